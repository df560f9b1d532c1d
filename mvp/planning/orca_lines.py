"""ORCA's half-planes: settings, neighbour search, one half-plane per neighbour, walls and static obstacles.

The half-planes follow RVO2's ``Agent::computeNewVelocity`` (van den Berg, Guy,
Lin and Manocha, "Reciprocal n-body collision avoidance", 2011), built for all
agents at once in numpy. A half-plane is a point and a unit direction; the
allowed velocities lie to the left of the direction. The linear programs that
pick a velocity inside them are in :mod:`mvp.planning.orca_lp` (numpy reference)
and :mod:`mvp.planning.orca_kernel` (compiled).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..arena import Arena
from .obstacles import Obstacle

__all__ = ["OrcaParams", "static_lines"]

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

