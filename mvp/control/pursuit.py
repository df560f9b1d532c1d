"""Pure pursuit path following for one vehicle or a whole fleet, with the paper's thrust cap.

The geometry (Coulter 1992, the platform paper's Fig. "pure pursuit"): find the
first point on the path, after the vehicle's progress point, at the look-ahead
distance ``l`` from the vehicle; the circle through the vehicle, tangent to its
heading, through that point has the curvature::

    kappa = 2 * y_body / d**2        (y_body: the point's left offset in the body frame, d: its distance)

which :func:`mvp.vehicle.curvature_to_thrusts` turns into wheel thrusts and
:class:`mvp.control.wheelmap.WheelMap` caps (0.7 by default) without changing the
curvature. A target behind the vehicle (bearing beyond ``turn_in_place_rad``)
makes it turn in place; at the end of an open path it stops. With
``reverse=True`` the vehicle drives backwards along the path (its rear leads).

:func:`lookahead_point` and :func:`pursue_one` are the plain one-vehicle
versions (easy to read, used as the reference); :class:`PurePursuit` runs the
same algorithm vectorized over a fleet.

Example
-------
>>> from mvp.geometry import Pose
>>> from mvp.control.path import line
>>> pp = PurePursuit({1: line([0, 0.1], [1, 0.1])}, PursuitParams(lookahead_m=0.2))
>>> cmd = pp({1: Pose(0.0, 0.0, 0.0)})
>>> round(float(pp.last_curvature_1_m[0]), 6)     # the circle through the target (0.1732, 0.1)
5.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..geometry import Pose, wrap_angle
from ..vehicle import MICRO_MVP, VehicleSpec, curvature_to_thrusts
from .commands import Commands
from .path import Path
from .wheelmap import WheelMap, check_cap

__all__ = [
    "PursuitParams",
    "PurePursuit",
    "pursuit_curvature",
    "lookahead_point",
    "pursue_one",
    "poses_to_array",
]


HEADING_TIE_M = 0.01
"""Where a path folds back on itself (a cusp), the way out and the way back are equally near.
The progress point then goes to the segment the vehicle faces: a segment pointing against the
vehicle's direction of travel counts as this much further away (metres), half that at a right
angle, so it only breaks near-ties and never pulls the progress off the nearest leg otherwise."""


def _clip(a, lo, hi):
    """``numpy.clip`` without its wrapper overhead (it dominates small per-tick arrays)."""
    return np.minimum(np.maximum(a, lo), hi)


@dataclass(frozen=True)
class PursuitParams:
    """Settings of the pure pursuit follower (SI units).

    Parameters
    ----------
    lookahead_m : float
        Look-ahead distance ``l``; 0.04 m. Shorter follows tighter (the steady
        offset on a circle of radius R is about ``l**2 / (2 R)``) but amplifies pose noise.
    speed_m_s : float
        Cruise speed; 0.1 m/s.
    cap : float
        Thrust cap on every wheel command, in ``(0, 1]``; 0.7 as in the paper.
    turn_in_place_rad : float
        Turn in place while the target's bearing exceeds this (``pi/2``: the target is behind).
    spin_thrust : float
        Ideal wheel thrust (fraction of top wheel speed) when turning in place; 0.4.
    goal_tolerance_m : float
        An open path's end counts as reached within this distance; 0.01 m.
    slow_down_m : float
        Speed ramps down linearly over this last stretch of an open path; 0.06 m.
    min_speed_fraction : float
        The ramp does not go below this fraction of the cruise speed; 0.3.
    search_back_m, search_ahead_m : float
        The progress point is searched this far behind / ahead of the last one along the path
        (so a self-crossing path such as a figure eight is followed in order); 0.03 m and 0.06 m.
    reverse : bool
        Drive the path backwards (rear first).
    stop_at_cusps : bool
        Drive right up to a *cusp* (a waypoint where the path turns by more than 90 degrees,
        such as a grid plan stepping back the way it came) before turning there, instead of
        cutting it by about the look-ahead; the vehicle turns once its progress is within
        ``goal_tolerance_m`` of it. True by default.
    """

    lookahead_m: float = 0.04
    speed_m_s: float = 0.1
    cap: float = 0.7
    turn_in_place_rad: float = math.pi / 2
    spin_thrust: float = 0.4
    goal_tolerance_m: float = 0.01
    slow_down_m: float = 0.06
    min_speed_fraction: float = 0.3
    search_back_m: float = 0.03
    search_ahead_m: float = 0.06
    reverse: bool = False
    stop_at_cusps: bool = True

    def __post_init__(self) -> None:
        for name in ("lookahead_m", "goal_tolerance_m", "search_back_m", "search_ahead_m"):
            _positive(name, getattr(self, name))
        for name in ("speed_m_s", "slow_down_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"PursuitParams.{name} must be a finite number >= 0; got {value!r}")
        check_cap(self.cap, "PursuitParams.cap")
        if not (isinstance(self.turn_in_place_rad, (int, float)) and 0 < self.turn_in_place_rad <= math.pi):
            raise ValueError(f"PursuitParams.turn_in_place_rad must be in (0, pi]; got {self.turn_in_place_rad!r}")
        if not (isinstance(self.spin_thrust, (int, float)) and 0 < self.spin_thrust <= 1):
            raise ValueError(f"PursuitParams.spin_thrust must be in (0, 1]; got {self.spin_thrust!r}")
        if not (isinstance(self.min_speed_fraction, (int, float)) and 0 <= self.min_speed_fraction <= 1):
            raise ValueError(f"PursuitParams.min_speed_fraction must be in [0, 1]; got {self.min_speed_fraction!r}")
        for name in ("reverse", "stop_at_cusps"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"PursuitParams.{name} must be a bool; got {getattr(self, name)!r}")


def _positive(name: str, value) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"PursuitParams.{name} must be a finite number > 0; got {value!r}")


# --------------------------------------------------------------------------- geometry
def pursuit_curvature(x, y, theta, target_x, target_y):
    """Curvature (1/m, positive turns left) of the circle through the vehicle, tangent to its heading,
    through the target; element-wise on arrays. A target on the vehicle gives 0.

    Example
    -------
    >>> pursuit_curvature(0.0, 0.0, 0.0, 0.0, 0.5)     # straight to the left: a half circle of radius 0.25
    4.0
    """
    dx, dy = np.asarray(target_x, float) - x, np.asarray(target_y, float) - y
    c, s = np.cos(theta), np.sin(theta)
    lateral = -s * dx + c * dy
    d2 = dx * dx + dy * dy
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(d2 > 0, 2.0 * lateral / np.where(d2 > 0, d2, 1.0), 0.0)
    return float(k) if k.ndim == 0 else k


def _path_arrays(path: Path, laps: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Vertices and arc lengths to follow: a closed path is unrolled ``laps`` times."""
    v = path.vertices_m
    if path.closed:
        lap = v[:-1]
        v = np.vstack([lap] * laps + [lap[:1]])
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(v, axis=0).T))])
    return v, arc, (path.length_m if path.closed else math.inf)


