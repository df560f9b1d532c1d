"""Conflict-based search and the repair search for the total distance, against exhaustive search."""

import numpy as np
import pytest

from mvp.planning import HexGrid, Problem, find_conflicts, lower_bound, objective_value, plan_prioritized
from mvp.planning.cbs import cbs_total_distance
from mvp.planning.exhaustive import exhaustive_optimum
from mvp.planning.repair import improve_total_distance
from mvp.planning.scenarios import random_problem


@pytest.mark.parametrize("slack, dive", [(0, 100), (1, 100), (3, 100), (1, 0), (3, 2)])
def test_cbs_matches_exhaustive_search(slack, dive, small_instances):
    checked = 0
    for k, problem in enumerate(small_instances):
        T = lower_bound(problem, "makespan")[0] + slack
        try:
            ref = exhaustive_optimum(problem, "total_distance", T, max_states=200_000)
        except ValueError:
            continue   # too large for the reference
        res = cbs_total_distance(problem, T, time_limit_s=60, dive_nodes=dive)
        if ref is None:
            assert res.paths is None and res.exhausted and not res.optimal, k
            continue
        assert res.optimal, (k, res)
        assert find_conflicts(problem, res.paths) == [], k
        assert res.paths.shape[1] == T + 1
        assert objective_value(res.paths, "total_distance") == ref == res.lower_bound, (k, ref, res.lower_bound)
        checked += 1
    assert checked >= 12


def test_cbs_twenty_robots_default_grid():
    grid = HexGrid.for_arena()
    problem = random_problem(grid, 20, rng=1)
    T = lower_bound(problem, "makespan")[0] + 2
    res = cbs_total_distance(problem, T, time_limit_s=120)
    assert res.optimal
    assert find_conflicts(problem, res.paths) == []
    value = objective_value(res.paths, "total_distance")
    assert value == res.lower_bound >= lower_bound(problem, "total_distance")[0]
    # no prioritized plan within the horizon beats it
    fast = plan_prioritized(problem, "total_distance", horizon_steps=T)
    if fast.ok and fast.paths.shape[1] - 1 <= T:
        assert fast.value >= value


def test_cbs_bad_input(siding):
    problem = Problem(siding, [0, 3], [3, 0])
    with pytest.raises(ValueError, match="horizon_steps"):
        cbs_total_distance(problem, 0)
    with pytest.raises(ValueError, match="time_limit_s"):
        cbs_total_distance(problem, 5, time_limit_s=0)
    with pytest.raises(ValueError, match="pair_cap_moves"):
        cbs_total_distance(problem, 5, pair_cap_moves=-1)
    with pytest.raises(ValueError, match="dive_nodes"):
        cbs_total_distance(problem, 5, dive_nodes=1.5)
    with pytest.raises(ValueError, match="labelled"):
        cbs_total_distance(Problem(siding, [0, 3], [3, 0], labelled=False), 5)


def test_repair_keeps_plans_valid_and_never_worse():
    grid = HexGrid.for_arena()
    for seed in range(3):
        problem = random_problem(grid, 20, rng=seed)
        T = lower_bound(problem, "makespan")[0] + 2
        start = plan_prioritized(problem, "total_distance", horizon_steps=T)
        assert start.ok and start.paths.shape[1] - 1 <= T
        better = improve_total_distance(problem, start.paths, T, time_limit_s=0.3, rng=seed)
        assert find_conflicts(problem, better) == []
        assert better.shape[1] - 1 <= T
        assert lower_bound(problem, "total_distance")[0] <= objective_value(better, "total_distance") <= start.value
    # at the target it stops at once and returns the plan as it was
    same = improve_total_distance(problem, start.paths, T, time_limit_s=10, target=start.value)
    assert np.array_equal(same[:, :start.paths.shape[1]], start.paths)
    with pytest.raises(ValueError, match="paths must have shape"):
        improve_total_distance(problem, start.paths, 2)


# --- symmetry reasoning, its constraints and the pair weights ---------------------------------------------


def _walks(adj, start, steps):
    """Every walk of ``steps`` steps from ``start`` (waits included): the brute-force reference."""
    out = [[start]]
    for _ in range(steps):
        out = [w + [u] for w in out for u in (w[-1],) + tuple(adj[w[-1]])]
    return out


def _moves(walk):
    return sum(a != b for a, b in zip(walk, walk[1:]))


def _kernel_tables(grid):
    from mvp.planning.cbs import _Tables
    return _Tables(grid)


