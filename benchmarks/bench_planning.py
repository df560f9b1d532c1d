"""Benchmark of mvp.planning: optimal planner vs the naive integer program, the fast planner, ORCA vs RVO2.

Run alone::

    python benchmarks/bench_planning.py           # about two minutes
    python benchmarks/bench_planning.py --quick   # a short smoke run

Prints, on the default arena's honeycomb:

1. robots x grid nodes -> median seconds and objective value for each objective,
   for ``plan_optimal`` (reachability pruning, bounds from the prioritized plan,
   lazy conflict rows; for the total distance conflict-based search and then SAT
   levels instead of the program) and, in the same run, the baseline: the naive program (one
   binary per robot, edge and step over every node at every step, all conflict
   rows, the objective directly, no heuristic) on the first instances, with the
   same time limit, and the ratio of medians (a floor when the naive one hit the
   limit); "optimal" counts proven optima; goal: 20 robots optimal in <= 2 s median;
2. the bounded-suboptimal prioritized planner for 100 robots on a 3 m x 1.8 m
   arena (goal <= 5 s) with its gap to the lower bound;
3. one ORCA step for 100 agents (goal <= 2 ms; half-planes in numpy, the linear
   programs compiled) against pyrvo (RVO2 C++ plus Python set/get; goal: within 3x)
   when pyrvo is installed; and the same step all in numpy (the reference and the
   fallback without numba), for comparison.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from mvp.arena import Arena
from mvp.planning import OBJECTIVES, HexGrid, MilpOptions, plan_optimal, plan_prioritized
from mvp.planning import orca
from mvp.planning.orca import OrcaParams, OrcaSim, orca_velocities
from mvp.planning.orca_lp import solve_lines_numpy
from mvp.planning.scenarios import random_problem


def _median(xs):
    return statistics.median(xs) if xs else float("nan")


def bench_optimal(n_robots: int, instances: int, naive_instances: int, time_limit_s: float) -> None:
    grid = HexGrid.for_arena()
    print(f"\n== optimal planning, {n_robots} robots x {grid.num_nodes} nodes (default arena), "
          f"time limit {time_limit_s:g} s ==")
    print(f"{'objective':16s} {'formulation':12s} {'inst':>4s} {'median s':>9s} {'max s':>7s} "
          f"{'median value':>12s} {'optimal':>7s} {'ratio':>7s}")
    for obj in OBJECTIVES:
        rows = {}
        for name, opts, count in (("pruned", MilpOptions(time_limit_s=time_limit_s), instances),
                                  ("naive", MilpOptions(time_limit_s=time_limit_s, prune=False, use_heuristic=False),
                                   naive_instances)):
            secs, vals, opt = [], [], 0
            for seed in range(count):
                problem = random_problem(grid, n_robots, rng=seed)
                t = time.perf_counter()
                plan = plan_optimal(problem, obj, opts)
                secs.append(time.perf_counter() - t)
                if plan.ok:
                    vals.append(plan.value)
                opt += plan.status == "optimal"
            rows[name] = (secs, vals, opt, count)
        base = _median(rows["naive"][0][: naive_instances])
        for name, (secs, vals, opt, count) in rows.items():
            ratio = base / _median(secs[:naive_instances]) if name == "pruned" and naive_instances else float("nan")
            capped = rows["naive"][2] < rows["naive"][3]   # naive stopped by the time limit: ratio is a floor
            note = ("  (naive / pruned, same instances" + (", naive hit the time limit: a floor)" if capped else ")")
                    if name == "pruned" else "")
            print(f"{obj:16s} {name:12s} {count:4d} {_median(secs):9.3f} {max(secs):7.2f} "
                  f"{_median(vals) if vals else float('nan'):12.1f} {opt:4d}/{count:<2d} "
                  f"{ratio:7.1f}" + note)
        if n_robots == 20:
            goal = _median(rows["pruned"][0]) <= 2.0
            print(f"{'':16s} goal: 20 robots optimal, <= 2 s median: {'PASS' if goal else 'BELOW GOAL'}")


def bench_prioritized(instances: int) -> None:
    arena = Arena(3.0, 1.8)
    grid = HexGrid.for_arena(arena)
    print(f"\n== bounded-suboptimal (prioritized), 100 robots x {grid.num_nodes} nodes (3 m x 1.8 m arena) ==")
    print(f"{'objective':16s} {'inst':>4s} {'median s':>9s} {'max s':>7s} {'median gap':>10s}  goal <= 5 s")
    for obj in OBJECTIVES:
        secs, gaps = [], []
        for seed in range(instances):
            problem = random_problem(grid, 100, rng=seed)
            t = time.perf_counter()
            plan = plan_prioritized(problem, obj)
            secs.append(time.perf_counter() - t)
            gaps.append(plan.gap)
        print(f"{obj:16s} {instances:4d} {_median(secs):9.3f} {max(secs):7.2f} {_median(gaps):10.3f}  "
              f"{'PASS' if _median(secs) <= 5 else 'BELOW GOAL'}")


def _orca_states():
    params = OrcaParams(time_step_s=0.25, neighbor_dist_m=15.0, max_neighbors=10, time_horizon_s=10.0,
                        time_horizon_obst_s=10.0, radius_m=1.5, max_speed_m_s=2.0)
    n = 100
    ang = np.arange(n) * 2 * np.pi / n
    start = 60.0 * np.stack([np.cos(ang), np.sin(ang)], 1)
    sim = OrcaSim(start, -start, params)
    states = {}
    for k in range(1, 301):
        sim.step()
        if k in (100, 300):
            states[f"circle step {k}"] = (sim.pos.copy(), sim.vel.copy(), sim.preferred())
    return params, states


def _chunks(fn, chunks: int, per_chunk: int) -> tuple[float, float]:
    """Best and median milliseconds per call over ``chunks`` short timed chunks (after one warm-up call)."""
    fn()
    times = []
    for _ in range(chunks):
        t = time.perf_counter()
        for _ in range(per_chunk):
            fn()
        times.append((time.perf_counter() - t) / per_chunk * 1e3)
    return min(times), statistics.median(times)


def bench_orca(chunks: int) -> None:
    params, states = _orca_states()
    try:
        import pyrvo
    except ImportError:
        pyrvo = None
    print("\n== ORCA, 100 agents, one step (RVO2 example settings; best chunk, median in brackets) ==")
    print("baseline: pyrvo (RVO2 C++) with the Python set/get of every agent's position, velocity and")
    print("preferred velocity and the read-back, as a Python controller would use it")
    print(f"{'state':16s} {'ours ms':>16s} {'pyrvo ms':>16s} {'ratio':>6s} {'max |dv| m/s':>12s}  goals <= 2 ms; <= 3x")
    numpy_only = {}
    for name, (pos, vel, pref) in states.items():
        ours = orca_velocities(pos, vel, pref, params)
        best, med = _chunks(lambda: orca_velocities(pos, vel, pref, params), chunks, 5)
        compiled, orca._solve_lines = orca._solve_lines, solve_lines_numpy  # the numpy linear programs, for the row below
        try:
            numpy_only[name] = _chunks(lambda: orca_velocities(pos, vel, pref, params), max(3, chunks // 4), 5)
        finally:
            orca._solve_lines = compiled
        if pyrvo is None:
            print(f"{name:16s} {best:7.3f} ({med:6.3f}) {'-':>16s}  pyrvo is not installed (pip install pyrvo): "
                  f"comparison skipped; {'PASS' if best <= 2 else 'BELOW GOAL'}")
            continue
        sim = pyrvo.RVOSimulator(params.time_step_s, params.neighbor_dist_m, params.max_neighbors,
                                 params.time_horizon_s, params.time_horizon_obst_s, params.radius_m,
                                 params.max_speed_m_s)
        for q in pos:
            sim.add_agent((float(q[0]), float(q[1])))
        out = {}

        def rvo_step():
            for i in range(len(pos)):
                sim.set_agent_position(i, (float(pos[i, 0]), float(pos[i, 1])))
                sim.set_agent_velocity(i, (float(vel[i, 0]), float(vel[i, 1])))
                sim.set_agent_pref_velocity(i, (float(pref[i, 0]), float(pref[i, 1])))
            sim.do_step()
            out["v"] = np.array([[sim.get_agent_velocity(i).x, sim.get_agent_velocity(i).y] for i in range(len(pos))])

        rbest, rmed = _chunks(rvo_step, chunks, 5)
        err = float(np.abs(ours - out["v"]).max())
        print(f"{name:16s} {best:7.3f} ({med:6.3f}) {rbest:7.3f} ({rmed:6.3f}) {best / rbest:6.2f} {err:12.2e}  "
              f"{'PASS' if best <= 2 else 'BELOW GOAL'}; {'PASS' if best <= 3 * rbest else 'BELOW GOAL'}")
        nbest, nmed = numpy_only[name]
        print(f"{'  all in numpy':16s} {nbest:7.3f} ({nmed:6.3f}) {'':16s} {nbest / rbest:6.2f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer instances (smoke run)")
    args = ap.parse_args()
    try:
        print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (figures are wall-clock)")
    except OSError:
        pass
    inst = 3 if args.quick else 10
    limit = 1.0 if args.quick else 4.0
    bench_optimal(10, 2 if args.quick else 5, 1, limit)
    bench_optimal(20, inst, 1 if args.quick else 2, limit)
    bench_prioritized(2 if args.quick else 5)
    bench_orca(5 if args.quick else 40)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
