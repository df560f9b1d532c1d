"""In the simulator with its default motor faults: plan -> follow -> all arrive, and ORCA online; no collisions."""

import math

import numpy as np
import pytest

import mvp
from mvp.planning import HexGrid, MilpOptions, Problem, TimingParams, plan_optimal, plan_trajectories, separation
from mvp.planning.execute import follow_trajectories
from mvp.planning.orca import OrcaController, control_points
from mvp.planning.scenarios import circle_swap


@pytest.mark.parametrize("n, seed, objective", [(6, 11, "total_distance"), (9, 2, "makespan"),
                                                (12, 8, "minmax_distance")])
def test_plan_follow_all_arrive_without_collisions(n, seed, objective):
    fleet = mvp.Fleet.sim(n, seed=seed)
    grid = HexGrid.for_arena(fleet.arena, fleet.spec)
    rng = np.random.default_rng(seed)
    starts = rng.permutation(grid.num_nodes)[:n]
    goals = rng.permutation(grid.num_nodes)[:n]
    headings = rng.uniform(-np.pi, np.pi, n)
    fleet.place({v: mvp.Pose(*grid.nodes_m[s], float(h)) for v, s, h in zip(fleet.ids, starts, headings)})
    plan = plan_optimal(Problem(grid, starts, goals), objective, MilpOptions(time_limit_s=30))
    assert plan.ok
    trajs = plan_trajectories(plan, grid, ids=fleet.ids, spec=fleet.spec,
                              params=TimingParams(start_time_s=fleet.time + 0.5), initial_headings_rad=headings)
    assert separation(trajs).ok(2 * fleet.spec.bounding_radius_m)
    worst = {"err": 0.0}

    def track(f):
        truth = f.sim.true_poses()
        for v in f.ids:
            ref = trajs[v].position_at(f.time)
            worst["err"] = max(worst["err"], math.hypot(truth[v].x - ref[0], truth[v].y - ref[1]))

    follow_trajectories(fleet, trajs, hz=30, on_tick=track)
    report = fleet.check()
    assert report.collisions == [] and report.boundary == [], report.reasons
    truth = fleet.sim.true_poses()
    for v, g in zip(fleet.ids, goals):
        assert math.hypot(truth[v].x - grid.nodes_m[g][0], truth[v].y - grid.nodes_m[g][1]) < 0.02
    assert worst["err"] < 0.04   # the synchronized follower keeps every vehicle near its schedule


@pytest.mark.parametrize("seed", range(10))
def test_orca_circle_swap_of_twenty_without_collisions(seed):
    """Every simulator seed (motor faults, camera noise): all twenty arrive, no contact with each other or the walls.

    Without giving way (``give_way=None``) some seeds leave a vehicle walled in for ever by the
    ring of vehicles already parked on their goals and the arena wall.
    """
    n, offset = 20, 0.005
    fleet = mvp.Fleet.sim(n, seed=seed)
    starts, goals, headings = circle_swap(n, fleet.arena, radius_m=0.38)
    fleet.place({v: mvp.Pose(float(s[0] - offset * math.cos(h)), float(s[1] - offset * math.sin(h)), float(h))
                 for v, s, h in zip(fleet.ids, starts, headings)})
    ctl = OrcaController(dict(zip(fleet.ids, goals)), spec=fleet.spec, arena=fleet.arena, offset_m=offset, hz=30)
    settled = 0
    for k, _ in enumerate(fleet.run(hz=30, seconds=90)):
        fleet.drive(ctl(fleet.poses(), fleet.time))
        if k % 15 == 0:
            truth = fleet.sim.true_poses()
            pts = control_points(np.array([[truth[v].x, truth[v].y, truth[v].theta] for v in fleet.ids]), offset)
            settled = settled + 1 if np.hypot(*(pts - goals).T).max() < 0.015 else 0
            if settled >= 4:      # everyone within 15 mm for 1.5 s
                break
    fleet.stop()
    report = fleet.check()
    assert report.collisions == [] and report.boundary == [], report.reasons
    truth = fleet.sim.true_poses()
    pts = control_points(np.array([[truth[v].x, truth[v].y, truth[v].theta] for v in fleet.ids]), offset)
    assert np.hypot(*(pts - goals).T).max() < 0.02
