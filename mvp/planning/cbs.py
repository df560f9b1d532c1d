"""Conflict-based search (CBS) for the minimum total distance of labelled robots, proven optimal.

Why not the integer program alone: waiting is free, so the time-expanded
program's linear relaxation spreads every robot fractionally over its shortest
paths and its bound is the bare sum of shortest distances; at 20 robots on the
default arena HiGHS cannot close that gap in seconds. Total distance is a sum of
per-robot costs, which is what CBS (Sharon et al., "Conflict-based search for
optimal multi-agent pathfinding", 2015) searches exactly:

- *low level*: one robot's fewest-moves path of exactly ``T`` steps (it must
  stand on its goal at step ``T``; waiting costs nothing) that respects the
  robot's constraints, by a layered dynamic programme over the time-expanded grid
  (compiled: :mod:`mvp.planning.cbs_kernel`). Among its fewest-moves paths it
  takes one with the fewest conflicts with the other robots' current paths
  (costs ``moves * K + conflicts``);
- *high level*: a best-first search over constraint trees, ordered by the total
  moves plus an admissible heuristic. A node's conflict (two robots on one node
  at one step, or two robots swapping along one edge) is split into two children
  that forbid it to one robot or the other; *cardinal* conflicts (both robots'
  fewest-moves paths all pass through it, read off their multi-valued decision
  diagrams, MDDs) are split first, and a child whose robot finds another path of
  the same cost with fewer conflicts replaces its parent's path instead of
  branching (the "bypass" of improved CBS, Boyarski et al. 2015);
- *heuristic*: two conflicting robots whose MDDs admit no conflict-free pair of
  paths are *dependent*: one of them must travel farther, by at least 2 moves on a
  bipartite grid such as the honeycomb (a robot's moves in ``T`` steps keep the
  parity of its distance). The increment times a minimum vertex cover of the
  dependency graph is added to the node's cost (the "DG" heuristic of CBSH,
  Felner et al. 2018; Li et al. 2019).

Every split keeps each conflict-free plan in one of the two children and the
heuristic never overestimates, so the first conflict-free node taken off the
queue is optimal among plans of ``T`` steps, and the smallest key left in the
queue is always a lower bound. Nodes that cannot beat a known plan (``upper``)
are dropped.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass

import numpy as np

from . import cbs_kernel as kern
from .hexgrid import HexGrid
from .problem import Problem

__all__ = ["CbsResult", "cbs_total_distance"]

@dataclass(frozen=True)
class CbsResult:
    """What :func:`cbs_total_distance` found.

    Attributes
    ----------
    paths : numpy.ndarray or None
        ``(n, T+1)`` node paths of the optimum (None unless ``optimal``).
    optimal : bool
        True when ``paths`` is proven optimal among plans of ``T`` steps.
    lower_bound : int
        Proven lower bound on the total moves of every plan of ``T`` steps
        (the value when optimal; ``upper`` when the search proved that nothing
        beats the given plan).
    exhausted : bool
        True when the search ran out of nodes: no plan of ``T`` steps has fewer
        total moves than ``upper`` (without ``upper``: there is no plan).
    nodes : int
        High-level nodes expanded.
    """

    paths: np.ndarray | None
    optimal: bool
    lower_bound: int
    exhausted: bool
    nodes: int


class _Tables:
    """The grid as the kernels want it: padded neighbours, arc numbers, bipartiteness."""

    def __init__(self, grid: HexGrid) -> None:
        m = grid.num_nodes
        arcs = grid.directed_edges()
        na = len(arcs)
        adj = grid.adjacency()
        deg = max(1, max((len(a) for a in adj), default=1))
        self.m, self.na = m, na
        self.arc_of = np.full((m + 1, m + 1), na, dtype=np.int64)   # waits and non-edges: the sentinel arc
        if na:
            self.arc_of[arcs[:, 0], arcs[:, 1]] = np.arange(na)
        self.nbr = np.full((m, deg), m, dtype=np.int64)
        for v, nb in enumerate(adj):
            self.nbr[v, :len(nb)] = nb
        self.arc_in = self.arc_of[self.nbr, np.arange(m)[:, None]]
        self.arc_out = self.arc_of[np.arange(m)[:, None], self.nbr]
        # on a bipartite grid (the honeycomb) a robot's moves in T steps keep the parity of its distance
        self.increment = 2 if grid.is_bipartite() else 1


@dataclass(frozen=True)
class _Mdd:
    """One robot's fewest-moves answer under its constraints (shared by the nodes that keep them)."""

    cons: tuple
    moves: int
    fwd: np.ndarray
    back: np.ndarray
    width: np.ndarray


