"""Grid plans to timed trajectories: timing, the exact separation checker, cusp splitting."""


import numpy as np
import pytest

from mvp.control.trajectory import Trajectory
from mvp.planning import HexGrid, MilpOptions, Problem, TimingParams, plan_optimal, plan_trajectories, separation
from mvp.planning.execute import LegFollower, cusp_times, split_at_cusps
from mvp.planning.scenarios import random_problem, swap_across
from mvp.vehicle import MICRO_MVP


def _sampled_min_distance(trajs, dt=0.005):
    t0 = min(t.start_time_s for t in trajs.values())
    t1 = max(t.end_time_s for t in trajs.values())
    ts = np.arange(t0, t1 + dt, dt)
    pos = np.stack([trajs[v].position_at(ts) for v in trajs], axis=1)
    d = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1) + np.eye(len(trajs)) * 1e9
    return d.min()


def test_trajectories_visit_the_plan_nodes_in_step():
    grid = HexGrid.for_arena()
    problem = random_problem(grid, 8, rng=4)
    plan = plan_optimal(problem, "minmax_distance")
    params = TimingParams(start_time_s=2.0)
    trajs = plan_trajectories(plan, grid, ids=range(11, 19), params=params, initial_headings_rad=np.zeros(8))
    assert sorted(trajs) == list(range(11, 19))
    for i, (vid, tr) in enumerate(trajs.items()):
        assert isinstance(tr, Trajectory)
        np.testing.assert_allclose(tr.points_m[0], grid.nodes_m[problem.starts[i]])
        np.testing.assert_allclose(tr.points_m[-1], grid.nodes_m[problem.goals[i]])
        assert tr.start_time_s == 2.0
        # the polyline is the node path (waits dropped)
        nodes = [plan.paths[i, 0]] + [b for a, b in zip(plan.paths[i], plan.paths[i, 1:]) if a != b]
        distinct = tr.points_m[np.concatenate([[True], np.any(np.diff(tr.points_m, axis=0) != 0, axis=1)])]
        np.testing.assert_allclose(distinct, grid.nodes_m[nodes])
        # never faster than the asked speed
        v = np.linalg.norm(np.diff(tr.points_m, axis=0), axis=1) / np.diff(tr.times_s)
        assert v.max() <= params.speed_fraction * MICRO_MVP.max_speed_m_s + 1e-9


def test_separation_is_exact_and_grid_keeps_discs_apart():
    grid = HexGrid.for_arena()
    for seed in range(3):
        problem = random_problem(grid, 12, rng=seed)
        plan = plan_optimal(problem, "makespan")
        trajs = plan_trajectories(plan, grid)
        sep = separation(trajs)
        assert sep.min_distance_m == pytest.approx(_sampled_min_distance(trajs), abs=2e-3)
        assert sep.ok(2 * MICRO_MVP.bounding_radius_m + 0.01 - 1e-9)


def test_separation_finds_a_crossing():
    a = Trajectory(np.array([0.0, 2.0]), np.array([[0.0, 0.0], [2.0, 0.0]]))
    b = Trajectory(np.array([0.0, 2.0]), np.array([[1.0, -1.0], [1.0, 1.0]]))
    sep = separation({1: a, 2: b})
    assert sep.min_distance_m == pytest.approx(0.0, abs=1e-12)
    assert sep.time_s == pytest.approx(1.0)
    assert sep.ids == (1, 2)
    assert not sep.ok(0.01)


def test_turn_phases_give_time_to_turn():
    grid = HexGrid.for_arena()
    problem = swap_across(grid, 2)
    plan = plan_optimal(problem, "makespan")
    params = TimingParams(turn_rate_rad_s=1.0, settle_s=0.0)
    slow = plan_trajectories(plan, grid, params=params, initial_headings_rad=np.zeros(4))
    fast = plan_trajectories(plan, grid, params=TimingParams(turn_rate_rad_s=4.0, settle_s=0.0),
                             initial_headings_rad=np.zeros(4))
    assert slow[1].end_time_s > fast[1].end_time_s


def test_cusps_are_found_and_split():
    pts = np.array([[0, 0], [1, 0], [1, 0], [0, 0], [0, 1]], float)
    tr = Trajectory(np.arange(5.0), pts)
    assert cusp_times(tr) == [1.0]
    other = Trajectory(np.array([0.0, 4.0]), np.array([[5.0, 5.0], [6.0, 5.0]]))
    legs = split_at_cusps({1: tr, 2: other})
    assert len(legs) == 2
    for vid, whole in ((1, tr), (2, other)):
        for leg in legs:
            ts = np.linspace(leg[vid].start_time_s, leg[vid].end_time_s, 7)
            np.testing.assert_allclose(leg[vid].position_at(ts), whole.position_at(ts), atol=1e-12)
        assert cusp_times(legs[0][vid]) == [] and cusp_times(legs[1][vid]) == []


def test_leg_follower_switches_legs_at_the_cusp_and_the_extra_cuts():
    pts = np.array([[0, 0], [1, 0], [1, 0], [0, 0], [0, 1]], float)
    trajs = {1: Trajectory(np.arange(5.0), pts), 2: Trajectory(np.array([0.0, 4.0]), np.array([[5.0, 5.0], [6.0, 5.0]]))}
    made = []

    def follower(leg):  # a stand-in controller: says which leg it follows and where vehicle 1 should be
        made.append(leg)
        k = len(made) - 1
        return lambda poses, t: (k, tuple(leg[1].position_at(t)))

    driver = LegFollower(trajs, follower, cuts_s=[3.5, 3.5 + 1e-9, 9.0])  # a repeat, and one past the end
    assert driver.cuts == [1.0, 3.5]
    assert len(driver.legs) == len(split_at_cusps(trajs, [3.5])) == 3
    seen = [driver({}, t) for t in (0.0, 0.5, 1.0, 2.0, 3.5, 4.0)]
    assert [leg for leg, _ in seen] == [0, 0, 1, 1, 2, 2]
    for (leg, where), t in zip(seen, (0.0, 0.5, 1.0, 2.0, 3.5, 4.0)):
        np.testing.assert_allclose(where, trajs[1].position_at(t), atol=1e-12)  # each leg is the same motion
    with pytest.raises(ValueError, match="cuts_s"):
        LegFollower(trajs, follower, cuts_s=[float("nan")])
    with pytest.raises(ValueError, match="non-empty"):
        LegFollower({}, follower)


def test_bad_timing_input():
    grid = HexGrid.for_arena()
    with pytest.raises(ValueError, match="speed_fraction"):
        TimingParams(speed_fraction=0.9)
    with pytest.raises(ValueError, match="turn_rate_rad_s"):
        TimingParams(turn_rate_rad_s=0)
    plan = plan_optimal(Problem(grid, [0, 1], [2, 3]), "makespan")
    with pytest.raises(ValueError, match="distinct vehicle ids"):
        plan_trajectories(plan, grid, ids=[1, 1])
    stuck = plan_optimal(Problem(HexGrid(np.array([[0, 0], [0.12, 0]]), [[0, 1]], 0.12), [0, 1], [1, 0]),
                         "makespan", MilpOptions(max_horizon_steps=4))
    with pytest.raises(ValueError, match="no paths"):
        plan_trajectories(stuck, grid)
