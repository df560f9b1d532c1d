"""ORCA's linear programs in numpy, vectorized over agents: the readable reference of :mod:`mvp.planning.orca_kernel`.

RVO2 solves, for each agent, a 2-D linear program (randomized incremental, in
neighbour order) for the velocity closest to the preferred one inside all
half-planes and the speed disc; when that is infeasible, a 3-D program
minimising the largest half-plane violation (``linearProgram3``), never relaxing
the static lines at the front. Here the 2-D program runs with one numpy pass per
half-plane index for all agents; the 3-D fallback, for only the agents whose 2-D
program is infeasible, with each projected sub-program solved in closed form for
a batch of agents at a time (one batch per line any agent takes, usually two or
three). :func:`solve_lines_numpy` has the signature of
:func:`mvp.planning.orca_kernel.solve_lines`, which runs RVO2's loops compiled.
"""

from __future__ import annotations

import numpy as np

from .orca_lines import _EPS

__all__ = ["solve_lines_numpy"]

# Inside the programs points and directions are complex numbers x + iy: det(a, b) = Im(conj(a) b) and
# a . b = Re(conj(a) b), so each step is one numpy call for both coordinates (for a hundred agents the
# cost is the number of calls, not the arithmetic).


def _lp1_bounds(P, D, valid, radius, earlier_only=True):
    """For every line ``i`` at once, the interval ``[t_left, t_right]`` RVO2's linearProgram1 finds along it.

    linearProgram1 on line ``i`` clips the line to the speed disc and to every
    earlier valid line ``j < i`` (every other line when not ``earlier_only``); that
    interval does not depend on the current result, so all of them are computed
    here in one pass over (N, L, L) arrays. ``P``, ``D``: complex points and
    directions (N, L). Returns ``(t_left, t_right, ok)``, each (N, L); ``ok`` False
    where the program fails.
    """
    lines = P.shape[1]
    dot = (P.conj() * D).real
    disc = dot * dot + (radius * radius)[:, None] - (P.real * P.real + P.imag * P.imag)
    ok = disc >= 0.0
    sq = np.sqrt(np.maximum(disc, 0.0))
    t_left = -dot - sq
    t_right = -dot + sq
    if lines > 1:
        # pair (i, j): line i (axis 1) clipped by line j (axis 2)
        dc = D.conj()
        denom = (dc[:, :, None] * D[:, None, :]).imag                    # det(d_i, d_j)
        numer = ((P[:, :, None] - P[:, None, :]) * dc[:, None, :]).imag   # det(d_j, p_i - p_j)
        pair = np.tri(lines, lines, -1, dtype=bool) if earlier_only else ~np.eye(lines, dtype=bool)
        clip = pair[None] & valid[:, None, :]
        parallel = np.abs(denom) <= _EPS
        ok &= ~(clip & parallel & (numer < 0.0)).any(axis=2)
        t = numer / np.where(parallel, 1.0, denom)
        live = clip & ~parallel
        up = denom >= 0.0
        t_right = np.minimum(t_right, np.where(live & up, t, np.inf).min(axis=2))
        t_left = np.maximum(t_left, np.where(live & ~up, t, -np.inf).max(axis=2))
        ok &= t_left <= t_right
    return t_left, t_right, ok


def _lp2(P, D, valid, radius, opt):
    """RVO2's linearProgram2 (velocity closest to ``opt``) for all agents at once.

    ``P``, ``D`` (N, L) and ``opt`` (N,) complex. Returns ``(result (N,) complex,
    index of the failing line or L)``; where it fails, the result is the one
    reached before that line (where linearProgram3 starts).
    """
    n, lines = P.shape
    speed = np.abs(opt)
    r = opt * np.where(speed > radius, radius / np.where(speed > 0, speed, 1.0), 1.0)
    fail = np.full(n, lines, dtype=np.int64)
    if lines == 0:
        return r, fail
    t_left, t_right, ok = _lp1_bounds(P, D, valid, radius)
    Dc = D.conj()
    # t of the projection of opt on every line, clamped to the line's interval
    t_all = np.minimum(np.maximum(((opt[:, None] - P) * Dc).real, t_left), t_right)
    best = P + t_all * D
    active = np.ones(n, dtype=bool)
    any_valid = valid.any(axis=0)
    for i in range(lines):
        if not any_valid[i]:
            continue
        viol = active & valid[:, i] & (((P[:, i] - r) * Dc[:, i]).imag > 0.0)   # det(d, p - r) > 0
        if not viol.any():
            continue
        r = np.where(viol & ok[:, i], best[:, i], r)
        bad = viol & ~ok[:, i]
        if bad.any():
            fail[bad] = i
            active &= ~bad
    return r, fail


