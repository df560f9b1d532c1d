"""Conflict-based search and the repair search for the total distance, against exhaustive search."""

import numpy as np
import pytest

from mvp.arena import Arena
from mvp.planning import HexGrid, Problem, find_conflicts, lower_bound, objective_value, plan_prioritized
from mvp.planning.cbs import cbs_total_distance
from mvp.planning.exhaustive import exhaustive_optimum
from mvp.planning.repair import improve_total_distance
from mvp.planning.scenarios import random_problem


def _siding():
    nodes = [[0, 0], [1, 0], [2, 0], [3, 0], [1, 1]]
    return HexGrid(np.array(nodes, float) * 0.12, [[0, 1], [1, 2], [2, 3], [1, 4]], 0.12)


def _triangle_loop():
    """A non-bipartite roadmap (a triangle with a tail): path lengths do not keep their parity."""
    nodes = [[0, 0], [1, 0], [0.5, 0.8], [2, 0]]
    return HexGrid(np.array(nodes, float) * 0.12, [[0, 1], [1, 2], [2, 0], [1, 3]], 0.12)


def _instances():
    out = []
    for k, (w, h) in enumerate([(0.6, 0.4), (0.5, 0.4), (0.6, 0.5)]):
        grid = HexGrid.for_arena(Arena(w, h))
        for seed in range(5):
            rng = np.random.default_rng(100 * k + seed)
            n = min(3, grid.num_nodes // 3)
            out.append(Problem(grid, rng.permutation(grid.num_nodes)[:n], rng.permutation(grid.num_nodes)[:n]))
    out.append(Problem(_siding(), [0, 3], [3, 0]))
    out.append(Problem(_siding(), [0, 3, 4], [4, 1, 0]))
    out.append(Problem(_triangle_loop(), [0, 3], [3, 0]))
    out.append(Problem(_triangle_loop(), [0, 1, 3], [1, 3, 0]))
    return out


@pytest.mark.parametrize("slack", [0, 1, 3])
def test_cbs_matches_exhaustive_search(slack):
    checked = 0
    for k, problem in enumerate(_instances()):
        T = lower_bound(problem, "makespan")[0] + slack
        try:
            ref = exhaustive_optimum(problem, "total_distance", T, max_states=200_000)
        except ValueError:
            continue   # too large for the reference
        res = cbs_total_distance(problem, T, time_limit_s=60)
        if ref is None:
            assert res.paths is None and res.exhausted and not res.optimal, k
            continue
        assert res.optimal, (k, res)
        assert find_conflicts(problem, res.paths) == [], k
        assert res.paths.shape[1] == T + 1
        assert objective_value(res.paths, "total_distance") == ref == res.lower_bound, (k, ref, res.lower_bound)
        checked += 1
    assert checked >= 12


def test_cbs_with_the_optimum_as_upper_bound_proves_it():
    problem = Problem(_siding(), [0, 3, 4], [4, 1, 0])
    T = lower_bound(problem, "makespan")[0] + 3
    best = exhaustive_optimum(problem, "total_distance", T)
    res = cbs_total_distance(problem, T, upper=best)
    assert res.exhausted and res.paths is None and res.lower_bound == best
    res = cbs_total_distance(problem, T, upper=best + 2)
    assert res.optimal and objective_value(res.paths, "total_distance") == best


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


def test_cbs_bad_input():
    problem = Problem(_siding(), [0, 3], [3, 0])
    with pytest.raises(ValueError, match="horizon_steps"):
        cbs_total_distance(problem, 0)
    with pytest.raises(ValueError, match="time_limit_s"):
        cbs_total_distance(problem, 5, time_limit_s=0)
    with pytest.raises(ValueError, match="labelled"):
        cbs_total_distance(Problem(_siding(), [0, 3], [3, 0], labelled=False), 5)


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
