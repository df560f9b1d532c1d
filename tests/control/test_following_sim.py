"""The issue's simulator runs, with the default motor faults and camera model, on the simulated clock."""

import math

import numpy as np
import pytest

import mvp.fleet
from mvp.control.formation import dance, formation_plan
from mvp.control.handdrawn import path_from_drawing
from mvp.control.path import Path, line
from mvp.control.pursuit import PurePursuit, PursuitParams
from mvp.control.scenarios import dance_run, figure_eight_run
from mvp.control.sync import SyncFollower
from mvp.geometry import Pose
from mvp.sim import CameraModel


@pytest.fixture
def sim():
    fleets = []

    def make(n, **kw):
        fleets.append(mvp.fleet.Fleet.sim(n, **kw))
        return fleets[-1]

    yield make
    for f in fleets:
        f.close()


@pytest.mark.parametrize("seed", [1, 2])
def test_figure_eight_at_10_cm_s_within_1_cm_rms(sim, seed):
    run = figure_eight_run(sim(1, seed=seed), seconds=40.0)
    assert run.rms_m <= 0.01
    assert run.max_m <= 0.02
    assert run.report.ok


def test_six_on_one_circle_stay_in_step_and_without_sync_they_drift(sim):
    synced = dance_run(sim(6, seed=1), seconds=60.0, sync=True)
    assert synced.max_timing_error_s <= 0.3
    assert synced.collisions == 0 and synced.report.ok
    drifting = dance_run(sim(6, seed=1), seconds=60.0, sync=False)
    # the same motors without the timing feedback: seconds of drift, spread, bumps
    assert drifting.max_timing_error_s > 2.0
    assert drifting.final_spread_s > 1.0 > 5 * synced.final_spread_s


def test_formation_from_the_start_grid_then_the_dance(sim):
    fleet = sim(6, seed=3)
    slots = dance(6, fleet.arena.centre, 0.3, 0.1, 30.0)
    plan = formation_plan(fleet.poses(), slots, approach_speed_m_s=0.08, start_time_s=fleet.time + 0.2, settle_s=2.0)
    follower = SyncFollower(plan)
    begin = min(t.times_s[2] for t in plan.values())  # start of the pattern (after approach and settle)
    end = max(t.end_time_s for t in plan.values())
    late = []
    for t in fleet.run(hz=30, seconds=end - fleet.time + 1.0):
        cmd = follower(fleet.poses(), t)
        fleet.drive(cmd)
        if begin + 2.0 <= t <= end:
            late.append(np.nanmax(np.abs(cmd.timing_error_s)))
    assert fleet.check().ok
    assert max(late) <= 0.3
    truth = fleet.true_poses()
    for vid, traj in plan.items():
        assert math.hypot(truth[vid].x - traj.points_m[-1, 0], truth[vid].y - traj.points_m[-1, 1]) < 0.03


def test_dropped_vehicles_get_stopped_every_tick(sim):
    fleet = sim(3, seed=2, camera=CameraModel(dropout=0.2))
    paths = {v: line([0.3, 0.2 + 0.2 * k], [1.2, 0.2 + 0.2 * k], spacing_m=0.01) for k, v in enumerate(fleet.ids)}
    fleet.place({v: Pose(0.3, 0.2 + 0.2 * k, 0.0) for k, v in enumerate(fleet.ids)})
    pp = PurePursuit(paths)
    seen_missing = 0
    for t in fleet.run(hz=30, seconds=18):
        poses = fleet.poses()
        cmd = pp(poses, t)
        assert set(cmd.missing) == set(poses.missing)
        for vid in poses.missing:
            assert cmd[vid] == (0.0, 0.0)
        seen_missing += len(poses.missing)
        fleet.drive(cmd)
    assert seen_missing > 0
    truth = fleet.true_poses()
    for k, vid in enumerate(fleet.ids):
        assert abs(truth[vid].y - (0.2 + 0.2 * k)) < 0.01 and abs(truth[vid].x - 1.2) < 0.015
    assert pp.done.all()


def test_a_hand_drawn_path_is_followed(sim):
    rng = np.random.default_rng(7)
    u = np.linspace(0, 1, 120)
    raw_px = np.stack([150 + 500 * u, 300 + 120 * np.sin(2 * math.pi * u)], 1) + rng.normal(0, 1.5, (120, 2))
    path = path_from_drawing(raw_px, metres_per_pixel=0.002, image_height_px=450)
    fleet = sim(1, seed=5)
    p0, p1 = path.points_m[0], path.points_m[1]
    fleet.place({1: Pose(p0[0], p0[1], math.atan2(p1[1] - p0[1], p1[0] - p0[0]))})
    pp = PurePursuit({1: path})
    errors = []
    for t in fleet.run(hz=30, seconds=25):
        cmd = pp(fleet.poses(), t)
        fleet.drive(cmd)
        truth = fleet.true_poses()[1]
        errors.append(path.distance_to([truth.x, truth.y]))
    assert cmd.done == (1,)
    assert np.sqrt(np.mean(np.square(errors))) < 0.01
    assert math.hypot(truth.x - path.points_m[-1, 0], truth.y - path.points_m[-1, 1]) <= 0.015


