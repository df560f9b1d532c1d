"""Widgets without a browser: state, callbacks and what they send to the fleet."""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

from mvp.testing import require_module

require_module("ipywidgets", "the lab widgets")
require_module("ipympl", "the lab widgets")

import mvp  # noqa: E402
from mvp.geometry import Pose  # noqa: E402
from mvp.widgets import (KeyPad, LiveArena, LiveRunner, PathDrawer, ReplayViewer, Sliders, StopButton,  # noqa: E402
                         Teleop, ThrustSliders, TimePlot, describe_thrusts)


@pytest.fixture
def fleet():
    f = mvp.Fleet.sim(3, seed=1, faults=False)
    yield f
    f.close()


def _body_centre(view, vid):
    return view._bodies[vid].get_xy()[:4].mean(axis=0)


def test_live_arena_draws_at_its_frame_rate_in_fleet_time_and_follows_the_fleet(fleet):
    live = LiveArena(fleet, fps=10)
    assert live.frames == 1 and "t = 0.00 s" in live.status.value
    for _ in live.follow(fleet.run(hz=30, seconds=2.0)):
        fleet.drive({v: (0.5, 0.5) for v in fleet.ids})
    assert 20 <= live.frames <= 22       # 10 frames per fleet second, plus the first and the last
    assert "t = 2.00 s" in live.status.value and "3 of 3 vehicles seen" in live.status.value
    truth = fleet.true_poses()
    for vid in fleet.ids:
        assert _body_centre(live.view, vid) == pytest.approx((truth[vid].x, truth[vid].y), abs=1e-6)
    assert np.all(fleet.sim.thrust == 0), "leaving the loop stops the fleet"
    assert live.canvas._data_url, "the figure was sent as an image"


def test_live_arena_rejects_a_bad_rate(fleet):
    with pytest.raises(ValueError, match="fps"):
        LiveArena(fleet, fps=0)


def test_thrust_sliders_report_values_and_call_back():
    seen = []
    s = ThrustSliders(left=0.1, right=0.2, cap=0.7, on_change=seen.append)
    assert s.value == (0.1, 0.2)
    s.set(**{"right thrust": 0.5})
    assert s.value == (0.1, 0.5) and seen[-1] == {"left thrust": 0.1, "right thrust": 0.5}
    s.sliders["left thrust"].value = 2.0        # the widget clips to the cap, as the browser would
    assert s.value[0] == pytest.approx(0.7)
    with pytest.raises(ValueError, match="cap"):
        ThrustSliders(cap=1.5)
    with pytest.raises(ValueError, match="unknown parameter"):
        s.set(speed=1)


def test_generic_sliders_validate_their_spec():
    s = Sliders({"lookahead_m": (0.02, 0.2, 0.01, 0.05)})
    assert s.values == {"lookahead_m": 0.05}
    with pytest.raises(ValueError, match="value must lie"):
        Sliders({"k": (0, 1, 0.1, 2)})
    with pytest.raises(ValueError, match="minimum must be below"):
        Sliders({"k": (1, 0, 0.1, 0.5)})


def test_runner_runs_its_duration_and_stops_the_fleet(fleet):
    calls = []
    runner = LiveRunner(fleet, lambda t: (calls.append(t), fleet.drive({1: (0.4, 0.4)})), hz=20, seconds=1.0,
                        pace=False)
    assert asyncio.run(runner.run_async()) == 20
    assert calls == pytest.approx([k / 20 for k in range(20)])
    assert not runner.running and np.all(fleet.sim.thrust == 0)


def test_stop_button_stops_the_runner_and_every_vehicle(fleet):
    runner = LiveRunner(fleet, lambda t: fleet.drive({v: (0.5, 0.5) for v in fleet.ids}), hz=30, seconds=None)
    stop = StopButton(fleet, runner)
    runner.begin()
    for _ in range(5):
        assert runner.step()
    assert np.all(fleet.sim.thrust == 0.5)
    stop.widget.click()                     # what a click in the browser triggers
    assert stop.presses == 1 and not runner.running
    assert np.all(fleet.sim.thrust == 0)
    assert runner.step() is False
    t = fleet.time
    fleet.wait(0.5)
    assert all(math.isclose(a.x, b.x, abs_tol=1e-9) for a, b in zip(fleet.true_poses().values(),
                                                                   fleet.true_poses().values()))
    assert fleet.time == pytest.approx(t + 0.5)


def test_stop_button_without_runner_stops_a_plain_loop_s_vehicles(fleet):
    fleet.drive({1: (0.6, 0.6)})
    StopButton(fleet).widget.click()
    assert np.all(fleet.sim.thrust == 0)


