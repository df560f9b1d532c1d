"""Self-checks of lab 10 (the capstone: a whole mission on a fleet with motor faults).

Exercise 1: ``shape_goals(grid, slots_m) -> node index per slot``, the distinct grid nodes that draw a shape.
Exercise 2: ``choose_plan(problem, grid, spec, headings_rad, start_time_s) -> (objective, plan)``, the optimal
plan whose timed schedule finishes first.
Exercise 3: ``mission_schedule(poses, grid, spec, mission, start_time_s) -> {"trajectories", "phases", "goals_m"}``,
the phases of the mission (onto the grid, the planned move to the shape, a hold, the dance) as one schedule.
Exercise 4: ``score_mission(times_s, xy_m, goals_m, start_s, planned_s, collisions, tol_m) -> dict``, the rubric.

Ground truth: the optimal assignment (Hungarian method) of slots to grid nodes (exercise 1); every objective
solved by :func:`mvp.planning.plan_optimal` and timed by :func:`mvp.planning.plan_trajectories` (exercise 2);
the exact separation of the schedule (:func:`mvp.planning.separation`) and a simulated fleet with motor faults,
calibrated and driven along the student's schedule, scored on its true poses and its pre-flight report
(exercise 3); hand-made traces whose scores are known, and a simulated run (exercise 4).

The module also holds what the lab's driving cells and these checks share: :class:`MissionDriver`, the per-tick
controller that follows a multi-phase schedule leg by leg, and :func:`reference_score`.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from ...control import CalibrationSet, SyncFollower, SyncParams, Trajectory
from ...geometry import Pose
from ...planning import (HexGrid, Plan, Problem, TimingParams, find_conflicts, plan_optimal, plan_trajectories,
                         separation)
from ...planning.execute import LegFollower
from ...vehicle import MICRO_MVP, VehicleSpec
from . import call_student, fail, passed, require_number

__all__ = ["check_shape_goals", "check_choose_plan", "check_mission_schedule", "check_score_mission",
           "MissionDriver", "phase_cuts", "shift_schedule", "reference_goals", "plan_duration_s",
           "reference_score", "fly_mission", "seen_poses", "require_written", "RUBRIC", "PHASES", "OBJECTIVES"]

EX1 = "Exercise 1 (shape_goals)"
EX2 = "Exercise 2 (choose_plan)"
EX3 = "Exercise 3 (mission_schedule)"
EX4 = "Exercise 4 (score_mission)"
OBJECTIVES = ("makespan", "minmax_distance", "total_distance")
PHASES = ("on_grid", "arrived", "dance", "end")
RUBRIC = {"safety": 40.0, "accuracy": 30.0, "speed": 30.0}
"""Points of each part of the mission's score (100 in all)."""
ACCURACY_ZERO_M = 0.05
"""Arrival error at which the accuracy points reach zero, metres."""


# ------------------------------------------------------------------------------------------ shared helpers
class MissionDriver(LegFollower):
    """Follow a multi-phase schedule one tick at a time (for ``LiveRunner`` or a ``fleet.run`` loop).

    A :class:`mvp.planning.execute.LegFollower` whose legs (cut at every cusp and at the phase
    boundaries ``cuts_s``) are each followed by a calibrated :class:`mvp.control.SyncFollower`.
    Cutting at a phase boundary makes the end of a phase the end of a path, so a vehicle that
    arrives off its point keeps closing in on it until the next phase starts (inside one long
    path it would stop as soon as its progress along the path caught up with the schedule).

    Parameters
    ----------
    trajectories : Mapping[int, Trajectory]
        ``{vehicle_id: trajectory}`` on the fleet clock, seconds.
    spec : VehicleSpec
    calibration : CalibrationSet, optional
        Per-wheel calibration; vehicles without one are driven as ideal motors.
    sync : SyncParams
    cuts_s : sequence of float
        Phase boundaries (fleet clock, seconds) at which to start a new leg, e.g.
        ``[on_grid, arrived + hold_s, dance]``.
    """

    def __init__(self, trajectories: Mapping[int, Trajectory], spec: VehicleSpec = MICRO_MVP,
                 calibration: CalibrationSet | None = None, sync: SyncParams = SyncParams(),
                 cuts_s: Sequence[float] = ()) -> None:
        self.spec, self.calibration, self.sync = spec, calibration, sync
        super().__init__(trajectories, self._follower_for, cuts_s)

    def _follower_for(self, leg: Mapping[int, Trajectory]) -> SyncFollower:
        wheel_map = None if self.calibration is None else self.calibration.wheel_map(list(leg), missing="ideal")
        return SyncFollower(leg, self.sync, spec=self.spec, wheel_map=wheel_map)