def test_reverse_following_on_the_simulator(sim):
    fleet = sim(1, seed=6)
    path = line([0.4, 0.45], [1.0, 0.45], spacing_m=0.01)
    fleet.place({1: Pose(0.4, 0.47, math.pi)})
    pp = PurePursuit({1: path}, PursuitParams(reverse=True, speed_m_s=0.06))
    for t in fleet.run(hz=30, seconds=15):
        fleet.drive(pp(fleet.poses(), t))
    truth = fleet.true_poses()[1]
    assert pp.done.all()
    assert abs(truth.x - 1.0) < 0.015 and abs(truth.y - 0.45) < 0.01
    assert math.cos(truth.theta) < -0.99                    # it still faces backwards


@pytest.mark.parametrize("seed", [0, 3])
def test_a_path_that_folds_back_is_followed_out_and_back(sim, seed):
    """Out along a line and back on the same line: both legs are equally near everywhere, so
    only the vehicle's heading tells which leg it is on. It must drive right up to the far end
    (a cusp: without stop_at_cusps pure pursuit turns about a look-ahead early) and come home;
    before the heading tie-break the progress point jumped between the legs and the vehicle
    never returned."""
    fleet = sim(1, seed=seed)
    a, b = np.array([0.4, 0.45]), np.array([1.0, 0.45])
    path = Path(np.vstack([np.linspace(a, b, 13), np.linspace(b, a, 13)[1:]]))
    fleet.place({1: Pose(*a, 0.0)})
    params = PursuitParams(speed_m_s=0.08)
    pp = PurePursuit({1: path}, params)
    far = 0.0
    for t in fleet.run(hz=30, seconds=30):
        fleet.drive(pp(fleet.poses(), t))
        far = max(far, fleet.sim.x[0])
        if pp.done.all():
            break
    truth = fleet.true_poses()[1]
    assert pp.done.all(), "the vehicle should have come back to the start"
    assert far > b[0] - 0.012
    assert math.hypot(truth.x - a[0], truth.y - a[1]) <= 0.015


class _FleetAPIOnly:
    """Only the Fleet API a real fleet has (no place, no true poses, no simulator)."""

    def __init__(self, fleet):
        self._f = fleet
        self.ids, self.spec, self.arena = fleet.ids, fleet.spec, fleet.arena

    @property
    def time(self):
        return self._f.time

    def poses(self):
        return self._f.poses()

    def drive(self, commands):
        self._f.drive(commands)

    def run(self, hz=30.0, seconds=None):
        return self._f.run(hz=hz, seconds=seconds)

    def stop(self):
        self._f.stop()

    def check(self):
        return self._f.check()


def test_the_dance_on_a_fleet_without_teleporting_gathers_first(sim):
    fleet = sim(4, seed=8)
    run = dance_run(_FleetAPIOnly(fleet), seconds=20.0)
    assert run.start_time_s - run.times_s[0] >= 2.0                   # approach and settle came first
    assert run.max_timing_error_s <= 0.3 and run.report.ok


def test_calibration_needs_only_the_fleet_api(sim):
    from mvp.control.calibration import calibrate

    fleet = sim(3, seed=9)
    cal = calibrate(_FleetAPIOnly(fleet))
    assert np.max(np.abs(cal.wheel_map(fleet.ids).gain / fleet.sim.effective_wheel_gain() - 1)) <= 0.03


def test_five_in_step_on_a_figure_eight_pass_the_crossing_safely(sim):
    from mvp.control.formation import min_separation, pattern
    from mvp.control.path import figure_eight

    fleet = sim(5, seed=2)
    plan = dict(zip(fleet.ids, pattern(figure_eight(fleet.arena.centre, 0.6, 0.25), 5, 0.08, 40.0, start_time_s=0.5)))
    assert min_separation(plan)[0] > 0.2
    start = {}
    for vid, traj in plan.items():
        (x0, y0), (x1, y1) = traj.points_m[0], traj.points_m[1]
        start[vid] = Pose(x0, y0, math.atan2(y1 - y0, x1 - x0))
    fleet.place(start)
    follower = SyncFollower(plan)
    worst = 0.0
    for t in fleet.run(hz=30, seconds=41):
        cmd = follower(fleet.poses(), t)
        fleet.drive(cmd)
        if t >= 1.0:
            worst = max(worst, float(np.nanmax(np.abs(cmd.timing_error_s))))
    assert worst <= 0.3
    assert fleet.check().ok                               # no contact at the crossing
