"""Optimal reciprocal collision avoidance (ORCA) for discs, vectorized over agents in numpy.

This follows the published algorithm of van den Berg, Guy, Lin and Manocha
("Reciprocal n-body collision avoidance", 2011) as the RVO2 library implements
it, step for step, so that its velocities agree with RVO2's:

1. neighbours: the ``max_neighbors`` nearest agents closer than ``neighbor_dist_m``;
2. one ORCA half-plane of velocities per neighbour (cut-off circle of the
   truncated velocity obstacle or its legs; the time step when already
   overlapping), each agent taking half the avoidance;
3. a 2-D linear program (randomized incremental, in neighbour order) for the
   velocity closest to the preferred one inside all half-planes and the speed
   disc; when that is infeasible, a 3-D program minimising the largest
   half-plane violation (RVO2's ``linearProgram3``).

Static obstacles and arena walls are half-planes too (placed first, never
relaxed): an agent at distance ``d`` from an obstacle point may approach it at
most at ``(d - r) / time_horizon_obst_s``.

Every step runs for all agents at once: the 2-D program with one numpy pass per
half-plane index; the 3-D fallback, for only the agents whose 2-D program is
infeasible, with each projected sub-program solved in closed form for a batch of
agents at a time (one batch per line any agent takes, usually two or three).
:class:`OrcaController` adds a deadlock breaker (:class:`GiveWay`): vehicles parked
on their goals step aside for a vehicle that has stopped making progress.

:func:`holonomic_to_twist` maps a planar velocity to the differential drive
through a point ``offset_m`` ahead of the axle (exact for that point), and
:func:`velocities_to_thrusts` saturates the wheels on both signs without
changing the direction the point moves in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..arena import Arena
from ..vehicle import MICRO_MVP, VehicleSpec, twist_to_thrusts
from .obstacles import Obstacle

__all__ = ["OrcaParams", "GiveWay", "orca_velocities", "OrcaSim", "OrcaController", "holonomic_to_twist",
           "velocities_to_thrusts", "control_points", "control_point_radius_m", "static_lines"]

_EPS = 1e-5  # RVO2's RVO_EPSILON


@dataclass(frozen=True)
class OrcaParams:
    """ORCA settings (SI units), named after RVO2's agent defaults.

    Parameters
    ----------
    time_step_s : float
        Simulation / control step, s (used when agents already overlap).
    neighbor_dist_m : float
        Only agents closer than this are considered, m.
    max_neighbors : int
        At most this many nearest neighbours.
    time_horizon_s : float
        Velocities must stay collision-free for this long against other agents, s.
    time_horizon_obst_s : float
        The same against static obstacles and walls, s.
    radius_m : float
        Agent disc radius, m.
    max_speed_m_s : float
        Largest speed, m/s.
    """

    time_step_s: float = 1.0 / 30.0
    neighbor_dist_m: float = 0.4
    max_neighbors: int = 10
    time_horizon_s: float = 1.5
    time_horizon_obst_s: float = 0.5
    radius_m: float = 0.056
    max_speed_m_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("time_step_s", "neighbor_dist_m", "time_horizon_s", "time_horizon_obst_s", "radius_m",
                     "max_speed_m_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"OrcaParams.{name} must be a finite number > 0; got {v!r}")
        if not (isinstance(self.max_neighbors, (int, np.integer)) and self.max_neighbors >= 1):
            raise ValueError(f"OrcaParams.max_neighbors must be an integer >= 1; got {self.max_neighbors!r}")


def control_point_radius_m(spec: VehicleSpec = MICRO_MVP, offset_m: float = 0.01) -> float:
    """Radius of the disc about the point ``offset_m`` ahead of the axle that holds the whole footprint, m."""
    return math.hypot(spec.length_m / 2 + abs(spec.axle_offset_m) + abs(offset_m), spec.width_m / 2)


# ------------------------------------------------------------------------------ half-planes
def _det(ax, ay, bx, by):
    return ax * by - ay * bx


def _neighbours(pos: np.ndarray, params: OrcaParams) -> tuple[np.ndarray, np.ndarray]:
    """Indices (N, K) of each agent's nearest neighbours in range, sorted by distance, and the validity mask."""
    n = len(pos)
    k = min(params.max_neighbors, n - 1)
    if k <= 0:
        return np.zeros((n, 0), np.int64), np.zeros((n, 0), bool)
    dx = pos[:, None, 0] - pos[None, :, 0]
    dy = pos[:, None, 1] - pos[None, :, 1]
    d2 = dx * dx + dy * dy
    np.fill_diagonal(d2, np.inf)
    if k < n - 1:
        idx = np.argpartition(d2, k - 1, axis=1)[:, :k]
    else:
        idx = np.broadcast_to(np.arange(n), (n, n))[~np.eye(n, dtype=bool)].reshape(n, n - 1)
    dk = np.take_along_axis(d2, idx, axis=1)
    order = np.argsort(dk, axis=1, kind="stable")
    idx = np.take_along_axis(idx, order, axis=1)
    dk = np.take_along_axis(dk, order, axis=1)
    return idx, dk < params.neighbor_dist_m ** 2