def shift_schedule(schedule: Mapping, dt_s: float) -> dict:
    """The same schedule ``dt_s`` seconds later: every trajectory and every phase time moved by ``dt_s``.

    On the real fleet the clock runs on while a mission is planned (the optimal planner takes a
    moment): shift the schedule by the time planning took so that it starts in the future.
    """
    if isinstance(dt_s, bool) or not (isinstance(dt_s, (int, float, np.floating)) and math.isfinite(dt_s)):
        raise ValueError(f"dt_s must be a finite number of seconds; got {dt_s!r}")
    out = dict(schedule)
    out["trajectories"] = {vid: tr.shifted(float(dt_s)) for vid, tr in schedule["trajectories"].items()}
    out["phases"] = {k: float(t) + float(dt_s) for k, t in schedule["phases"].items()}
    return out


def phase_cuts(schedule: Mapping, mission: Mapping) -> list[float]:
    """Where :class:`MissionDriver` starts new legs: ``[on_grid, arrived + hold_s, dance]`` (fleet clock, s)."""
    phases = schedule["phases"]
    return [float(phases["on_grid"]), float(phases["arrived"]) + float(mission["hold_s"]), float(phases["dance"])]


def reference_goals(grid: HexGrid, slots_m) -> np.ndarray:
    """Distinct nodes nearest the slots: minimum sum of squared distances (Hungarian method); node per slot."""
    slots = np.asarray(slots_m, dtype=float).reshape(-1, np.shape(slots_m)[-1])[:, :2]
    cost = ((slots[:, None, :] - grid.nodes_m[None, :, :]) ** 2).sum(axis=2)
    rows, cols = linear_sum_assignment(cost)
    out = np.empty(len(slots), dtype=np.int64)
    out[rows] = cols
    return out


def plan_duration_s(plan: Plan, grid: HexGrid, spec: VehicleSpec, headings_rad, start_time_s: float = 0.0) -> float:
    """Seconds from ``start_time_s`` until the timed schedule of ``plan`` ends (turns included)."""
    trajs = plan_trajectories(plan, grid, spec=spec, params=TimingParams(start_time_s=start_time_s),
                              initial_headings_rad=headings_rad)
    return max(t.end_time_s for t in trajs.values()) - start_time_s


def reference_score(times_s, xy_m, goals_m, start_s: float, planned_s: float, collisions: int,
                    tol_m: float = 0.02) -> dict:
    """The mission's score (see the lab): arrival error, makespan, collisions and points out of 100.

    ``times_s`` (T,), ``xy_m`` (T, N, 2) positions, ``goals_m`` (N, 2) goal of each vehicle.
    """
    times = np.asarray(times_s, dtype=float)
    xy = np.asarray(xy_m, dtype=float)
    goals = np.asarray(goals_m, dtype=float)
    d = np.hypot(*(xy - goals[None, :, :]).transpose(2, 0, 1))          # (T, N)
    error = float(d[-1].max())
    inside = d <= tol_m
    arrivals = []
    for i in range(d.shape[1]):
        if not inside[-1, i]:
            arrivals.append(math.inf)
            continue
        outside = np.flatnonzero(~inside[:, i])
        arrivals.append(float(times[0] if outside.size == 0 else times[outside[-1] + 1]))
    makespan = max(0.0, max(arrivals) - float(start_s))
    safety = RUBRIC["safety"] if int(collisions) == 0 else 0.0
    accuracy = RUBRIC["accuracy"] * min(max(1.0 - error / ACCURACY_ZERO_M, 0.0), 1.0)
    if math.isinf(makespan):
        speed = 0.0
    elif makespan <= 0:
        speed = RUBRIC["speed"]
    else:
        speed = RUBRIC["speed"] * min(float(planned_s) / makespan, 1.0)
    return {"arrival_error_m": error, "makespan_s": makespan, "collisions": int(collisions),
            "score": safety + accuracy + speed}


def fly_mission(fleet, schedule: Mapping, calibration: CalibrationSet | None = None, cuts_s: Sequence[float] = (),
                hz: float = 30.0, extra_s: float = 1.0, on_tick=None) -> dict:
    """Drive ``schedule["trajectories"]`` on ``fleet`` with :class:`MissionDriver` (legs cut at ``cuts_s``
    too); return the true trace.

    Returns ``{"times_s": (T,), "xy_m": (T, N, 2) true positions in fleet.ids order, "report": fleet.check()}``
    (simulated fleets only: it reads ``fleet.sim``).
    """
    driver = MissionDriver(schedule["trajectories"], fleet.spec, calibration, cuts_s=cuts_s)
    times, xy = [], []
    for t in fleet.run(hz=hz, seconds=max(driver.end_time_s - fleet.time + extra_s, 0.0)):
        fleet.drive(driver(fleet.poses(), t))
        truth = fleet.sim.true_poses()
        times.append(fleet.time)
        xy.append([(truth[v].x, truth[v].y) for v in fleet.ids])
        if on_tick is not None:
            on_tick(fleet)
    return {"times_s": np.asarray(times), "xy_m": np.asarray(xy).reshape(len(times), len(fleet.ids), 2),
            "report": fleet.check()}


