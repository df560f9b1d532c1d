"""The ZeroMQ pose stream on real loopback sockets: schema, subsets, ages, CONFLATE, restarts, threads."""

import math
import threading
import time

import numpy as np
import pytest
import zmq

from mvp.geometry import Pose
from mvp.sim.camera import SyntheticCamera
from mvp.tracking import Calibration, Tracker
from mvp.tracking.stream import HEADER, MAGIC, RECORD, PoseClient, PosePublisher, SchemaError, decode, encode

ANY = "tcp://127.0.0.1:*"


def _records(n, frame=0):
    rec = np.zeros(n, RECORD)
    rec["vehicle"] = np.arange(n)
    rec["tag"] = np.arange(n)
    rec["status"] = 3
    rec["x"] = np.arange(n) * 0.01 + frame * 1e-4
    rec["y"] = 0.5
    rec["theta"] = 0.25
    rec["age"] = 0.0
    return rec


def _publish_until(pub, client, frame=0, n=50, timeout_s=5.0):
    """Publish frame `frame` repeatedly until the client has it (covers the subscription handshake)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        pub.send_records(frame, time.time(), _records(n, frame))
        try:
            snap = client.wait_next(timeout_s=0.05)
        except TimeoutError:
            continue
        if snap.frame == frame:
            return snap
    raise AssertionError("the client never received the frame")


@pytest.fixture()
def pair():
    pub = PosePublisher(ANY)
    client = PoseClient(pub.endpoint)
    yield pub, client
    client.close()
    pub.close()


def test_encode_decode_roundtrip_and_header():
    rec = _records(3)
    msg = encode(42, 12.5, rec, session=7, publish_time_s=13.0)
    assert msg[:4] == MAGIC and len(msg) == HEADER.size + 3 * RECORD.itemsize
    header, back = decode(msg)
    assert header["frame"] == 42 and header["frame_time_s"] == 12.5 and header["session"] == 7
    assert np.array_equal(back, rec)


def test_decode_rejects_other_schemas():
    with pytest.raises(SchemaError, match="not a microMVP pose message"):
        decode(b"1,234,567,890 ascii corners")
    v2 = bytearray(encode(1, 0.0, _records(2)))
    v2[4] = 2  # version field
    with pytest.raises(SchemaError, match="version 2"):
        decode(bytes(v2))
    with pytest.raises(SchemaError, match="holds"):
        decode(encode(1, 0.0, _records(2))[:-5])


def test_tracker_frame_reaches_client_with_poses_seen_and_missing(pair):
    pub, client = pair
    cam = SyntheticCamera(seed=2)
    truth = {0: Pose(0.3, 0.3, 0.1), 1: Pose(1.0, 0.6, -2.0)}
    tracker = Tracker(Calibration.from_geometry(cam.geometry, 0.06), vehicles={0: 10, 1: 11, 2: 12})
    track = tracker.process(cam.render(truth))
    deadline = time.monotonic() + 5
    snap = None
    while time.monotonic() < deadline:
        pub.publish(track)
        try:
            snap = client.wait_next(0.05)
            break
        except TimeoutError:
            pass
    assert snap is not None and snap.frame == track.index
    assert snap.seen == {10, 11} and snap.missing == {12}
    assert set(snap.poses) == {10, 11}
    assert snap.poses[10].distance_to(truth[0]) < 0.002
    assert snap.ages_s[10] < 1.0 and math.isinf(snap.ages_s[12])
    assert snap.covariances[11].shape == (3, 3) and snap.covariances[11][0, 0] > 0
    assert set(snap.seen_poses) == {10, 11}
    sub = client.latest(ids=[11, 12])
    assert set(sub.poses) == {11} and sub.missing == {12}


def test_bridged_vehicle_has_a_pose_but_is_not_seen(pair):
    pub, client = pair
    rec = _records(3)
    rec["status"][1] = 2  # has a (predicted) pose, not measured in this frame
    rec["age"][1] = 0.1
    rec["status"][2] = 0  # lost
    rec["x"][2] = np.nan
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        pub.send_records(3, time.time(), rec)
        try:
            snap = client.wait_next(0.05)
            break
        except TimeoutError:
            pass
    assert snap.seen == {0} and set(snap.poses) == {0, 1} and set(snap.seen_poses) == {0}
    assert snap.missing == {2} and snap.ages_s[1] >= 0.1


def test_subset_client_and_unknown_id(pair):
    pub, _ = pair
    with PoseClient(pub.endpoint, ids=[1, 3, 99]) as client:
        snap = _publish_until(pub, client)
        assert set(snap.poses) == {1, 3}
        assert snap.missing == {99} and math.isinf(snap.ages_s[99])


def test_wait_next_times_out_without_publisher():
    with PoseClient("tcp://127.0.0.1:1") as client:
        t0 = time.monotonic()
        with pytest.raises(TimeoutError, match="no pose frame"):
            client.wait_next(timeout_s=0.2)
        assert time.monotonic() - t0 < 5
        assert client.latest().frame == -1 and client.latest().poses == {}


def test_slow_reader_gets_the_newest_frame_not_a_backlog(pair):
    """CONFLATE: after 200 frames a reader that did not read gets frame 200, not frame 1."""
    pub, client = pair
    _publish_until(pub, client, frame=0)
    for k in range(1, 201):
        pub.send_records(k, time.time(), _records(50, k))
    deadline = time.monotonic() + 5
    snap = client.latest()
    while snap.frame != 200 and time.monotonic() < deadline:
        time.sleep(0.01)
        snap = client.latest()
    assert snap.frame == 200
    assert snap.poses[7].x == pytest.approx(0.07 + 200e-4)


def test_client_survives_publisher_restart():
    pub = PosePublisher(ANY)
    endpoint = pub.endpoint
    client = PoseClient(endpoint, reconnect_s=0.05)
    try:
        _publish_until(pub, client, frame=5)
        pub.close()
        with pytest.raises(TimeoutError):
            client.wait_next(0.2)
        pub = PosePublisher(endpoint)  # a restarted tracker: same endpoint, new session, frames from 0
        snap = _publish_until(pub, client, frame=0)
        assert snap.frame == 0 and client.restarts == 1
    finally:
        client.close()
        pub.close()


def test_clear_error_on_a_foreign_publisher():
    ctx = zmq.Context()
    raw = ctx.socket(zmq.PUB)
    raw.setsockopt(zmq.LINGER, 0)
    raw.bind(ANY)
    endpoint = raw.getsockopt_string(zmq.LAST_ENDPOINT)
    try:
        with PoseClient(endpoint) as client:
            deadline = time.monotonic() + 5
            with pytest.raises(SchemaError, match="not a microMVP pose message"):
                while time.monotonic() < deadline:
                    raw.send(b"0 512 300 540 300 540 330 512 330")
                    client.latest()
                    time.sleep(0.01)
    finally:
        raw.close()
        ctx.term()


def test_threads_share_one_client(pair):
    """Four threads read latest() and wait_next() while frames arrive; every read is consistent."""
    pub, client = pair
    _publish_until(pub, client, frame=0)
    stop = threading.Event()
    errors, frames_seen = [], []

    def reader(k):
        try:
            while not stop.is_set():
                snap = client.wait_next(2.0) if k % 2 else client.latest()
                if snap.frame >= 0:
                    # every field of a snapshot comes from the same frame
                    assert snap.poses[7].x == pytest.approx(0.07 + snap.frame * 1e-4)
                    frames_seen.append(snap.frame)
        except Exception as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=reader, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for k in range(1, 150):
        pub.send_records(k, time.time(), _records(50, k))
        time.sleep(0.002)
    stop.set()
    pub.send_records(150, time.time(), _records(50, 150))
    for t in threads:
        t.join(timeout=10)
    assert not any(t.is_alive() for t in threads)
    assert not errors, errors
    assert max(frames_seen) >= 100


def test_bad_arguments():
    with pytest.raises(ValueError, match="endpoint"):
        PoseClient("localhost:5556")
    with pytest.raises(ValueError, match="endpoint"):
        PosePublisher("5556")
    with PoseClient("tcp://127.0.0.1:1") as c:
        with pytest.raises(ValueError, match="timeout_s"):
            c.wait_next(-1)


def test_client_rejects_wrong_version_and_truncated_messages_on_the_wire():
    """The client's own header check (it parses records only when read) names the fault like decode() does."""
    ctx = zmq.Context()
    raw = ctx.socket(zmq.PUB)
    raw.setsockopt(zmq.LINGER, 0)
    raw.bind(ANY)
    endpoint = raw.getsockopt_string(zmq.LAST_ENDPOINT)
    v2 = bytearray(encode(1, 0.0, _records(2)))
    v2[4] = 2
    try:
        for bad, match in ((bytes(v2), "version 2"), (encode(1, 0.0, _records(2))[:-5], "holds"), (b"MVP", "not a microMVP")):
            with PoseClient(endpoint) as client:
                deadline = time.monotonic() + 5
                with pytest.raises(SchemaError, match=match):
                    while time.monotonic() < deadline:
                        raw.send(bad)
                        try:
                            client.wait_next(timeout_s=0.05)
                        except TimeoutError:
                            pass
                assert client.latest().frame == -1  # nothing bad was kept
    finally:
        raw.close()
        ctx.term()