def cusp_vertices(vertices_m: np.ndarray) -> np.ndarray:
    """Which waypoints are cusps: the path turns there by more than 90 degrees, shape (K,) bool.

    Repeated waypoints are skipped over: the turn is measured between the segment that ends at
    the waypoint and the next segment of non-zero length.
    """
    v = np.asarray(vertices_m, dtype=float)
    flags = np.zeros(len(v), dtype=bool)
    d = np.diff(v, axis=0)
    moving = (d * d).sum(axis=1) > 0
    following = -1  # the next segment of non-zero length, scanning backwards
    for k in range(len(d) - 1, 0, -1):
        if moving[k]:
            following = k
        if moving[k - 1] and following >= k and float(d[k - 1] @ d[following]) < 0.0:
            flags[k] = True
    return flags


def lookahead_point(vertices_m: np.ndarray, arc_m: np.ndarray, xy_m, lookahead_m: float, progress_m: float,
                    search_back_m: float = 0.03, search_ahead_m: float = 0.06, heading_rad: float | None = None,
                    cusp_release_m: float | None = None):
    """The pure pursuit target of one vehicle: plain, unvectorized reference.

    Parameters
    ----------
    vertices_m : numpy.ndarray, shape (K, 2)
        Path waypoints (consecutive repeats allowed).
    arc_m : numpy.ndarray, shape (K,)
        Arc length at each waypoint.
    xy_m : array_like, shape (2,)
        Vehicle position.
    lookahead_m : float
        Look-ahead distance.
    progress_m : float
        Arc length of the vehicle's last progress point; the new one is searched in
        ``[progress - search_back, progress + search_ahead]`` (and never leaves it).
    heading_rad : float, optional
        The vehicle's direction of travel (its heading; plus pi when it drives rear first).
        Breaks near-ties between segments in favour of the one it faces (see
        :data:`HEADING_TIE_M`), so a path that folds back is followed out, then back.
    cusp_release_m : float, optional
        Aim at the next cusp (:func:`cusp_vertices`) within the look-ahead along the path
        until the progress point is this close to it (``PursuitParams.stop_at_cusps``).

    Returns
    -------
    tuple
        ``(target (2,), progress_m, segment_index, cross_track_m, at_end)`` where
        ``at_end`` says the path ends within the look-ahead circle and the target is its last point.
    """
    p = np.asarray(xy_m, dtype=float)
    lo_s, hi_s = progress_m - search_back_m, progress_m + search_ahead_m
    best = (math.inf, math.inf, 0, 0.0, p)
    for j in range(len(vertices_m) - 1):
        a, b = vertices_m[j], vertices_m[j + 1]
        if arc_m[j + 1] < lo_s or arc_m[j] > hi_s:
            if not (arc_m[j] <= progress_m <= arc_m[j + 1]):
                continue
        ab = b - a
        n2 = float(ab @ ab)
        tau = 0.0 if n2 == 0 else min(max(float((p - a) @ ab) / n2, 0.0), 1.0)
        length = arc_m[j + 1] - arc_m[j]
        if length > 0:  # stay inside the search window along the path
            t_lo, t_hi = max((lo_s - arc_m[j]) / length, 0.0), min((hi_s - arc_m[j]) / length, 1.0)
            if t_lo <= t_hi:
                tau = min(max(tau, t_lo), t_hi)
        q = a + tau * ab
        d = math.hypot(*(p - q))
        cost = d * d
        if heading_rad is not None and n2 > 0:
            facing = (ab[0] * math.cos(heading_rad) + ab[1] * math.sin(heading_rad)) / math.sqrt(n2)
            cost += HEADING_TIE_M ** 2 * 0.5 * (1.0 - facing)
        if cost < best[0]:
            best = (cost, d, j, tau, q)
    _cost, cross, j, tau, q = best
    s_c = arc_m[j] + tau * (arc_m[j + 1] - arc_m[j])
    if cusp_release_m is not None:
        cusps = cusp_vertices(vertices_m)
        for c in range(j + 1, len(vertices_m)):
            if arc_m[c] > s_c + lookahead_m:
                break
            if cusps[c] and arc_m[c] - s_c > cusp_release_m:
                return vertices_m[c].copy(), s_c, j, cross, False
    l2 = lookahead_m * lookahead_m
    for k in range(j + 1, len(vertices_m)):
        b = vertices_m[k]
        if float((b - p) @ (b - p)) >= l2:
            a = q if k == j + 1 else vertices_m[k - 1]
            f = a - p
            if float(f @ f) >= l2:  # off the path by more than l: aim l further along the path
                return _carrot(vertices_m, arc_m, s_c + lookahead_m), s_c, j, cross, False
            dd = b - a
            qa, qb, qc = float(dd @ dd), 2.0 * float(f @ dd), float(f @ f) - l2
            t = (-qb + math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
            return a + t * dd, s_c, j, cross, False
    return vertices_m[-1].copy(), s_c, j, cross, True


def _carrot(vertices_m: np.ndarray, arc_m: np.ndarray, s_m: float) -> np.ndarray:
    return np.array([np.interp(s_m, arc_m, vertices_m[:, 0]), np.interp(s_m, arc_m, vertices_m[:, 1])])


def pursue_one(pose: Pose, target_xy, speed_fraction: float, params: PursuitParams = PursuitParams(),
               spec: VehicleSpec = MICRO_MVP) -> tuple[float, float, float]:
    """Ideal thrusts ``(left, right)`` and the curvature (1/m) for one vehicle aiming at ``target_xy``.

    ``speed_fraction`` is the mean thrust (fraction of top speed, >= 0); the cap is not applied here
    (see :class:`~mvp.control.wheelmap.WheelMap`).
    """
    tx, ty = float(target_xy[0]), float(target_xy[1])
    kappa = pursuit_curvature(pose.x, pose.y, pose.theta, tx, ty)
    if speed_fraction <= 0:
        return 0.0, 0.0, kappa
    bearing = math.atan2(ty - pose.y, tx - pose.x) - pose.theta
    if params.reverse:
        bearing -= math.pi
    bearing = wrap_angle(bearing)
    if abs(bearing) > params.turn_in_place_rad:
        spin = math.copysign(params.spin_thrust, bearing)
        return -spin, spin, kappa
    direction = -1.0 if params.reverse else 1.0
    left, right = curvature_to_thrusts(kappa, direction * speed_fraction, spec, cap=1.0)
    return float(left), float(right), kappa


def poses_to_array(poses: Mapping[int, Pose], ids: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """``(xyt (N, 3), present (N,))`` for ``ids`` from a pose mapping; rows of absent vehicles are NaN."""
    n = len(ids)
    xyt = np.full((n, 3), np.nan)
    present = np.zeros(n, dtype=bool)
    array = getattr(poses, "array", None)
    seen = getattr(poses, "ids", None)
    if callable(array) and seen is not None:
        data = array()
        rows = {v: k for k, v in enumerate(seen)}
        for i, vid in enumerate(ids):
            k = rows.get(vid)
            if k is not None:
                xyt[i] = data[k]
                present[i] = True
        return xyt, present
    for i, vid in enumerate(ids):
        p = poses.get(vid)
        if p is not None:
            xyt[i] = (p.x, p.y, p.theta)
            present[i] = True
    return xyt, present


# --------------------------------------------------------------------------- the fleet follower
class _Packed:
    """N paths padded into arrays (N, K) for vectorized look-ups."""

    def __init__(self, arrays: list[tuple[np.ndarray, np.ndarray, float]], lap_vertices: list[int]) -> None:
        n = len(arrays)
        k = max((len(v) for v, _, _ in arrays), default=2)
        self.pts = np.zeros((n, k, 2))
        self.arc = np.zeros((n, k))
        self.count = np.zeros(n, dtype=int)
        self.lap_m = np.full(n, math.inf)
        self.lap_vertices = np.asarray(lap_vertices, dtype=int)
        min_seg = math.inf
        for i, (v, arc, lap) in enumerate(arrays):
            m = len(v)
            self.pts[i, :m], self.pts[i, m:] = v, v[-1]
            self.arc[i, :m], self.arc[i, m:] = arc, arc[-1]
            self.count[i] = m
            self.lap_m[i] = lap
            seg = np.diff(arc)
            if np.any(seg > 0):
                min_seg = min(min_seg, float(seg[seg > 0].min()))
        self.length_m = self.arc[np.arange(n), self.count - 1] if n else np.zeros(0)
        self.end_m = self.pts[np.arange(n), self.count - 1] if n else np.zeros((0, 2))
        self.min_segment_m = min_seg
        self.max_vertices = k
        self.row_offset = np.arange(n) * k
        self.flat_x = self.pts[:, :, 0].ravel()
        self.flat_y = self.pts[:, :, 1].ravel()
        self.flat_s = self.arc.ravel()
        cusp = np.zeros((n, k), dtype=bool)
        for i, (v, _arc, _lap) in enumerate(arrays):
            cusp[i, :len(v)] = cusp_vertices(v)
        self.flat_cusp = cusp.ravel()


class _Track:
    __slots__ = ("target", "progress", "segment", "cross", "at_end")

    def __init__(self, target, progress, segment, cross, at_end) -> None:
        self.target, self.progress, self.segment, self.cross, self.at_end = target, progress, segment, cross, at_end


def _band_sizes(packed: _Packed, params: PursuitParams) -> tuple[int, int]:
    """Segments searched behind and ahead of the progress segment (index space)."""
    if not math.isfinite(packed.min_segment_m):
        return 1, 1
    per_m = 1.0 / packed.min_segment_m
    back = int(math.ceil(params.search_back_m * per_m)) + 1
    ahead = int(math.ceil((params.search_ahead_m + 2.0 * params.lookahead_m) * per_m)) + 2
    limit = packed.max_vertices
    return min(back, limit), min(ahead, limit)


def _track(packed: _Packed, xy: np.ndarray, progress: np.ndarray, segment: np.ndarray,
           params: PursuitParams, band: tuple[int, int], heading: np.ndarray | None = None) -> _Track:
    """Vectorized :func:`lookahead_point` over a band of segments around each vehicle's progress.

    Written with separate x / y arrays (no einsum, few temporaries): for a fleet of
    tens of vehicles the cost is the number of numpy calls, not the arithmetic.
    """
    n = xy.shape[0]
    back, ahead = band
    width = back + ahead + 1
    b0 = np.maximum(segment - back, 0)
    cols = np.minimum(b0[:, None] + np.arange(width), (packed.count - 1)[:, None])  # (N, W+1) vertex indices
    flat = cols + packed.row_offset[:, None]
    vx, vy, s = packed.flat_x[flat], packed.flat_y[flat], packed.flat_s[flat]
    px, py = xy[:, 0:1], xy[:, 1:2]
    ax, ay = vx[:, :-1], vy[:, :-1]
    abx, aby = vx[:, 1:] - ax, vy[:, 1:] - ay
    n2 = abx * abx + aby * aby
    relx, rely = px - ax, py - ay
    tau = (relx * abx + rely * aby) / np.where(n2 > 0, n2, 1.0)
    tau = np.minimum(np.maximum(tau, 0.0), 1.0)
    prog = progress[:, None]
    lo_s, hi_s = prog - params.search_back_m, prog + params.search_ahead_m
    length = s[:, 1:] - s[:, :-1]
    positive = length > 0
    safe = np.where(positive, length, 1.0)
    t_lo = np.maximum((lo_s - s[:, :-1]) / safe, 0.0)
    t_hi = np.minimum((hi_s - s[:, :-1]) / safe, 1.0)
    clip = positive & (t_lo <= t_hi)  # stay inside the search window along the path
    tau = np.where(clip, np.minimum(np.maximum(tau, t_lo), t_hi), tau)
    dx, dy = relx - tau * abx, rely - tau * aby
    d2 = dx * dx + dy * dy
    ok = (cols[:, 1:] > cols[:, :-1]) & (
        ((s[:, 1:] >= lo_s) & (s[:, :-1] <= hi_s))
        | ((s[:, :-1] <= prog) & (prog <= s[:, 1:])))
    ok[:, 0] |= ~ok.any(axis=1)
    cost = d2
    if heading is not None:
        facing = (abx * np.cos(heading)[:, None] + aby * np.sin(heading)[:, None]) / np.sqrt(np.where(n2 > 0, n2, 1.0))
        cost = d2 + np.where(n2 > 0, HEADING_TIE_M ** 2 * 0.5 * (1.0 - facing), 0.0)
    j = np.where(ok, cost, np.inf).argmin(axis=1)
    r = np.arange(n)
    tj = tau[r, j]
    qx, qy = ax[r, j] + tj * abx[r, j], ay[r, j] + tj * aby[r, j]
    cross = np.sqrt(d2[r, j])
    s_c = s[r, j] + tj * (s[r, j + 1] - s[r, j])

    l2 = params.lookahead_m ** 2
    ex, ey = vx - px, vy - py
    cand = (np.arange(width)[None, :] > j[:, None]) & (ex * ex + ey * ey >= l2)
    has = cand.any(axis=1)
    k = np.where(has, cand.argmax(axis=1), width - 1)
    first = k == j + 1
    km = np.maximum(k - 1, 0)
    sx = np.where(first, qx, vx[r, km])
    sy = np.where(first, qy, vy[r, km])
    ddx, ddy = vx[r, k] - sx, vy[r, k] - sy
    fx, fy = sx - xy[:, 0], sy - xy[:, 1]
    qa = ddx * ddx + ddy * ddy
    qb = 2.0 * (fx * ddx + fy * ddy)
    qc = fx * fx + fy * fy - l2
    t = (np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0)) - qb) / (2.0 * np.where(qa > 0, qa, 1.0))
    t = np.minimum(np.maximum(t, 0.0), 1.0)
    tx, ty = sx + t * ddx, sy + t * ddy
    # off the path by more than l: aim l further along the path (within the band)
    off = has & (qc >= 0)
    if off.any():
        s_t = s_c + params.lookahead_m
        m = np.minimum((s >= s_t[:, None]).argmax(axis=1), width - 1)
        m = np.where(s[:, -1] < s_t, width - 1, np.maximum(m, 1))
        s0, s1 = s[r, m - 1], s[r, m]
        u = np.where(s1 > s0, (s_t - s0) / np.where(s1 > s0, s1 - s0, 1.0), 1.0)
        u = np.minimum(np.maximum(u, 0.0), 1.0)
        tx = np.where(off, vx[r, m - 1] + u * (vx[r, m] - vx[r, m - 1]), tx)
        ty = np.where(off, vy[r, m - 1] + u * (vy[r, m] - vy[r, m - 1]), ty)
    no_hit = ~has
    if no_hit.any():
        tx = np.where(no_hit, vx[:, -1], tx)
        ty = np.where(no_hit, vy[:, -1], ty)
    if params.stop_at_cusps:  # aim at the next cusp within the look-ahead until the progress reaches it
        ahead = s - s_c[:, None]
        cusp = (packed.flat_cusp[flat] & (np.arange(width)[None, :] > j[:, None])
                & (ahead > params.goal_tolerance_m) & (ahead <= params.lookahead_m))
        first_cusp = cusp.argmax(axis=1)
        aim = cusp.any(axis=1)
        if aim.any():
            tx = np.where(aim, vx[r, first_cusp], tx)
            ty = np.where(aim, vy[r, first_cusp], ty)
            no_hit = no_hit & ~aim
    seg_global = cols[r, j]
    # closed paths are unrolled: fold the progress back into the first lap
    wrap = s_c >= packed.lap_m
    if wrap.any():
        s_c = np.where(wrap, s_c - packed.lap_m, s_c)
        seg_global = np.where(wrap, seg_global - packed.lap_vertices, seg_global)
    return _Track(np.stack([tx, ty], axis=1), s_c, seg_global, cross, no_hit & (cols[:, -1] == packed.count - 1))