# --------------------------------------------------------------------------------------------- exercise 1
def _ex1_cases(grid: HexGrid) -> list[tuple[str, np.ndarray]]:
    from ...control import circle_slots, line_slots

    c = np.mean(grid.nodes_m, axis=0)
    return [("a circle of 6", circle_slots(6, c, 0.3)),
            ("a line of 5 slots 8 cm apart (closer than the grid spacing)",
             line_slots(5, c - [0.16, 0.0], c + [0.16, 0.0])),
            ("a tight circle of 6 (radius 7 cm)", circle_slots(6, c + [0.2, 0.0], 0.07)),
            ("three slots on one spot", np.array([[0.5, 0.45], [0.5, 0.45], [0.52, 0.44]])),
            ("a V of 7", np.array([[0.45 + 0.09 * k, 0.45 + 0.09 * abs(k - 3)] for k in range(7)])),
            ("a cluster of 5", np.array([[0.9, 0.39], [0.83, 0.4], [0.94, 0.44], [0.82, 0.31], [0.82, 0.38]]))]


def check_shape_goals(f, grid: HexGrid | None = None) -> None:
    """Check ``f(grid, slots_m)`` against the optimal slot-to-node assignment."""
    grid = HexGrid.for_arena() if grid is None else grid
    cases = _ex1_cases(grid)
    for name, slots in cases:
        got = call_student(EX1, f, "shape_goals", grid, slots.copy())
        try:
            nodes = np.asarray(got)
        except Exception:  # noqa: BLE001 - anything that is not array-like
            nodes = np.asarray([None])
        if got is None or nodes.ndim != 1 or len(nodes) != len(slots):
            fail(EX1, f"for {name} shape_goals should return {len(slots)} node indices (one per slot), got "
                      f"{type(got).__name__} {got!r:.80}",
                 "return a list like [12, 40, 7, ...]; did you forget the `return`?" if got is None else
                 "one node index per slot, in slot order")
        if nodes.dtype.kind == "f" and nodes.size and np.all(nodes == np.round(nodes)):
            nodes = nodes.astype(np.int64)
        if nodes.dtype.kind not in "iu":
            fail(EX1, f"for {name} the answer should hold integer node indices, got {nodes!r:.80}",
                 "return the indices of the nodes (rows of grid.nodes_m), not their positions")
        if nodes.min() < 0 or nodes.max() >= grid.num_nodes:
            fail(EX1, f"for {name} node {int(nodes.max() if nodes.max() >= grid.num_nodes else nodes.min())} is not a "
                      f"node of the grid (indices 0 to {grid.num_nodes - 1})")
        values, counts = np.unique(nodes, return_counts=True)
        if np.any(counts > 1):
            node = int(values[np.argmax(counts > 1)])
            who = np.flatnonzero(nodes == node).tolist()
            fail(EX1, f"for {name} slots {who} all got node {node}: two vehicles cannot share a goal",
                 "snapping each slot to its nearest node (grid.snap) is not enough when slots are closer than the "
                 "grid spacing: assign slots to distinct nodes with linear_sum_assignment on the squared distances")
        want = reference_goals(grid, slots)
        xy = slots[:, :2]
        cost_of = lambda n: float(((grid.nodes_m[n] - xy) ** 2).sum())  # noqa: E731
        mine, best = cost_of(nodes), cost_of(want)
        if mine > best + 1e-9:
            hint = "minimize the sum of squared distances between each slot and its node over all assignments"
            plain = float(np.sqrt(((grid.nodes_m[nodes] - xy) ** 2).sum(axis=1)).sum())
            if set(nodes.tolist()) == set(want.tolist()):
                hint = "you found the right nodes but in the wrong order: entry k must be the node of slot k"
            elif plain <= _plain_optimum(grid, xy) + 1e-9:
                hint = ("that assignment minimizes the sum of plain distances; use squared distances (they keep "
                        "synchronized straight moves apart, lab 06)")
            fail(EX1, f"for {name} your nodes {nodes.tolist()} cost {mine * 1e4:.2f} cm^2 (sum of squared distances to "
                      f"the slots); the best distinct nodes {want.tolist()} cost {best * 1e4:.2f} cm^2", hint)
    worst = max(float(np.max(np.hypot(*(grid.nodes_m[reference_goals(grid, s)] - s[:, :2]).T))) for _, s in cases[:1])
    passed(EX1, f"Your goal sets are optimal on {len(cases)} shapes (the circle's nodes lie at most "
                f"{100 * worst:.1f} cm from its slots).")


