"""From ORCA's planar velocities to a differential drive: control points ahead of the axle, twists, thrusts.

:func:`holonomic_to_twist` maps a planar velocity to the differential drive
through a point ``offset_m`` ahead of the axle (exact for that point), and
:func:`velocities_to_thrusts` saturates the wheels on both signs without
changing the direction the point moves in.
"""

from __future__ import annotations

import math

import numpy as np

from ..vehicle import MICRO_MVP, VehicleSpec, twist_to_thrusts

__all__ = ["control_point_radius_m", "holonomic_to_twist", "velocities_to_thrusts", "control_points"]


def control_point_radius_m(spec: VehicleSpec = MICRO_MVP, offset_m: float = 0.01) -> float:
    """Radius of the disc about the point ``offset_m`` ahead of the axle that holds the whole footprint, m."""
    return math.hypot(spec.length_m / 2 + abs(spec.axle_offset_m) + abs(offset_m), spec.width_m / 2)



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

