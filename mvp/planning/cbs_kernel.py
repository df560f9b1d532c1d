"""Compiled inner loops of conflict-based search (numba; plain Python where numba is missing).

- :func:`low_level`: one robot's fewest-moves path of exactly ``T`` steps under its
  constraints, fewest conflicts with the other robots among those, plus the
  forward / backward move counts that define its multi-valued decision diagram
  (MDD: every (step, node) on some fewest-moves path);
- :func:`find_conflicts_flat`: every vertex and swap conflict of a joint plan;
- :func:`dependent`: whether two robots' MDDs admit no conflict-free pair of
  paths (then at least one of them must travel farther: the pairwise
  dependency behind the search's admissible heuristic).

All arrays are int64 / bool; nodes ``0..m-1`` with ``m`` a sentinel in the padded
neighbour table ``nbr (m, deg)``; ``arc_in[v, k]`` is the arc ``nbr[v, k] -> v`` and
``arc_out[v, k]`` the arc ``v -> nbr[v, k]`` (``na`` = no arc).
"""

from __future__ import annotations

import numpy as np

try:  # numba is a dependency; without it these run as (slow) plain Python
    import numba

    def _jit(function):
        return numba.njit(cache=True, nogil=True)(function)
except ImportError:  # pragma: no cover - only where numba is missing
    def _jit(function):
        return function

__all__ = ["INF", "K", "low_level", "find_conflicts_flat", "dependent", "warm_up"]

INF = np.int64(1) << 58
K = np.int64(1) << 20   # one move outweighs any number of conflicts


@_jit
def low_level(nbr, arc_in, arc_out, start, goal, T, cons, others, arc_of):
    """Fewest-moves path from ``start`` to ``goal`` in exactly ``T`` steps; fewest conflicts among those.

    ``cons (c, 3)``: rows ``(kind, t, a)``, kind 0 forbids node ``a`` at step ``t``,
    kind 1 forbids arc ``a`` from step ``t`` to ``t + 1``. ``others (k, T+1)``: the
    other robots' paths (conflicts with them are counted). Returns
    ``(path (T+1,), moves, fwd (T+1, m), back (T+1, m))`` with ``moves = -1`` when
    no path exists; ``fwd`` / ``back`` are the fewest moves from the start to
    (t, v) / from (t, v) to the goal at ``T`` (``INF`` where impossible).
    """
    m, deg = nbr.shape
    na = arc_of[m, m]
    vforb = np.zeros((T + 1, m), dtype=np.bool_)
    eforb = np.zeros((T, na + 1), dtype=np.bool_)
    for r in range(cons.shape[0]):
        if cons[r, 0] == 0:
            vforb[cons[r, 1], cons[r, 2]] = True
        else:
            eforb[cons[r, 1], cons[r, 2]] = True
    occ = np.zeros((T + 1, m), dtype=np.int64)
    cross = np.zeros((T, na + 1), dtype=np.int64)
    for k in range(others.shape[0]):
        for t in range(T + 1):
            occ[t, others[k, t]] += 1
        for t in range(T):
            cross[t, arc_of[others[k, t], others[k, t + 1]]] += 1
    cost = np.full((T + 1, m), INF, dtype=np.int64)
    choice = np.zeros((T + 1, m), dtype=np.int64)
    path = np.zeros(T + 1, dtype=np.int64)
    fwd = np.full((T + 1, m), INF, dtype=np.int64)
    back = np.full((T + 1, m), INF, dtype=np.int64)
    if vforb[0, start]:
        return path, np.int64(-1), fwd, back
    cost[0, start] = 0
    for t in range(T):
        for v in range(m):
            if vforb[t + 1, v]:
                continue
            best = cost[t, v]
            arg = 0
            for k in range(deg):
                u = nbr[v, k]
                if u == m:
                    break
                cu = cost[t, u]
                if cu >= INF or eforb[t, arc_in[v, k]]:
                    continue
                c = cu + K + cross[t, arc_out[v, k]]    # someone crossing v -> u meanwhile: a swap
                if c < best:
                    best = c
                    arg = k + 1
            if best < INF:
                cost[t + 1, v] = best + occ[t + 1, v]
                choice[t + 1, v] = arg
    if cost[T, goal] >= INF:
        return path, np.int64(-1), fwd, back
    v = goal
    for t in range(T, 0, -1):
        path[t] = v
        a = choice[t, v]
        if a > 0:
            v = nbr[v, a - 1]
    path[0] = v
    moves = cost[T, goal] // K
    for t in range(T + 1):
        for v in range(m):
            if cost[t, v] < INF:
                fwd[t, v] = cost[t, v] // K
    if not vforb[T, goal]:
        back[T, goal] = 0
    for t in range(T - 1, -1, -1):
        for v in range(m):
            if vforb[t, v]:
                continue
            b = back[t + 1, v]
            for k in range(deg):
                u = nbr[v, k]
                if u == m:
                    break
                if eforb[t, arc_out[v, k]]:
                    continue
                c = back[t + 1, u] + 1
                if c < b:
                    b = c
            back[t, v] = b
    return path, moves, fwd, back