def _plain_optimum(grid: HexGrid, xy: np.ndarray) -> float:
    cost = np.sqrt(((xy[:, None, :] - grid.nodes_m[None, :, :]) ** 2).sum(axis=2))
    r, c = linear_sum_assignment(cost)
    return float(cost[r, c].sum())


# --------------------------------------------------------------------------------------------- exercise 2
def _ex2_cases(grid: HexGrid) -> list[tuple[str, Problem, np.ndarray]]:
    """Instances where the fewest steps is not the earliest finish (turns take time), and one where it is."""
    from ...planning import random_problem

    out = []
    for k, labelled in ((27, True), (19, True), (3, False)):
        n = 4 + k % 3
        p = random_problem(grid, n, rng=100 + k)
        heads = np.random.default_rng(k).uniform(-np.pi, np.pi, n)
        out.append((f"{n} robots ({'labelled' if labelled else 'unlabelled'} goals, random_problem seed {100 + k})",
                    Problem(grid, p.starts, p.goals, labelled=labelled), heads))
    return out


def check_choose_plan(f, grid: HexGrid | None = None, spec: VehicleSpec = MICRO_MVP) -> None:
    """Check ``f(problem, grid, spec, headings_rad, start_time_s)`` against every objective, timed."""
    grid = HexGrid.for_arena() if grid is None else grid
    cases = _ex2_cases(grid)
    beaten = 0
    for name, problem, heads in cases:
        start = 12.5
        got = call_student(EX2, f, "choose_plan", problem, grid, spec, heads.copy(), start)
        if not (isinstance(got, tuple) and len(got) == 2):
            fail(EX2, f"choose_plan should return a pair (objective, plan), got {type(got).__name__} {got!r:.80}",
                 "end with `return objective, plan`")
        objective, plan = got
        if objective not in OBJECTIVES:
            fail(EX2, f"the objective should be one of {list(OBJECTIVES)}, got {objective!r}")
        if not isinstance(plan, Plan) or not plan.ok:
            fail(EX2, f"the plan should be a Plan with paths (from plan_optimal), got {plan!r:.80}")
        bad = find_conflicts(problem, plan.paths)
        if bad:
            fail(EX2, f"for {name} your plan breaks the rules: {bad[0].kind} at step {bad[0].step} ({bad[0].detail})",
                 "return the plan plan_optimal gave for the chosen objective, unchanged")
        if plan.objective != objective:
            fail(EX2, f"you named the objective {objective!r} but the plan minimizes {plan.objective!r}")
        durations = {obj: plan_duration_s(plan_optimal(problem, obj), grid, spec, heads, start) for obj in OBJECTIVES}
        mine = plan_duration_s(plan, grid, spec, heads, start)
        best = min(durations, key=durations.get)
        if mine > durations[best] + 1e-3:
            hint = ("time each optimal plan with plan_trajectories (start_time_s and the headings) and keep the "
                    "earliest end")
            blind = {obj: plan_duration_s(plan_optimal(problem, obj), grid, spec, None, start) for obj in OBJECTIVES}
            if objective == "makespan" and plan.value == min(plan_optimal(problem, "makespan").value, plan.value):
                hint = ("the fewest steps is not the earliest finish: every step with a turn also waits for the "
                        "slowest turn, so a plan with more steps and fewer turns can end sooner; time all three")
            if objective == min(blind, key=blind.get) and objective != best:
                hint = ("pass the vehicles' headings to plan_trajectories (initial_headings_rad): without them every "
                        "vehicle is given time for a half turn at its first move, which changes the ranking")
            table = ", ".join(f"{o} {d:.2f} s" for o, d in durations.items())
            fail(EX2, f"for {name} you chose {objective!r}, whose schedule takes {mine:.2f} s; the optimal plans take "
                      f"{table}", hint)
        if durations["makespan"] > durations[best] + 1e-3:
            beaten += 1
    passed(EX2, f"You picked the earliest finish on {len(cases)} instances ({beaten} of them not the makespan "
                "objective's plan: turning costs time the step count does not see).")


