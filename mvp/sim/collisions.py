"""Vehicle-vehicle and wall collisions between rectangular footprints.

Vehicles are oriented rectangles (``VehicleSpec.length_m x width_m``). Each
step, pairs closer than twice the bounding radius are found (brute force for
small fleets, a uniform-grid broad phase for large ones), tested with the
separating-axis theorem, and pushed apart along the axis of least overlap, half
each; vehicles are then pushed back inside the arena. These small robots are
geared 120:1 and friction-dominated, so resolving contacts as positional
corrections (no bounce, no momentum) is the physically right model: a stalled
vehicle simply stops where it meets another or the wall.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Contacts", "Collider", "candidate_pairs", "rectangle_overlaps"]

_BRUTE_FORCE_MAX = 96


@dataclass(frozen=True)
class Contacts:
    """Contacts found in one step.

    Attributes
    ----------
    pairs : numpy.ndarray, shape (P, 2)
        Indices ``(i, j)``, ``i < j``, of vehicles whose footprints overlapped before resolution.
    walls : numpy.ndarray, shape (W,)
        Indices of vehicles that touched or crossed an arena wall.
    """

    pairs: np.ndarray
    walls: np.ndarray


def candidate_pairs(cx: np.ndarray, cy: np.ndarray, reach_m: float) -> np.ndarray:
    """All index pairs ``(i, j)``, ``i < j``, whose centres are closer than ``reach_m``, shape (P, 2).

    Pairs come in ascending ``(i, j)`` order whatever the broad phase, so contact
    resolution (which sums pushes in pair order) does not depend on how they were found.
    """
    n = cx.shape[0]
    if n < 2:
        return np.empty((0, 2), dtype=np.intp)
    if n <= _BRUTE_FORCE_MAX:
        i, j = np.triu_indices(n, 1)
    else:
        i, j = _grid_pairs(cx, cy, reach_m)
    close = (cx[i] - cx[j]) ** 2 + (cy[i] - cy[j]) ** 2 < reach_m * reach_m
    i, j = i[close], j[close]
    if n > _BRUTE_FORCE_MAX:  # ascending (i, j), as the brute force gives: the broad phase leaves no trace
        order = np.argsort(i.astype(np.int64) * n + j, kind="stable")
        i, j = i[order], j[order]
    return np.stack([i, j], axis=1)


def _grid_pairs(cx: np.ndarray, cy: np.ndarray, cell_m: float):
    """Pairs in the same or neighbouring grid cells of size ``cell_m`` (each pair once).

    Vehicles are sorted by cell; each of the five "forward" neighbour cells of a
    vehicle's cell is then a slice of that order. A counting table (one ``bincount``)
    finds the slices by indexing; for a very sparse arena, where the table would be
    large, binary search does.
    """
    gx = ((cx - cx.min()) / cell_m).astype(np.int64) + 1
    gy = ((cy - cy.min()) / cell_m).astype(np.int64) + 1
    stride = int(gy.max()) + 2
    cells = (int(gx.max()) + 2) * stride
    key = gx * stride + gy
    order = np.argsort(key, kind="stable")
    if cells <= 64 * len(key) + 4096:
        counts = np.bincount(key, minlength=cells)
        ends = np.cumsum(counts)
        starts = ends - counts

        def cell_slice(wanted):
            return starts[wanted], counts[wanted]
    else:
        sorted_keys = key[order]

        def cell_slice(wanted):
            lo = np.searchsorted(sorted_keys, wanted, "left")
            return lo, np.searchsorted(sorted_keys, wanted, "right") - lo

    idx = np.arange(len(key))
    out_i, out_j = [], []
    for dx, dy in ((0, 0), (1, -1), (1, 0), (1, 1), (0, 1)):
        lo, count = cell_slice(key + (dx * stride + dy))
        total = int(count.sum())
        if total == 0:
            continue
        offsets = np.arange(total) - np.repeat(np.cumsum(count) - count, count)
        j = order[np.repeat(lo, count) + offsets]
        i = np.repeat(idx, count)
        if dx == 0 and dy == 0:
            keep = j > i
            i, j = i[keep], j[keep]
        out_i.append(i)
        out_j.append(j)
    if not out_i:
        empty = np.empty(0, dtype=np.intp)
        return empty, empty
    i, j = np.concatenate(out_i), np.concatenate(out_j)
    return np.minimum(i, j), np.maximum(i, j)


def rectangle_overlaps(cx, cy, theta, half_length_m: float, half_width_m: float, pairs: np.ndarray):
    """Separating-axis test for pairs of equal oriented rectangles.

    For two rectangles at relative angle ``phi`` the other rectangle's projected
    half-extent on an axis of the first is ``hl |cos phi| + hw |sin phi|`` (long
    axis) or ``hl |sin phi| + hw |cos phi|`` (short axis), so the four candidate
    axes need no corner arithmetic.

    Returns
    -------
    depth : numpy.ndarray, shape (P,)
        Penetration depth along the axis of least overlap (<= 0 means apart), metres.
    normal : numpy.ndarray, shape (P, 2)
        Unit axis of least overlap, pointing from the first to the second rectangle.
    """
    i, j = pairs[:, 0], pairs[:, 1]
    hl, hw = half_length_m, half_width_m
    dx, dy = cx[j] - cx[i], cy[j] - cy[i]
    ti, tj = theta[i], theta[j]
    ci, si, cj, sj = np.cos(ti), np.sin(ti), np.cos(tj), np.sin(tj)
    ac, as_ = np.abs(ci * cj + si * sj), np.abs(sj * ci - cj * si)  # |cos|, |sin| of the relative heading tj - ti
    long_reach = hl + hl * ac + hw * as_
    short_reach = hw + hl * as_ + hw * ac
    along = np.stack([dx * ci + dy * si, dy * ci - dx * si, dx * cj + dy * sj, dy * cj - dx * sj], axis=1)
    reach = np.stack([long_reach, short_reach, long_reach, short_reach], axis=1)
    overlap = reach - np.abs(along)  # (P, 4)
    best = np.argmin(overlap, axis=1)
    rows = np.arange(len(pairs))
    depth = overlap[rows, best]
    sign = np.where(along[rows, best] >= 0, 1.0, -1.0)
    ax = np.stack([ci, -si, cj, -sj], axis=1)[rows, best]
    ay = np.stack([si, ci, sj, cj], axis=1)[rows, best]
    normal = np.stack([ax * sign, ay * sign], axis=1)
    return depth, normal


class _PairCache:
    """Upper-triangle index pairs for brute-force fleets, built once per fleet size."""

    def __init__(self) -> None:
        self._n = -1
        self.i = self.j = np.empty(0, dtype=np.intp)

    def get(self, n: int):
        if n != self._n:
            self.i, self.j = np.triu_indices(n, 1)
            self._n = n
        return self.i, self.j


class Collider:
    """Resolves contacts for one fleet; keeps the per-fleet-size scratch data between steps.

    Parameters
    ----------
    length_m, width_m : float
        Footprint size.
    arena_w_m, arena_h_m : float
        Arena extent; walls at 0 and at these values.
    centre_offset_m : float
        Footprint centre ahead of the axle midpoint along the heading.
    iterations : int
        Relaxation passes; resolving one contact can create another in a crowd.
    slop_m : float
        Extra separation added when pushing apart (0.1 mm), so contacts end strictly apart
        and a crowd settles in a few passes rather than creeping apart by micrometres.
    """

    def __init__(self, length_m: float, width_m: float, arena_w_m: float, arena_h_m: float,
                 centre_offset_m: float = 0.0, iterations: int = 32, slop_m: float = 1e-4) -> None:
        self.hl, self.hw = 0.5 * length_m, 0.5 * width_m
        self.arena_w_m, self.arena_h_m = arena_w_m, arena_h_m
        self.offset = centre_offset_m
        self.iterations = iterations
        self.slop_m = slop_m
        self.reach = 2.0 * float(np.hypot(self.hl, self.hw)) + 0.01
        self._pairs = _PairCache()

    def _close_pairs(self, cx: np.ndarray, cy: np.ndarray) -> np.ndarray:
        n = cx.shape[0]
        if n < 2:
            return np.empty((0, 2), dtype=np.intp)
        if n > _BRUTE_FORCE_MAX:
            return candidate_pairs(cx, cy, self.reach)
        i, j = self._pairs.get(n)
        dx = cx[i] - cx[j]
        dy = cy[i] - cy[j]
        close = np.flatnonzero(dx * dx + dy * dy < self.reach * self.reach)
        if close.size == 0:
            return np.empty((0, 2), dtype=np.intp)
        return np.stack([i[close], j[close]], axis=1)

    def resolve(self, x: np.ndarray, y: np.ndarray, theta: np.ndarray) -> Contacts:
        """Push overlapping footprints apart and back inside the arena; ``x`` and ``y`` change in place."""
        hl, hw, off = self.hl, self.hw, self.offset
        c, s = np.cos(theta), np.sin(theta)
        if off:
            cx, cy = x + off * c, y + off * s
        else:
            cx, cy = x, y
        ac, as_ = np.abs(c), np.abs(s)
        ext_x = hl * ac + hw * as_
        ext_y = hl * as_ + hw * ac
        touched_pairs: list[np.ndarray] = []
        touched_walls = None
        pairs = None
        for _ in range(self.iterations):
            moved = False
            if pairs is None:
                # candidates within reach plus a margin are reused for the later passes: a pass
                # moves a vehicle by at most half an overlap depth (millimetres per 10 ms step)
                pairs = self._close_pairs(cx, cy)
            if len(pairs):
                depth, normal = rectangle_overlaps(cx, cy, theta, hl, hw, pairs)
                hit = depth > 0
                if np.any(hit):
                    moved = True
                    p, push = pairs[hit], 0.5 * (depth[hit] + self.slop_m)[:, None] * normal[hit]
                    touched_pairs.append(p)
                    np.subtract.at(cx, p[:, 0], push[:, 0])
                    np.subtract.at(cy, p[:, 0], push[:, 1])
                    np.add.at(cx, p[:, 1], push[:, 0])
                    np.add.at(cy, p[:, 1], push[:, 1])
            # walls: clamp each footprint's extent inside the arena
            wall = (cx < ext_x) | (cx > self.arena_w_m - ext_x) | (cy < ext_y) | (cy > self.arena_h_m - ext_y)
            if wall.any():
                touched_walls = wall if touched_walls is None else (touched_walls | wall)
                np.clip(cx, ext_x, self.arena_w_m - ext_x, out=cx)
                np.clip(cy, ext_y, self.arena_h_m - ext_y, out=cy)
            if not moved:
                break
        if off:
            x[:] = cx - off * c
            y[:] = cy - off * s
        if touched_pairs:
            both = np.concatenate(touched_pairs)
            n = x.shape[0]
            keys = np.unique(both[:, 0] * n + both[:, 1])
            pairs = np.stack([keys // n, keys % n], axis=1)
        else:
            pairs = _NO_PAIRS
        walls = _NO_WALLS if touched_walls is None else np.flatnonzero(touched_walls)
        return Contacts(pairs=pairs, walls=walls)


_NO_PAIRS = np.empty((0, 2), dtype=np.intp)
_NO_WALLS = np.empty(0, dtype=np.intp)
_NO_PAIRS.flags.writeable = False
_NO_WALLS.flags.writeable = False