@pytest.mark.parametrize("cons", [
    [],
    [(2, 2, 0)],                          # must stand off the goal at some step >= 2
    [(2, 1, 0), (0, 3, 1)],
    [(2, 3, 0), (0, 4, 2), (1, 2, 0)],
    [(2, 4, 0), (0, 5, 1)],               # can only leave the goal by waiting elsewhere
    [(3, 2, 0), (3, 3, 0)],               # must stand on node 0 at steps 2 and 3
    [(3, 3, 2), (2, 3, 0), (4, 5, 0)],
    [(4, 2, 0)],                          # must stand off the start at some step in 1..2
    [(4, 3, 0), (0, 1, 1), (0, 2, 1)],
    [(4, 1, 0), (2, 3, 0), (3, 2, 0)],    # leave the start at once, come back, leave the goal late
    [(4, 4, 0), (3, 1, 0), (3, 2, 0), (3, 3, 0), (3, 4, 0)],   # impossible: on the start at steps 0..4
])
@pytest.mark.parametrize("start, goal", [(0, 1), (1, 1), (4, 3)])
def test_low_level_constraints_match_brute_force(cons, start, goal, siding):
    from mvp.planning import cbs_kernel as kern
    grid = siding
    tab = _kernel_tables(grid)
    adj = grid.adjacency()
    T = 5
    arc = {tuple(e): k for k, e in enumerate(grid.directed_edges().tolist())}

    def ok(w):
        for kind, t, a in cons:
            if kind == 0 and w[t] == a:
                return False
            if kind == 1 and w[t] != w[t + 1] and arc[(w[t], w[t + 1])] == a:
                return False
            if kind == 2 and all(v == goal for v in w[t:]):
                return False
            if kind == 3 and w[t] != a:
                return False
            if kind == 4 and all(v == start for v in w[:t + 1]):
                return False
        return w[-1] == goal

    good = [w for w in _walks(adj, start, T) if ok(w)]
    ref = min((_moves(w) for w in good), default=-1)
    path, moves, fwd, back = kern.low_level(tab.nbr, tab.arc_in, tab.arc_out, start, goal, T,
                                            np.array(cons, dtype=np.int64).reshape(-1, 3),
                                            np.zeros((0, T + 1), dtype=np.int64), tab.arc_of)
    assert moves == ref
    if ref >= 0:
        assert ok(path.tolist()) and _moves(path.tolist()) == ref
        assert all(path[t + 1] == path[t] or path[t + 1] in adj[path[t]] for t in range(T))
        # fwd + back never overestimates a constrained path through (t, v)
        for w in good:
            for t, v in enumerate(w):
                assert fwd[t, v] + back[t, v] <= _moves(w)


@pytest.mark.parametrize("si, gi, sj, gj", [(0, 3, 3, 0), (0, 4, 4, 0), (0, 3, 1, 1), (4, 3, 2, 0), (0, 2, 2, 1)])
def test_pair_excess_matches_brute_force(si, gi, sj, gj, siding):
    from mvp.planning import cbs_kernel as kern
    grid = siding
    tab = _kernel_tables(grid)
    adj = grid.adjacency()
    T = 5
    none = np.zeros((0, 3), dtype=np.int64)
    empty = np.zeros((0, T + 1), dtype=np.int64)
    _, ci, fi, bi = kern.low_level(tab.nbr, tab.arc_in, tab.arc_out, si, gi, T, none, empty, tab.arc_of)
    _, cj, fj, bj = kern.low_level(tab.nbr, tab.arc_in, tab.arc_out, sj, gj, T, none, empty, tab.arc_of)
    wi = [w for w in _walks(adj, si, T) if w[-1] == gi]
    wj = [w for w in _walks(adj, sj, T) if w[-1] == gj]
    best = None
    for a in wi:
        for b in wj:
            if any(a[t] == b[t] for t in range(T + 1)) or any(
                    a[t] == b[t + 1] and b[t] == a[t + 1] and a[t] != a[t + 1] for t in range(T)):
                continue
            c = _moves(a) + _moves(b)
            best = c if best is None else min(best, c)
    for cap in (0, 2, 8):
        got = kern.pair_excess(tab.nbr, tab.arc_of, T, si, gi, fi, bi, ci, none, sj, gj, fj, bj, cj, none, cap)
        want = cap + 1 if best is None or best - ci - cj > cap else best - ci - cj
        assert got == want, (cap, got, want)


@pytest.mark.parametrize("slack", [0, 2, 4])
def test_symmetry_reasoning_matches_exhaustive_search(slack, sitting_instances):
    modes = [(True, False), (False, True), (True, True), (False, False)]
    fired = dict.fromkeys(modes, 0)
    checked = 0
    for k, problem in enumerate(sitting_instances):
        T = max(1, lower_bound(problem, "makespan")[0]) + slack
        try:
            ref = exhaustive_optimum(problem, "total_distance", T, max_states=200_000)
        except ValueError:
            continue
        for target, start in modes:
            res = cbs_total_distance(problem, T, time_limit_s=20, target_reasoning=target, start_reasoning=start)
            if ref is None:
                assert not res.optimal, k
                continue
            assert res.optimal, (k, target, start, res)
            assert find_conflicts(problem, res.paths) == [], k
            assert res.paths.shape[1] == T + 1
            assert objective_value(res.paths, "total_distance") == ref == res.lower_bound, (k, target, start)
            fired[(target, start)] += res.symmetry_splits > 0
        checked += ref is not None
    assert checked >= 12
    assert fired[(False, False)] == 0
    assert min(fired[(True, False)], fired[(False, True)], fired[(True, True)]) >= 3, fired