# --------------------------------------------------------------------------------------------- exercise 3
def _ex3_missions(arena_centre) -> list[tuple[str, dict, dict]]:
    cx, cy = arena_centre
    parking = {vid: Pose(x, y, 0.0) for vid, (x, y) in
               enumerate([(0.16, 0.22), (0.16, 0.45), (0.16, 0.68), (0.32, 0.22), (0.32, 0.45), (0.32, 0.68)], 1)}
    return [("6 vehicles parked on the left, circle of radius 0.28 m",
             {"centre_m": (cx + 0.12, cy), "radius_m": 0.28, "approach_speed_m_s": 0.05, "hold_s": 1.0,
              "dance_speed_m_s": 0.08, "dance_s": 4.0}, parking)]


def _nearest(grid: HexGrid, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) to the nearest node and its index, for each point."""
    d = np.hypot(*(points_m[:, None, :] - grid.nodes_m[None, :, :]).transpose(2, 0, 1))
    k = np.argmin(d, axis=1)
    return d[np.arange(len(points_m)), k], k


def _schedule_problem(schedule, poses, grid, spec, mission, start_time_s) -> tuple[str, str] | None:
    """What is wrong with a schedule before it is driven (problem, hint), or None."""
    if not isinstance(schedule, Mapping) or not {"trajectories", "phases", "goals_m"} <= set(schedule):
        return (f"mission_schedule should return a dict with the keys 'trajectories', 'phases' and 'goals_m', "
                f"got {type(schedule).__name__} {schedule!r:.80}",
                "return {'trajectories': ..., 'phases': ..., 'goals_m': ...}")
    trajs, phases, goals = schedule["trajectories"], schedule["phases"], schedule["goals_m"]
    ids = sorted(poses)
    if (not isinstance(trajs, Mapping) or sorted(trajs) != ids
            or not all(isinstance(t, Trajectory) for t in trajs.values())):
        return (f"'trajectories' should map every vehicle id {ids} to a Trajectory, got {trajs!r:.80}",
                "join each vehicle's phases with mvp.control.concatenate into one Trajectory")
    if not isinstance(phases, Mapping) or set(phases) != set(PHASES):
        return (f"'phases' should have the keys {list(PHASES)}, got {phases!r:.80}",
                "the times (fleet clock, seconds) at which each phase ends or begins")
    times = [require_number(EX3, phases[k], f"phases[{k!r}]") for k in PHASES]
    if not (start_time_s <= times[0] < times[1] < times[2] < times[3]):
        return (f"the phases should follow one another after start_time_s = {start_time_s:.2f} s: got "
                + ", ".join(f"{k} {t:.2f} s" for k, t in zip(PHASES, times)),
                "on_grid < arrived < dance < end")
    if not isinstance(goals, Mapping) or sorted(goals) != ids:
        return (f"'goals_m' should map every vehicle id {ids} to its goal (x, y) in metres, got {goals!r:.80}", "")
    on_grid, arrived, dance_t, end = times
    for vid in ids:
        traj, p = trajs[vid], poses[vid]
        if traj.start_time_s > start_time_s + 1.0 or math.dist(traj.points_m[0], (p.x, p.y)) > 0.01:
            return (f"vehicle {vid}'s trajectory starts at {np.round(traj.points_m[0], 3).tolist()} m at "
                    f"{traj.start_time_s:.2f} s, but the vehicle stands at ({p.x:.3f}, {p.y:.3f}) m at "
                    f"{start_time_s:.2f} s",
                    "the first phase starts where each vehicle is now (poses), at start_time_s")
    at_grid = np.array([trajs[v].position_at(on_grid) for v in ids])
    snap_d, snap_n = _nearest(grid, at_grid)
    if np.max(snap_d) > 0.002 or len(set(snap_n.tolist())) != len(ids):
        k = int(np.argmax(snap_d))
        return (f"at phases['on_grid'] = {on_grid:.2f} s vehicle {ids[k]} should stand on its own grid node; it is "
                f"{100 * snap_d[k]:.1f} cm from the nearest one" if np.max(snap_d) > 0.002 else
                f"at phases['on_grid'] two vehicles stand on one node",
                "first move every vehicle to a distinct node nearby: shape_goals(grid, current positions) and approach")
    from ...control import circle_slots

    shape = set(reference_goals(grid, circle_slots(len(ids), mission["centre_m"], mission["radius_m"])).tolist())
    at_goal = np.array([trajs[v].position_at(arrived) for v in ids])
    goal_d, goal_n = _nearest(grid, at_goal)
    for k, vid in enumerate(ids):
        if math.dist(at_goal[k], np.asarray(goals[vid], float)[:2]) > 0.002:
            return (f"at phases['arrived'] = {arrived:.2f} s vehicle {vid} is at {np.round(at_goal[k], 3).tolist()} m, "
                    "not "
                    f"at its goal {np.round(np.asarray(goals[vid], float)[:2], 3).tolist()} m", "")
    if np.max(goal_d) > 0.002 or set(goal_n.tolist()) != shape:
        return (f"at phases['arrived'] the vehicles stand on nodes {sorted(goal_n.tolist())}, not on the shape's "
                f"nodes {sorted(shape)}", "plan from the on-grid nodes to shape_goals(grid, circle_slots(...)) "
                "(an unlabelled Problem) and follow the plan_trajectories of the chosen plan")
    if dance_t < arrived + mission["hold_s"] - 1e-6 or np.max(np.hypot(*(at_goal - np.array(
            [trajs[v].position_at(arrived + mission["hold_s"]) for v in ids])).T)) > 0.002:
        return (f"the shape should be held for mission['hold_s'] = {mission['hold_s']} s after phases['arrived']",
                "start the move to the dance (formation_plan) at phases['arrived'] + mission['hold_s']")
    sample = np.linspace(dance_t, end, 25)
    pos = np.stack([trajs[v].position_at(sample) for v in ids], axis=1)       # (K, N, 2)
    rel = pos - np.asarray(mission["centre_m"], float)
    radial = np.abs(np.hypot(rel[..., 0], rel[..., 1]) - mission["radius_m"])
    if np.max(radial) > 0.003 or abs((end - dance_t) - mission["dance_s"]) > 0.05:
        return (f"from phases['dance'] to phases['end'] the vehicles should dance on the circle of radius "
                f"{mission['radius_m']} m about {tuple(mission['centre_m'])} for {mission['dance_s']} s: largest "
                "distance "
                f"from the circle {100 * np.max(radial):.1f} cm, dance length {end - dance_t:.2f} s",
                "dance(n, centre, radius, speed, dance_s) gives the slot trajectories; formation_plan moves the "
                "vehicles to them and phases['dance'] is when the pattern itself begins")
    gap = separation(trajs)
    need = 2 * spec.bounding_radius_m
    if gap.min_distance_m < need:
        phase = next((k for k, t in zip(PHASES, times) if gap.time_s <= t + 1e-9), "end")
        return (f"the schedule brings vehicles {gap.ids[0]} and {gap.ids[1]} within {100 * gap.min_distance_m:.1f} cm "
                f"of each other at t = {gap.time_s:.2f} s (before phases[{phase!r}]); their discs need "
                f"{100 * need:.1f} cm", "assign nodes and slots by squared distances and let every move of a phase "
                "start and end together (approach, plan_trajectories, formation_plan)")
    return None


def seen_poses(fleet, seconds: float = 1.0) -> dict:
    """Every vehicle's latest measured pose, waiting up to ``seconds`` for a vehicle the camera missed."""
    poses = dict(fleet.poses())
    for _ in fleet.run(hz=30, seconds=seconds):
        if len(poses) == len(fleet.ids):
            break
        poses.update(fleet.poses())
    return poses