def _agent_lines(pos, vel, radius, idx, valid, params):
    """ORCA half-planes (point, direction), each (N, K, 2), as RVO2's Agent::computeNewVelocity builds them."""
    rpx = pos[idx, 0] - pos[:, None, 0]
    rpy = pos[idx, 1] - pos[:, None, 1]
    rvx = vel[:, None, 0] - vel[idx, 0]
    rvy = vel[:, None, 1] - vel[idx, 1]
    dist_sq = rpx * rpx + rpy * rpy
    comb = radius[:, None] + radius[idx]
    comb_sq = comb * comb
    inv_th = 1.0 / params.time_horizon_s
    inv_dt = 1.0 / params.time_step_s
    apart = dist_sq > comb_sq
    # no collision: w relative to the cut-off centre
    wx = rvx - inv_th * rpx
    wy = rvy - inv_th * rpy
    w_sq = wx * wx + wy * wy
    dot1 = wx * rpx + wy * rpy
    cutoff = apart & (dot1 < 0.0) & (dot1 * dot1 > comb_sq * w_sq)
    # collision: cut-off circle of the time step
    cwx = rvx - inv_dt * rpx
    cwy = rvy - inv_dt * rpy
    circle = cutoff | ~apart
    wx_c = np.where(cutoff, wx, cwx)
    wy_c = np.where(cutoff, wy, cwy)
    w_len = np.sqrt(wx_c * wx_c + wy_c * wy_c)
    w_len_safe = np.where(w_len > 0, w_len, 1.0)
    ux_w, uy_w = wx_c / w_len_safe, wy_c / w_len_safe
    scale = np.where(cutoff, comb * inv_th, comb * inv_dt) - w_len
    c_dirx, c_diry = uy_w, -ux_w
    c_ux, c_uy = scale * ux_w, scale * uy_w
    # legs
    leg = np.sqrt(np.maximum(dist_sq - comb_sq, 0.0))
    ds = np.where(dist_sq > 0, dist_sq, 1.0)
    left = _det(rpx, rpy, wx, wy) > 0.0
    lx = (rpx * leg - rpy * comb) / ds
    ly = (rpx * comb + rpy * leg) / ds
    rx = -(rpx * leg + rpy * comb) / ds
    ry = -(-rpx * comb + rpy * leg) / ds
    l_dirx = np.where(left, lx, rx)
    l_diry = np.where(left, ly, ry)
    dot2 = rvx * l_dirx + rvy * l_diry
    l_ux = dot2 * l_dirx - rvx
    l_uy = dot2 * l_diry - rvy
    dirx = np.where(circle, c_dirx, l_dirx)
    diry = np.where(circle, c_diry, l_diry)
    ux = np.where(circle, c_ux, l_ux)
    uy = np.where(circle, c_uy, l_uy)
    px = vel[:, None, 0] + 0.5 * ux
    py = vel[:, None, 1] + 0.5 * uy
    return np.stack([px, py], -1), np.stack([dirx, diry], -1)


