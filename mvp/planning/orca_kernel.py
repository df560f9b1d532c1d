"""Compiled ORCA linear programs (numba; plain Python where numba is missing).

:func:`solve_lines` runs RVO2's ``linearProgram2`` and, where that fails, its
``linearProgram3`` for one agent after another, line by line, exactly as
RVO2's ``Agent::computeNewVelocity`` does (in float64 instead of RVO2's float32).
:mod:`mvp.planning.orca_lp` is the readable reference that does the same for
all agents at once in numpy; ``tests/planning/test_orca.py`` holds the two to
the same velocities and both to RVO2. The half-planes themselves are built in
numpy (:mod:`mvp.planning.orca_lines`); only the programs, sequential by
nature, are compiled.

numba compiles on first use (a few seconds, cached on disk afterwards).
"""

from __future__ import annotations

import math

import numpy as np

from .orca_lines import _EPS

from ..compiled import HAVE_NUMBA, jit

__all__ = ["HAVE_NUMBA", "solve_lines"]


@jit
def _lp1(px, py, dx, dy, no, radius, ox, oy, direction_opt, res):
    """RVO2's linearProgram1 on line ``no`` (clipped by the disc and lines ``< no``); False when infeasible.

    Writes the optimum along the line to ``res[0], res[1]``.
    """
    dot = px[no] * dx[no] + py[no] * dy[no]
    disc = dot * dot + radius * radius - (px[no] * px[no] + py[no] * py[no])
    if disc < 0.0:
        return False
    sq = math.sqrt(disc)
    t_left = -dot - sq
    t_right = -dot + sq
    for i in range(no):
        denom = dx[no] * dy[i] - dy[no] * dx[i]                             # det(d_no, d_i)
        numer = dx[i] * (py[no] - py[i]) - dy[i] * (px[no] - px[i])         # det(d_i, p_no - p_i)
        if abs(denom) <= _EPS:
            if numer < 0.0:
                return False
            continue
        t = numer / denom
        if denom >= 0.0:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return False
    if direction_opt:
        t = t_right if ox * dx[no] + oy * dy[no] > 0.0 else t_left
    else:
        t = dx[no] * (ox - px[no]) + dy[no] * (oy - py[no])
        t = min(max(t, t_left), t_right)
    res[0] = px[no] + t * dx[no]
    res[1] = py[no] + t * dy[no]
    return True


@jit
def _lp2(px, py, dx, dy, count, radius, ox, oy, direction_opt, res):
    """RVO2's linearProgram2 over the first ``count`` lines; the failing line's index, or ``count``.

    ``res`` (2,) receives the result (on failure: the one reached before the failing line).
    """
    if direction_opt:
        res[0], res[1] = ox * radius, oy * radius
    elif ox * ox + oy * oy > radius * radius:
        s = radius / math.sqrt(ox * ox + oy * oy)
        res[0], res[1] = ox * s, oy * s
    else:
        res[0], res[1] = ox, oy
    keep = np.empty(2)
    for i in range(count):
        if dx[i] * (py[i] - res[1]) - dy[i] * (px[i] - res[0]) > 0.0:     # det(d, p - res) > 0: violated
            keep[0], keep[1] = res[0], res[1]
            if not _lp1(px, py, dx, dy, i, radius, ox, oy, direction_opt, res):
                res[0], res[1] = keep[0], keep[1]
                return i
    return count


@jit
def _lp3(px, py, dx, dy, count, num_obst, begin, radius, res, qx, qy, ex, ey):
    """RVO2's linearProgram3 from line ``begin`` on: the velocity of least largest violation, into ``res``.

    ``qx, qy, ex, ey`` (``count``,) are scratch space for the projected lines.
    """
    distance = 0.0
    keep = np.empty(2)
    for i in range(begin, count):
        if dx[i] * (py[i] - res[1]) - dy[i] * (px[i] - res[0]) > distance:
            m = 0
            for j in range(num_obst):
                qx[m], qy[m], ex[m], ey[m] = px[j], py[j], dx[j], dy[j]
                m += 1
            for j in range(num_obst, i):
                det = dx[i] * dy[j] - dy[i] * dx[j]                       # det(d_i, d_j)
                if abs(det) <= _EPS:
                    if dx[i] * dx[j] + dy[i] * dy[j] > 0.0:
                        continue                                           # same direction
                    qx[m], qy[m] = 0.5 * (px[i] + px[j]), 0.5 * (py[i] + py[j])
                else:
                    f = (dx[j] * (py[i] - py[j]) - dy[j] * (px[i] - px[j])) / det
                    qx[m], qy[m] = px[i] + f * dx[i], py[i] + f * dy[i]
                vx, vy = dx[j] - dx[i], dy[j] - dy[i]
                norm = math.sqrt(vx * vx + vy * vy)
                if norm > 0.0:
                    vx, vy = vx / norm, vy / norm
                ex[m], ey[m] = vx, vy
                m += 1
            keep[0], keep[1] = res[0], res[1]
            if _lp2(qx, qy, ex, ey, m, radius, -dy[i], dx[i], True, res) < m:
                res[0], res[1] = keep[0], keep[1]                          # float error: keep the result
            distance = dx[i] * (py[i] - res[1]) - dy[i] * (px[i] - res[0])


@jit
def solve_lines(point, direction, valid, num_obst, max_speed, pref):
    """New velocities (N, 2) from the ORCA half-planes of every agent, as RVO2 computes them.

    Parameters
    ----------
    point, direction : ndarray (N, L, 2)
        Half-planes (the feasible side is left of ``direction``), static ones first.
    valid : ndarray (N, L) bool
        Which lines apply to each agent (the first ``num_obst`` always do).
    num_obst : int
        Number of static lines at the front (never relaxed by the 3-D program).
    max_speed : ndarray (N,)
        Speed limit of each agent, m/s.
    pref : ndarray (N, 2)
        Preferred velocities, m/s.
    """
    n, lines = valid.shape
    out = np.empty((n, 2))
    px, py = np.empty(lines), np.empty(lines)
    dx, dy = np.empty(lines), np.empty(lines)
    qx, qy = np.empty(lines), np.empty(lines)
    ex, ey = np.empty(lines), np.empty(lines)
    res = np.empty(2)
    for a in range(n):
        count = 0
        obst = 0
        for k in range(lines):
            if valid[a, k]:
                px[count], py[count] = point[a, k, 0], point[a, k, 1]
                dx[count], dy[count] = direction[a, k, 0], direction[a, k, 1]
                count += 1
                if k < num_obst:
                    obst += 1
        fail = _lp2(px, py, dx, dy, count, max_speed[a], pref[a, 0], pref[a, 1], False, res)
        if fail < count:
            _lp3(px, py, dx, dy, count, obst, fail, max_speed[a], res, qx, qy, ex, ey)
        out[a, 0], out[a, 1] = res[0], res[1]
    return out