def check_mission_schedule(f, seed: int = 21) -> None:
    """Check ``f(poses, grid, spec, mission, start_time_s)``: the schedule itself, then a simulated run of it."""
    from ...control import calibrate
    from ...fleet import Fleet

    for name, mission, start in _ex3_missions((0.75, 0.45)):
        with Fleet.sim(len(start), seed=seed, start=start) as fleet:
            grid = HexGrid.for_arena(fleet.arena, fleet.spec)
            calibration = calibrate(fleet)              # the vehicles spin in place first, as in the lab
            poses = seen_poses(fleet)
            t0 = fleet.time + 0.5
            schedule = call_student(EX3, f, "mission_schedule", dict(poses), grid, fleet.spec, dict(mission), t0)
            problem = _schedule_problem(schedule, poses, grid, fleet.spec, mission, t0)
            if problem is not None:
                fail(EX3, f"{name}: {problem[0]}", problem[1])
            run = fly_mission(fleet, schedule, calibration, cuts_s=phase_cuts(schedule, mission))
        phases = {k: float(schedule["phases"][k]) for k in PHASES}
        ids = list(fleet.ids)
        goals = np.array([np.asarray(schedule["goals_m"][v], float)[:2] for v in ids])
        times, xy, report = run["times_s"], run["xy_m"], run["report"]
        window = (times >= phases["on_grid"]) & (times <= phases["arrived"] + mission["hold_s"])
        score = reference_score(times[window], xy[window], goals, phases["on_grid"],
                                phases["arrived"] - phases["on_grid"], len(report.collisions))
        if report.collisions or report.boundary:
            fail(EX3, f"{name}: the simulated fleet following your schedule had {len(report.collisions)} "
                      "collision(s) and "
                      f"{len(report.boundary)} boundary contact(s): {report.reasons[0]}",
                 "keep the references apart (the check found them apart, so look at where the vehicles lag): slow the "
                 "approach (mission['approach_speed_m_s']) or leave more time between phases")
        if score["arrival_error_m"] > 0.03:
            fail(EX3, f"{name}: at the end of the hold the vehicles were up to {100 * score['arrival_error_m']:.1f} cm "
                      "from their goals (true poses)",
                 "leave every vehicle time to settle: hold the shape for mission['hold_s']")
        dance = (times >= phases["dance"]) & (times <= phases["end"])
        rel = xy[dance] - np.asarray(mission["centre_m"], float)
        radial = float(np.mean(np.abs(np.hypot(rel[..., 0], rel[..., 1]) - mission["radius_m"])))
        if radial > 0.02:
            fail(EX3, f"{name}: while dancing the vehicles were {100 * radial:.1f} cm from the circle on average",
                 "give the vehicles time to reach their dance slots and turn before the pattern starts (settle_s)")
    passed(EX3, f"The simulated fleet flew your mission without a collision: arrival error "
                f"{100 * score['arrival_error_m']:.1f} cm, makespan {score['makespan_s']:.1f} s (planned "
                f"{phases['arrived'] - phases['on_grid']:.1f} s), {1000 * radial:.1f} mm from the circle while "
                "dancing; "
                f"score {score['score']:.0f} / 100.")


