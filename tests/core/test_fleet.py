"""The Fleet API on the simulator: poses, drive, run, stop, check, determinism, bad input."""

import math
import time

import numpy as np
import pytest

import mvp
from mvp import Pose
from mvp.fleet import PoseSet, PreflightError


def test_quickstart_from_the_issue_runs():
    fleet = mvp.Fleet.sim(6, seed=1)
    for t in fleet.run(hz=30, seconds=10):
        fleet.drive({vid: (0.4, 0.5) for vid in fleet.poses()})
    assert fleet.time == pytest.approx(10.0)
    assert np.all(fleet.sim.thrust == 0)  # stopped at the end of the loop
    fleet.close()


def test_poses_are_measurements_with_timestamps_and_latency():
    fleet = mvp.Fleet.sim(6, seed=3)
    for _ in fleet.run(hz=100, seconds=2):
        fleet.drive({v: (0.5, 0.5) for v in fleet.ids})
    poses = fleet.poses()
    assert isinstance(poses, PoseSet)
    truth = fleet.true_poses()
    period = 1 / 60
    # one frame of latency: the delivered frame is one to two camera periods old
    assert period - 1e-9 <= fleet.time - poses.time <= 2 * period + 0.011
    for vid, p in poses.items():
        assert poses.stamps[vid] == poses.time
        assert p.distance_to(truth[vid]) < 0.01  # noise (1 mm) plus ~2 frames of motion
    sub = fleet.poses([2, 4])
    assert set(sub) <= {2, 4}
    with pytest.raises(ValueError, match="unknown vehicle id 99"):
        fleet.poses([99])


def test_measurement_noise_statistics_against_truth():
    fleet = mvp.Fleet.sim(50, seed=4)  # vehicles at rest: the error is pure camera noise
    errs, seen, total = [], 0, 0
    for _ in fleet.run(hz=60, seconds=10):
        poses, truth = fleet.poses(), fleet.true_poses()
        total += len(fleet.ids)
        seen += len(poses)
        errs += [(p.x - truth[v].x, p.theta - truth[v].theta) for v, p in poses.items()]
        assert set(poses.missing).isdisjoint(poses)
    e = np.array(errs)
    assert e[:, 0].std() == pytest.approx(0.001, rel=0.05)
    assert e[:, 1].std() == pytest.approx(0.005, rel=0.05)
    assert 1 - seen / total == pytest.approx(0.003, abs=0.0015)


def test_dropped_vehicle_is_missing_not_stale():
    cam = mvp.sim.CameraModel(dropout=0.5)
    fleet = mvp.Fleet.sim(4, seed=0, camera=cam)
    saw_missing = False
    for _ in fleet.run(hz=60, seconds=1):
        poses = fleet.poses()
        for vid in poses.missing:
            saw_missing = True
            assert vid not in poses
            with pytest.raises(KeyError, match="not seen"):
                poses[vid]
    assert saw_missing


def test_same_seed_same_run_and_different_seed_differs():
    def run(seed):
        fleet = mvp.Fleet.sim(6, seed=seed)
        rng = np.random.default_rng(0)
        for _ in fleet.run(hz=30, seconds=5):
            fleet.drive(rng.uniform(-0.7, 0.7, (6, 2)))
        return np.array([tuple(p) for p in fleet.true_poses().values()]), fleet.poses().array()

    a, b, c = run(7), run(7), run(8)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.allclose(a[0], c[0])


@pytest.mark.parametrize("commands, match", [
    ({1: (float("nan"), 0.0)}, "not a finite number"),
    ({1: (0.0, float("inf"))}, "not a finite number"),
    ({42: (0.1, 0.1)}, "unknown vehicle id 42"),
    ({1: (1.5, 0.0)}, r"must be in \[-1, 1\]"),
    ({1: (0.1,)}, "pair"),
    ({1: "fast"}, "pair"),
    (np.zeros((3, 3)), r"shape \(6, 2\)"),
])
def test_bad_commands_raise_and_stop_the_fleet(commands, match):
    fleet = mvp.Fleet.sim(6, seed=0)
    fleet.drive({v: (0.5, 0.5) for v in fleet.ids})
    with pytest.raises(ValueError, match=match):
        fleet.drive(commands)
    assert np.all(fleet.sim.thrust == 0)


def test_drive_rejects_wrong_type():
    fleet = mvp.Fleet.sim(2)
    with pytest.raises(TypeError, match="drive"):
        fleet.drive(3.0)


@pytest.mark.parametrize("hz, seconds, match", [(-1, 1, "hz"), (0, 1, "hz"), (float("nan"), 1, "hz"),
                                                 (10, -1, "seconds"), (10, float("inf"), "seconds")])
def test_run_validates_rate_and_duration_and_stops(hz, seconds, match):
    fleet = mvp.Fleet.sim(2)
    fleet.drive({1: (0.5, 0.5), 2: (0.5, 0.5)})
    with pytest.raises(ValueError, match=match):
        fleet.run(hz=hz, seconds=seconds)
    assert np.all(fleet.sim.thrust == 0)


@pytest.mark.parametrize("call", [
    lambda f: f.wait(-1.0),
    lambda f: f.poses([1, 77]),
    lambda f: f.place({9: Pose(0.5, 0.5)}),
])
def test_any_bad_argument_stops_the_fleet(call):
    fleet = mvp.Fleet.sim(2)
    fleet.drive({1: (0.5, 0.5), 2: (0.5, 0.5)})
    with pytest.raises(ValueError):
        call(fleet)
    assert np.all(fleet.sim.thrust == 0)