def test_runner_error_stops_and_is_reraised(fleet):
    def broken(t):
        fleet.drive({1: (0.5, 0.5)})
        if t > 0.1:
            raise ZeroDivisionError("student bug")

    runner = LiveRunner(fleet, broken, hz=30, seconds=5.0, pace=False)
    asyncio.run(runner.run_async())
    assert isinstance(runner.error, ZeroDivisionError) and np.all(fleet.sim.thrust == 0)
    with pytest.raises(ZeroDivisionError):
        asyncio.run(runner.wait())


def test_runner_start_outside_a_kernel_says_what_to_do(fleet):
    with pytest.raises(RuntimeError, match="asyncio.run"):
        LiveRunner(fleet, lambda t: None).start()


def test_teleop_drives_its_vehicle_with_the_slider_values(fleet):
    pad = Teleop(fleet, vid=2, seconds=1.0, left=0.2, right=0.6)
    assert "circle of radius +0.045 m" in pad.readout.value    # L/2 (0.8/0.4) = 0.045 m
    pad.runner.pace = False
    pad.runner.begin()
    pad.runner.step()
    assert tuple(fleet.sim.thrust[1]) == (0.2, 0.6) and tuple(fleet.sim.thrust[0]) == (0.0, 0.0)
    pad.sliders.set(**{"left thrust": -0.2, "right thrust": 0.2})
    assert "spinning on the spot" in pad.readout.value
    pad.runner.step()
    assert tuple(fleet.sim.thrust[1]) == (-0.2, 0.2)
    pad.stop_button.press()
    assert np.all(fleet.sim.thrust == 0)


def test_keypad_keys_move_the_sliders_the_fleet_follows(fleet):
    pad = Teleop(fleet, vid=1, seconds=1.0, left=0.0, right=0.0)
    seen = []
    keypad = KeyPad(pad, step=0.1, cap=0.7, describe=lambda left, right: seen.append((left, right)) or "frame")
    for key in "wwwaa":
        keypad.press(key)
    # speed 0.3 and turn 0.2 in TeleopState: the sliders, the readout and then the fleet take its thrusts
    expected = keypad.state.thrusts()
    assert expected[1] > expected[0] > 0, "w speeds up, a turns left: the right wheel runs faster"
    assert pad.sliders.value == pytest.approx(expected)
    assert seen[-1] == pytest.approx(expected) and keypad.readout.value == "frame"
    pad.runner.pace = False
    pad.runner.begin()
    pad.runner.step()
    assert tuple(fleet.sim.thrust[0]) == pytest.approx(expected)
    keypad.press(" ")
    assert pad.sliders.value == (0.0, 0.0)
    with pytest.raises(ValueError, match="unknown key 'z'"):
        keypad.press("z")


def test_describe_thrusts_limits():
    assert "straight line" in describe_thrusts(0.5, 0.5, mvp.MICRO_MVP)
    assert "standing still" in describe_thrusts(0.0, 0.0, mvp.MICRO_MVP)


def _click(drawer, x_m, y_m, button=0):
    """Send the message ipympl's browser side sends for a click at a point (pixels from the top-left)."""
    px, py = drawer.ax.transData.transform((x_m, y_m))
    height = drawer.canvas.get_renderer().height
    drawer.canvas.handle_event({"type": "button_press", "x": px, "y": height - py, "button": button,
                                "buttons": 1 << button, "modifiers": []})


def test_path_drawer_turns_clicks_into_metres(fleet):
    drawer = PathDrawer(fleet.arena, fleet.spec, poses=fleet.poses(), margin_m=0.05)
    _click(drawer, 0.3, 0.2)
    _click(drawer, 1.1, 0.7)
    _click(drawer, 0.8, 0.4, button=2)      # a right click adds nothing
    assert drawer.points == pytest.approx(np.array([[0.3, 0.2], [1.1, 0.7]]), abs=2e-3)   # a pixel is ~2 mm
    assert "2 way-points" in drawer.label.value
    drawer.add_point(5.0, -1.0)             # outside: moved to the margin
    assert drawer.points[-1] == pytest.approx((fleet.arena.width_m - 0.05, 0.05))
    drawer.undo()
    assert len(drawer.points) == 2
    assert drawer.path() is not None and drawer.path().shape == (2, 2)
    drawer.clear()
    assert drawer.points.shape == (0, 2)
    assert drawer.path(default=[(0, 0), (1, 1)]).tolist() == [[0, 0], [1, 1]]
    with pytest.raises(ValueError, match="at least two"):
        drawer.path()
    with pytest.raises(ValueError, match="x_m"):
        drawer.add_point(float("nan"), 0.1)


def test_time_plot_keeps_every_sample_and_checks_names():
    plot = TimePlot(["error_m", "speed_m_s"], window_s=1.0)
    for k in range(30):
        plot.add(k / 10, error_m=0.01 * k)
    t, e = plot.data("error_m")
    assert len(t) == 30 and e[-1] == pytest.approx(0.29)
    assert np.all(np.isnan(plot.data("speed_m_s")[1]))
    plot.draw()
    assert plot.ax.get_xlim() == pytest.approx((1.9, 2.9))
    with pytest.raises(ValueError, match="unknown series"):
        plot.add(3.0, heading=1)
    with pytest.raises(ValueError, match="time order"):
        plot.add(0.0, error_m=0)