# --------------------------------------------------------------------------------------------- exercise 4
def _ex4_cases(seed: int = 4) -> list[tuple[str, dict]]:
    """Hand-made traces (known answers) and a noisy one."""
    t = np.linspace(10.0, 20.0, 101)
    goals = np.array([[0.5, 0.3], [0.8, 0.6], [1.0, 0.3]])

    def trace(arrive_s, final_err_m):
        xy = np.empty((len(t), 3, 2))
        for i, (ta, e) in enumerate(zip(arrive_s, final_err_m)):
            u = np.clip((t - 11.0) / (ta - 11.0), 0.0, 1.0)[:, None]
            start = goals[i] + [-0.3, 0.0]
            xy[:, i] = start + u * (goals[i] + [e, 0.0] - start)
        return xy

    cases = []
    xy = trace([15.0, 17.0, 14.0], [0.004, 0.01, 0.002])
    cases.append(("three vehicles arriving at 15, 17 and 14 s", dict(times_s=t, xy_m=xy, goals_m=goals, start_s=11.0,
                                                                       planned_s=5.0, collisions=0)))
    xy2 = xy.copy()
    xy2[(t >= 12.0) & (t < 13.0), 2] = goals[2]                 # vehicle 3 passes its goal, leaves, comes back
    xy2[(t >= 13.0) & (t < 18.5), 2] = goals[2] + [0.0, 0.05]
    cases.append(("a vehicle that passes its goal early, leaves it and comes back",
                  dict(times_s=t, xy_m=xy2, goals_m=goals, start_s=11.0, planned_s=5.0, collisions=0)))
    cases.append(("a run with a collision", dict(times_s=t, xy_m=xy, goals_m=goals, start_s=11.0, planned_s=5.0,
                                                 collisions=2)))
    xy3 = trace([15.0, 16.0, 14.0], [0.004, 0.07, 0.002])
    cases.append(("a vehicle that stops 7 cm short", dict(times_s=t, xy_m=xy3, goals_m=goals, start_s=11.0,
                                                          planned_s=5.0, collisions=0)))
    cases.append(("a run faster than planned", dict(times_s=t, xy_m=trace([12.0, 12.5, 12.2], [0.0, 0.001, 0.0]),
                                                    goals_m=goals, start_s=11.0, planned_s=4.0, collisions=0)))
    rng = np.random.default_rng(seed)
    xy4 = trace([16.0, 15.5, 17.5], [0.012, 0.006, 0.015]) + rng.normal(0.0, 0.002, (len(t), 3, 2))
    cases.append(("a noisy trace", dict(times_s=t, xy_m=xy4, goals_m=goals, start_s=11.0, planned_s=6.0, collisions=0)))
    return cases


