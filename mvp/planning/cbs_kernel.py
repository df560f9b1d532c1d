"""Compiled inner loops of conflict-based search (numba; plain Python where numba is missing).

- :func:`low_level`: one robot's fewest-moves path of exactly ``T`` steps under its
  constraints, fewest conflicts with the other robots among those, plus the
  forward / backward move counts that define its multi-valued decision diagram
  (MDD: every (step, node) on some fewest-moves path);
- :func:`find_conflicts_flat`: every vertex and swap conflict of a joint plan;
- :func:`pair_excess`: the fewest extra moves two robots need, under their
  constraints, to reach their goals without conflict between them (the edge
  weights of the search's admissible heuristic).

All arrays are int64 / bool; nodes ``0..m-1`` with ``m`` a sentinel in the padded
neighbour table ``nbr (m, deg)``; ``arc_in[v, k]`` is the arc ``nbr[v, k] -> v`` and
``arc_out[v, k]`` the arc ``v -> nbr[v, k]`` (``na`` = no arc).
"""

from __future__ import annotations

import numpy as np

from ..compiled import jit

__all__ = ["INF", "K", "low_level", "find_conflicts_flat", "pair_excess", "warm_up"]

INF = np.int64(1) << 58
K = np.int64(1) << 20   # one move outweighs any number of conflicts


@jit
def low_level(nbr, arc_in, arc_out, start, goal, T, cons, others, arc_of):
    """Fewest-moves path from ``start`` to ``goal`` in exactly ``T`` steps; fewest conflicts among those.

    ``cons (c, 3)``: rows ``(kind, t, a)``, kind 0 forbids node ``a`` at step ``t``,
    kind 1 forbids arc ``a`` from step ``t`` to ``t + 1``, kind 2 demands that the
    robot stand off its goal at some step ``>= t`` (it may not sit on its goal
    from step ``t`` to ``T``: a length constraint of target reasoning; ``a`` is
    unused), kind 3 demands that it stand on node ``a`` at step ``t``, kind 4 that
    it stand off its start at some step in ``1..t`` (``a`` unused).
    ``others (k, T+1)``: the other robots' paths (conflicts with them are
    counted). Returns ``(path (T+1,), moves, fwd (T+1, m), back (T+1, m))`` with
    ``moves = -1`` when no path exists; ``fwd`` / ``back`` are the fewest moves
    from the start to (t, v) / from (t, v) to the goal at ``T`` under the node and
    arc constraints (``INF`` where impossible; the length constraint is left out
    of ``back`` and the departure one out of ``fwd`` before its step, so
    ``fwd + back`` never overestimates a constrained path).
    """
    m, deg = nbr.shape
    na = arc_of[m, m]
    vforb = np.zeros((T + 1, m), dtype=np.bool_)
    eforb = np.zeros((T, na + 1), dtype=np.bool_)
    leave = -1   # the robot must stand off its goal at some step >= leave (-1: no such demand)
    depart = T + 1   # ... and off its start at some step in 1..depart (T + 1: no such demand)
    for r in range(cons.shape[0]):
        kind = cons[r, 0]
        if kind == 0:
            vforb[cons[r, 1], cons[r, 2]] = True
        elif kind == 1:
            eforb[cons[r, 1], cons[r, 2]] = True
        elif kind == 2:
            if cons[r, 1] > leave:
                leave = cons[r, 1]
        elif kind == 3:
            for v in range(m):
                if v != cons[r, 2]:
                    vforb[cons[r, 1], v] = True
        elif cons[r, 1] < depart:
            depart = cons[r, 1]
    if depart < 1:
        depart = 0   # off the start at no step in 1..0: no path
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
    if vforb[0, start] or depart == 0:
        return path, np.int64(-1), fwd, back
    cost[0, start] = 0
    # with a departure demand: the best way onto the start at steps 1..depart having left it (ret, its choice)
    ret = np.full(T + 1, INF, dtype=np.int64)
    ret_choice = np.zeros(T + 1, dtype=np.int64)
    for t in range(T):
        if t + 1 <= depart <= T and not vforb[t + 1, start]:
            best = ret[t]
            arg = 0
            for k in range(deg):
                u = nbr[start, k]
                if u == m:
                    break
                cu = cost[t, u]
                if cu >= INF or eforb[t, arc_in[start, k]]:
                    continue
                c = cu + K + cross[t, arc_out[start, k]]
                if c < best:
                    best = c
                    arg = k + 1
            if best < INF:
                ret[t + 1] = best + occ[t + 1, start]
                ret_choice[t + 1] = arg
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
        if t + 1 == depart:
            cost[t + 1, start] = ret[t + 1]   # never having left the start is out from here on
    final = cost[T, goal]
    top = T   # backtrack the forward choices from (top, from_v)
    from_v = goal
    if leave >= 0:
        # the last step off the goal is some s >= leave: a forward path to a neighbour u at s, then u -> goal
        # and the goal from s + 1 to T
        final = INF
        if leave < T:
            tail = np.int64(0)   # conflicts on the goal from s + 1 to T
            for s in range(T - 1, leave - 1, -1):
                if vforb[s + 1, goal]:
                    break
                tail += occ[s + 1, goal]
                for k in range(deg):
                    u = nbr[goal, k]
                    if u == m:
                        break
                    if cost[s, u] >= INF or eforb[s, arc_in[goal, k]]:
                        continue
                    c = cost[s, u] + K + cross[s, arc_out[goal, k]] + tail
                    if c < final:
                        final = c
                        top = s
                        from_v = u
    if final >= INF:
        return path, np.int64(-1), fwd, back
    for t in range(top + 1, T + 1):
        path[t] = goal
    v = from_v
    returned = False   # on the start at a step <= depart after having left it: follow ret_choice
    for t in range(top, 0, -1):
        path[t] = v
        if v == start and t == depart:
            returned = True
        if returned and v == start and t <= depart:
            a = ret_choice[t]
            if a > 0:
                returned = False
        else:
            a = choice[t, v]
        if a > 0:
            v = nbr[v, a - 1]
    path[0] = v
    moves = final // K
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