@_jit
def find_conflicts_flat(paths, m, arc_of):
    """Rows ``(kind, t, i, j, a)``: kind 0 robots ``i < j`` on node ``a`` at step ``t``; kind 1 robot ``i``
    crossing arc ``a`` from step ``t`` while ``j`` crosses it the other way.

    Empty exactly when the plan is conflict-free (at a step where two robots share
    a node a swap through that node may go unlisted: the vertex conflict is).
    """
    n, steps = paths.shape
    out = np.zeros((64, 5), dtype=np.int64)
    cnt = 0
    who = np.full(m, -1, dtype=np.int64)
    for t in range(steps):
        for i in range(n):
            v = paths[i, t]
            j = who[v]
            if j >= 0:
                if cnt == out.shape[0]:
                    bigger = np.zeros((2 * cnt, 5), dtype=np.int64)
                    bigger[:cnt] = out
                    out = bigger
                out[cnt, 0] = 0
                out[cnt, 1] = t
                out[cnt, 2] = min(i, j)
                out[cnt, 3] = max(i, j)
                out[cnt, 4] = v
                cnt += 1
            else:
                who[v] = i
        for i in range(n):
            who[paths[i, t]] = -1
    for t in range(steps - 1):
        for i in range(n):
            who[paths[i, t]] = i
        for i in range(n):
            u = paths[i, t]
            v = paths[i, t + 1]
            if u >= v:
                continue
            j = who[v]          # the robot on v at step t (one of them, if several: a vertex conflict anyway)
            if j < 0 or paths[j, t + 1] != u:
                continue
            if cnt == out.shape[0]:
                bigger = np.zeros((2 * cnt, 5), dtype=np.int64)
                bigger[:cnt] = out
                out = bigger
            out[cnt, 0] = 1
            out[cnt, 1] = t
            out[cnt, 2] = i
            out[cnt, 3] = j
            out[cnt, 4] = arc_of[u, v]
            cnt += 1
        for i in range(n):
            who[paths[i, t]] = -1
    return out[:cnt]


@_jit
def _forbidden(cons, t, arc):
    for r in range(cons.shape[0]):
        if cons[r, 0] == 1 and cons[r, 1] == t and cons[r, 2] == arc:
            return True
    return False


@_jit
def dependent(nbr, arc_of, T, si, gi, fi, bi, ci, cons_i, sj, gj, fj, bj, cj, cons_j):
    """True when robots i and j cannot both take a fewest-moves path (costs ``ci``, ``cj``) without conflict.

    ``fi, bi`` / ``fj, bj``: forward and backward move counts of :func:`low_level`
    (they carry each robot's node constraints); ``cons_i``, ``cons_j`` its arc
    constraints as in :func:`low_level`. Breadth-first over joint (node_i, node_j)
    states of the two MDDs, step by step.
    """
    m, deg = nbr.shape
    cur_a = np.zeros(m * m, dtype=np.int64)
    cur_b = np.zeros(m * m, dtype=np.int64)
    nxt_a = np.zeros(m * m, dtype=np.int64)
    nxt_b = np.zeros(m * m, dtype=np.int64)
    seen = np.full(m * m, -1, dtype=np.int64)
    if si == sj:
        return True
    cur_a[0] = si
    cur_b[0] = sj
    nc = 1
    opts_a = np.zeros(deg + 1, dtype=np.int64)
    opts_b = np.zeros(deg + 1, dtype=np.int64)
    for t in range(T):
        nn = 0
        for s in range(nc):
            a = cur_a[s]
            b = cur_b[s]
            # successors of a in i's MDD
            ka = 0
            if fi[t, a] + bi[t + 1, a] == ci:
                opts_a[ka] = a
                ka += 1
            for k in range(deg):
                u = nbr[a, k]
                if u == m:
                    break
                if fi[t, a] + 1 + bi[t + 1, u] == ci and not _forbidden(cons_i, t, arc_of[a, u]):
                    opts_a[ka] = u
                    ka += 1
            kb = 0
            if fj[t, b] + bj[t + 1, b] == cj:
                opts_b[kb] = b
                kb += 1
            for k in range(deg):
                u = nbr[b, k]
                if u == m:
                    break
                if fj[t, b] + 1 + bj[t + 1, u] == cj and not _forbidden(cons_j, t, arc_of[b, u]):
                    opts_b[kb] = u
                    kb += 1
            for x in range(ka):
                a2 = opts_a[x]
                for y in range(kb):
                    b2 = opts_b[y]
                    if a2 == b2 or (a2 == b and b2 == a):
                        continue
                    key = a2 * m + b2
                    if seen[key] == t:
                        continue
                    seen[key] = t
                    nxt_a[nn] = a2
                    nxt_b[nn] = b2
                    nn += 1
        if nn == 0:
            return True
        for s in range(nn):
            cur_a[s] = nxt_a[s]
            cur_b[s] = nxt_b[s]
        nc = nn
    for s in range(nc):
        if cur_a[s] == gi and cur_b[s] == gj:
            return False
    return True


def warm_up() -> None:
    """Compile the kernels now (numba compiles on first use, then caches on disk; microseconds once compiled).

    :func:`mvp.planning.plan_optimal` calls this before it starts its clock, so the
    one-off compilation is not taken out of a solve's time limit.
    """
    nbr = np.array([[1], [0]], dtype=np.int64)
    arc_of = np.full((3, 3), 2, dtype=np.int64)
    arc_of[0, 1], arc_of[1, 0] = 0, 1
    arc_in = np.array([[1], [0]], dtype=np.int64)
    arc_out = np.array([[0], [1]], dtype=np.int64)
    cons = np.zeros((0, 3), dtype=np.int64)
    others = np.zeros((0, 2), dtype=np.int64)
    path, moves, fwd, back = low_level(nbr, arc_in, arc_out, 0, 1, 1, cons, others, arc_of)
    find_conflicts_flat(np.array([[0, 1], [1, 0]], dtype=np.int64), 2, arc_of)
    dependent(nbr, arc_of, 1, 0, 1, fwd, back, moves, cons, 1, 0, fwd, back, moves, cons)