def static_lines(pos: np.ndarray, radius: np.ndarray, params: OrcaParams, arena: Arena | None = None,
                 obstacles: Sequence[Obstacle] = ()) -> tuple[np.ndarray, np.ndarray]:
    """Half-planes (point, direction), each (N, S, 2), keeping agents off the walls and static obstacles.

    The constraint against a closest obstacle point at distance ``d`` along the unit
    vector ``a`` (obstacle to agent) is ``v . a >= -(d - r) / time_horizon_obst_s``.
    """
    n = len(pos)
    normals, dists = [], []
    if arena is not None:
        for a, d in (((1.0, 0.0), pos[:, 0]), ((-1.0, 0.0), arena.width_m - pos[:, 0]),
                     ((0.0, 1.0), pos[:, 1]), ((0.0, -1.0), arena.height_m - pos[:, 1])):
            normals.append(np.broadcast_to(np.array(a), (n, 2)))
            dists.append(d)
    for ob in obstacles:
        q = ob.closest_point(pos)
        rel = pos - q
        d = np.hypot(rel[:, 0], rel[:, 1])
        a = rel / np.where(d > 0, d, 1.0)[:, None]
        normals.append(a)
        dists.append(d)
    if not normals:
        return np.zeros((n, 0, 2)), np.zeros((n, 0, 2))
    a = np.stack(normals, axis=1)
    d = np.stack(dists, axis=1)
    bound = (d - radius[:, None]) / params.time_horizon_obst_s
    point = -a * bound[..., None]
    direction = np.stack([a[..., 1], -a[..., 0]], axis=-1)
    return point, direction


# ------------------------------------------------------------------------------ linear programs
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


def orca_velocities(positions_m, velocities_m_s, pref_velocities_m_s, params: OrcaParams = OrcaParams(),
                    radii_m=None, max_speeds_m_s=None, arena: Arena | None = None,
                    obstacles: Sequence[Obstacle] = (), static_margin_m: float = 0.0) -> np.ndarray:
    """New collision-avoiding velocities for ``N`` disc agents (one ORCA step, no position update).

    Parameters
    ----------
    positions_m, velocities_m_s, pref_velocities_m_s : array_like, shape (N, 2)
        Current positions (m), current velocities and preferred velocities (m/s).
    params : OrcaParams
    radii_m, max_speeds_m_s : array_like, shape (N,), optional
        Per-agent radius and speed limit; default ``params.radius_m`` / ``params.max_speed_m_s``.
    arena : Arena, optional
        Keep agents inside its walls.
    obstacles : sequence of Obstacle
        Static discs / boxes to keep off.
    static_margin_m : float
        Extra clearance kept from walls and obstacles (added to the radii there), m.

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        The chosen velocities, m/s.
    """
    pos = _array(positions_m, "positions_m")
    n = len(pos)
    vel = _array(velocities_m_s, "velocities_m_s", n)
    pref = _array(pref_velocities_m_s, "pref_velocities_m_s", n)
    radius = np.full(n, params.radius_m) if radii_m is None else np.asarray(radii_m, float).reshape(n)
    vmax = np.full(n, params.max_speed_m_s) if max_speeds_m_s is None else np.asarray(max_speeds_m_s, float).reshape(n)
    if n == 0:
        return np.zeros((0, 2))
    idx, valid = _neighbours(pos, params)
    a_point, a_dir = _agent_lines(pos, vel, radius, idx, valid, params)
    s_point, s_dir = static_lines(pos, radius + float(static_margin_m), params, arena, obstacles)
    num_obst = s_point.shape[1]
    point = np.concatenate([s_point, a_point], axis=1)
    direc = np.concatenate([s_dir, a_dir], axis=1)
    mask = np.concatenate([np.ones((n, num_obst), bool), valid], axis=1)
    P = point[..., 0] + 1j * point[..., 1]
    D = direc[..., 0] + 1j * direc[..., 1]
    r, fail = _lp2(P, D, mask, vmax, pref[:, 0] + 1j * pref[:, 1])
    r = _lp3(P, D, mask, num_obst, fail, vmax, r)
    return np.stack([r.real, r.imag], axis=1)


