"""Deadlock breaking for :class:`mvp.planning.orca.OrcaController`: parked vehicles step aside for a stuck one."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .orca_lines import OrcaParams

__all__ = ["GiveWay"]


@dataclass(frozen=True)
class GiveWay:
    """How :class:`~mvp.planning.orca.OrcaController` breaks a deadlock against vehicles parked on their goals.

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

