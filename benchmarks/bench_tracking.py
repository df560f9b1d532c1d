"""Tracking benchmark: pipeline frame rate on 1080p frames with 50 tags, and pose-stream latency.

Run ``python benchmarks/bench_tracking.py`` (about 2 minutes) or ``--quick`` (about 40 s);
``--only stream`` or ``--only pipeline`` runs one part, ``--gil`` adds the stream with a busy
Python thread in the receiving process.
The pipeline runs on one core (``cv2.setNumThreads(1)``).

Baselines, measured in the same run on the same frames / bytes:

- pipeline: OpenCV's ``cv2.aruco.ArucoDetector`` with default parameters on every full
  frame (detection only: no pose, no calibration), with its recall on the same frames;
- pose stream: raw pyzmq PUB/SUB ``send``/``recv`` of the same bytes (default socket options,
  blocking ``recv``), one process publishing and another receiving, like the stream under test.
  Measured two ways, one publisher process serving all of it and this process receiving:
  interleaved (every frame goes out on both streams, ours first and raw half a frame later, and
  this process waits on each in turn, so both see the same moments of machine load: the goal
  line), and as whole runs alternating ABBA over several rounds (median per-round ratio and its
  spread). On a machine shared with other work the p99s are mostly other processes' time
  slices; the interleaved figures are the stable ones.

Goals (from the tracking issue): pipeline >= 60 fps (stretch 120) and >= 4x the
baseline at the same recall; stream p99 <= 1.3x raw; a 50 Hz reader never reads a
frame older than one frame.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import struct
import sys
import time

import numpy as np


# --------------------------------------------------------------------------- pipeline
def make_sequence(n_frames: int, seed: int = 3, image_size: tuple[int, int] = (1920, 1080)):
    """Rendered 1080p frames of 50 vehicles driving arcs at up to top speed, 60 fps, with motion blur.

    Speeds are lowered (down to standing still) for vehicles whose paths would cross another's,
    so no vehicle drives over another and every tag in view is truly visible.
    """
    from mvp.geometry import Pose
    from mvp.sim.camera import SyntheticCamera
    from mvp.tracking.scenes import random_poses
    from mvp.vehicle import MICRO_MVP, integrate_ddr

    from mvp.sim.camera import CameraGeometry

    cam = SyntheticCamera(CameraGeometry.overhead(image_size=image_size), seed=seed)
    rng = np.random.default_rng(seed)
    start = random_poses(50, seed=seed, clearance_m=0.01)
    ids = sorted(start)
    v = rng.uniform(-1, 1, 50) * MICRO_MVP.max_speed_m_s
    w = rng.uniform(-1.5, 1.5, 50)
    sep = 2 * MICRO_MVP.bounding_radius_m + 0.004

    def paths(v, w):
        x = np.array([start[i].x for i in ids])
        y = np.array([start[i].y for i in ids])
        t = np.array([start[i].theta for i in ids])
        out = []
        for _ in range(n_frames):
            out.append((x.copy(), y.copy(), t.copy()))
            x, y, t = (np.asarray(a) for a in integrate_ddr(x, y, t, v, w, 1 / 60))
        return out

    for _ in range(60):
        p = paths(v, w)
        xs = np.stack([q[0] for q in p])
        ys = np.stack([q[1] for q in p])
        d = np.hypot(xs[:, :, None] - xs[:, None, :], ys[:, :, None] - ys[:, None, :]).min(axis=0)
        np.fill_diagonal(d, np.inf)
        bad = np.unique(np.argwhere(d < sep)[:, 0])
        if bad.size == 0:
            break
        v[bad] *= 0.5
        w[bad] *= 0.5
    frames = []
    for k, (x, y, t) in enumerate(paths(v, w)):
        poses = {i: Pose(float(x[j]), float(y[j]), float(t[j])) for j, i in enumerate(ids)}
        frames.append(cam.render(poses, time_s=k / 60, twists={i: (float(v[j]), float(w[j])) for j, i in enumerate(ids)}))
    return cam, frames


def ping_pong(n_distinct: int, n_total: int) -> list[int]:
    """Frame order 0..n-1, n-2..1, 0.. so motion stays continuous when frames are replayed."""
    cycle = list(range(n_distinct)) + list(range(n_distinct - 2, 0, -1))
    return [cycle[k % len(cycle)] for k in range(n_total)]


def bench_pipeline(n_distinct: int, n_total: int, image_size: tuple[int, int] = (1920, 1080)) -> dict:
    import cv2

    from mvp.tracking import Calibration, Tracker
    from mvp.tracking.markers import default_parameters, dictionary

    cv2.setNumThreads(1)
    t0 = time.perf_counter()
    cam, frames = make_sequence(n_distinct, image_size=image_size)
    print(f"rendered {n_distinct} distinct {image_size[0]}x{image_size[1]} frames of 50 vehicles in {time.perf_counter() - t0:.1f} s")
    order = ping_pong(n_distinct, n_total)
    cal = Calibration.from_geometry(cam.geometry, 0.06)

    # ours: the full pipeline, frame -> poses in metres (filtered), on the replayed sequence
    tracker = Tracker(cal, vehicles={i: i for i in range(50)})
    times, cpu, found, expected, pos_err, head_err, size_err = [], [], 0, 0, [], [], []
    for k, idx in enumerate(order):
        f = frames[idx]
        f.time_s = k / 60
        t, c = time.perf_counter(), time.thread_time()
        out = tracker.process(f)
        times.append(time.perf_counter() - t)
        cpu.append(time.thread_time() - c)
        expected += len(f.visible)
        for tag in f.visible:
            m = out.measurements.get(tag)
            if m is not None:
                found += 1
                tr = f.truth[tag]
                pos_err.append(math.hypot(m.pose.x - tr.x, m.pose.y - tr.y))
                head_err.append(math.atan2(math.sin(m.pose.theta - tr.theta), math.cos(m.pose.theta - tr.theta)))
                size_err.append(m.size_error)
    ours = {
        "fps": len(times) / sum(times),
        "cpu_fps": len(cpu) / sum(cpu),
        "p50_ms": 1e3 * float(np.percentile(times, 50)),
        "p99_ms": 1e3 * float(np.percentile(times, 99)),
        "recall": found / expected,
        "pos_rms_mm": 1e3 * float(np.sqrt(np.mean(np.square(pos_err)))) if pos_err else math.nan,
        "head_rms_deg": math.degrees(float(np.sqrt(np.mean(np.square(head_err))))) if head_err else math.nan,
        "head_max_deg": math.degrees(float(np.max(np.abs(head_err)))) if head_err else math.nan,
        "size_err": float(np.mean(size_err)) if size_err else math.nan,
    }

    # baseline: bare default ArucoDetector on the same frames
    det = cv2.aruco.ArucoDetector(dictionary(), default_parameters())
    btimes, bcpu, bfound, bexpected = [], [], 0, 0
    for idx in order:
        f = frames[idx]
        t, c = time.perf_counter(), time.thread_time()
        _, ids, _ = det.detectMarkers(f.image)
        btimes.append(time.perf_counter() - t)
        bcpu.append(time.thread_time() - c)
        got = set() if ids is None else set(int(i) for i in ids.ravel())
        bexpected += len(f.visible)
        bfound += len(got & f.visible)
    base = {
        "fps": len(btimes) / sum(btimes),
        "cpu_fps": len(bcpu) / sum(bcpu),
        "p50_ms": 1e3 * float(np.percentile(btimes, 50)),
        "p99_ms": 1e3 * float(np.percentile(btimes, 99)),
        "recall": bfound / bexpected,
    }
    return {"ours": ours, "base": base, "frames": len(order)}


# --------------------------------------------------------------------------- stream
def _records(n: int, k: int):
    from mvp.tracking.stream import RECORD

    rec = np.zeros(n, RECORD)
    rec["vehicle"] = np.arange(n)
    rec["tag"] = np.arange(n)
    rec["status"] = 3
    rec["x"] = 0.01 * np.arange(n) + 1e-5 * k
    rec["y"] = 0.45
    rec["theta"] = 0.1
    rec["cov"] = 1e-6
    return rec


def _bind_run(kind: str, endpoint, rec: list, template: list):
    """Bind the PUB socket(s) of one run; returns ``send(k, start_s, period_s)`` and ``close()``.

    ``send`` puts out frame ``k`` of a run started at ``start_s`` (``time.monotonic()``) with frames
    ``period_s`` apart. ``kind="ours"``: a :class:`~mvp.tracking.stream.PosePublisher` on ``endpoint``;
    ``kind="raw"``: a plain pyzmq PUB socket on ``endpoint`` sending the same bytes (``template``), the
    frame number and the send time (frame-time field) written into the header; ``kind="pair"``: both,
    ``endpoint = (ours, raw)``, frame ``k`` on ours, then on raw half a period later.
    """
    import zmq

    from mvp.tracking.stream import PosePublisher

    if kind not in ("ours", "raw", "pair"):
        raise ValueError(f"kind must be 'ours', 'raw' or 'pair'; got {kind!r}")
    ep_ours, ep_raw = {"ours": (endpoint, None), "raw": (None, endpoint), "pair": endpoint}[kind]
    off = struct.calcsize("<4sHHQQ")  # the frame-time field; the frame number is the 8 bytes before it
    pub = PosePublisher(ep_ours) if ep_ours is not None else None
    if ep_raw is not None:
        ctx = zmq.Context()
        sock = ctx.socket(zmq.PUB)
        sock.setsockopt(zmq.LINGER, 0)
        sock.bind(ep_raw)

    def send_ours(k: int) -> None:
        pub.send_records(k, time.time(), rec[k % 4])

    def send_raw(k: int) -> None:
        msg = template[k % 4]
        struct.pack_into("<Q", msg, off - 8, k)  # the frame number, to pair the two streams
        struct.pack_into("<d", msg, off, time.time())  # the same bytes, with the send time
        sock.send(msg)

    if kind == "pair":

        def send(k: int, start_s: float, period_s: float) -> None:
            send_ours(k)
            time.sleep(max(0.0, start_s + (k + 0.5) * period_s - time.monotonic()))
            send_raw(k)

    else:
        send_one = send_ours if kind == "ours" else send_raw

        def send(k: int, start_s: float, period_s: float) -> None:
            send_one(k)

    def close() -> None:
        if pub is not None:
            pub.close()
        if ep_raw is not None:
            sock.close(0)
            ctx.term()

    return send, close


def _stream_server(conn, sent) -> None:
    """Child process: publishes on request, one run at a time, until told to stop (or left alone for a minute).

    Each request ``(kind, endpoint, n_msgs, hz)`` binds fresh PUB sockets (see :func:`_bind_run`:
    ``"ours"``, ``"raw"`` or both interleaved, ``"pair"``). Replies ``"bound"``, waits for ``"go"``
    (the receiver has connected), then sends ``n_msgs`` frames of 50 vehicles at ``hz`` (``sent``
    holds the newest frame number sent), and replies ``"done"``.
    """
    from mvp.tracking.stream import encode

    rec = [_records(50, k) for k in range(4)]
    template = [bytearray(encode(0, 0.0, r)) for r in rec]
    while conn.poll(60):
        cmd = conn.recv()
        if cmd is None:
            return
        kind, endpoint, n_msgs, hz = cmd
        send, close = _bind_run(kind, endpoint, rec, template)
        try:
            sent.value = -1
            conn.send("bound")
            if conn.poll(10):
                conn.recv()
                time.sleep(0.5)  # subscription handshake
                period = 1.0 / hz
                start = time.monotonic()
                for k in range(n_msgs):
                    send(k, start, period)
                    sent.value = k
                    time.sleep(max(0.0, start + (k + 1) * period - time.monotonic()))
                time.sleep(0.2)
        finally:
            close()
        conn.send("done")


class _StreamServer:
    """The publishing child process, started once and reused by every run (so runs alternate cheaply)."""

    def __init__(self) -> None:
        ctx = mp.get_context("spawn")
        self.conn, child = ctx.Pipe()
        self.sent = ctx.Value("q", -1)
        self.proc = ctx.Process(target=_stream_server, args=(child, self.sent), daemon=True)
        self.proc.start()
        self._port = 5580

    def start(self, kind: str, n_msgs: int, hz: float = 60.0):
        """Have it bind and get ready for a run; returns the endpoint (for ``"pair"``: ours, raw)."""
        self._port += 2
        endpoint = f"tcp://127.0.0.1:{self._port}"
        if kind == "pair":
            endpoint = (endpoint, f"tcp://127.0.0.1:{self._port + 1}")
        self.conn.send((kind, endpoint, n_msgs, hz))
        if not self.conn.poll(30) or self.conn.recv() != "bound":
            raise RuntimeError("the publisher process did not start its run")
        return endpoint

    def go(self) -> None:
        self.conn.send("go")

    def finished(self) -> bool:
        return self.conn.poll(0)

    def wait_done(self) -> None:
        if not self.conn.poll(30) or self.conn.recv() != "done":
            raise RuntimeError("the publisher process did not finish its run")

    def close(self) -> None:
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self.proc.join(timeout=10)
        if self.proc.is_alive():
            self.proc.terminate()


def _latency_run(server: _StreamServer, kind: str, n_msgs: int) -> tuple[np.ndarray, np.ndarray]:
    """One run: publisher process -> this process, ``n_msgs`` at 60 Hz. Latencies (s), and for ours
    also to the ``{vid: Pose}`` dict built. The first few messages (connection set-up) are dropped."""
    import zmq

    from mvp.tracking.stream import PoseClient

    endpoint = server.start(kind, n_msgs)
    lat, lat_poses = [], []
    off = struct.calcsize("<4sHHQQ")
    deadline = time.monotonic() + n_msgs / 60.0 + 10
    if kind == "ours":
        client = PoseClient(endpoint)
        server.go()
        while time.monotonic() < deadline and len(lat) < n_msgs and not server.finished():
            try:
                snap = client.wait_next(0.5)
            except TimeoutError:
                continue
            delivered = time.time()
            _ = snap.poses  # the client API's Pose dict, built on first access
            lat_poses.append(time.time() - snap.frame_time_s)
            lat.append(delivered - snap.frame_time_s)
        client.close()
    else:
        zctx = zmq.Context()
        sub = zctx.socket(zmq.SUB)
        sub.setsockopt(zmq.LINGER, 0)
        sub.setsockopt(zmq.SUBSCRIBE, b"")
        sub.setsockopt(zmq.RCVTIMEO, 500)
        sub.connect(endpoint)
        server.go()
        while time.monotonic() < deadline and len(lat) < n_msgs and not server.finished():
            try:
                msg = sub.recv()
            except zmq.Again:
                continue
            lat.append(time.time() - struct.unpack_from("<d", msg, off)[0])
        sub.close(0)
        zctx.term()
    server.wait_done()
    return np.array(lat[5:]), np.array(lat_poses[5:])


def bench_stream_interleaved(n_msgs: int) -> tuple[np.ndarray, np.ndarray]:
    """Ours and raw interleaved message by message: the publisher process sends frame k on both streams,
    ours at k / 60 s and raw half a period later; this process waits on the client, then on the raw
    socket, in turn. Both see the same moments of machine load. Returns paired latencies (s)."""
    import zmq

    from mvp.tracking.stream import PoseClient

    server = _StreamServer()
    ours, raw = [], []
    off = struct.calcsize("<4sHHQQ")
    try:
        ep_ours, ep_raw = server.start("pair", n_msgs)
        client = PoseClient(ep_ours)
        zctx = zmq.Context()
        sub = zctx.socket(zmq.SUB)
        sub.setsockopt(zmq.LINGER, 0)
        sub.setsockopt(zmq.SUBSCRIBE, b"")
        sub.setsockopt(zmq.RCVTIMEO, 500)
        sub.connect(ep_raw)
        server.go()
        deadline = time.monotonic() + n_msgs / 60.0 + 10
        frame = -1
        while time.monotonic() < deadline and len(raw) < n_msgs and not server.finished():
            try:
                snap = client.wait_next(0.5)
            except TimeoutError:
                continue
            a = time.time() - snap.frame_time_s
            try:
                while True:  # the raw message of the same frame (older ones, queued after a stall, skipped)
                    msg = sub.recv()
                    b = time.time() - struct.unpack_from("<d", msg, off)[0]
                    if struct.unpack_from("<Q", msg, off - 8)[0] >= snap.frame:
                        break
            except zmq.Again:
                continue
            if struct.unpack_from("<Q", msg, off - 8)[0] == snap.frame > frame:  # a pair of the same frame
                ours.append(a)
                raw.append(b)
                frame = snap.frame
        client.close()
        sub.close(0)
        zctx.term()
        server.wait_done()
    finally:
        server.close()
    return np.array(ours[5:]), np.array(raw[5:])


class _BusyThread:
    """A Python thread that keeps the CPU (and the GIL) busy while a run receives, at a given switch interval."""

    def __init__(self, switch_s: float) -> None:
        self.switch_s = switch_s

    def __enter__(self) -> "_BusyThread":
        import threading

        self._old = sys.getswitchinterval()
        sys.setswitchinterval(self.switch_s)
        self._stop = threading.Event()

        def spin():
            while not self._stop.is_set():
                sum(range(2000))

        self._thread = threading.Thread(target=spin, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        sys.setswitchinterval(self._old)


def bench_stream(rounds: int, n_msgs: int, busy_switch_s: float | None = None) -> dict:
    """Client and raw runs alternating (ABBA) in this one process against one publisher process.

    With ``busy_switch_s``, a busy Python thread runs in this process during every run, with
    ``sys.setswitchinterval(busy_switch_s)``.
    """
    import contextlib

    server = _StreamServer()
    runs: dict[str, list[np.ndarray]] = {"ours": [], "raw": [], "poses": []}
    try:
        for r in range(rounds):
            for kind in (("ours", "raw") if r % 2 == 0 else ("raw", "ours")):
                with _BusyThread(busy_switch_s) if busy_switch_s is not None else contextlib.nullcontext():
                    lat, lat_poses = _latency_run(server, kind, n_msgs)
                runs[kind].append(lat)
                if kind == "ours":
                    runs["poses"].append(lat_poses)
    finally:
        server.close()
    return runs


def _staleness_run(server: _StreamServer, conflate: bool, seconds: float) -> tuple[int, float, float]:
    """A reader polling at 50 Hz while 60 Hz frames arrive.

    Returns the worst number of frames the read was behind the newest frame sent before the
    read started, the fraction of reads at most one frame behind, and the worst age (s).
    """
    import zmq

    from mvp.tracking.stream import PoseClient, decode

    n_msgs = int(seconds * 60)
    endpoint = server.start("ours", n_msgs)
    behind, age = [], []
    if conflate:
        client = PoseClient(endpoint)
        read = client.latest
    else:
        zctx = zmq.Context()
        sub = zctx.socket(zmq.SUB)  # a plain SUB queue: one message per read
        sub.setsockopt(zmq.LINGER, 0)
        sub.setsockopt(zmq.SUBSCRIBE, b"")
        sub.connect(endpoint)

        class _Snap:
            def __init__(self, header):
                self.frame, self.frame_time_s = header["frame"], header["frame_time_s"]

        def read():
            try:
                return _Snap(decode(sub.recv(zmq.NOBLOCK))[0])
            except zmq.Again:
                return None

    server.go()
    t_end = time.monotonic() + seconds + 3
    nxt = time.monotonic()
    while time.monotonic() < t_end and not server.finished():
        latest = server.sent.value  # newest frame already sent when the read starts
        snap = read()
        # scored while frames still come (once the publisher stops, the last frame only ages)
        if snap is not None and getattr(snap, "frame", -1) >= 0 and 0 <= latest < n_msgs - 1:
            behind.append(latest - snap.frame)
            age.append(time.time() - snap.frame_time_s)
        nxt += 0.02
        time.sleep(max(0.0, nxt - time.monotonic()))
    if conflate:
        client.close()
    else:
        sub.close(0)
        zctx.term()
    server.wait_done()
    if not behind:
        return -1, math.nan, math.nan
    return max(behind), float(np.mean(np.array(behind) <= 1)), max(age)


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "BELOW GOAL"


def _load() -> str:
    return f"{os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else "n/a"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short smoke run")
    parser.add_argument("--rounds", type=int, default=None, help="client/raw stream rounds (default 4, quick 2)")
    parser.add_argument("--only", choices=("pipeline", "stream"), help="run one part only")
    parser.add_argument("--gil", action="store_true",
                        help="also measure the stream with a busy Python thread in the receiving process (switch interval 5 ms and 0.5 ms)")
    args = parser.parse_args(argv)
    n_distinct, n_total = (10, 40) if args.quick else (40, 300)
    rounds = args.rounds if args.rounds is not None else (2 if args.quick else 4)
    if rounds < 1:
        parser.error("--rounds must be >= 1")
    n_msgs = 120 if args.quick else 180
    stale_s = 2.0 if args.quick else 4.0
    print(f"load average (1 min) at start: {_load()} on {os.cpu_count()} CPUs")

    # the stream first, while this process is fresh: after the pipeline part (hundreds of MB of frames
    # allocated and freed, caches full of image data) the client runs measured 1.5x slower at p50
    # while the raw runs did not change
    if args.only != "pipeline":
        status = _report_stream(rounds, n_msgs, stale_s)
        if status:
            return status
        if args.gil:
            _report_gil(max(1, rounds // 2), n_msgs)
    if args.only != "stream":
        _report_pipeline(n_distinct, n_total)
    return 0


def _report_gil(rounds: int, n_msgs: int) -> None:
    print(f"== pose stream with a busy Python thread in the receiving process ({rounds} rounds each; not a goal) ==")
    us = lambda a, q: 1e6 * float(np.percentile(a, q))  # noqa: E731
    for switch_s in (0.005, 0.0005):
        runs = bench_stream(rounds, n_msgs, busy_switch_s=switch_s)
        ours, raw = np.concatenate(runs["ours"]), np.concatenate(runs["raw"])
        print(f"  sys.setswitchinterval({switch_s:g}): client p50 {us(ours, 50):7.1f} us p99 {us(ours, 99):8.1f} us |"
              f" raw p50 {us(raw, 50):7.1f} us p99 {us(raw, 99):8.1f} us  (both wait for the GIL after the receive)")


def _report_pipeline(n_distinct: int, n_total: int) -> None:
    print("== pipeline: frame -> poses in metres, 1920x1080, 50 tags, one core ==")
    r = bench_pipeline(n_distinct, n_total)
    o, b = r["ours"], r["base"]
    print("  ours (window search near predictions, whole-frame search for missing tags every 30 frames, filter):")
    print(f"    {o['fps']:7.1f} fps   p50 {o['p50_ms']:.2f} ms  p99 {o['p99_ms']:.2f} ms   recall {o['recall'] * 100:.2f} %"
          f"   position RMS {o['pos_rms_mm']:.3f} mm  heading RMS {o['head_rms_deg']:.3f} deg")
    print("  baseline: cv2.aruco.ArucoDetector, default parameters, whole frame (detection only):")
    print(f"    {b['fps']:7.1f} fps   p50 {b['p50_ms']:.2f} ms  p99 {b['p99_ms']:.2f} ms   recall {b['recall'] * 100:.2f} %")
    ratio = o["fps"] / b["fps"]
    print(f"  ratio ours / baseline: {ratio:.2f}x  [{r['frames']} frames]")
    print(f"  on this thread's CPU time (what other processes on the machine do not inflate): ours {o['cpu_fps']:.1f} fps,"
          f" baseline {b['cpu_fps']:.1f} fps, ratio {o['cpu_fps'] / b['cpu_fps']:.2f}x")
    print(f"  goal >= 60 fps: {o['fps']:.1f} fps  {_verdict(o['fps'] >= 60)}")
    print(f"  goal >= 4x the default detector: {ratio:.2f}x  {_verdict(ratio >= 4)}")
    print(f"  goal same recall (>= 99.5 % and >= the baseline's - 0.1 %): {o['recall'] * 100:.2f} %"
          f"  {_verdict(o['recall'] >= 0.995 and o['recall'] >= b['recall'] - 0.001)}")

    n7, t7 = max(6, n_distinct // 2), max(20, n_total // 3)
    print("== pipeline at 1280x720 (cells of 4.4 px: the corner refinement window scales to them), 50 tags, one core ==")
    r = bench_pipeline(n7, t7, image_size=(1280, 720))
    o, b = r["ours"], r["base"]
    print(f"  ours: {o['fps']:7.1f} fps (CPU time {o['cpu_fps']:.1f})  recall {o['recall'] * 100:.2f} %  position RMS {o['pos_rms_mm']:.3f} mm"
          f"  heading RMS {o['head_rms_deg']:.3f} deg (worst {o['head_max_deg']:.2f})  tag size {o['size_err'] * 100:+.2f} %")
    print(f"  baseline (default detector): {b['fps']:7.1f} fps (CPU time {b['cpu_fps']:.1f})  recall {b['recall'] * 100:.2f} %   [{r['frames']} frames]")
    print(f"  1080p accuracy goals held at 720p (recall >= 99.5 %, position RMS <= 2 mm, heading RMS <= 0.5 deg):"
          f"  {_verdict(o['recall'] >= 0.995 and o['pos_rms_mm'] <= 2 and o['head_rms_deg'] <= 0.5)}")


def _report_stream(rounds: int, n_msgs: int, stale_s: float) -> int:
    us = lambda a, q: 1e6 * float(np.percentile(a, q))  # noqa: E731
    print(f"== pose stream, interleaved: 50 vehicles at 60 Hz on both streams, one publisher process -> this process,"
          f" loopback; frame k goes out on ours, then half a period later on raw; {rounds} x {n_msgs} frames ==")
    ia, ib = bench_stream_interleaved(rounds * n_msgs)
    if ia.size < rounds * 10:
        print("  too few paired messages received")
        return 1
    seg = np.array_split(np.arange(ia.size), rounds)
    q50 = np.array([us(ia[i], 50) / us(ib[i], 50) for i in seg])
    q99 = np.array([us(ia[i], 99) / us(ib[i], 99) for i in seg])
    print(f"  ours, PosePublisher.send_records -> PoseClient.wait_next returns: p50 {us(ia, 50):7.1f} us  p99 {us(ia, 99):7.1f} us  [{ia.size} msgs]")
    print(f"  baseline: raw pyzmq PUB send / SUB recv of the same bytes:        p50 {us(ib, 50):7.1f} us  p99 {us(ib, 99):7.1f} us  [{ib.size} msgs]")
    print(f"  ratio ours / raw, all frames: p50 {us(ia, 50) / us(ib, 50):.2f}x  p99 {us(ia, 99) / us(ib, 99):.2f}x;"
          f"  per block of {seg[0].size} frames, median [min - max]: p50 {np.median(q50):.2f}x [{q50.min():.2f} - {q50.max():.2f}]"
          f"  p99 {np.median(q99):.2f}x [{q99.min():.2f} - {q99.max():.2f}]")
    print(f"  goal p99 <= 1.3x raw (all interleaved frames): {us(ia, 99) / us(ib, 99):.2f}x  {_verdict(us(ia, 99) / us(ib, 99) <= 1.3)}")

    print(f"== pose stream: 50 vehicles at 60 Hz, publisher process -> this process, loopback, "
          f"{rounds} rounds of client and raw runs alternating (ABBA), {n_msgs} messages each ==")
    runs = bench_stream(rounds, n_msgs)
    if any(a.size == 0 for a in runs["ours"] + runs["raw"]):
        print("  no messages received in a run")
        return 1
    for k, (a, c) in enumerate(zip(runs["ours"], runs["raw"])):
        print(f"  round {k + 1}: client p50 {us(a, 50):6.1f} us p99 {us(a, 99):7.1f} us | raw p50 {us(c, 50):6.1f} us p99 {us(c, 99):7.1f} us"
              f" | ratio p50 {us(a, 50) / us(c, 50):.2f}x p99 {us(a, 99) / us(c, 99):.2f}x")
    ours, raw, poses = (np.concatenate(runs[k]) for k in ("ours", "raw", "poses"))
    r50 = np.array([us(a, 50) / us(c, 50) for a, c in zip(runs["ours"], runs["raw"])])
    r99 = np.array([us(a, 99) / us(c, 99) for a, c in zip(runs["ours"], runs["raw"])])
    print("  all rounds pooled:")
    print(f"    ours, PosePublisher.send_records -> PoseClient.wait_next returns:  p50 {us(ours, 50):7.1f} us  p99 {us(ours, 99):7.1f} us  [{ours.size} msgs]")
    print(f"    ours, ... and the {{vid: Pose}} dict of 50 built (snapshot.poses): p50 {us(poses, 50):7.1f} us  p99 {us(poses, 99):7.1f} us")
    print(f"    baseline: raw pyzmq PUB send / SUB recv of the same bytes:         p50 {us(raw, 50):7.1f} us  p99 {us(raw, 99):7.1f} us  [{raw.size} msgs]")
    print(f"    pooled ratio ours / raw: p50 {us(ours, 50) / us(raw, 50):.2f}x  p99 {us(ours, 99) / us(raw, 99):.2f}x;"
          f"  with the Pose dict: p99 {us(poses, 99) / us(raw, 99):.2f}x")
    print(f"  per-round ratio ours / raw, median [min - max] over {rounds} rounds:"
          f" p50 {np.median(r50):.2f}x [{r50.min():.2f} - {r50.max():.2f}]  p99 {np.median(r99):.2f}x [{r99.min():.2f} - {r99.max():.2f}]")
    print(f"  (the same goal on whole runs: p99 <= 1.3x raw, median per-round ratio: {np.median(r99):.2f}x  {_verdict(np.median(r99) <= 1.3)})")
    print(f"  load average (1 min) after the stream runs: {_load()} (p99s on a shared machine are mostly other processes' time slices)")

    print(f"== staleness: a reader polling at 50 Hz, frames at 60 Hz, {stale_s:g} s ==")
    server = _StreamServer()
    try:
        behind_c, ok_c, age_c = _staleness_run(server, True, stale_s)
        behind_q, ok_q, age_q = _staleness_run(server, False, stale_s)
    finally:
        server.close()
    print(f"  ours (CONFLATE on PUB and SUB): worst {behind_c} frame(s) behind, {ok_c * 100:.1f} % of reads <= 1 behind,"
          f" worst age {age_c * 1e3:.1f} ms")
    print(f"  baseline: plain SUB queue, one message per read: worst {behind_q} frames behind, {ok_q * 100:.1f} % of reads <= 1 behind,"
          f" worst age {age_q * 1e3:.0f} ms")
    print("  (ages include any stall of the publisher process; 'behind' counts frames sent before the read began)")
    print(f"  goal a 50 Hz reader is never more than one frame behind: worst {behind_c}  {_verdict(0 <= behind_c <= 1)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