def test_partial_commands_keep_the_others():
    fleet = mvp.Fleet.sim(3, seed=0)
    fleet.drive({1: (0.2, 0.3), 2: (0.4, 0.4)})
    fleet.drive({2: (-0.1, 0.1)})
    assert np.allclose(fleet.sim.thrust, [[0.2, 0.3], [-0.1, 0.1], [0, 0]])


@pytest.mark.parametrize("how", ["break", "exception", "keyboard"])
def test_leaving_the_loop_stops_the_fleet(how):
    fleet = mvp.Fleet.sim(3, seed=0)

    def body():
        for k, _ in enumerate(fleet.run(hz=30, seconds=5)):
            fleet.drive({v: (0.5, 0.5) for v in fleet.ids})
            if k == 10:
                if how == "break":
                    break
                raise RuntimeError("controller bug") if how == "exception" else KeyboardInterrupt

    if how == "break":
        body()
    else:
        with pytest.raises(RuntimeError if how == "exception" else KeyboardInterrupt):
            body()
    assert np.all(fleet.sim.thrust == 0)
    v0 = np.abs(fleet.sim.motors.speed_rad_s).max()
    fleet.wait(1.0)  # the wheels spin down (motor lag) and the vehicles come to rest
    assert np.abs(fleet.sim.motors.speed_rad_s).max() < 1e-6 < v0


def test_context_manager_and_close():
    with mvp.Fleet.sim(2) as fleet:
        fleet.drive({1: (0.5, 0.5)})
    assert fleet.closed and np.all(fleet.sim.thrust == 0)
    with pytest.raises(RuntimeError, match="closed"):
        fleet.drive({1: (0.1, 0.1)})
    fleet.stop()  # harmless after close
    fleet.close()


def test_check_reports_saturation_and_fast_loops():
    fleet = mvp.Fleet.sim(2, seed=0, start={1: Pose(0.3, 0.3, 0), 2: Pose(1.2, 0.6, math.pi)})
    for _ in fleet.run(hz=200, seconds=0.5):
        fleet.drive({1: (1.0, 1.0), 2: (0.2, 0.2)})
    report = fleet.check()
    assert not report.ok
    assert any("200 Hz" in r for r in report.reasons)
    assert report.saturation[1] == 1.0 and report.saturation[2] == 0.0
    assert any("saturated" in w for w in report.warnings)
    assert report.peak_thrust == {1: 1.0, 2: 0.2}
    with pytest.raises(PreflightError, match="200 Hz"):
        report.raise_if_failed()
    assert "FAILED" in str(report)


def test_clean_run_passes_check():
    fleet = mvp.Fleet.sim(6, seed=1)
    for _ in fleet.run(hz=30, seconds=3):
        fleet.drive({v: (-0.3, 0.3) for v in fleet.ids})  # spin in place: nobody moves
    report = fleet.check()
    assert report.ok and bool(report) and not report.reasons
    assert "OK" in str(report)


def test_preflight_helper_runs_a_script_on_a_fresh_sim():
    def script(fleet):
        for _ in fleet.run(hz=30, seconds=2):
            fleet.drive({v: (0.6, 0.6) for v in fleet.ids})

    report = mvp.preflight(script, lambda: mvp.Fleet.sim(6, seed=1, start={
        v: Pose(0.2 + 0.2 * v, 0.45, math.pi / 2) for v in range(1, 7)}))
    assert report.ok


def test_realtime_pacing_follows_the_wall_clock():
    fleet = mvp.Fleet.sim(2, realtime=True)
    t0 = time.perf_counter()
    for _ in fleet.run(hz=20, seconds=0.5):
        pass
    assert time.perf_counter() - t0 >= 0.45
    with pytest.raises(ValueError, match="realtime"):
        mvp.Fleet.sim(2, realtime=-2)


def test_place_and_sim_options_validation():
    fleet = mvp.Fleet.sim(2)
    fleet.place({1: Pose(0.2, 0.2, 0.0)})
    assert fleet.poses()[1].distance_to(Pose(0.2, 0.2)) < 0.01
    with pytest.raises(ValueError, match="unknown vehicle id"):
        fleet.place({5: Pose(0.2, 0.2)})
    with pytest.raises(TypeError, match="Pose"):
        fleet.place({1: (0.2, 0.2, 0.0)})
    with pytest.raises(ValueError, match="n"):
        mvp.Fleet.sim(-1)
    with pytest.raises(ValueError, match="unique"):
        mvp.Fleet.sim(2, ids=[3, 3])
    with pytest.raises(ValueError, match="holds"):
        mvp.Fleet.sim(200, arena=mvp.Arena())
    big = mvp.Fleet.sim(1000)
    assert big.arena.width_m > 1.5 and len(big.poses()) > 950


def test_pose_set_of_a_frame_holds_the_seen_rows_whichever_is_read_first():
    from mvp.fleet.poseset import PoseSet

    ids, xyt, seen = np.array([3, 5, 7, 9]), np.arange(12.0).reshape(4, 3), np.array([True, False, True, False])
    first = PoseSet.seen_in_frame(1.5, ids, xyt, seen)
    assert first.missing == (5, 9) and list(first) == [3, 7] and len(first) == 2
    second = PoseSet.seen_in_frame(1.5, ids, xyt, seen)
    np.testing.assert_array_equal(second.array(), xyt[[0, 2]])
    assert second[7] == mvp.Pose(6.0, 7.0, 8.0) and 5 not in second and second.missing == (5, 9)
    assert PoseSet.seen_in_frame(0.0, ids, xyt, np.ones(4, bool)).missing == ()