def check_score_mission(f) -> None:
    """Check ``f(times_s, xy_m, goals_m, start_s, planned_s, collisions, tol_m)`` against the rubric."""
    keys = ("arrival_error_m", "makespan_s", "collisions", "score")
    cases = _ex4_cases()
    for name, case in cases:
        args = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in case.items()}
        got = call_student(EX4, f, "score_mission", args["times_s"], args["xy_m"], args["goals_m"], args["start_s"],
                           args["planned_s"], args["collisions"], 0.02)
        if not isinstance(got, Mapping) or not set(keys) <= set(got):
            fail(EX4, f"score_mission should return a dict with the keys {list(keys)}, got {got!r:.80}",
                 "return {'arrival_error_m': ..., 'makespan_s': ..., 'collisions': ..., 'score': ...}")
        want = reference_score(case["times_s"], case["xy_m"], case["goals_m"], case["start_s"], case["planned_s"],
                               case["collisions"], 0.02)
        for key in keys:
            value = require_number(EX4, got[key], f"the {key}")
            ok = ((math.isinf(want[key]) and math.isinf(value))
                  or math.isclose(value, want[key], rel_tol=1e-6, abs_tol=1e-6))
            if ok:
                continue
            fail(EX4, f"for {name}: {key} = {value:.4g}, expected {want[key]:.4g}", _ex4_hint(key, value, case, want))
    passed(EX4, f"Your rubric scores {len(cases)} runs exactly like the reference.")


def _ex4_hint(key: str, value: float, case: dict, want: dict) -> str:
    t, xy, goals = case["times_s"], case["xy_m"], case["goals_m"]
    d = np.hypot(*(xy - goals[None]).transpose(2, 0, 1))
    if key == "arrival_error_m":
        if math.isclose(value, float(d[-1].mean()), rel_tol=1e-6):
            return "the arrival error is the worst vehicle's (a max over vehicles), not the mean"
        if math.isclose(value, float(d.min(axis=0).max()), rel_tol=1e-6):
            return "measure at the last sample (where the vehicles ended), not the closest they ever came"
        return "the largest distance, over the vehicles, between the last sample's position and the goal"
    if key == "makespan_s":
        first = [t[np.flatnonzero(d[:, i] <= 0.02)[0]] if np.any(d[:, i] <= 0.02) else math.inf
                 for i in range(d.shape[1])]
        if math.isclose(value, max(first) - case["start_s"], rel_tol=1e-6):
            return ("a vehicle has arrived only when it stays within tol_m of its goal to the end; one that passes its "
                    "goal and leaves again has not arrived yet")
        if math.isclose(value, want["makespan_s"] + case["start_s"] - t[0], rel_tol=1e-6):
            return "measure from start_s (when the planned move began), not from the first sample"
        if math.isinf(want["makespan_s"]):
            return "a vehicle that never ends within tol_m of its goal never arrives: the makespan is math.inf"
        return "the makespan is the latest arrival time (over the vehicles) minus start_s"
    if key == "collisions":
        return "pass the number of collisions through unchanged"
    safety = RUBRIC["safety"] if case["collisions"] == 0 else 0.0
    if case["collisions"] and math.isclose(value, want["score"] + RUBRIC["safety"], rel_tol=1e-6):
        return "a run with a collision gets no safety points (0 of 40)"
    if want["arrival_error_m"] > ACCURACY_ZERO_M:
        return "the accuracy points never go below 0: clip 1 - error / 0.05 m to [0, 1]"
    if want["makespan_s"] < case["planned_s"]:
        return "the speed points never exceed 30: cap planned_s / makespan_s at 1"
    if math.isinf(want["makespan_s"]):
        return "no arrival, no speed points"
    return (f"score = 40 (no collision) + 30 clip(1 - error / 0.05 m, 0, 1) + 30 min(planned_s / makespan_s, 1); "
            f"here safety {safety:.0f} + accuracy and speed")


# ------------------------------------------------------------------------------- cells that need the exercises
def _small_cases() -> dict:
    """A small input for each exercise function, to find out whether it is written yet."""
    from ...control import circle_slots

    grid = HexGrid.for_arena()
    name, mission, start = _ex3_missions((0.75, 0.45))[0]
    case = _ex4_cases()[0][1]
    problem = Problem(grid, [0, 9], [9, 0])
    return {
        "shape_goals": (EX1, (grid, circle_slots(3, (0.75, 0.45), 0.2))),
        "choose_plan": (EX2, (problem, grid, MICRO_MVP, np.zeros(2), 0.0)),
        "mission_schedule": (EX3, (dict(start), grid, MICRO_MVP, dict(mission), 0.0)),
        "score_mission": (EX4, (case["times_s"], case["xy_m"], case["goals_m"], case["start_s"], case["planned_s"],
                                case["collisions"], 0.02)),
    }


def require_written(*functions) -> None:
    """Raise :class:`LabCheckError` ("... is not written yet") for the first exercise function that is a stub.

    Cells that use the results of earlier exercise cells start with this line, so that in a fresh
    lab they say which exercise to do first instead of failing on a missing variable.
    """
    cases = _small_cases()
    for f in functions:
        name = getattr(f, "__name__", None)
        if name not in cases:
            raise ValueError(f"require_written() knows the functions {sorted(cases)}; got {f!r}")
        exercise, args = cases[name]
        call_student(exercise, f, name, *args)
