"""Minimum total distance within a horizon by Boolean satisfiability (a SAT solver through ``pysat``).

For a value level ``L`` the question "is there a plan of ``T`` steps whose
robots move at most ``L`` edges in all?" becomes one propositional formula
(after Surynek's MDD-SAT); the levels are asked upward from a lower bound, so
the first satisfiable one is the optimum, and an unsatisfiable level is a proof
that no plan is that short. A clause-learning solver settles the dense cases
(20 robots on the 64-node honeycomb) where conflict-based search cannot raise its
lower bound: there many plans of equal cost differ only in who waits when, and
the solver's learnt clauses rule them out together rather than one by one.

The formula of level ``L`` for ``n`` robots (``d_i`` robot ``i``'s shortest
distance, ``e = L - sum d_i`` the *excess* moves allowed):

- a variable ``x[i, t, v]`` ("robot ``i`` is at node ``v`` at step ``t``") only
  where ``dist(start_i, v) <= t``, ``dist(v, goal_i) <= T - t`` and
  ``dist(start_i, v) + dist(v, goal_i) <= d_i + e`` (an ellipse around the robot's
  shortest paths), so every robot starts at its start and is at its goal at ``T``;
- moves: ``x[i, t, u]`` implies ``x[i, t+1, w]`` for ``w`` = ``u`` or one of its
  neighbours;
- vertex conflicts: at most one robot at ``v`` at each step; swap conflicts: a
  variable per robot, step and arc, at most one use of each edge per step in
  either direction;
- cost: a move ``u -> w`` has excess ``1 + dist(w, goal_i) - dist(u, goal_i)``
  (0 towards the goal, 1 sideways, 2 away); the moves of a path to its goal add up to
  ``moves_i - d_i``, so "at most ``e`` excess" is a cardinality constraint over one
  literal per robot, step and unit of excess. On a bipartite grid (the honeycomb)
  every move is towards or away, and one literal counts a move away as 2.

A satisfying assignment may mark a robot at more than one node at a step; the
plan read from it follows one chain of marked nodes from the start, which keeps
every constraint (its nodes and arcs are a subset of the marked ones, its excess
at most the counted one). Every plan of value ``<= L`` satisfies the formula, so
an unsatisfiable level proves the bound.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .problem import Problem, lower_bound, objective_value

__all__ = ["SatResult", "sat_total_distance", "SOLVERS"]

#: pysat solver names accepted by :func:`sat_total_distance` (all support interruption).
SOLVERS = ("glucose4", "glucose42", "cadical195", "minisat22")


@dataclass(frozen=True)
class SatResult:
    """What :func:`sat_total_distance` found.

    Attributes
    ----------
    paths : numpy.ndarray or None
        ``(n, T+1)`` node paths of the optimum (None unless ``optimal``).
    optimal : bool
        True when ``paths`` is proven optimal among plans of ``T`` steps.
    lower_bound : int
        Proven lower bound on the total moves of every plan of ``T`` steps (the
        value when optimal; ``upper`` when every smaller value is infeasible).
    exhausted : bool
        True when every value below ``upper`` is infeasible: the plan behind
        ``upper`` is optimal (without ``upper``: there is no plan of ``T`` steps).
    levels : list of (int, str, float)
        Each value level asked: the value, "sat" / "unsat" / "timed out", seconds.
    """

    paths: np.ndarray | None
    optimal: bool
    lower_bound: int
    exhausted: bool
    levels: list = field(default_factory=list)


class _Formula:
    """The clauses of one level and the variable numbering to read a plan back."""

    def __init__(self, problem: Problem, horizon: int, excess: int, unit: int) -> None:
        from pysat.card import CardEnc, EncType

        grid = problem.grid
        adj = grid.adjacency()
        n, m, T = problem.num_robots, grid.num_nodes, horizon
        dg = problem.goal_distances()
        ds = np.stack([grid.distances_from(int(s)) for s in problem.starts])
        d = dg[np.arange(n), problem.starts]
        var = np.zeros((n, T + 1, m), dtype=np.int64)   # 0: no variable (the robot cannot be there then)
        steps = np.arange(T + 1)[:, None]
        for i in range(n):
            keep = (ds[i] <= steps) & (dg[i] <= T - steps) & (ds[i] + dg[i] <= d[i] + excess) & (ds[i] >= 0)
            var[i][keep] = 1
        self.possible = bool(np.all(var[np.arange(n), 0, problem.starts]))
        count = int(var.sum())
        var[var > 0] = np.arange(1, count + 1)
        self.var, self.adj, self.top = var, adj, count
        clauses: list[list[int]] = []
        occupants: dict = {}      # (t, v) -> the robots' position variables
        crossings: dict = {}      # (t, edge) -> the robots' arc variables
        costs: list[int] = []
        cost_of: dict = {}        # (i, t, k) -> the literal of the k-th unit of excess at that step
        for i in range(n):
            if self.possible:
                clauses.append([int(var[i, 0, problem.starts[i]])])
            gi = dg[i]
            for t in range(T + 1):
                for u in np.flatnonzero(var[i, t]).tolist():
                    x = int(var[i, t, u])
                    occupants.setdefault((t, u), []).append(x)
                    if t == T:
                        continue
                    nxt = var[i, t + 1]
                    succ = [int(nxt[u])] if nxt[u] else []
                    for w in adj[u]:
                        y = int(nxt[w])
                        if not y:
                            continue
                        succ.append(y)
                        arc = self._new()
                        clauses.append([-x, -y, arc])
                        crossings.setdefault((t, min(u, w), max(u, w)), []).append(arc)
                        units = (1 + gi[w] - gi[u]) // unit
                        for k in range(units):
                            lit = cost_of.get((i, t, k))
                            if lit is None:
                                lit = cost_of[i, t, k] = self._new()
                                costs.append(lit)
                            clauses.append([-x, -y, lit])
                    clauses.append([-x] + succ)
        for group in list(occupants.values()) + list(crossings.values()):
            if len(group) <= 1:
                continue
            if len(group) <= 6:
                clauses.extend([-a, -b] for k, a in enumerate(group) for b in group[k + 1:])
            else:
                enc = CardEnc.atmost(group, 1, top_id=self.top, encoding=EncType.seqcounter)
                self.top = max(self.top, enc.nv)
                clauses.extend(enc.clauses)
        bound = excess // unit
        if bound == 0:
            clauses.extend([-c] for c in costs)
        elif len(costs) > bound:
            enc = CardEnc.atmost(costs, bound, top_id=self.top, encoding=EncType.seqcounter)
            self.top = max(self.top, enc.nv)
            clauses.extend(enc.clauses)
        self.clauses = clauses

    def _new(self) -> int:
        self.top += 1
        return self.top

    def paths(self, model: list[int], starts: np.ndarray) -> np.ndarray:
        """The plan along one chain of true position variables from each start."""
        true = np.zeros(self.top + 1, dtype=bool)
        pos = np.asarray([v for v in model if 0 < v <= self.top], dtype=np.int64)
        true[pos] = True
        n, t1, _ = self.var.shape
        out = np.zeros((n, t1), dtype=np.int64)
        for i in range(n):
            u = int(starts[i])
            out[i, 0] = u
            for t in range(1, t1):
                row = self.var[i, t]
                u = next(w for w in (u, *self.adj[u]) if row[w] and true[row[w]])
                out[i, t] = u
        return out


def _solve(formula: _Formula, solver: str, seconds: float) -> tuple[bool | None, list[int] | None]:
    """Satisfiable (with a model), unsatisfiable, or None when ``seconds`` ran out."""
    from pysat.solvers import Solver

    if not formula.possible:
        return False, None
    with Solver(name=solver, bootstrap_with=formula.clauses) as s:
        timer = threading.Timer(max(0.0, seconds), s.interrupt)
        timer.start()
        try:
            ok = s.solve_limited(expect_interrupt=True)
        finally:
            timer.cancel()
        return ok, (s.get_model() if ok else None)


def sat_total_distance(problem: Problem, horizon_steps: int, time_limit_s: float = 10.0,
                       upper: int | None = None, lower: int | None = None, solver: str = "glucose4",
                       progress: Callable[[str], None] | None = None) -> SatResult:
    """Minimum total moves of ``problem`` (labelled) among plans of exactly ``horizon_steps`` steps, by SAT.

    Parameters
    ----------
    problem : Problem
        Labelled instance.
    horizon_steps : int
        Plan length ``T`` (robots may wait, also at their goals until then), >= 1.
    time_limit_s : float
        Wall-clock budget, seconds, > 0; a level still open then is interrupted.
    upper : int, optional
        Total moves of a known valid plan of ``T`` steps: only smaller values are
        asked (then ``exhausted`` proves that plan optimal).
    lower : int, optional
        A proven lower bound to start from (e.g. conflict-based search's); default
        the sum of shortest distances.
    solver : str
        One of :data:`SOLVERS`.
    progress : callable, optional
        Called with one line per level.

    Returns
    -------
    SatResult
    """
    if not problem.labelled:
        raise ValueError("problem must be labelled: the formula plans each robot to its own goal")
    if not (isinstance(horizon_steps, (int, np.integer)) and horizon_steps >= 1):
        raise ValueError(f"horizon_steps must be an integer >= 1; got {horizon_steps!r}")
    if not time_limit_s > 0:
        raise ValueError(f"time_limit_s must be > 0 seconds; got {time_limit_s!r}")
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}; got {solver!r}")
    t0 = time.perf_counter()
    say = progress if progress is not None else (lambda msg: None)
    T = int(horizon_steps)
    unit = 2 if problem.grid.is_bipartite() else 1
    shortest = int(problem.start_goal_distances().diagonal().sum())
    start = max(lower_bound(problem, "total_distance")[0], shortest if lower is None else int(lower))
    level = shortest + unit * -(-(start - shortest) // unit)     # the first value of the right parity
    levels: list = []
    best = None
    if upper is None:
        # is there any plan at all?  Its value is then the upper bound (no robot moves more than once a step)
        found = _level(problem, T, problem.num_robots * T, shortest, unit, solver, time_limit_s, t0, say, levels)
        if found is None or found is False:
            return SatResult(None, False, level, found is False, levels)
        best = found
        upper = objective_value(found, "total_distance")
    while level < upper:
        found = _level(problem, T, level, shortest, unit, solver, time_limit_s, t0, say, levels)
        if found is None:
            return SatResult(None, False, level, False, levels)
        if found is not False:
            value = objective_value(found, "total_distance")
            return SatResult(found, True, value, False, levels)
        level += unit
    if best is not None:
        return SatResult(best, True, upper, False, levels)
    return SatResult(None, False, upper, True, levels)


def _level(problem: Problem, T: int, level: int, shortest: int, unit: int, solver: str, time_limit_s: float,
           t0: float, say: Callable[[str], None], levels: list):
    """Paths of a plan of value <= ``level``, False when there is none, None when the time ran out."""
    t = time.perf_counter()
    left = time_limit_s - (t - t0)
    if left <= 0:
        return None
    formula = _Formula(problem, T, level - shortest, unit)
    ok, model = _solve(formula, solver, time_limit_s - (time.perf_counter() - t0))
    verdict = {True: "sat", False: "unsat", None: "timed out"}[ok]
    levels.append((level, verdict, time.perf_counter() - t))
    say(f"total_distance: satisfiability, value <= {level} within {T} steps: {verdict} "
        f"({formula.top} variables, {len(formula.clauses)} clauses, {time.perf_counter() - t:.3f} s)")
    if ok is None:
        return None
    return formula.paths(model, problem.starts) if ok else False