def _cons_array(cons: tuple) -> np.ndarray:
    return np.array(cons, dtype=np.int64).reshape(-1, 3)


def _min_vertex_cover(edges: set) -> int:
    """Size of a minimum vertex cover of a small graph (exact branching)."""
    if not edges:
        return 0
    deg: dict = {}
    for a, b in edges:
        deg[a] = deg.get(a, 0) + 1
        deg[b] = deg.get(b, 0) + 1
    v = max(deg, key=deg.get)
    if deg[v] == 1:      # a matching: every edge needs its own vertex
        return len(edges)
    nb = {b if a == v else a for a, b in edges if v in (a, b)}
    take_v = 1 + _min_vertex_cover({e for e in edges if v not in e})
    take_nb = len(nb) + _min_vertex_cover({e for e in edges if not (e[0] in nb or e[1] in nb)})
    return min(take_v, take_nb)


def cbs_total_distance(problem: Problem, horizon_steps: int, time_limit_s: float = 10.0,
                       upper: int | None = None, max_nodes: int = 1_000_000) -> CbsResult:
    """Minimum total moves of ``problem`` (labelled) among plans of exactly ``horizon_steps`` steps, by CBS.

    Parameters
    ----------
    problem : Problem
        Labelled instance.
    horizon_steps : int
        Plan length ``T`` (robots may wait at their goals until then), >= 1.
    time_limit_s : float
        Wall-clock budget, seconds, > 0.
    upper : int, optional
        Total moves of a known valid plan of at most ``T`` steps: nodes that cannot
        beat it are dropped (then ``exhausted`` proves that plan optimal).
    max_nodes : int
        High-level expansion budget.

    Returns
    -------
    CbsResult
    """
    if not problem.labelled:
        raise ValueError("problem must be labelled: conflict-based search plans each robot to its own goal")
    if not (isinstance(horizon_steps, (int, np.integer)) and horizon_steps >= 1):
        raise ValueError(f"horizon_steps must be an integer >= 1; got {horizon_steps!r}")
    if not time_limit_s > 0:
        raise ValueError(f"time_limit_s must be > 0 seconds; got {time_limit_s!r}")
    t0 = time.perf_counter()
    T = int(horizon_steps)
    tab = _Tables(problem.grid)
    n = problem.num_robots
    starts = [int(s) for s in problem.starts]
    goals = [int(x) for x in problem.goals]
    no_cons = np.zeros((0, 3), dtype=np.int64)
    memo_dep: dict = {}

    def plan_one(i: int, cons: tuple, paths: np.ndarray | None):
        others = np.delete(paths, i, axis=0) if paths is not None else np.zeros((0, T + 1), dtype=np.int64)
        path, moves, fwd, back = kern.low_level(tab.nbr, tab.arc_in, tab.arc_out, starts[i], goals[i], T,
                                                _cons_array(cons) if cons else no_cons, others, tab.arc_of)
        if moves < 0:
            return None, None
        width = np.count_nonzero(fwd + back == moves, axis=1)
        return path, _Mdd(cons, int(moves), fwd, back, width)

    def dep(i: int, a: _Mdd, j: int, b: _Mdd) -> bool:
        key = (i, a.cons, j, b.cons)
        hit = memo_dep.get(key)
        if hit is None:
            hit = bool(kern.dependent(tab.nbr, tab.arc_of, T, starts[i], goals[i], a.fwd, a.back, a.moves,
                                      _cons_array(a.cons) if a.cons else no_cons, starts[j], goals[j], b.fwd,
                                      b.back, b.moves, _cons_array(b.cons) if b.cons else no_cons))
            memo_dep[key] = hit
        return hit

    def evaluate(paths: np.ndarray, mdds: list):
        """Conflicts and the heuristic: increment x minimum vertex cover of the dependent conflicting pairs."""
        conf = kern.find_conflicts_flat(paths, tab.m, tab.arc_of)
        pairs = {(int(r[2]), int(r[3])) for r in conf}
        edges = {(i, j) for i, j in pairs if dep(i, mdds[i], j, mdds[j])}
        return conf, tab.increment * _min_vertex_cover(edges)

    paths = np.zeros((n, T + 1), dtype=np.int64)
    mdds: list = []
    for i in range(n):
        p, mdd = plan_one(i, (), None)
        if p is None:
            return CbsResult(None, False, 0, True, 0)
        paths[i] = p
        mdds.append(mdd)
    for i in range(n):   # re-plan each against the others: same cost, fewer conflicts
        paths[i], _ = plan_one(i, (), paths)
    counter = itertools.count()
    g = sum(a.moves for a in mdds)
    conf, h = evaluate(paths, mdds)
    open_: list = [(g + h, len(conf), next(counter), g, paths, mdds, conf)]
    expanded = 0
    while open_:
        f, _, _, g, paths, mdds, conf = heapq.heappop(open_)
        if upper is not None and f >= upper:
            return CbsResult(None, False, int(upper), True, expanded)
        if len(conf) == 0:
            return CbsResult(paths, True, int(g), False, expanded)
        if expanded >= max_nodes or time.perf_counter() - t0 > time_limit_s:
            return CbsResult(None, False, int(f), False, expanded)
        expanded += 1
        # the conflict to split: cardinal first (both robots' MDDs are one node wide there), then earliest
        best, best_key = None, None
        for r in conf:
            kind, t, i, j = int(r[0]), int(r[1]), int(r[2]), int(r[3])
            if kind == 0:
                ci, cj = mdds[i].width[t] == 1, mdds[j].width[t] == 1
            else:
                ci = mdds[i].width[t] == 1 and mdds[i].width[t + 1] == 1
                cj = mdds[j].width[t] == 1 and mdds[j].width[t + 1] == 1
            key = (-(int(ci) + int(cj)), t)
            if best_key is None or key < best_key:
                best, best_key = r, key
        kind, t, i, j = int(best[0]), int(best[1]), int(best[2]), int(best[3])
        children = []
        bypass = None
        for who in (i, j):
            if kind == 0:
                con = (0, t, int(best[4]))
            else:
                con = (1, t, int(tab.arc_of[paths[who, t], paths[who, t + 1]]))
            cons = mdds[who].cons + (con,)
            path, mdd = plan_one(who, cons, paths)
            if path is None:
                continue
            child_paths = paths.copy()
            child_paths[who] = path
            if mdd.moves == mdds[who].moves:
                child_conf = kern.find_conflicts_flat(child_paths, tab.m, tab.arc_of)
                if len(child_conf) < len(conf):
                    bypass = child_paths   # the parent takes this path: it meets the parent's constraints too
                    break
            child_mdds = list(mdds)
            child_mdds[who] = mdd
            cg = g - mdds[who].moves + mdd.moves
            child_conf, ch = evaluate(child_paths, child_mdds)
            cf = max(cg + ch, f)
            if upper is None or cf < upper:
                children.append((cf, len(child_conf), next(counter), cg, child_paths, child_mdds, child_conf))
        if bypass is not None:
            conf2, h2 = evaluate(bypass, mdds)
            heapq.heappush(open_, (max(g + h2, f), len(conf2), next(counter), g, bypass, mdds, conf2))
            continue
        for c in children:
            heapq.heappush(open_, c)
    return CbsResult(None, False, int(upper) if upper is not None else 0, True, expanded)