def _lp2_direction(P, D, valid, radius, o):
    """linearProgram2 in its direction mode (maximise ``o . v`` over the speed disc and the half-planes)
    for every row at once, in closed form instead of incrementally.

    Points ``P``, directions ``D`` (R, L) and the direction ``o`` (R,) are complex
    (``x + iy``). The optimum is ``o * radius`` when that point is feasible, else the
    end of the feasible segment of some line (the line clipped by the disc and by
    *every* other line) with the largest ``o . v``: the point RVO2's incremental
    program reaches. Returns ``(v, ok)``, ``v`` complex (R,); ``ok`` False where the
    program is infeasible (RVO2 then keeps its previous result).
    """
    t_left, t_right, seg = _lp1_bounds(P, D, valid, radius, earlier_only=False)
    seg &= valid
    oc = o.conj()[:, None]
    t_opt = np.where((oc * D).real > 0.0, t_right, t_left)
    c = P + t_opt * D
    value = np.where(seg, (oc * c).real, -np.inf)
    best = np.argmax(value, axis=1)
    rows = np.arange(len(P))
    v, ok = c[rows, best], seg[rows, best]
    q = o * radius                                     # the disc's own optimum, where no line cuts it off
    free = ~(valid & (((P - q[:, None]) * D.conj()).imag > 0.0)).any(axis=1)   # det(d, p - q) > 0: violated
    return np.where(free, q, v), free | ok


def _lp3(P_all, D_all, valid, num_obst, fail, radius, result):
    """RVO2's linearProgram3 for the agents whose 2-D program failed; returns the new ``result`` (N,) complex.

    linearProgram3 walks the lines from the failing one on and, at each line ``i``
    the current result violates by more than the violation so far, solves a 2-D
    program over the lines before ``i`` projected onto it (which does not depend on
    the result). Here the projected lines of every (agent, line) pair the walk may
    reach are built at once; then each round finds every agent's next such line
    and solves all their programs in one batch (:func:`_lp2_direction`): as many
    rounds as the most lines any agent takes, instead of one per line with a loop
    per line inside.
    """
    lines = P_all.shape[1]
    agents = np.flatnonzero(fail < lines)
    if agents.size == 0:
        return result
    P, D, V = P_all[agents], D_all[agents], valid[agents]
    R = radius[agents]
    # projected lines for each (agent a, line i >= its failing line), agent lines j < i
    reach = (np.arange(lines)[None, :] >= fail[agents][:, None]) & V
    ra, ri = np.nonzero(reach)
    row_of = np.full((agents.size, lines), -1, dtype=np.int64)
    row_of[ra, ri] = np.arange(ra.size)
    nj = max(int(ri.max()) - num_obst, 0)
    j = num_obst + np.arange(nj)
    di = D[ra, ri][:, None]
    pi = P[ra, ri][:, None]
    pj, dj = P[ra][:, j], D[ra][:, j]
    cross = di.conj() * dj
    det_ij = cross.imag
    par = np.abs(det_ij) <= _EPS
    same = par & (cross.real > 0.0)
    f = ((pi - pj) * dj.conj()).imag / np.where(par, 1.0, det_ij)      # det(d_j, p_i - p_j) / det(d_i, d_j)
    lp = np.where(par, 0.5 * (pi + pj), pi + f * di)
    e = dj - di
    norm = np.abs(e)
    e = e / np.where(norm > 0, norm, 1.0)
    qv = V[ra][:, j] & ~same & (j[None, :] < ri[:, None])
    if num_obst:
        lp = np.concatenate([P[ra, :num_obst], lp], axis=1)
        e = np.concatenate([D[ra, :num_obst], e], axis=1)
        qv = np.concatenate([V[ra, :num_obst], qv], axis=1)
    o = 1j * di[:, 0]                                   # (-d_y, d_x): into the half-plane of line i
    # the walk, one round per line taken
    cur = fail[agents].copy()
    s = result[agents]
    distance = np.zeros(agents.size)
    col = np.arange(lines)[None, :]
    Dc = D.conj()
    while True:
        viol = ((P - s[:, None]) * Dc).imag                # det(d, p - s)
        hit = V & (col >= cur[:, None]) & (viol > distance[:, None])
        live = np.flatnonzero(hit.any(axis=1))
        if live.size == 0:
            break
        i = np.argmax(hit[live], axis=1)
        r = row_of[live, i]
        v, ok = _lp2_direction(lp[r], e[r], qv[r], R[live], o[r])
        s[live] = np.where(ok, v, s[live])
        distance[live] = ((P[live, i] - s[live]) * Dc[live, i]).imag
        cur[live] = i + 1
    result = result.copy()
    result[agents] = s
    return result


def solve_lines_numpy(point: np.ndarray, direction: np.ndarray, valid: np.ndarray, num_obst: int,
                      max_speed: np.ndarray, pref: np.ndarray) -> np.ndarray:
    """New velocities (N, 2) from the half-planes ``point``, ``direction`` (N, L, 2) with mask ``valid`` (N, L).

    The first ``num_obst`` lines are static (never relaxed); ``max_speed`` (N,) in
    m/s; ``pref`` (N, 2) the preferred velocities, m/s.
    """
    P = point[..., 0] + 1j * point[..., 1]
    D = direction[..., 0] + 1j * direction[..., 1]
    r, fail = _lp2(P, D, valid, max_speed, pref[:, 0] + 1j * pref[:, 1])
    r = _lp3(P, D, valid, num_obst, fail, max_speed, r)
    return np.stack([r.real, r.imag], axis=1)