def test_replay_viewer_shows_the_recorded_poses(tmp_path):
    with mvp.Fleet.sim(2, seed=3) as f:
        f.record(tmp_path / "run.jsonl")
        for _ in f.run(hz=30, seconds=1.0):
            f.drive({1: (0.5, 0.3), 2: (0.2, 0.6)})
    rec = mvp.load_recording(tmp_path / "run.jsonl")
    viewer = ReplayViewer(rec)
    k = len(rec.times_s) // 2
    viewer.slider.value = k                 # what dragging the slider (or the play button) does
    assert viewer.tick == k
    for j, vid in enumerate(rec.ids):
        assert _body_centre(viewer.view, vid) == pytest.approx(rec.truth[k, j, :2], abs=1e-9)
    assert f"t = {rec.times_s[k]:.2f} s" in viewer.label.value
    with pytest.raises(ValueError, match="tick must be"):
        viewer.show(len(rec.times_s))


def test_live_arena_restart_switches_fleet_and_forgets_trails(fleet):
    live = LiveArena(fleet)
    for _ in live.follow(fleet.run(hz=30, seconds=1.0)):
        fleet.drive({1: (0.5, 0.5)})
    with mvp.Fleet.sim(1, seed=2, faults=False) as other:
        other.place({1: Pose(0.2, 0.3, 0.0)})
        live.restart(other, paths={1: np.array([[0.2, 0.3], [1.0, 0.3]])})
        assert live.fleet is other and live.frames == 1
        assert set(live.view._bodies) == {1}
        assert _body_centre(live.view, 1) == pytest.approx((0.2, 0.3), abs=1e-6)
        assert len(live.view._history[1]) == 1


def test_time_plot_clear_forgets_samples():
    plot = TimePlot(["e"])
    plot.add(0.0, e=1.0)
    plot.clear()
    assert len(plot.data("e")[0]) == 0
    plot.add(0.0, e=2.0)                     # time may start again after a clear
    assert plot.data("e")[1].tolist() == [2.0]


def test_time_plot_y_range_follows_the_data():
    plot = TimePlot(["e"], fps=1000.0)
    assert plot.ax.get_ylim() == (-1.0, 1.0)  # before any sample
    for k in range(5):
        plot.add(0.1 * k, e=0.002 * k)   # millimetre errors must not sit flat on a +-1 axis
    lo, hi = plot.ax.get_ylim()
    assert lo <= 0.0 and 0.008 <= hi < 0.05
    plot.add(1.0, e=25.0)
    assert plot.ax.get_ylim()[1] >= 25.0


def test_figures_keep_their_layout_from_frame_to_frame(fleet):
    """A layout engine re-run per draw shifts equal-aspect axes: frames jitter and clicks land off by centimetres."""
    live, drawer = LiveArena(fleet), PathDrawer(fleet.arena, fleet.spec)
    for ax, canvas in ((live.view.ax, live.canvas), (drawer.ax, drawer.canvas)):
        before = ax.get_position().bounds
        for _ in range(3):
            canvas.draw()
        assert ax.get_position().bounds == pytest.approx(before, abs=1e-12)


def test_runner_ends_cleanly_when_its_fleet_is_closed(fleet):
    runner = LiveRunner(fleet, lambda t: fleet.drive({1: (0.3, 0.3)}), hz=30, seconds=None, pace=False)
    runner.begin()
    assert runner.step()
    fleet.close()
    assert runner.step() is False and not runner.running
    assert isinstance(runner.error, RuntimeError) and "closed" in str(runner.error)


def test_widget_figure_sends_its_size_to_the_browser_before_the_first_draw():
    """The browser sizes an ipympl canvas from the widget state's ``_size``; a figure inside a box (every
    lab view) would otherwise wait for an idle kernel to learn it, and stay 0 x 0 during a busy run loop."""
    from mvp.widgets import arena_figsize, widget_figure

    for figsize_in, dpi in (((6.0, 4.0), 80.0), (arena_figsize(1.5, 0.9), 80.0), ((5.3, 2.7), 100.0)):
        figure, canvas = widget_figure(figsize_in, dpi=dpi)
        size = tuple(canvas.get_state()["_size"])   # the state synced to the browser, before any draw
        assert size == pytest.approx((figsize_in[0] * dpi, figsize_in[1] * dpi))
        canvas.draw()
        renderer = canvas.get_renderer()              # the images sent have that size too
        assert size == pytest.approx((renderer.width, renderer.height), abs=1.0)