def test_snapshot_fields_match_the_records_sent(pair):
    """Records parsed on first use equal the array sent, also for a per-call subset and a non-contiguous input."""
    pub, client = pair
    rec = _records(6, frame=3)
    rec["v"] = np.arange(6) * 0.1
    rec["cov"] = np.arange(6)[:, None] * 1e-6 + np.arange(6)[None, :] * 1e-7
    strided = np.zeros(12, RECORD)[::2]
    strided[:] = rec
    assert not strided.flags.c_contiguous
    deadline = time.monotonic() + 5
    snap = None
    while time.monotonic() < deadline:
        sent = pub.send_records(9, 123.25, strided)
        try:
            snap = client.wait_next(0.05, ids=[1, 4])
            break
        except TimeoutError:
            pass
    assert snap is not None and snap.frame == 9 and snap.frame_time_s == 123.25
    header, back = decode(sent)
    assert np.array_equal(back, rec) and header["session"] == pub.session
    assert np.array_equal(snap.records, rec[[1, 4]])
    assert set(snap.poses) == {1, 4} and snap.poses[4].x == pytest.approx(0.04 + 3e-4)
    assert snap.velocities[4][0] == pytest.approx(0.4)
    assert snap.covariances[1][2, 1] == pytest.approx(rec["cov"][1][4])  # yt
    full = client.latest()
    assert full.frame == 9 and np.array_equal(full.records, rec)