def _array(a, name: str, n: int | None = None) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2 or (n is not None and arr.shape[0] != n):
        want = "(N, 2)" if n is None else f"({n}, 2)"
        raise ValueError(f"{name} must have shape {want}; got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def _keep_right(pref: np.ndarray, dist: np.ndarray, angle_rad: float, beyond_m: float) -> np.ndarray:
    """Turn preferred velocities ``angle_rad`` clockwise where the goal is farther than ``beyond_m``.

    A symmetric crowd (all heading for the centre) then circulates like a
    roundabout instead of locking up, a standard ORCA remedy.
    """
    if not angle_rad:
        return pref
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    out = pref.copy()
    far = dist > beyond_m
    out[far] = np.stack([c * pref[far, 0] + s * pref[far, 1], -s * pref[far, 0] + c * pref[far, 1]], axis=1)
    return out


class OrcaSim:
    """Holonomic ORCA agents stepped in time (``position += velocity * dt``), as RVO2's simulator does.

    Used offline: simulate a few seconds ahead and turn the positions into timed
    waypoints (:meth:`trajectories`), as the platform paper does with RVO2.
    Preferred velocities get a random push of up to ``perturb_fraction`` of the top
    speed (seeded) to break the deadlocks of perfectly symmetric scenes.
    """

    def __init__(self, positions_m, goals_m, params: OrcaParams = OrcaParams(), arena: Arena | None = None,
                 obstacles: Sequence[Obstacle] = (), perturb_fraction: float = 0.01, seed: int = 0,
                 keep_right_rad: float = 0.3, keep_right_m: float = 0.1) -> None:
        self.pos = _array(positions_m, "positions_m").copy()
        self.goals = _array(goals_m, "goals_m", len(self.pos)).copy()
        self.vel = np.zeros_like(self.pos)
        self.params, self.arena, self.obstacles = params, arena, tuple(obstacles)
        self.time_s = 0.0
        self.history = [self.pos.copy()]
        self.perturb = float(perturb_fraction) * params.max_speed_m_s
        self.keep_right_rad, self.keep_right_m = float(keep_right_rad), float(keep_right_m)
        self.rng = np.random.default_rng(seed)

    def preferred(self) -> np.ndarray:
        """Velocity toward each goal at full speed, slowing to arrive within one step."""
        to = self.goals - self.pos
        d = np.hypot(to[:, 0], to[:, 1])
        speed = np.minimum(self.params.max_speed_m_s, d / self.params.time_step_s)
        pref = _keep_right(to * (speed / np.where(d > 0, d, 1.0))[:, None], d, self.keep_right_rad,
                           self.keep_right_m)
        if self.perturb > 0:
            # as RVO2's examples do: a tiny random push breaks the deadlocks of perfect symmetry
            ang = self.rng.uniform(0, 2 * np.pi, len(pref))
            push = self.perturb * self.rng.uniform(0, 1, len(pref))
            pref += push[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
        return pref

    def step(self) -> None:
        """One ORCA step of ``params.time_step_s`` seconds."""
        self.vel = orca_velocities(self.pos, self.vel, self.preferred(), self.params, arena=self.arena,
                                   obstacles=self.obstacles)
        self.pos = self.pos + self.vel * self.params.time_step_s
        self.time_s += self.params.time_step_s
        self.history.append(self.pos.copy())

    def run(self, seconds: float, tolerance_m: float = 0.005) -> bool:
        """Step for up to ``seconds``; True when every agent is within ``tolerance_m`` of its goal."""
        for _ in range(int(math.ceil(seconds / self.params.time_step_s))):
            if np.all(np.hypot(*(self.goals - self.pos).T) <= tolerance_m):
                return True
            self.step()
        return bool(np.all(np.hypot(*(self.goals - self.pos).T) <= tolerance_m))

    def trajectories(self, ids: Sequence[int], start_time_s: float = 0.0, every: int = 3) -> dict:
        """The simulated motion as ``{vehicle_id: Trajectory}`` (every ``every``-th step a waypoint)."""
        from ..control.trajectory import Trajectory

        hist = np.stack(self.history)
        k = np.unique(np.concatenate([np.arange(0, len(hist), every), [len(hist) - 1]]))
        times = start_time_s + k * self.params.time_step_s
        return {int(v): Trajectory(times, hist[k, i]) for i, v in enumerate(ids)}


# ------------------------------------------------------------------------------ DDR mapping
def holonomic_to_twist(velocity_m_s, theta_rad, offset_m: float = 0.01):
    """Body twist ``(v m/s, omega rad/s)`` that moves the point ``offset_m`` ahead of the axle at ``velocity_m_s``.

    For a point ``P = (x, y) + l (cos theta, sin theta)`` on a differential drive,
    ``P' = v (cos, sin) + omega l (-sin, cos)``, which inverts exactly to
    ``v = cos * vx + sin * vy`` and ``omega = (-sin * vx + cos * vy) / l``.
    Works element-wise (``velocity_m_s`` shape (N, 2), ``theta_rad`` shape (N,)).
    """
    if not (isinstance(offset_m, (int, float)) and math.isfinite(offset_m) and offset_m > 0):
        raise ValueError(f"offset_m must be a positive number of metres; got {offset_m!r}")
    vxy = np.asarray(velocity_m_s, float)
    th = np.asarray(theta_rad, float)
    c, s = np.cos(th), np.sin(th)
    v = c * vxy[..., 0] + s * vxy[..., 1]
    w = (-s * vxy[..., 0] + c * vxy[..., 1]) / offset_m
    return v, w


def velocities_to_thrusts(velocity_m_s, theta_rad, offset_m: float = 0.01, spec: VehicleSpec = MICRO_MVP,
                          cap: float = 0.7):
    """Wheel thrusts ``(left, right)`` (N,) for planar velocities of the control points.

    The twist of :func:`holonomic_to_twist` goes through
    :func:`mvp.vehicle.twist_to_thrusts`, which scales both wheels down together
    when either exceeds ``cap`` in magnitude (forward or backward): the point then
    moves slower but in the same direction.
    """
    v, w = holonomic_to_twist(velocity_m_s, theta_rad, offset_m)
    return twist_to_thrusts(v, w, spec, cap)


def control_points(xy_theta: np.ndarray, offset_m: float = 0.01) -> np.ndarray:
    """Positions (N, 2) of the points ``offset_m`` ahead of the axle for poses (N, 3)."""
    p = np.asarray(xy_theta, float)
    return p[:, :2] + offset_m * np.stack([np.cos(p[:, 2]), np.sin(p[:, 2])], axis=1)


@dataclass(frozen=True)
class GiveWay:
    """How :class:`OrcaController` breaks a deadlock against vehicles parked on their goals.

    Parameters
    ----------
    stuck_after_s : float
        A vehicle away from its goal whose distance to it has not shrunk by
        ``progress_m`` for this long is *stuck*, s (> 0).
    progress_m : float
        Progress that counts, m (> 0).
    stuck_beyond_m : float
        Only a vehicle farther than this from its goal can be stuck, m (> 0; nearer
        ones are parking, where camera noise alone stalls the distance).
    hold_s : float
        Vehicles give way to a stuck vehicle for this long after it was last found
        stuck, s (>= 0).
    settled_m : float
        Only vehicles this close to their own goals give way, m (>= 0).
    range_m : float
        ... and only those this close to the stuck vehicle, m (> 0).
    speed_fraction : float
        Speed of stepping aside, as a fraction of the top ORCA speed, in (0, 1].
    enabled : bool
        False turns giving way off.
    """

    stuck_after_s: float = 2.0
    progress_m: float = 0.01
    stuck_beyond_m: float = 0.05
    hold_s: float = 4.0
    settled_m: float = 0.15
    range_m: float = 0.3
    speed_fraction: float = 0.3
    enabled: bool = True

    def __post_init__(self) -> None:
        for name, lo, closed in (("stuck_after_s", 0.0, False), ("progress_m", 0.0, False),
                                 ("stuck_beyond_m", 0.0, False), ("hold_s", 0.0, True),
                                 ("settled_m", 0.0, True), ("range_m", 0.0, False)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and (v >= lo if closed else v > lo)):
                raise ValueError(f"GiveWay.{name} must be a finite number {'>=' if closed else '>'} {lo}; got {v!r}")
        if not (isinstance(self.speed_fraction, (int, float)) and 0 < self.speed_fraction <= 1):
            raise ValueError(f"GiveWay.speed_fraction must be in (0, 1]; got {self.speed_fraction!r}")


class _GiveWayState:
    """Per vehicle: the best distance to its goal so far, when it last improved, until when others give way."""

    def __init__(self, n: int) -> None:
        self.best = np.full(n, np.inf)
        self.since = np.zeros(n)
        self.until = np.full(n, -np.inf)

    def update(self, dist: np.ndarray, now: float, gw: GiveWay) -> np.ndarray:
        better = dist < self.best - gw.progress_m
        first = ~np.isfinite(self.best)
        self.since[better | first] = now
        self.best[better | first] = dist[better | first]
        far = dist > gw.stuck_beyond_m
        found = far & (now - self.since >= gw.stuck_after_s)
        self.until[found] = now + gw.hold_s
        # a stuck vehicle that moves on starts its count afresh from where it is
        self.best[found] = dist[found]
        self.since[found] = now
        return far & (now <= self.until)


def _make_way(pts: np.ndarray, goals: np.ndarray, dist: np.ndarray, pref: np.ndarray, stuck: np.ndarray,
              gw: GiveWay, params: OrcaParams) -> np.ndarray:
    """Preferred velocities with the settled vehicles near a stuck one stepping out of its line of travel."""
    if not stuck.any():
        return pref
    pref = pref.copy()
    push = np.zeros_like(pref)
    settled = (dist <= gw.settled_m) & ~stuck
    for i in np.flatnonzero(stuck):
        to = goals[i] - pts[i]
        u = to / max(float(np.hypot(*to)), 1e-9)
        rel = pts - pts[i]
        along = rel @ u
        near = settled & (np.hypot(rel[:, 0], rel[:, 1]) <= gw.range_m) & (along > -params.radius_m)
        near &= along < dist[i] + params.radius_m      # not beyond its goal
        for j in np.flatnonzero(near):
            side = rel[j] - along[j] * u                 # away from the stuck vehicle's line of travel
            n = float(np.hypot(*side))
            side = side / n if n > 1e-6 else np.array([-u[1], u[0]])
            push[j] += side
    mag = np.hypot(push[:, 0], push[:, 1])
    moving = mag > 0
    pref[moving] = push[moving] / mag[moving, None] * (gw.speed_fraction * params.max_speed_m_s)
    return pref


class OrcaController:
    """ORCA online on a differential-drive fleet: poses in, wheel thrusts out, once per control tick.

    Each tick the control points (``offset_m`` ahead of each axle) get ORCA
    velocities toward their goals (the previous tick's choices serve as the
    current velocities, as in RVO2), mapped to thrusts by
    :func:`velocities_to_thrusts`. Vehicles within ``goal_tolerance_m`` of their
    goal prefer to stand still but still give way to others.

    Parameters
    ----------
    goals_m : Mapping[int, array_like]
        ``{vehicle_id: (x, y)}`` goal of each vehicle's control point, metres.
    spec : VehicleSpec
    params : OrcaParams, optional
        Default: radius from :func:`control_point_radius_m` plus ``margin_m``,
        top speed ``speed_fraction`` of the vehicle's, time step ``1 / hz``.
    arena : Arena, optional
        Walls to keep off.
    obstacles : sequence of Obstacle
    offset_m : float
        Control point ahead of the axle, m.
    hz : float
        Control rate (sets the ORCA time step), Hz.
    margin_m : float
        Added to the footprint radius, m.
    speed_fraction, cap : float
        Top ORCA speed as a fraction of the vehicle's; wheel thrust cap.
    goal_tolerance_m : float
        Distance at which a vehicle counts as arrived, m.
    keep_right_rad, keep_right_m : float
        Farther than ``keep_right_m`` from its goal a vehicle's preferred velocity is
        turned ``keep_right_rad`` to the right (0 to disable): a symmetric crowd
        such as the circle swap then circulates instead of locking up.
    give_way : GiveWay or None
        How vehicles already at (or near) their goals step aside for a vehicle that
        has made no progress for a while (default :class:`GiveWay`; None disables it).
    wall_margin_m : float
        Extra clearance from walls and obstacles, m: the wheels cannot follow ORCA's
        velocities exactly, and a vehicle squeezed along a wall would graze it.

    Notes
    -----
    ORCA is purely local: a vehicle whose way to its goal is walled in by vehicles
    already parked on theirs (in the circle swap: the ring of arrived vehicles and
    the arena wall, when it came round the outside of the ring) stands still for
    ever, because parked vehicles have no reason to move and a vehicle that stands
    still asks nothing of them. :class:`GiveWay` detects such a vehicle (no progress
    toward its goal for ``stuck_after_s``) and, for ``hold_s`` afterwards, gives the
    parked vehicles near it and ahead of it a preferred velocity away from its line of
    travel; ORCA keeps everyone apart while they make room, and they return to their
    goals afterwards.
    """

    def __init__(self, goals_m, spec: VehicleSpec = MICRO_MVP, params: OrcaParams | None = None,
                 arena: Arena | None = None, obstacles: Sequence[Obstacle] = (), offset_m: float = 0.01,
                 hz: float = 30.0, margin_m: float = 0.002, speed_fraction: float = 0.5, cap: float = 0.7,
                 goal_tolerance_m: float = 0.01, keep_right_rad: float = 0.3, keep_right_m: float = 0.1,
                 give_way: GiveWay | None = GiveWay(), wall_margin_m: float = 0.005) -> None:
        self.ids = tuple(int(v) for v in goals_m)
        self.goals = np.array([np.asarray(goals_m[v], float).reshape(2) for v in self.ids])
        self.spec, self.arena, self.obstacles = spec, arena, tuple(obstacles)
        self.offset_m, self.cap, self.tol = float(offset_m), float(cap), float(goal_tolerance_m)
        self.keep_right_rad, self.keep_right_m = float(keep_right_rad), float(keep_right_m)
        if params is None:
            params = OrcaParams(time_step_s=1.0 / hz, radius_m=control_point_radius_m(spec, offset_m) + margin_m,
                                max_speed_m_s=speed_fraction * spec.max_speed_m_s)
        self.params = params
        self.velocity = np.zeros((len(self.ids), 2))
        self.last_pose = None
        if give_way is not None and not isinstance(give_way, GiveWay):
            raise TypeError(f"give_way must be a GiveWay or None; got {type(give_way).__name__}")
        self.give_way = GiveWay(enabled=False) if give_way is None else give_way
        if not (isinstance(wall_margin_m, (int, float)) and math.isfinite(wall_margin_m) and wall_margin_m >= 0):
            raise ValueError(f"wall_margin_m must be a finite number >= 0 metres; got {wall_margin_m!r}")
        self.wall_margin_m = float(wall_margin_m)
        self._way = _GiveWayState(len(self.ids))
        self._ticks = 0

    def __call__(self, poses, time_s: float | None = None) -> dict:
        """Thrusts ``{vehicle_id: (left, right)}`` for the poses seen now (missing vehicles keep their last pose)."""
        rows = []
        for k, v in enumerate(self.ids):
            p = poses.get(v) if hasattr(poses, "get") else poses[v]
            if p is None:
                rows.append(self.last_pose[k] if self.last_pose is not None else (np.nan, np.nan, np.nan))
            else:
                rows.append((p.x, p.y, p.theta))
        xyt = np.array(rows, dtype=float)
        if np.isnan(xyt).any():
            raise ValueError("a vehicle has never been seen: ORCA needs every vehicle's pose once")
        self.last_pose = xyt
        pts = control_points(xyt, self.offset_m)
        to = self.goals - pts
        d = np.hypot(to[:, 0], to[:, 1])
        p = self.params
        speed = np.minimum(p.max_speed_m_s, d / max(p.time_horizon_obst_s, p.time_step_s))
        straight = to * (speed / np.where(d > 0, d, 1.0))[:, None]
        pref = _keep_right(straight, d, self.keep_right_rad, self.keep_right_m)
        pref[d <= self.tol] = 0.0
        now = self._ticks * p.time_step_s if time_s is None else float(time_s)
        self._ticks += 1
        if self.give_way.enabled:
            stuck = self._way.update(d, now, self.give_way)
            # a stuck vehicle heads straight for its goal: the keep-right turn would press it into a wall
            pref[stuck] = straight[stuck]
            pref = _make_way(pts, self.goals, d, pref, stuck, self.give_way, p)
        vel = orca_velocities(pts, self.velocity, pref, p, arena=self.arena, obstacles=self.obstacles,
                              static_margin_m=self.wall_margin_m)
        self.velocity = vel
        left, right = velocities_to_thrusts(vel, xyt[:, 2], self.offset_m, self.spec, self.cap)
        left, right = np.atleast_1d(left), np.atleast_1d(right)
        # a vehicle at its goal has no preferred velocity but keeps its ORCA velocity: it gives way
        stop = (d <= self.tol) & (np.hypot(vel[:, 0], vel[:, 1]) < 1e-3) & (np.hypot(pref[:, 0], pref[:, 1]) == 0)
        return {v: ((0.0, 0.0) if stop[k] else (float(left[k]), float(right[k]))) for k, v in enumerate(self.ids)}