class PurePursuit:
    """Pure pursuit for a fleet: each vehicle follows its own path; one vectorized tick per call.

    Parameters
    ----------
    paths : Mapping[int, Path or array_like]
        ``{vehicle_id: path}``: a :class:`~mvp.control.path.Path` (open paths end with a stop,
        closed ones loop forever) or a (K, 2) array of waypoints in metres (an open path).
    params : PursuitParams
        Look-ahead, speed, cap and the rest.
    spec : VehicleSpec
        The vehicle (axle length, top speed).
    wheel_map : WheelMap, optional
        Per-wheel gain and deadband in ``paths`` order (see :mod:`mvp.control.calibration`);
        ideal motors when omitted.

    Calling the follower with the poses (``Mapping[int, Pose]``, e.g. ``fleet.poses()``) returns
    :class:`~mvp.control.commands.Commands` for ``fleet.drive``. A vehicle absent from the poses gets
    ``(0, 0)`` and is listed in ``Commands.missing``; its progress is kept.
    """

    def __init__(self, paths: Mapping[int, Path], params: PursuitParams = PursuitParams(),
                 spec: VehicleSpec = MICRO_MVP, wheel_map: WheelMap | None = None) -> None:
        if not isinstance(paths, Mapping) or not paths:
            raise ValueError("paths must be a non-empty mapping {vehicle_id: Path}")
        checked = {}
        for vid, path in paths.items():
            if isinstance(path, (np.ndarray, list, tuple)):
                try:
                    path = Path(np.asarray(path, dtype=float))
                except ValueError as exc:
                    raise ValueError(f"paths[{vid!r}]: {exc}") from None
            if not isinstance(path, Path):
                raise TypeError(f"paths[{vid!r}] must be a mvp.control.Path or a (K, 2) waypoint array in metres; "
                                f"got {type(path).__name__} (time-stamped trajectories go to SyncFollower)")
            checked[vid] = path
        if not isinstance(params, PursuitParams):
            raise TypeError(f"params must be PursuitParams; got {type(params).__name__}")
        self.paths = checked
        self._setup(tuple(checked), [_path_arrays(p, 2) for p in self.paths.values()],
                    [len(p.points_m) if p.closed else 0 for p in self.paths.values()],
                    [p.closed for p in self.paths.values()], params, spec, wheel_map)

    def _setup(self, ids, arrays, lap_vertices, closed, params, spec, wheel_map) -> None:
        self.ids: tuple[int, ...] = tuple(ids)
        self.params = params
        if not isinstance(spec, VehicleSpec):
            raise TypeError(f"spec must be a VehicleSpec; got {type(spec).__name__}")
        self.spec = spec
        self.wheel_map = _check_map(wheel_map, len(self.ids))
        self._packed = _Packed(arrays, lap_vertices)
        self._band = _band_sizes(self._packed, params)
        self._closed = np.asarray(closed, dtype=bool)
        n = len(self.ids)
        self.progress_m = np.zeros(n)
        """Arc length of each vehicle's progress point along its path, metres."""
        self._segment = np.zeros(n, dtype=int)
        self.done = np.zeros(n, dtype=bool)
        """Whether each vehicle has reached the end of its (open) path."""
        self.last_curvature_1_m = np.zeros(n)
        """The curvature commanded at the last tick, 1/m."""
        self.last_target_m = np.full((n, 2), np.nan)
        """The look-ahead point of each vehicle at the last tick (NaN when missing), metres."""

    def reset(self) -> None:
        """Forget progress: every vehicle starts its path again."""
        self.progress_m[:] = 0.0
        self._segment[:] = 0
        self.done[:] = False

    def __call__(self, poses: Mapping[int, Pose], time_s: float | None = None) -> Commands:
        """One control tick: thrusts for every vehicle from its measured pose."""
        xyt, present = poses_to_array(poses, self.ids)
        p = self.params
        speed = np.full(len(self.ids), p.speed_m_s)
        left, right, track = self._steer(xyt, present, speed, np.full(len(self.ids), p.cap))
        return self._commands(left, right, present, track, time_s, np.full(len(self.ids), p.cap))

    # -- shared with the synchronized follower ---------------------------------------------
    def _steer(self, xyt: np.ndarray, present: np.ndarray, speed_m_s: np.ndarray, cap: np.ndarray,
               hold: np.ndarray | None = None, ramp_down: bool = True, align_rad: float | None = None):
        """Track, choose curvature or spin, and map to capped commands for the present vehicles."""
        p = self.params
        n = len(self.ids)
        xy = np.where(present[:, None], xyt[:, :2], self._packed.end_m if n else xyt[:, :2])
        theta = np.where(present, xyt[:, 2], 0.0)
        travel = theta + math.pi if p.reverse else theta  # the direction of travel breaks cusp ties
        track = _track(self._packed, xy, self.progress_m, self._segment, p, self._band, np.where(present, travel, 0.0))
        upd = present & ~self.done
        self.progress_m = np.where(upd, track.progress, self.progress_m)
        self._segment = np.where(upd, track.segment, self._segment)
        to_end = np.hypot(xy[:, 0] - self._packed.end_m[:, 0], xy[:, 1] - self._packed.end_m[:, 1])
        open_path = ~self._closed
        reached = present & open_path & track.at_end & (to_end <= p.goal_tolerance_m)
        if hold is not None:
            reached &= ~hold
        self.done |= reached
        # speed: ramp down over the last stretch of an open path
        remaining = np.where(open_path, np.maximum(self._packed.length_m - track.progress, 0.0), np.inf)
        remaining = np.where(track.at_end, np.minimum(remaining, to_end), remaining)
        if ramp_down and p.slow_down_m > 0:
            ramp = _clip(remaining / p.slow_down_m, p.min_speed_fraction, 1.0)
        else:
            ramp = np.ones(n)
        fraction = np.maximum(speed_m_s, 0.0) * ramp / self.spec.max_speed_m_s
        # the target in the body frame: curvature 2 y / d^2 and bearing atan2(y, x) (the formula of
        # pursuit_curvature, inlined: one tick is a few dozen numpy calls for the whole fleet)
        dx, dy = track.target[:, 0] - xy[:, 0], track.target[:, 1] - xy[:, 1]
        c, sn = np.cos(theta), np.sin(theta)
        ahead, lateral = c * dx + sn * dy, c * dy - sn * dx
        d2 = dx * dx + dy * dy
        kappa = np.where(d2 > 0, 2.0 * lateral / np.where(d2 > 0, d2, 1.0), 0.0)
        bearing = np.arctan2(-lateral, -ahead) if p.reverse else np.arctan2(lateral, ahead)
        abs_bearing = np.abs(bearing)
        direction = -1.0 if p.reverse else 1.0
        il, ir = curvature_to_thrusts(kappa, direction * fraction, self.spec, cap=1.0)
        spin = abs_bearing > p.turn_in_place_rad
        waiting = fraction <= 0
        stop = ~present | self.done | waiting
        if spin.any():
            spin_t = np.copysign(p.spin_thrust, bearing)
            il = np.where(spin, -spin_t, il)
            ir = np.where(spin, spin_t, ir)
        il = np.where(stop, 0.0, il)
        ir = np.where(stop, 0.0, ir)
        if align_rad is not None:
            # a waiting vehicle turns in place to face the way it will go next
            turn = waiting & present & ~self.done & (abs_bearing > align_rad)
            if turn.any():
                w = np.copysign(_clip(p.spin_thrust * abs_bearing / (math.pi / 2), 0.15, p.spin_thrust), bearing)
                il = np.where(turn, -w, il)
                ir = np.where(turn, w, ir)
        self.last_curvature_1_m = np.where(present, kappa, 0.0)
        self.last_target_m = np.where(present[:, None], track.target, np.nan)
        left, right = self.wheel_map._command(il, ir, cap)
        track.cross = np.where(present, track.cross, np.nan)
        return left, right, track

    def _commands(self, left, right, present, track, time_s, cap, timing=None) -> Commands:
        thrusts = dict(zip(self.ids, zip(left.tolist(), right.tolist())))
        missing = tuple(v for v, ok in zip(self.ids, present) if not ok)
        done = tuple(v for v, d in zip(self.ids, self.done) if d)
        return Commands(thrusts, ids=self.ids, time_s=time_s, missing=missing, done=done,
                        cross_track_m=track.cross, timing_error_s=timing, cap=cap)


def _check_map(wheel_map: WheelMap | None, n: int) -> WheelMap:
    if wheel_map is None:
        return WheelMap.ideal(n)
    if not isinstance(wheel_map, WheelMap):
        raise TypeError(f"wheel_map must be a WheelMap (see CalibrationSet.wheel_map); got {type(wheel_map).__name__}")
    if len(wheel_map) != n:
        raise ValueError(f"wheel_map has {len(wheel_map)} vehicles; expected {n}")
    return wheel_map
