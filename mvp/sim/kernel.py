"""Compiled physics step (numba) and its pure-numpy twin.

One physics sub-step is: motors (deadband, gain, noise, first-order lag) ->
twist (paper Eq. 1) -> exact arc integration -> contact resolution -> the camera
frame when one falls inside the step. The numpy code in :mod:`mvp.sim.motors`,
:mod:`mvp.vehicle`, :mod:`mvp.sim.collisions` and :mod:`mvp.sim.measurement` is
the readable reference; this module does the same arithmetic in one compiled
call per step (Python's per-call costs are paid once), with a kept neighbour list
and an active set of contacts that give the same pairs as the reference does.
``tests/core/test_sim_kernel.py`` holds the two to the same results.

numba compiles on first use (a few seconds, cached on disk afterwards). Where
numba is not installed the simulator falls back to the numpy reference.
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import HAVE_NUMBA, jit

__all__ = ["HAVE_NUMBA", "compiled_step", "frame_poses", "P_SIZE"]


# layout of the parameter vector handed to the compiled step (one array: cheap to dispatch)
(P_NOISE, P_DECAY, P_MEAN_W, P_LAG, P_H, P_R, P_AXLE, P_HL, P_HW, P_OFF, P_W, P_H_ARENA, P_REACH, P_ITER, P_SLOP,
 P_DRAIN, P_FRAME, P_SKIN) = range(18)
P_SIZE = 18
"""``P_FRAME``: where in the step a camera frame is taken (fraction in [0, 1]), or -1 for no frame.
``P_SKIN``: extra reach of the kept neighbour list, metres (see :func:`_step`)."""

# layout of the int64 array the compiled step returns: four counts, then the three lists
R_KEYS, R_NEW_KEYS, R_NEW_WALLS, R_LIST_NEED, R_HEAD = range(5)
NEAR_LIST_SKIN_M = 0.03
"""Skin of the kept neighbour list: rebuilt after a footprint centre moved 1.5 cm (a few steps)."""

# layout of the kept neighbour list: its length (-1: none kept), then i and j of each pair
L_COUNT, L_HEAD = range(2)

_BRUTE_FORCE_MAX = 96  # same switch-over as mvp.sim.collisions


def _step(x, y, th, speed, thrust, scale, deadband, noise, driven, p, walls, result, frame_noise, frame_out,
          near, kept):
    """One sub-step in place; returns the contacts in ``result``, or in a larger new array when they do not fit.

    The result (int64) holds three counts at ``R_KEYS``, ``R_NEW_KEYS``, ``R_NEW_WALLS`` and
    from ``R_HEAD`` on, one after the other: the sorted contact keys ``i * n + j`` (``i < j``)
    of this step, those that were not in contact in the previous step (the contacts that
    began) and the vehicles that began touching a wall. On entry ``result`` holds the
    previous step's (zero counts at the start). ``walls`` (N,) marks the vehicles touching a
    wall: the previous step's on entry, this step's on return. When ``p[P_FRAME]`` is a fraction ``a`` in
    [0, 1], ``frame_out`` (N, 3) receives the poses ``a`` of the way from the start of the
    step to its end, plus ``frame_noise`` (N, 3; empty for none), as :func:`frame_poses`.
    One call, one small result: the dispatch and boxing costs are paid once per step.

    For fleets beyond the brute-force size the broad phase keeps a neighbour list
    (``near``, int64, layout ``L_*``) of the pairs closer than reach + skin, built when the
    footprint centres were at ``kept[:2N]`` (x and y of each). While no centre has moved more than
    half the skin since, every pair now closer than reach is on it, so each step only
    filters the list; it is rebuilt (in ascending pair order, as the reference gives) when
    a centre moved further, and ``result[R_LIST_NEED]`` asks for a longer ``near`` when the
    list did not fit (it is then rebuilt every step until the caller provides one).

    ``kept`` (float64, ``kept_size(N)``) is what the step keeps between calls: the list's
    anchor, then per vehicle the heading of the last step and its cosine and sine (the
    next step rotates them by its turn instead of calling the library; NaN headings, or
    headings changed since, are recomputed, and each vehicle is recomputed every 64 steps
    so rounding cannot build up), then a step count.
    """
    n = x.shape[0]
    noise_sigma, decay, mean_w, lag, h = p[P_NOISE], p[P_DECAY], p[P_MEAN_W], p[P_LAG] > 0.0, p[P_H]
    r, axle, hl, hw, off = p[P_R], p[P_AXLE], p[P_HL], p[P_HW], p[P_OFF]
    arena_w, arena_h, reach, iterations, slop = p[P_W], p[P_H_ARENA], p[P_REACH], int(p[P_ITER]), p[P_SLOP]
    drain = p[P_DRAIN] > 0.0
    frame_a = p[P_FRAME] if frame_out.shape[0] == n and frame_out.shape[1] == 3 else -1.0
    if frame_a >= 0.0:  # the state before the step, for the frame taken inside it
        for k in range(n):
            frame_out[k, 0] = x[k]
            frame_out[k, 1] = y[k]
            frame_out[k, 2] = th[k]
    # -- motors and kinematics --------------------------------------------------------------
    cs = np.empty(n)
    sn = np.empty(n)
    trig = 2 * n  # where the heading cache starts in kept
    refresh = int(kept[5 * n]) & 63
    kept[5 * n] += 1.0
    for k in range(n):
        wl = 0.0
        wr = 0.0
        for w in range(2):
            u = thrust[k, w]
            mag = abs(u) - deadband[k, w]
            if mag < 0.0:
                mag = 0.0
            mag *= scale[k, w]
            target = math.copysign(mag, u)
            if noise_sigma > 0.0:
                target *= 1.0 + noise_sigma * noise[k, w]
            if lag:
                gap = speed[k, w] - target
                mean = target + gap * mean_w
                speed[k, w] = target + gap * decay
            else:
                mean = target
                speed[k, w] = target
            if w == 0:
                wl = mean
            else:
                wr = mean
        if drain and (thrust[k, 0] != 0.0 or thrust[k, 1] != 0.0):
            driven[k] += h
        v = 0.5 * r * (wl + wr)
        om = r / axle * (wr - wl)
        half = (0.5 * h) * om
        ratio, cos_half, sin_half = _half_turn(half)
        chord = (v * h) * ratio
        t = th[k]
        cache = trig + 3 * k
        if kept[cache] == t and (k & 63) != refresh:
            c = kept[cache + 1]
            s = kept[cache + 2]
        else:
            c = math.cos(t)
            s = math.sin(t)
        heading = t + half
        c, s = c * cos_half - s * sin_half, s * cos_half + c * sin_half  # the chord's direction, t + half
        x[k] = x[k] + chord * c
        y[k] = y[k] + chord * s
        t = _wrap(heading + half)
        c, s = c * cos_half - s * sin_half, s * cos_half + c * sin_half  # the new heading's
        th[k] = t
        cs[k] = c
        sn[k] = s
        kept[cache] = t
        kept[cache + 1] = c
        kept[cache + 2] = s

    # -- contacts -----------------------------------------------------------------------------
    cx = np.empty(n)
    cy = np.empty(n)
    ext_x = np.empty(n)
    ext_y = np.empty(n)
    for k in range(n):
        c = cs[k]
        s = sn[k]
        cx[k] = x[k] + off * c
        cy[k] = y[k] + off * s
        ac = abs(c)
        as_ = abs(s)
        ext_x[k] = hl * ac + hw * as_
        ext_y[k] = hl * as_ + hw * ac

    # candidate pairs, computed once per step, in ascending (i, j) order (see mvp.sim.collisions)
    result[R_LIST_NEED] = 0
    if n <= _BRUTE_FORCE_MAX:
        r2 = reach * reach
        ci = np.empty(n * (n - 1) // 2, np.int64)
        cj = np.empty(n * (n - 1) // 2, np.int64)
        m = 0
        for i in range(n):
            for j in range(i + 1, n):
                dx = cx[i] - cx[j]
                dy = cy[i] - cy[j]
                if dx * dx + dy * dy < r2:
                    ci[m] = i
                    cj[m] = j
                    m += 1
        ci = ci[:m]
        cj = cj[:m]
    else:
        ci, cj = _near_pairs(cx, cy, reach, p[P_SKIN], near, kept, result)
    m = ci.shape[0]

    push_x = np.empty(m)
    push_y = np.empty(m)
    hit = np.zeros(m, np.bool_)
    ever_hit = np.zeros(m, np.bool_)
    long_r = np.empty(m)
    short_r = np.empty(m)
    for q in range(m):  # headings do not change while contacts are resolved
        i = ci[q]
        j = cj[q]
        ac = abs(cs[i] * cs[j] + sn[i] * sn[j])  # |cos| and |sin| of the relative heading
        as_ = abs(sn[j] * cs[i] - cs[j] * sn[i])
        long_r[q] = hl + hl * ac + hw * as_
        short_r[q] = hw + hl * as_ + hw * ac
    prev_walls = walls.copy()
    for k in range(n):
        walls[k] = False
    # Relaxation passes over an active set: after the first pass only the pairs with a vehicle
    # that moved in the previous pass are looked at again. A pair whose vehicles both stood
    # still was not hit in that pass (a hit moves both) and would not be hit now, so the result
    # is the same as re-testing every candidate pair each pass, as the numpy reference does.
    active = np.arange(m)
    n_active = m
    moved_in = np.full(n, -1, np.int64)  # the last pass in which each vehicle moved
    moved = np.empty(n, np.int64)  # the vehicles that moved in this pass
    for it in range(iterations):
        n_moved = 0
        any_hit = False
        for t in range(n_active):
            q = active[t]
            i = ci[q]
            j = cj[q]
            dx = cx[j] - cx[i]
            dy = cy[j] - cy[i]
            c_i, s_i, c_j, s_j = cs[i], sn[i], cs[j], sn[j]
            long_reach = long_r[q]
            short_reach = short_r[q]
            a0 = dx * c_i + dy * s_i
            a1 = dy * c_i - dx * s_i
            a2 = dx * c_j + dy * s_j
            a3 = dy * c_j - dx * s_j
            best = long_reach - abs(a0)
            along = a0
            nx, ny = c_i, s_i
            o = short_reach - abs(a1)
            if o < best:
                best, along, nx, ny = o, a1, -s_i, c_i
            o = long_reach - abs(a2)
            if o < best:
                best, along, nx, ny = o, a2, c_j, s_j
            o = short_reach - abs(a3)
            if o < best:
                best, along, nx, ny = o, a3, -s_j, c_j
            if best > 0.0:
                sign = 1.0 if along >= 0.0 else -1.0
                mag = 0.5 * (best + slop)
                push_x[q] = mag * nx * sign
                push_y[q] = mag * ny * sign
                hit[q] = True
                ever_hit[q] = True
                any_hit = True
            else:
                hit[q] = False
        if any_hit:
            # the same accumulation order as numpy's subtract.at / add.at in the reference:
            # for each coordinate, first every i-side push in pair order, then every j-side push
            for t in range(n_active):
                q = active[t]
                if hit[q]:
                    i = ci[q]
                    j = cj[q]
                    cx[i] -= push_x[q]
                    cy[i] -= push_y[q]
                    for k in (i, j):
                        if moved_in[k] != it:
                            moved_in[k] = it
                            moved[n_moved] = k
                            n_moved += 1
            for t in range(n_active):
                q = active[t]
                if hit[q]:
                    cx[cj[q]] += push_x[q]
                    cy[cj[q]] += push_y[q]
        # walls: in the first pass any vehicle can be outside, later only one pushed in that pass
        for t in range(n if it == 0 else n_moved):
            k = t if it == 0 else moved[t]
            lo_x, hi_x = ext_x[k], arena_w - ext_x[k]
            lo_y, hi_y = ext_y[k], arena_h - ext_y[k]
            if cx[k] < lo_x or cx[k] > hi_x or cy[k] < lo_y or cy[k] > hi_y:
                walls[k] = True
                moved_in[k] = it
                cx[k] = min(max(cx[k], lo_x), hi_x)
                cy[k] = min(max(cy[k], lo_y), hi_y)
        if not any_hit:
            break
        n_active = 0
        for q in range(m):  # ascending, so the accumulation order above stays that of the reference
            if moved_in[ci[q]] == it or moved_in[cj[q]] == it:
                active[n_active] = q
                n_active += 1
            else:
                hit[q] = False
    for k in range(n):
        x[k] = cx[k] - off * cs[k]
        y[k] = cy[k] - off * sn[k]
    if frame_a >= 0.0:
        frame_poses(x, y, th, frame_out[:, 0], frame_out[:, 1], frame_out[:, 2], frame_a, frame_noise, frame_out)

    # -- what began this step -----------------------------------------------------------------------
    hits = 0
    for q in range(m):
        if ever_hit[q]:
            hits += 1
    keys = np.empty(hits, np.int64)
    e = 0
    for q in range(m):
        if ever_hit[q]:
            keys[e] = ci[q] * n + cj[q]  # ascending: the candidate pairs come in ascending (i, j) order
            e += 1
    prev_keys = result[R_HEAD:R_HEAD + result[R_KEYS]].copy()
    out = result
    if result.shape[0] < R_HEAD + 2 * hits + n:  # a pile-up: a larger result array from now on
        out = np.empty(R_HEAD + 4 * hits + 2 * n, np.int64)
        out[R_LIST_NEED] = result[R_LIST_NEED]
    out[R_KEYS] = hits
    out[R_HEAD:R_HEAD + hits] = keys
    e = 0
    b = 0
    base = R_HEAD + hits
    for a in range(hits):  # sorted difference keys - prev_keys
        while b < prev_keys.shape[0] and prev_keys[b] < keys[a]:
            b += 1
        if b == prev_keys.shape[0] or prev_keys[b] != keys[a]:
            out[base + e] = keys[a]
            e += 1
    out[R_NEW_KEYS] = e
    base += e
    w = 0
    for k in range(n):
        if walls[k] and not prev_walls[k]:
            out[base + w] = k
            w += 1
    out[R_NEW_WALLS] = w
    return out


def kept_size(n: int) -> int:
    """Length of the ``kept`` array of the compiled step for ``n`` vehicles (see :func:`_step`)."""
    return 5 * n + 1


def new_kept(n: int) -> np.ndarray:
    """A fresh ``kept`` array for ``n`` vehicles: nothing cached yet."""
    kept = np.zeros(kept_size(n))
    kept[2 * n:5 * n] = np.nan
    return kept


def _half_turn(half):
    """``(sin(a)/a, cos(a), sin(a))`` of the half turn ``a`` (radians) of one step.

    A step turns a vehicle by a few hundredths of a radian, where short Taylor series
    are exact to the last bit or two and much cheaper than the library calls.
    """
    if abs(half) > 0.125:
        sin_half = math.sin(half)
        return sin_half / half, math.cos(half), sin_half
    a2 = half * half  # the first omitted terms are below 3e-21 (ratio) and 2e-24 (cosine) at |a| = 0.125
    ratio = 1.0 + a2 * (-1.0 / 6.0 + a2 * (1.0 / 120.0 + a2 * (-1.0 / 5040.0 + a2 * (
        1.0 / 362880.0 + a2 * (-1.0 / 39916800.0)))))
    cos_half = 1.0 + a2 * (-0.5 + a2 * (1.0 / 24.0 + a2 * (-1.0 / 720.0 + a2 * (1.0 / 40320.0 + a2 * (
        -1.0 / 3628800.0 + a2 * (1.0 / 479001600.0))))))
    return ratio, cos_half, half * ratio


def _wrap(angle):
    """``((angle + pi) % 2 pi) - pi``, bit for bit, without the division for angles in [-3 pi, 3 pi)."""
    u = angle + math.pi
    two_pi = 2.0 * math.pi
    if u >= two_pi:
        if u < 2.0 * two_pi:
            u -= two_pi  # exact (Sterbenz), as fmod is
        else:
            u %= two_pi
    elif u < 0.0:
        if u >= -two_pi:
            u += two_pi  # what Python's and numpy's modulo do for a negative remainder
        else:
            u %= two_pi
    return u - math.pi


def _near_pairs(cx, cy, reach, skin, near, anchor, result):
    """The pairs closer than ``reach``, in ascending (i, j) order, from the kept neighbour list.

    ``anchor`` holds from its start the centres the list was built at, x and y of each vehicle.
    """
    n = cx.shape[0]
    cap = (near.shape[0] - L_HEAD) // 2
    fresh = near[L_COUNT] >= 0
    if fresh:
        limit = 0.25 * skin * skin
        for k in range(n):
            dx = cx[k] - anchor[2 * k]
            dy = cy[k] - anchor[2 * k + 1]
            if dx * dx + dy * dy >= limit:
                fresh = False
                break
    if fresh:
        count = near[L_COUNT]
        return _within(cx, cy, reach, near[L_HEAD:L_HEAD + count], near[L_HEAD + cap:L_HEAD + cap + count])
    gi, gj = _grid_candidates(cx, cy, reach + skin)
    order = np.argsort(gi * n + gj)
    si = gi[order]
    sj = gj[order]
    count = si.shape[0]
    if count <= cap:
        near[L_HEAD:L_HEAD + count] = si
        near[L_HEAD + cap:L_HEAD + cap + count] = sj
        near[L_COUNT] = count
        for k in range(n):
            anchor[2 * k] = cx[k]
            anchor[2 * k + 1] = cy[k]
    else:  # no room: use this step's pairs once and ask for more
        near[L_COUNT] = -1
        result[R_LIST_NEED] = count
    return _within(cx, cy, reach, si, sj)


def _within(cx, cy, reach, pi, pj):
    """The pairs ``(pi[t], pj[t])`` whose centres are closer than ``reach``, in their order."""
    count = pi.shape[0]
    ci = np.empty(count, np.int64)
    cj = np.empty(count, np.int64)
    m = 0
    r2 = reach * reach
    for t in range(count):
        i = pi[t]
        j = pj[t]
        dx = cx[i] - cx[j]
        dy = cy[i] - cy[j]
        if dx * dx + dy * dy < r2:
            ci[m] = i
            cj[m] = j
            m += 1
    return ci[:m], cj[:m]


def _grid_candidates(cx, cy, reach):
    """Pairs closer than ``reach`` via a cell list over cells of size ``reach``.

    Vehicles are sorted by cell; each vehicle is compared with the later vehicles of its
    own cell and with the vehicles of four "forward" neighbour cells (a half stencil, so
    each pair is seen once). Cell ranges come from a counting table, or from binary search
    when the fleet is so spread out that the table would be large.
    """
    n = cx.shape[0]
    x0 = cx.min()
    y0 = cy.min()
    gx = np.empty(n, np.int64)
    gy = np.empty(n, np.int64)
    for k in range(n):
        gx[k] = int((cx[k] - x0) / reach) + 1
        gy[k] = int((cy[k] - y0) / reach) + 1
    stride = gy.max() + 2
    cells = (gx.max() + 2) * stride
    key = gx * stride + gy
    table = cells <= 64 * n + 4096
    if table:  # counting sort by cell: stable, like the merge sort below, and linear
        start = np.zeros(cells + 1, np.int64)
        for k in range(n):
            start[key[k] + 1] += 1
        for c in range(cells):
            start[c + 1] += start[c]
        fill = start[:-1].copy()
        order = np.empty(n, np.int64)
        for k in range(n):
            order[fill[key[k]]] = k
            fill[key[k]] += 1
    else:
        start = np.zeros(1, np.int64)
        order = np.argsort(key, kind="mergesort")
    skey = key[order]
    sx = cx[order]
    sy = cy[order]
    r2 = reach * reach
    cap = 8 * n + 16
    ci = np.empty(cap, np.int64)
    cj = np.empty(cap, np.int64)
    m = 0
    offsets = np.array([0, stride - 1, stride, stride + 1, 1])
    for a in range(n):
        ka = skey[a]
        xa = sx[a]
        ya = sy[a]
        for o in range(5):
            c = ka + offsets[o]
            if table:
                lo = start[c]
                hi = start[c + 1]
            else:
                lo = np.searchsorted(skey, c)
                hi = np.searchsorted(skey, c, side="right")
            if o == 0:
                lo = a + 1
            for b in range(lo, hi):
                dx = xa - sx[b]
                dy = ya - sy[b]
                if dx * dx + dy * dy < r2:
                    if m == cap:
                        cap *= 2
                        ci2 = np.empty(cap, np.int64)
                        cj2 = np.empty(cap, np.int64)
                        ci2[:m] = ci[:m]
                        cj2[:m] = cj[:m]
                        ci, cj = ci2, cj2
                    i = order[a]
                    j = order[b]
                    if i < j:
                        ci[m] = i
                        cj[m] = j
                    else:
                        ci[m] = j
                        cj[m] = i
                    m += 1
    return ci[:m], cj[:m]


def frame_poses(x, y, th, x0, y0, th0, a, noise, out):
    """A camera frame's poses into ``out`` (N, 3): the state a fraction ``a`` of the way from
    ``(x0, y0, th0)`` to ``(x, y, th)`` plus ``noise`` (N, 3; empty for none), heading wrapped."""
    n = x.shape[0]
    for k in range(n):
        dth = _wrap(th[k] - th0[k])
        px = x0[k] + a * (x[k] - x0[k])
        py = y0[k] + a * (y[k] - y0[k])
        pt = th0[k] + a * dth
        if noise.shape[0]:
            px += noise[k, 0]
            py += noise[k, 1]
            pt += noise[k, 2]
        out[k, 0] = px
        out[k, 1] = py
        out[k, 2] = _wrap(pt)
    return out


_half_turn = jit(inline=True)(_half_turn)
_wrap = jit(inline=True)(_wrap)
_grid_candidates = jit(_grid_candidates)
_near_pairs = jit(_near_pairs)
_within = jit(_within)
frame_poses = jit(frame_poses)
compiled_step = jit(_step) if HAVE_NUMBA else None