@jit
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


@jit
def _arc_table(cons, T, na):
    """``eforb (T, na + 1)``: True where a row of ``cons`` forbids the arc from that step."""
    eforb = np.zeros((T, na + 1), dtype=np.bool_)
    for r in range(cons.shape[0]):
        if cons[r, 0] == 1:
            eforb[cons[r, 1], cons[r, 2]] = True
    return eforb


@jit
def _options(nbr, arc_of, t, a, f, b, limit, eforb, out_v, out_d):
    """Where a robot at node ``a`` at step ``t`` may be at ``t + 1`` on a path of at most ``limit`` moves.

    ``f``, ``b``: its forward / backward move counts (INF at forbidden or hopeless
    nodes); ``eforb`` its forbidden arcs. Fills ``out_v`` (nodes) and ``out_d``
    (0 = wait, 1 = move); returns how many.
    """
    m, deg = nbr.shape
    k = 0
    if f[t + 1, a] < INF and b[t + 1, a] < INF and f[t, a] + b[t + 1, a] <= limit:
        out_v[k] = a
        out_d[k] = 0
        k += 1
    for q in range(deg):
        u = nbr[a, q]
        if u == m:
            break
        if f[t + 1, u] >= INF or b[t + 1, u] >= INF or eforb[t, arc_of[a, u]]:
            continue
        if f[t, a] + 1 + b[t + 1, u] <= limit:
            out_v[k] = u
            out_d[k] = 1
            k += 1
    return k


@jit
def pair_excess(nbr, arc_of, T, si, gi, fi, bi, ci, cons_i, sj, gj, fj, bj, cj, cons_j, cap):
    """Fewest extra moves (over ``ci + cj``) two robots need to reach their goals in ``T`` steps without conflict.

    Exact for the two robots under their own constraints, ignoring everyone else:
    a dynamic programme over joint (node_i, node_j) states step by step, keeping
    only states from which the pair can still finish within ``ci + cj + cap``
    moves (its forward cost so far plus both backward counts). ``fi, bi`` /
    ``fj, bj``: forward and backward move counts of :func:`low_level` (they carry
    each robot's node constraints); ``cons_i``, ``cons_j`` their constraints as in
    :func:`low_level` (the arc rows are read here). Returns the extra moves, or
    ``cap + 1`` when more than ``cap`` are needed (or the pair cannot finish).
    """
    m, deg = nbr.shape
    na = arc_of[m, m]
    if si == sj:
        return cap + 1
    ei = _arc_table(cons_i, T, na)
    ej = _arc_table(cons_j, T, na)
    bound = ci + cj + cap
    gcur = np.full(m * m, INF, dtype=np.int64)
    gnxt = np.full(m * m, INF, dtype=np.int64)
    cur = np.zeros(m * m, dtype=np.int64)
    nxt = np.zeros(m * m, dtype=np.int64)
    va = np.zeros(deg + 1, dtype=np.int64)
    da = np.zeros(deg + 1, dtype=np.int64)
    vb = np.zeros(deg + 1, dtype=np.int64)
    db = np.zeros(deg + 1, dtype=np.int64)
    gcur[si * m + sj] = 0
    cur[0] = si * m + sj
    nc = 1
    for t in range(T):
        nn = 0
        for s in range(nc):
            key = cur[s]
            g = gcur[key]
            a = key // m
            b = key - a * m
            # each robot alone may use at most the slack the other leaves it
            ka = _options(nbr, arc_of, t, a, fi, bi, ci + cap, ei, va, da)
            if ka == 0:
                continue
            kb = _options(nbr, arc_of, t, b, fj, bj, cj + cap, ej, vb, db)
            for x in range(ka):
                a2 = va[x]
                for y in range(kb):
                    b2 = vb[y]
                    if a2 == b2 or (a2 == b and b2 == a):
                        continue
                    g2 = g + da[x] + db[y]
                    if g2 + bi[t + 1, a2] + bj[t + 1, b2] > bound:
                        continue
                    k2 = a2 * m + b2
                    if gnxt[k2] >= INF:
                        nxt[nn] = k2
                        nn += 1
                        gnxt[k2] = g2
                    elif g2 < gnxt[k2]:
                        gnxt[k2] = g2
        for s in range(nc):
            gcur[cur[s]] = INF
        if nn == 0:
            return cap + 1
        for s in range(nn):
            k2 = nxt[s]
            cur[s] = k2
            gcur[k2] = gnxt[k2]
            gnxt[k2] = INF
        nc = nn
    best = gcur[gi * m + gj]
    if best >= INF:
        return cap + 1
    return best - ci - cj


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
    pair_excess(nbr, arc_of, 1, 0, 1, fwd, back, moves, cons, 1, 0, fwd, back, moves, cons, 2)
