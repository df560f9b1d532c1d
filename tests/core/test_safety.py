"""Vehicles stop however a program ends: normal exit, an exception, Ctrl-C, SIGTERM (real processes)."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from mvp.safety import _CHAIN, StopGuard

CHILD = textwrap.dedent("""
    import sys, mvp
    how, path = sys.argv[1], sys.argv[2]
    fleet = mvp.Fleet.sim(3, seed=0, realtime=True, record=path)   # never closed by this script
    for k, t in enumerate(fleet.run(hz=20, seconds=30)):
        fleet.drive({v: (0.5, 0.5) for v in fleet.ids})
        if k == 5:
            print("driving", flush=True)
            if how == "exit":
                sys.exit(0)
            if how == "exception":
                raise RuntimeError("bug in the controller")
            if how == "leave":
                break
    if how == "leave":
        fleet.drive({v: (0.4, 0.4) for v in fleet.ids})   # drives again, then the script just ends
""")


def run_child(how, tmp_path, sig=None):
    path = tmp_path / f"{how}.jsonl"
    proc = subprocess.Popen([sys.executable, "-c", CHILD, how, str(path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.strip() == "driving", proc.stderr.read()
        if sig is not None:
            time.sleep(0.2)
            proc.send_signal(sig)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    rows = [json.loads(ln) for ln in path.read_text().splitlines()]
    return proc.returncode, rows, proc.stderr.read()


@pytest.mark.parametrize("how, sig, code", [
    ("exit", None, 0),
    ("leave", None, 0),
    ("exception", None, 1),
    ("sigint", signal.SIGINT, -signal.SIGINT),  # Python re-raises an uncaught Ctrl-C as the signal
    ("sigterm", signal.SIGTERM, 128 + signal.SIGTERM),
])
def test_process_end_stops_the_fleet(tmp_path, how, sig, code):
    returncode, rows, stderr = run_child(how, tmp_path, sig)
    assert returncode == code, stderr
    ticks = rows[1:]
    assert any(any(c != 0 for pair in r["cmd"] for c in pair) for r in ticks), "the child never drove"
    final = ticks[-1]
    assert final.get("stop") is True, f"no final stop row ({how})"
    assert all(c == 0 for pair in final["cmd"] for c in pair)
    if how == "sigint":
        assert "KeyboardInterrupt" in stderr


def test_stop_guard_runs_once_and_release():
    calls = []
    g = StopGuard(lambda: calls.append(1), name="test")
    g.trigger()
    g.trigger()
    assert calls == [1] and not g.active
    g2 = StopGuard(lambda: calls.append(2))
    g2.release()
    g2.trigger()
    assert calls == [1]
    with pytest.raises(TypeError, match="callable"):
        StopGuard(None)


def test_stop_guard_reports_a_failing_stop(capsys):
    def boom():
        raise OSError("port gone")

    StopGuard(boom, name="radio link").trigger()
    assert "stopping the radio link failed" in capsys.readouterr().err


def test_signal_handler_in_process_triggers_guards():
    if os.name != "posix":
        pytest.skip("POSIX signals")
    calls = []
    g = StopGuard(lambda: calls.append("stopped"))
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1)
    assert calls == ["stopped"]
    g.release()


def test_a_handler_installed_after_the_first_guard_is_chained_behind_the_next():
    """A library that replaces the SIGINT handler after one fleet existed must not silence the next fleet's
    stop: the new guard goes back in front, and the library's handler still runs after the stop."""
    if os.name != "posix":
        pytest.skip("POSIX signals")
    StopGuard(lambda: None).release()              # the chain is installed
    before, chained = signal.getsignal(signal.SIGINT), _CHAIN.previous.get(signal.SIGINT)
    seen = []

    def library_handler(signum, frame):
        seen.append("library")

    signal.signal(signal.SIGINT, library_handler)  # replaces ours
    try:
        g = StopGuard(lambda: seen.append("stopped"))
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        assert seen == ["stopped", "library"] and not g.active
        # SIG_IGN stays "ignore" after the stop: no KeyboardInterrupt
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        g = StopGuard(lambda: seen.append("stopped again"))
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        assert seen[-1] == "stopped again" and not g.active
    finally:                                       # as it was, for the tests after this one
        signal.signal(signal.SIGINT, before)
        _CHAIN.previous[signal.SIGINT] = chained
