"""Lab 10 self-checks: right answers pass; wrong answers fail with a message a student understands."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import mvp
from mvp.control import approach, circle_slots, concatenate, dance, formation_plan
from mvp.labs import LabCheckError
from mvp.labs.checks import lab10
from mvp.planning import HexGrid, Problem, TimingParams, plan_optimal, plan_trajectories, separation
from mvp.testing import check_failure

failure = check_failure  # the LabCheckError a wrong answer must raise


# ------------------------------------------------------------------- reference answers (independent of the checks)
def goals_ok(grid, slots_m, squared=True):
    slots = np.asarray(slots_m, float)[:, :2]
    d2 = ((slots[:, None, :] - grid.nodes_m[None, :, :]) ** 2).sum(axis=2)
    _, cols = linear_sum_assignment(d2 if squared else np.sqrt(d2))
    return [int(c) for c in cols]


def end_of(plan, grid, spec, headings, start):
    trajs = plan_trajectories(plan, grid, spec=spec, params=TimingParams(start_time_s=start),
                              initial_headings_rad=headings)
    return max(t.end_time_s for t in trajs.values())


def choose_ok(problem, grid, spec, headings, start, use_headings=True):
    plans = {o: plan_optimal(problem, o) for o in ("makespan", "minmax_distance", "total_distance")}
    ends = {o: end_of(p, grid, spec, headings if use_headings else None, start) for o, p in plans.items()}
    best = min(ends, key=ends.get)
    return best, plans[best]


def schedule_ok(poses, grid, spec, mission, start, *, hold=True, dance_index=2, onto_grid=True, goals=None):
    """The solution, with switches that turn it into typical wrong answers."""
    ids = sorted(poses)
    n = len(ids)
    here = np.array([[poses[v].x, poses[v].y] for v in ids])
    nodes = goals_ok(grid, here)
    if onto_grid:
        onto = approach(dict(zip(ids, here)), dict(zip(ids, grid.nodes_m[nodes])), mission["approach_speed_m_s"], start)
        on_grid = max(t.end_time_s for t in onto.values()) + 0.5
    else:
        on_grid = start
    moved = grid.nodes_m[nodes] - here
    heads = [math.atan2(dy, dx) if math.hypot(dx, dy) > 0.01 else poses[v].theta for v, (dx, dy) in zip(ids, moved)]
    shape = goals_ok(grid, circle_slots(n, mission["centre_m"], mission["radius_m"])) if goals is None else goals
    problem = Problem(grid, nodes, shape, labelled=False)
    _, plan = choose_ok(problem, grid, spec, heads, on_grid)
    planned = plan_trajectories(plan, grid, ids=ids, spec=spec, params=TimingParams(start_time_s=on_grid),
                                initial_headings_rad=heads)
    arrived = max(t.end_time_s for t in planned.values())
    goals_m = {v: grid.nodes_m[g] for v, g in zip(ids, plan.assigned_goals)}
    slots = dance(n, mission["centre_m"], mission["radius_m"], mission["dance_speed_m_s"], mission["dance_s"])
    pattern = formation_plan(goals_m, slots, mission["approach_speed_m_s"],
                             arrived + (mission["hold_s"] if hold else 1e-3), settle_s=1.5)
    dance_start = min(float(t.times_s[dance_index]) for t in pattern.values())
    trajs = {v: (concatenate(onto[v], planned[v], pattern[v]) if onto_grid else concatenate(planned[v], pattern[v]))
             for v in ids}
    end = max(t.end_time_s for t in trajs.values())
    return {"trajectories": trajs, "goals_m": goals_m,
            "phases": {"on_grid": on_grid, "arrived": arrived, "dance": dance_start, "end": end}}


def score_ok(times_s, xy_m, goals_m, start_s, planned_s, collisions, tol_m=0.02, *, first_entry=False, mean=False,
             safety=True, clip=True, cap=True, from_first_sample=False):
    d = np.linalg.norm(np.asarray(xy_m) - np.asarray(goals_m)[None], axis=2)
    error = float(d[-1].mean() if mean else d[-1].max())
    arrive = []
    for i in range(d.shape[1]):
        inside = np.flatnonzero(d[:, i] <= tol_m)
        if first_entry:
            arrive.append(times_s[inside[0]] if inside.size else math.inf)
            continue
        out = np.flatnonzero(d[:, i] > tol_m)
        arrive.append(math.inf if out.size and out[-1] == len(times_s) - 1 else
                      (times_s[out[-1] + 1] if out.size else times_s[0]))
    makespan = max(0.0, max(arrive) - (times_s[0] if from_first_sample else start_s))
    points = 40.0 if (collisions == 0 or not safety) else 0.0
    acc = 1.0 - error / 0.05
    points += 30.0 * (min(max(acc, 0.0), 1.0) if clip else acc)
    ratio = planned_s / makespan if makespan > 0 else 1.0
    points += 30.0 * (min(ratio, 1.0) if cap else ratio)
    return {"arrival_error_m": error, "makespan_s": makespan, "collisions": collisions, "score": points}


@pytest.mark.parametrize("check, answer, name", [
    (lab10.check_shape_goals, goals_ok, "Exercise 1 (shape_goals)"),
    (lab10.check_choose_plan, choose_ok, "Exercise 2 (choose_plan)"),
    (lab10.check_mission_schedule, schedule_ok, "Exercise 3 (mission_schedule)"),
    (lab10.check_score_mission, score_ok, "Exercise 4 (score_mission)"),
])
def test_right_answers_pass_with_a_friendly_message(check, answer, name, capsys):
    check(answer)
    assert capsys.readouterr().out.startswith(f"Well done: {name} is correct.")


# ----------------------------------------------------------------------------- the ground truth the checks use
def test_reference_score_on_a_run_whose_score_is_known():
    t = np.arange(0.0, 10.5, 0.5)
    xy = np.zeros((len(t), 2, 2))
    goals = np.array([[0.0, 0.0], [1.0, 0.0]])
    xy[:, 1, 0] = np.clip(t / 4.0, 0.0, 1.0)        # vehicle 2 arrives at t = 4 s; vehicle 1 sits on its goal
    clean = lab10.reference_score(t, xy, goals, 1.0, 3.0, 0)
    assert clean["makespan_s"] == pytest.approx(3.0) and clean["arrival_error_m"] == 0.0
    assert clean["score"] == pytest.approx(100.0)
    slow = lab10.reference_score(t, xy, goals, 1.0, 1.5, 1)          # twice as slow as planned, one collision
    assert slow["score"] == pytest.approx(0.0 + 30.0 + 15.0)
    short = xy.copy()
    short[:, 1, 0] -= 0.03                                          # stops 3 cm short: never within 2 cm
    missed = lab10.reference_score(t, short, goals, 1.0, 3.0, 0)
    assert math.isinf(missed["makespan_s"]) and missed["score"] == pytest.approx(40.0 + 30.0 * 0.4)


def test_reference_goals_are_distinct_and_no_worse_than_any_greedy_snap():
    grid = HexGrid.for_arena()
    for _, slots in lab10._ex1_cases(grid):
        nodes = lab10.reference_goals(grid, slots)
        assert len(set(nodes.tolist())) == len(slots)
        greedy, taken = [], set()
        for s in slots[:, :2]:
            order = np.argsort(np.hypot(*(grid.nodes_m - s).T))
            greedy.append(next(int(k) for k in order if int(k) not in taken))
            taken.add(greedy[-1])
        cost = lambda ns: float(((grid.nodes_m[ns] - slots[:, :2]) ** 2).sum())  # noqa: E731
        assert cost(nodes) <= cost(greedy) + 1e-12


def test_the_exercise_2_instances_include_ones_where_the_fewest_steps_finish_later():
    grid = HexGrid.for_arena()
    later = 0
    for _, problem, heads in lab10._ex2_cases(grid):
        plans = {o: plan_optimal(problem, o) for o in lab10.OBJECTIVES}
        ends = {o: lab10.plan_duration_s(p, grid, mvp.MICRO_MVP, heads) for o, p in plans.items()}
        later += ends["makespan"] > min(ends.values()) + 0.5
    assert later >= 2


def test_mission_driver_cuts_legs_at_the_phases_and_flies_them_without_collisions():
    grid = HexGrid.for_arena()
    mission = dict(centre_m=(0.87, 0.45), radius_m=0.28, approach_speed_m_s=0.05, hold_s=1.0, dance_speed_m_s=0.08,
                   dance_s=3.0)
    _, _, start = lab10._ex3_missions((0.75, 0.45))[0]
    with mvp.Fleet.sim(6, seed=3, start=start, faults=False) as fleet:
        schedule = schedule_ok(dict(start), grid, fleet.spec, mission, fleet.time + 0.5)
        cuts = lab10.phase_cuts(schedule, mission)
        driver = lab10.MissionDriver(schedule["trajectories"], fleet.spec, cuts_s=cuts)
        assert set(cuts) <= set(driver.cuts) and len(driver.legs) == len(driver.cuts) + 1
        for leg, (a, b) in zip(driver.legs, zip([None, *driver.cuts], [*driver.cuts, None])):
            for vid, piece in leg.items():        # every leg is the original schedule between its cuts
                whole = schedule["trajectories"][vid]
                t = np.linspace(piece.start_time_s, piece.end_time_s, 7)
                assert np.allclose(piece.position_at(t), whole.position_at(t), atol=1e-9)
        run = lab10.fly_mission(fleet, schedule, cuts_s=cuts)
        truth = fleet.sim.true_poses()
    assert run["report"].ok and not run["report"].collisions
    assert separation(schedule["trajectories"]).min_distance_m >= 2 * mvp.MICRO_MVP.bounding_radius_m
    at_hold = np.searchsorted(run["times_s"], schedule["phases"]["arrived"] + mission["hold_s"]) - 1
    goals = np.array([schedule["goals_m"][v] for v in sorted(start)])
    assert np.max(np.linalg.norm(run["xy_m"][at_hold] - goals, axis=1)) < 0.01
    radii = [math.dist((p.x, p.y), mission["centre_m"]) for p in truth.values()]
    assert np.allclose(radii, mission["radius_m"], atol=0.02)


def test_mission_driver_refuses_bad_input():
    with pytest.raises(ValueError, match="non-empty mapping"):
        lab10.MissionDriver({})
    traj = mvp.control.Trajectory(np.array([0.0, 1.0]), np.array([[0.2, 0.2], [0.3, 0.2]]))
    with pytest.raises(ValueError, match="cuts_s must hold finite times"):
        lab10.MissionDriver({1: traj}, cuts_s=[math.nan])


# ------------------------------------------------------------------------------------- exercise 1, wrong answers
def test_goals_by_snapping_each_slot():
    err = failure(lab10.check_shape_goals, lambda grid, s: [int(k) for k in grid.snap(np.asarray(s)[:, :2], 1.0)])
    assert "all got node" in err.problem and "grid.snap" in err.hint


def test_goals_as_positions():
    err = failure(lab10.check_shape_goals, lambda grid, s: grid.nodes_m[goals_ok(grid, s)][:, 0])
    assert "integer node indices" in err.problem and "not their positions" in err.hint


def test_goals_in_the_wrong_order():
    err = failure(lab10.check_shape_goals, lambda grid, s: sorted(goals_ok(grid, s)))
    assert "cost" in err.problem and "wrong order" in err.hint


def test_goals_by_plain_distances():
    err = failure(lab10.check_shape_goals, lambda grid, s: goals_ok(grid, s, squared=False))
    assert "a cluster of 5" in err.problem and "squared distances" in err.hint


def test_goals_not_returned():
    err = failure(lab10.check_shape_goals, lambda grid, s: None)
    assert "should return 6 node indices" in err.problem and "forget the `return`" in err.hint


# ------------------------------------------------------------------------------------- exercise 2, wrong answers
def test_always_the_fewest_steps():
    err = failure(lab10.check_choose_plan, lambda p, g, s, h, t: ("makespan", plan_optimal(p, "makespan")))
    assert "you chose 'makespan'" in err.problem and "fewest steps is not the earliest finish" in err.hint


def test_choice_returning_only_the_plan():
    err = failure(lab10.check_choose_plan, lambda p, g, s, h, t: choose_ok(p, g, s, h, t)[1])
    assert "pair (objective, plan)" in err.problem


def test_choice_naming_another_objective():
    err = failure(lab10.check_choose_plan, lambda p, g, s, h, t: ("total_distance", plan_optimal(p, "makespan")))
    assert "you named the objective 'total_distance'" in err.problem


# ------------------------------------------------------------------------------------- exercise 3, wrong answers
def test_schedule_without_the_hold():
    err = failure(lab10.check_mission_schedule, lambda *a: schedule_ok(*a, hold=False))
    assert "held for mission['hold_s']" in err.problem


def test_schedule_with_the_dance_starting_at_its_approach():
    err = failure(lab10.check_mission_schedule, lambda *a: schedule_ok(*a, dance_index=0))
    assert "dance on the circle" in err.problem and "formation_plan" in err.hint


def test_schedule_that_skips_the_move_onto_the_grid():
    err = failure(lab10.check_mission_schedule, lambda *a: schedule_ok(*a, onto_grid=False))
    assert "but the vehicle stands at" in err.problem


def test_schedule_to_the_wrong_shape():
    def wrong_shape(poses, grid, spec, mission, start):
        other = goals_ok(grid, circle_slots(6, mission["centre_m"], mission["radius_m"] - 0.12))
        return schedule_ok(poses, grid, spec, mission, start, goals=other)

    err = failure(lab10.check_mission_schedule, wrong_shape)
    assert "not on the shape's nodes" in err.problem


def test_schedule_with_missing_phases():
    def fewer(*a):
        out = schedule_ok(*a)
        del out["phases"]["dance"]
        return out

    err = failure(lab10.check_mission_schedule, fewer)
    assert "'phases' should have the keys" in err.problem


# ------------------------------------------------------------------------------------- exercise 4, wrong answers
def test_makespan_at_the_first_visit():
    err = failure(lab10.check_score_mission, lambda *a: score_ok(*a, first_entry=True))
    assert "passes its goal early" in err.problem and "stays within tol_m" in err.hint


def test_mean_arrival_error():
    err = failure(lab10.check_score_mission, lambda *a: score_ok(*a, mean=True))
    assert "arrival_error_m" in err.problem and "not the mean" in err.hint


def test_collisions_keep_the_safety_points():
    err = failure(lab10.check_score_mission, lambda *a: score_ok(*a, safety=False))
    assert "a run with a collision: score" in err.problem and "no safety points" in err.hint


def test_accuracy_not_clipped():
    err = failure(lab10.check_score_mission, lambda *a: score_ok(*a, clip=False))
    assert "7 cm short: score" in err.problem and "never go below 0" in err.hint


def test_speed_not_capped():
    err = failure(lab10.check_score_mission, lambda *a: score_ok(*a, cap=False))
    assert "faster than planned: score" in err.problem and "never exceed 30" in err.hint


def test_makespan_from_the_first_sample():
    err = failure(lab10.check_score_mission, lambda *a: score_ok(*a, from_first_sample=True))
    assert "makespan_s" in err.problem and "measure from start_s" in err.hint


def test_score_without_the_keys():
    err = failure(lab10.check_score_mission, lambda *a: {"score": 100})
    assert "with the keys" in err.problem


# --------------------------------------------------------------------- the guard of cells that use the exercises
def test_require_written_names_the_first_stub_and_passes_written_functions():
    def score_mission(*args, **kwargs):
        raise NotImplementedError("Exercise: replace this line with your code")

    def mission_schedule(*args):
        return schedule_ok(*args)

    with pytest.raises(LabCheckError) as info:
        lab10.require_written(mission_schedule, score_mission)
    assert str(info.value).startswith("Exercise 4 (score_mission): score_mission is not written yet")
    lab10.require_written(mission_schedule)
    with pytest.raises(ValueError, match="require_written"):
        lab10.require_written(print)


# ------------------------------------------------------------------ the switch cell on the hardware twin
@pytest.mark.timeout(420)
def test_switch_cell_flies_the_mission_on_the_twin_fleet():
    """The whole mission on the real-fleet path (pseudo-terminal radio, pose stream, wall clock):
    the rehearsal passes, the real run's own report passes (no collision, no supervisor
    intervention), and the twin's true poses end on the dance circle."""
    from pathlib import Path

    from mvp.labs.execute import execute_on_twin
    from mvp.testing import require_module

    for module in ("nbclient", "ipykernel", "ipywidgets", "ipympl", "zmq"):
        require_module(module, "runs lab 10 against the hardware twin")
    parking = [(0.16, 0.22), (0.16, 0.45), (0.16, 0.68), (0.32, 0.22), (0.32, 0.45), (0.32, 0.68)]
    start = {vid: mvp.Pose(x, y, 0.0) for vid, (x, y) in enumerate(parking, 1)}
    notebook = Path(__file__).resolve().parents[2] / "solutions" / "10-capstone.ipynb"
    run = execute_on_twin(notebook, start, timeout_s=360)
    assert run.result.raised == {}, run.result.raised
    assert run.switch_text.count("PRE-FLIGHT OK") == 2, run.switch_text  # the rehearsal, then the real run
    for vid, v in run.vehicles.items():
        radius = math.hypot(v["x"] - 0.8, v["y"] - 0.45)
        assert abs(radius - 0.3) < 0.03, (vid, v, radius)
