"""Per-vehicle pose filter: an extended Kalman filter on the differential-drive model.

State per vehicle ``[x, y, theta, v, omega]`` (metres, radians, m/s, rad/s).

* **Predict** along the exact DDR arc (:func:`mvp.vehicle.integrate_ddr`) at the
  state's twist; random-acceleration process noise on ``v`` and ``omega``. When
  the commanded wheel thrusts are known, their ideal twist
  (:func:`mvp.vehicle.thrusts_to_twist`) enters as a measurement of ``(v, omega)``
  whose spread covers real motors' gain mismatch and lag (the paper's future work).
* **Update** with a camera pose; an innovation outside the chi-square gate is an
  **outlier** and rejected, unless several arrive in a row (the vehicle was picked
  up and put down elsewhere): then the filter restarts at the new pose.
* **Dropouts** are bridged by prediction for at most ``max_bridge_s``; after that
  the vehicle is *lost*: no pose is reported until it is seen again. A vehicle that
  is not seen is never reported at its old pose.

All vehicles are filtered together as arrays, so fifty cost about what one does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..geometry import Pose, wrap_angle
from ..vehicle import MICRO_MVP, VehicleSpec, integrate_ddr, thrusts_to_twist

__all__ = ["FilterConfig", "FilterBank", "Estimate", "trusted_pose"]


def trusted_pose(x: float, y: float, theta: float) -> Pose:
    """A :class:`Pose` from values already checked to be finite floats (skips the per-field checks).

    For hot loops that build fifty poses per frame from arrays validated in bulk.
    """
    p = object.__new__(Pose)
    object.__setattr__(p, "x", x)
    object.__setattr__(p, "y", y)
    object.__setattr__(p, "theta", theta)
    return p


@dataclass(frozen=True)
class FilterConfig:
    """Noise levels and limits of the pose filter (SI units).

    Parameters
    ----------
    position_sigma_m, heading_sigma_rad : float
        Camera measurement noise (one standard deviation).
    accel_sigma_m_s2, angular_accel_sigma_rad_s2 : float
        Process noise: how hard a vehicle may accelerate and turn up between frames.
    command_v_sigma_m_s, command_omega_sigma_rad_s : float
        Spread of the real twist around the commanded thrusts' ideal twist.
    gate_chi2 : float
        Mahalanobis gate for a 3-dof innovation (16.27 = 99.9 %).
    reacquire_after : int
        Consecutive gated-out measurements after which the filter restarts at the new pose.
    max_bridge_s : float
        Longest dropout bridged by prediction, seconds.
    spec : VehicleSpec
        For the thrust-to-twist mapping.
    """

    position_sigma_m: float = 0.0008
    heading_sigma_rad: float = 0.006
    accel_sigma_m_s2: float = 0.5
    angular_accel_sigma_rad_s2: float = 6.0
    command_v_sigma_m_s: float = 0.03
    command_omega_sigma_rad_s: float = 0.8
    gate_chi2: float = 16.27
    reacquire_after: int = 3
    max_bridge_s: float = 0.25
    spec: VehicleSpec = MICRO_MVP

    def __post_init__(self) -> None:
        for name in (
            "position_sigma_m",
            "heading_sigma_rad",
            "accel_sigma_m_s2",
            "angular_accel_sigma_rad_s2",
            "command_v_sigma_m_s",
            "command_omega_sigma_rad_s",
            "gate_chi2",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"FilterConfig.{name} must be > 0; got {value!r}")
        if not (0 <= self.max_bridge_s <= 5):
            raise ValueError(f"FilterConfig.max_bridge_s must be in [0, 5] seconds; got {self.max_bridge_s!r}")
        if not (isinstance(self.reacquire_after, int) and self.reacquire_after >= 1):
            raise ValueError(f"FilterConfig.reacquire_after must be an int >= 1; got {self.reacquire_after!r}")


@dataclass(frozen=True)
class Estimate:
    """One vehicle's filtered state at a frame.

    ``pose`` is None when the vehicle is lost (not seen for longer than the bridge).
    ``seen`` is True only when this frame measured it (and the measurement passed the gate).
    """

    pose: Pose | None
    seen: bool
    bridged: bool
    age_s: float
    v_m_s: float
    omega_rad_s: float
    covariance: np.ndarray


class FilterBank:
    """EKFs for a fixed set of vehicles, updated together.

    Parameters
    ----------
    ids : sequence of int
        Vehicle ids, in the order of the arrays.
    config : FilterConfig
        Noise levels and limits.
    """

    def __init__(self, ids: Sequence[int], config: FilterConfig = FilterConfig()) -> None:
        self.config = config
        self.ids = tuple(int(i) for i in ids)
        self._row = {vid: k for k, vid in enumerate(self.ids)}
        n = len(self.ids)
        self.x = np.zeros((n, 5))
        self.P = np.tile(np.eye(5), (n, 1, 1))
        self.time_s = np.full(n, -np.inf)  # time the state refers to
        self.last_seen_s = np.full(n, -np.inf)
        self.active = np.zeros(n, bool)  # has a state (seen, or bridging)
        self.rejects = np.zeros(n, int)
        c = config
        self._R = np.diag([c.position_sigma_m**2, c.position_sigma_m**2, c.heading_sigma_rad**2])

    def row(self, vid: int) -> int:
        """Index of vehicle ``vid`` in the state arrays."""
        return self._row[int(vid)]

    # -- prediction --------------------------------------------------------
    def predicted(self, time_s: float, rows: np.ndarray | None = None) -> np.ndarray:
        """Predicted ``(x, y, theta)`` of the given rows at ``time_s`` without changing the state, (K, 3)."""
        rows = np.arange(len(self.ids)) if rows is None else rows
        x = self.x[rows]
        dt = np.clip(time_s - self.time_s[rows], 0.0, 1.0)
        nx, ny, nt = integrate_ddr(x[:, 0], x[:, 1], x[:, 2], x[:, 3], x[:, 4], dt)
        return np.stack([np.atleast_1d(nx), np.atleast_1d(ny), np.atleast_1d(nt)], axis=1)

    def predicted_state(self, time_s: float, commands: Mapping[int, tuple[float, float]] | None = None,
                        rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """What :meth:`predict` would make of the given rows (default: all), without changing the state.

        Returns the states ``(x, y, theta, v, omega)`` (K, 5), metres, radians, m/s, rad/s,
        and their covariances (K, 5, 5) at ``time_s``, with the commanded thrusts
        ``{vid: (left, right)}`` folded in.
        """
        rows = np.arange(len(self.ids)) if rows is None else np.asarray(rows)
        return self._propagate(rows, time_s, commands)

    def predict(self, time_s: float, commands: Mapping[int, tuple[float, float]] | None = None) -> None:
        """Advance every active filter to ``time_s``; fold in commanded thrusts ``{vid: (left, right)}``."""
        rows = np.flatnonzero(self.active)
        if rows.size == 0:
            return
        self.x[rows], self.P[rows] = self._propagate(rows, time_s, commands)
        self.time_s[rows] = time_s

    def _propagate(self, rows: np.ndarray, time_s: float, commands) -> tuple[np.ndarray, np.ndarray]:
        """States and covariances of ``rows`` carried to ``time_s`` along the exact arc, commands folded in."""
        c = self.config
        x, P = self.x[rows], self.P[rows]
        dt = np.clip(time_s - self.time_s[rows], 0.0, 1.0)
        v, w, th = x[:, 3], x[:, 4], x[:, 2]
        h = th + 0.5 * w * dt
        s = v * dt
        ch, sh = np.cos(h), np.sin(h)
        nx, ny, nt = integrate_ddr(x[:, 0], x[:, 1], th, v, w, dt)
        F = np.tile(np.eye(5), (rows.size, 1, 1))
        F[:, 0, 2] = -s * sh
        F[:, 0, 3] = dt * ch
        F[:, 0, 4] = -0.5 * s * dt * sh
        F[:, 1, 2] = s * ch
        F[:, 1, 3] = dt * sh
        F[:, 1, 4] = 0.5 * s * dt * ch
        F[:, 2, 4] = dt
        G = np.zeros((rows.size, 5, 2))
        G[:, 0, 0] = 0.5 * dt * dt * ch
        G[:, 1, 0] = 0.5 * dt * dt * sh
        G[:, 2, 1] = 0.5 * dt * dt
        G[:, 3, 0] = dt
        G[:, 4, 1] = dt
        q = np.diag([c.accel_sigma_m_s2**2, c.angular_accel_sigma_rad_s2**2])
        P = F @ P @ F.transpose(0, 2, 1) + G @ q @ G.transpose(0, 2, 1)
        x = np.stack([np.atleast_1d(nx), np.atleast_1d(ny), np.atleast_1d(nt), v, w], axis=1)
        if commands:
            for k, r in enumerate(rows):
                cmd = commands.get(self.ids[r])
                if cmd is None:
                    continue
                vc, wc = thrusts_to_twist(float(cmd[0]), float(cmd[1]), c.spec)
                x[k], P[k] = _twist_update(x[k], P[k], vc, wc, c)
        return x, P

    # -- measurement -------------------------------------------------------
    def update(self, time_s: float, measurements: Mapping[int, Sequence[float]]) -> set[int]:
        """Fold in measured poses ``{vid: (x, y, theta)}`` taken at ``time_s``; returns the accepted ids.

        Call :meth:`predict` for ``time_s`` first.
        """
        c = self.config
        pairs = [(self._row[int(v)], z) for v, z in measurements.items() if int(v) in self._row]
        if not pairs:
            return set()
        rows = np.array([r for r, _ in pairs])
        z = np.array([z for _, z in pairs], float).reshape(-1, 3)
        fresh = (~self.active[rows]) | (time_s - self.last_seen_s[rows] > c.max_bridge_s)
        x, P = self.x[rows], self.P[rows]
        y = z - x[:, :3]
        y[:, 2] = wrap_angle(y[:, 2])
        S = P[:, :3, :3] + self._R
        Si = np.linalg.inv(S)
        d2 = np.einsum("ni,nij,nj->n", y, Si, y)
        gated = (d2 > c.gate_chi2) & ~fresh
        self.rejects[rows[gated]] += 1
        restart = fresh | (gated & (self.rejects[rows] >= c.reacquire_after))
        good = ~gated & ~fresh
        if good.any():
            K = P[good][:, :, :3] @ Si[good]
            xg = x[good] + np.einsum("nij,nj->ni", K, y[good])
            xg[:, 2] = wrap_angle(xg[:, 2])
            Pg = P[good] - K @ P[good][:, :3, :]
            g = rows[good]
            self.x[g], self.P[g] = xg, 0.5 * (Pg + Pg.transpose(0, 2, 1))
            self.last_seen_s[g] = time_s
            self.rejects[g] = 0
        for k in np.flatnonzero(restart):
            self._start(int(rows[k]), time_s, z[k])
        ok = good | restart
        return {self.ids[r] for r in rows[ok]}

    def _start(self, r: int, time_s: float, z: np.ndarray) -> None:
        c = self.config
        self.x[r] = [z[0], z[1], wrap_angle(z[2]), 0.0, 0.0]
        self.P[r] = np.diag([c.position_sigma_m**2, c.position_sigma_m**2, c.heading_sigma_rad**2, 0.2**2, 4.0**2])
        self.time_s[r] = time_s
        self.last_seen_s[r] = time_s
        self.active[r] = True
        self.rejects[r] = 0

    def expire(self, time_s: float) -> None:
        """Drop the state of vehicles unseen for longer than ``max_bridge_s`` (they are lost)."""
        lost = self.active & (time_s - self.last_seen_s > self.config.max_bridge_s)
        self.active[lost] = False

    def estimates(self, vids: Sequence[int], time_s: float, accepted: set[int]) -> dict[int, Estimate]:
        """:meth:`estimate` for many vehicles at once (``accepted``: the ids measured in this frame)."""
        if not vids:
            return {}
        rows = np.array([self._row[int(v)] for v in vids])
        x = self.x[rows]
        theta = wrap_angle(x[:, 2])
        ok = self.active[rows] & np.all(np.isfinite(x[:, :3]), axis=1)
        last = self.last_seen_s[rows]
        age = np.where(np.isfinite(last), time_s - last, np.inf).tolist()
        xs, ys, ts, vs, ws = x[:, 0].tolist(), x[:, 1].tolist(), np.atleast_1d(theta).tolist(), x[:, 3].tolist(), x[:, 4].tolist()
        P = self.P[rows, :3, :3]
        nan3 = np.full((3, 3), np.nan)
        out = {}
        for k, vid in enumerate(vids):
            if ok[k]:
                seen = vid in accepted
                out[vid] = Estimate(trusted_pose(xs[k], ys[k], ts[k]), seen, not seen, age[k], vs[k], ws[k], P[k])
            else:
                out[vid] = Estimate(None, False, False, age[k], math.nan, math.nan, nan3)
        return out

    def estimate(self, vid: int, time_s: float, seen: bool) -> Estimate:
        """The reported state of vehicle ``vid`` at ``time_s`` (call after predict/update/expire)."""
        r = self._row[int(vid)]
        age = float(time_s - self.last_seen_s[r]) if np.isfinite(self.last_seen_s[r]) else math.inf
        if not self.active[r]:
            return Estimate(None, False, False, age, math.nan, math.nan, np.full((3, 3), np.nan))
        x = self.x[r]
        return Estimate(Pose(float(x[0]), float(x[1]), float(wrap_angle(x[2]))), bool(seen), not seen, age, float(x[3]), float(x[4]), self.P[r, :3, :3].copy())


def _twist_update(x: np.ndarray, P: np.ndarray, vc: float, wc: float, c: FilterConfig):
    """Kalman update of ``(v, omega)`` with the commanded twist as a measurement."""
    R = np.diag([c.command_v_sigma_m_s**2, c.command_omega_sigma_rad_s**2])
    y = np.array([vc - x[3], wc - x[4]])
    S = P[3:, 3:] + R
    K = P[:, 3:] @ np.linalg.inv(S)
    x = x + K @ y
    H = np.zeros((2, 5))
    H[0, 3] = H[1, 4] = 1.0
    P = (np.eye(5) - K @ H) @ P
    return x, 0.5 * (P + P.T)
