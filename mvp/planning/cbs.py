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
- *target reasoning*: when one robot passes the goal of another that already
  sits on it until the end, the split is not one step at a time (the passer
  would only come a step later, over and over) but by the sitter's length
  (Li et al., "Pairwise symmetry reasoning for multi-agent path finding
  search", 2021): either the sitter stands off its goal at some step from then
  on (a length constraint, kind 2 of :func:`mvp.planning.cbs_kernel.low_level`),
  or it stands on its goal at every step from then on (kind 3 rows) and the
  passer may not stand there at any of them; the two children are disjoint.
  Optionally (``start_reasoning``) the same for a robot passing the start of a
  robot that has not left it yet: the sitter leaves its start by then (kind 4),
  or stands on it up to then and the passer may not;
- *heuristic*: for each pair of conflicting robots the fewest extra moves they
  need together to avoid each other under their constraints (a two-robot
  search, :func:`mvp.planning.cbs_kernel.pair_excess`, remembered per pair of
  constraint sets); a minimum edge-weighted vertex cover of these weights (in
  increments of 2 moves on a bipartite grid such as the honeycomb, where a
  robot's moves in ``T`` steps keep the parity of its distance) is added to the
  node's cost (the "WDG" heuristic, Li et al., "Improved heuristics for
  multi-agent path finding with conflict-based search", 2019; for a robot
  under a length or departure constraint the pair search relaxes it, so the
  weight can only be smaller; pairs needing more than ``pair_cap_moves``
  count as needing one increment more);
- *order*: nodes by cost plus heuristic, then fewest conflicts, then the newest
  first (depth-first along a plateau of equal cost);
- *dives*: every other node goes to a randomised depth-first search from the
  root that keeps only nodes within the current lower bound and restarts every
  ``dive_nodes`` nodes; a conflict-free plan it meets costs no more than the
  lower bound, so it is optimal. At 31 % density most of the search is spent on
  a plateau of equal bounds where finding a plan is a matter of luck, which
  restarts cut short (heavy-tailed search, Gomes et al. 1998).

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
from .cbs_cover import weighted_cover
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
    symmetry_splits : int
        Of those, the nodes split by target (or start) reasoning.
    """

    paths: np.ndarray | None
    optimal: bool
    lower_bound: int
    exhausted: bool
    nodes: int
    symmetry_splits: int = 0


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


def cbs_total_distance(problem: Problem, horizon_steps: int, time_limit_s: float = 10.0,
                       upper: int | None = None, max_nodes: int = 1_000_000,
                       pair_cap_moves: int = 2, target_reasoning: bool = True,
                       start_reasoning: bool = False, dive_nodes: int = 100) -> CbsResult:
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
    pair_cap_moves : int
        Largest extra cost of a pair of robots the heuristic works out exactly,
        moves (>= 0; a pair needing more counts as needing this much plus one).
    target_reasoning : bool
        Split a conflict of a robot passing the goal of a robot that sits on it
        to the end by the sitter's length instead of one step at a time (see above).
    start_reasoning : bool
        The same for a robot passing the start of a robot that has not left it
        yet (split by the sitter's departure).

    dive_nodes : int
        Nodes of each randomised depth-first dive for a plan meeting the lower
        bound, between restarts (every other node goes to the dives; 0: none).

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
    if not (isinstance(pair_cap_moves, (int, np.integer)) and pair_cap_moves >= 0):
        raise ValueError(f"pair_cap_moves must be an integer >= 0; got {pair_cap_moves!r}")
    if not (isinstance(dive_nodes, (int, np.integer)) and dive_nodes >= 0):
        raise ValueError(f"dive_nodes must be an integer >= 0; got {dive_nodes!r}")
    t0 = time.perf_counter()
    T = int(horizon_steps)
    tab = _Tables(problem.grid)
    n = problem.num_robots
    starts = [int(s) for s in problem.starts]
    goals = [int(x) for x in problem.goals]
    no_cons = np.zeros((0, 3), dtype=np.int64)
    memo_pair: dict = {}
    memo_cover: dict = {}
    cap = int(pair_cap_moves)

    def plan_one(i: int, cons: tuple, paths: np.ndarray | None):
        others = np.delete(paths, i, axis=0) if paths is not None else np.zeros((0, T + 1), dtype=np.int64)
        path, moves, fwd, back = kern.low_level(tab.nbr, tab.arc_in, tab.arc_out, starts[i], goals[i], T,
                                                _cons_array(cons) if cons else no_cons, others, tab.arc_of)
        if moves < 0:
            return None, None
        width = np.count_nonzero(fwd + back == moves, axis=1)
        return path, _Mdd(cons, int(moves), fwd, back, width)

    def weight(i: int, a: _Mdd, j: int, b: _Mdd) -> int:
        """Extra moves robots i and j need together, in increments (at least ``pair_cap_moves`` when capped)."""
        key = (i, a.cons, j, b.cons)
        hit = memo_pair.get(key)
        if hit is None:
            ci = _cons_array(a.cons) if a.cons else no_cons
            cj = _cons_array(b.cons) if b.cons else no_cons
            args = (tab.nbr, tab.arc_of, T, starts[i], goals[i], a.fwd, a.back, a.moves, ci,
                    starts[j], goals[j], b.fwd, b.back, b.moves, cj)
            extra = int(kern.pair_excess(*args, 0))
            if extra > 0:
                extra = int(kern.pair_excess(*args, cap))
            hit = -(-extra // tab.increment)
            memo_pair[key] = hit
        return hit

    def evaluate(paths: np.ndarray, mdds: list):
        """Conflicts and the heuristic: a weighted vertex cover of the conflicting pairs' extra moves."""
        conf = kern.find_conflicts_flat(paths, tab.m, tab.arc_of)
        pairs = {(int(r[2]), int(r[3])) for r in conf}
        edges = {}
        for i, j in pairs:
            w = weight(i, mdds[i], j, mdds[j])
            if w > 0:
                edges[(i, j)] = w
        return conf, tab.increment * weighted_cover(edges, memo_cover)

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
    stats = {"symmetry": 0}

    def expand(f: int, g: int, paths: np.ndarray, mdds: list, conf: np.ndarray, rng=None) -> list:
        """Children ``(f, conflicts, g, paths, mdds, conf)`` of a node (one when a bypass replaces it).

        The conflict to split: cardinal first (both robots' MDDs are one node wide
        there), then a robot passing another that sits on its goal to the end or on
        its start since step 0 (a symmetry), then earliest; with ``rng``, any of
        the first class at random and the children in random order.
        """
        best, best_key, best_sym, ties = None, None, None, 0
        for r in conf:
            kind, t, i, j = int(r[0]), int(r[1]), int(r[2]), int(r[3])
            sym = None
            if kind == 0:
                ci, cj = mdds[i].width[t] == 1, mdds[j].width[t] == 1
                v = int(r[4])
                if target_reasoning or start_reasoning:
                    for who in (i, j):
                        if target_reasoning and goals[who] == v and t < T and bool(np.all(paths[who, t:] == v)):
                            sym = ("target", who)
                        elif start_reasoning and starts[who] == v and t >= 1 and bool(np.all(paths[who, :t + 1] == v)):
                            sym = sym or ("start", who)
            else:
                ci = mdds[i].width[t] == 1 and mdds[i].width[t + 1] == 1
                cj = mdds[j].width[t] == 1 and mdds[j].width[t + 1] == 1
            key = (-(int(ci) + int(cj)), -int(sym is not None), t if rng is None else 0)
            if best_key is None or key < best_key:
                best, best_key, best_sym, ties = r, key, sym, 1
            elif rng is not None and key == best_key:
                ties += 1
                if rng.random() * ties < 1:   # a uniform choice among the ties, one pass
                    best, best_sym = r, sym
        kind, t, i, j = int(best[0]), int(best[1]), int(best[2]), int(best[3])
        # children: (robot, its added constraints, optional (second robot, its added constraints))
        splits: list = []
        if best_sym is not None:
            what, sitter = best_sym
            passer = j if sitter == i else i
            v = int(best[4])
            span = range(t, T + 1) if what == "target" else range(1, t + 1)
            # the sitter either leaves the node within the span (a length / departure constraint), or
            # stays on it throughout and no one else may stand there then: every plan is in one child
            splits.append((sitter, ((2, t, 0),) if what == "target" else ((4, t, 0),), None))
            splits.append((passer, tuple((0, tt, v) for tt in span), (sitter, tuple((3, tt, v) for tt in span))))
            stats["symmetry"] += 1
        else:
            for who in (i, j):
                if kind == 0:
                    splits.append((who, ((0, t, int(best[4])),), None))
                else:
                    splits.append((who, ((1, t, int(tab.arc_of[paths[who, t], paths[who, t + 1]])),), None))
        if rng is not None and rng.random() < 0.5:
            splits.reverse()
        children = []
        for who, new_cons, second in splits:
            have = set(mdds[who].cons)
            cons = mdds[who].cons + tuple(c for c in new_cons if c not in have)
            path, mdd = plan_one(who, cons, paths)
            if path is None:
                continue
            child_paths = paths.copy()
            child_paths[who] = path
            if mdd.moves == mdds[who].moves:
                child_conf = kern.find_conflicts_flat(child_paths, tab.m, tab.arc_of)
                if len(child_conf) < len(conf):
                    # the parent takes this path (a bypass): it meets the parent's constraints too
                    conf2, h2 = evaluate(child_paths, mdds)
                    return [(max(g + h2, f), len(conf2), g, child_paths, mdds, conf2)]
            child_mdds = list(mdds)
            child_mdds[who] = mdd
            cg = g - mdds[who].moves + mdd.moves
            if second is not None:
                other, more = second
                have = set(mdds[other].cons)
                cons2 = mdds[other].cons + tuple(c for c in more if c not in have)
                path2, mdd2 = plan_one(other, cons2, child_paths)
                if path2 is None:
                    continue
                child_paths[other] = path2
                child_mdds[other] = mdd2
                cg += mdd2.moves - mdds[other].moves
            child_conf, ch = evaluate(child_paths, child_mdds)
            children.append((max(cg + ch, f), len(child_conf), cg, child_paths, child_mdds, child_conf))
        return children

    def done(paths, optimal, bound, exhausted):
        return CbsResult(paths, optimal, int(bound), exhausted, expanded, stats["symmetry"])

    counter = itertools.count()   # pushed as -next(counter): among equal keys the newest node first
    g = sum(a.moves for a in mdds)
    conf, h = evaluate(paths, mdds)
    root = (g + h, len(conf), g, paths, mdds, conf)
    open_: list = [(g + h, len(conf), -next(counter), root)]
    expanded = 0
    # a randomised depth-first dive for a conflict-free plan whose cost meets the lower bound (then it is
    # optimal), restarted from the root every ``dive_nodes`` nodes, alternating with the best-first search
    rng = np.random.default_rng(0)
    dive: list = []
    dive_left = 0
    while open_:
        f = open_[0][0]
        if upper is not None and f >= upper:
            return done(None, False, upper, True)
        if expanded >= max_nodes or time.perf_counter() - t0 > time_limit_s:
            return done(None, False, f, False)
        if dive_nodes > 0 and expanded % 2 == 1:
            if not dive or dive_left <= 0:
                dive, dive_left = [root], dive_nodes
            node = dive.pop()
            dive_left -= 1
            if node[0] > f:
                continue
            if len(node[5]) == 0:
                return done(node[3], True, node[2], False)
            expanded += 1
            kids = [c for c in expand(node[0], node[2], node[3], node[4], node[5], rng) if c[0] <= f]
            kids.sort(key=lambda c: -c[1])   # the fewest conflicts on top
            dive.extend(kids)
            continue
        node = heapq.heappop(open_)[3]
        f, _, g, paths, mdds, conf = node
        if len(conf) == 0:
            return done(paths, True, g, False)
        expanded += 1
        for c in expand(f, g, paths, mdds, conf):
            if upper is None or c[0] < upper:
                heapq.heappush(open_, (c[0], c[1], -next(counter), c))
    return done(None, False, upper if upper is not None else 0, True)
