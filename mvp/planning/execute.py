"""Driving planned trajectories on a fleet with the synchronized follower.

A grid plan can send a vehicle back the way it came (it steps aside to let
another pass, then returns). Such a *cusp* folds the path onto itself, and a
path follower that tracks progress along the path by the nearest point cannot
tell the way out from the way back. :func:`split_at_cusps` therefore cuts the
fleet's trajectories into *legs* at the instants when some vehicle arrives at a
cusp (all vehicles stand on nodes then), and :func:`follow_trajectories` follows
the legs one after another with a fresh :class:`mvp.control.sync.SyncFollower`
each, on the fleet clock.
"""

from __future__ import annotations

import math
from typing import Callable, Mapping, Sequence

import numpy as np

from ..control.trajectory import Trajectory

__all__ = ["cusp_times", "split_at_cusps", "LegFollower", "follow_trajectories"]


def cusp_times(traj: Trajectory, min_turn_rad: float = 2.5) -> list[float]:
    """Times at which ``traj`` arrives at a waypoint where it turns back by more than ``min_turn_rad``."""
    pts, times = traj.points_m, traj.times_s
    out = []
    last_dir, last_end_t = None, None
    for k in range(len(pts) - 1):
        d = pts[k + 1] - pts[k]
        if np.hypot(*d) <= 1e-12:
            continue
        if last_dir is not None:
            cos = float(np.dot(last_dir, d) / (np.hypot(*last_dir) * np.hypot(*d)))
            if math.acos(max(-1.0, min(1.0, cos))) > min_turn_rad:
                out.append(float(last_end_t))
        last_dir, last_end_t = d, times[k + 1]
    return out


def _tail(traj: Trajectory, t0: float, t1: float | None) -> Trajectory:
    """The part of ``traj`` between ``t0`` and ``t1`` (None: to the end), starting with its position at ``t0``."""
    times = traj.times_s
    keep = (times > t0) & (times < t1 if t1 is not None else True)
    ts = [t0] + times[keep].tolist()
    ps = [traj.position_at(t0)] + list(traj.points_m[keep])
    if t1 is not None:
        ts.append(t1)
        ps.append(traj.position_at(t1))
    if len(ts) == 1:
        ts.append(t0 + 1e-3)
        ps.append(ps[0])
    return Trajectory(np.asarray(ts), np.asarray(ps))


def split_at_cusps(trajectories: Mapping[int, Trajectory], cuts_s: Sequence[float] = ()) -> list[dict[int, Trajectory]]:
    """Cut the trajectories at every cusp of any of them; each leg is cusp-free for every vehicle.

    Parameters
    ----------
    trajectories : Mapping[int, Trajectory]
        ``{vehicle_id: trajectory}`` on the fleet clock.
    cuts_s : sequence of float
        More instants to cut at (fleet clock, seconds), e.g. the boundaries of a mission's
        phases; those outside the trajectories' span are ignored.

    Returns a list of ``{vehicle_id: Trajectory}``, in time order; consecutive legs
    meet at the cut instants (:func:`cut_times`).
    """
    cuts = cut_times(trajectories, cuts_s)
    if not cuts:
        return [dict(trajectories)]
    start = min(tr.start_time_s for tr in trajectories.values())
    bounds = [start] + cuts + [None]
    legs = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        legs.append({vid: _tail(tr, a, b) for vid, tr in trajectories.items()})
    return legs


def cut_times(trajectories: Mapping[int, Trajectory], cuts_s: Sequence[float] = ()) -> list[float]:
    """Where :func:`split_at_cusps` cuts: every cusp of any trajectory and ``cuts_s``, strictly inside
    the trajectories' span, sorted, without repeats (seconds)."""
    for t in cuts_s:
        if isinstance(t, bool) or not (isinstance(t, (int, float, np.floating)) and math.isfinite(t)):
            raise ValueError(f"cuts_s must hold finite times in seconds; got {t!r}")
    start = min(tr.start_time_s for tr in trajectories.values())
    end = max(tr.end_time_s for tr in trajectories.values())
    cusps = {t for tr in trajectories.values() for t in cusp_times(tr)}
    cuts = sorted(t for t in cusps | {float(t) for t in cuts_s} if start + 1e-6 < t < end - 1e-6)
    return [t for k, t in enumerate(cuts) if k == 0 or t - cuts[k - 1] > 1e-6]


class LegFollower:
    """Follow trajectories one tick at a time, a fresh follower for each leg (for ``LiveRunner`` or any loop).

    The trajectories are cut into legs (:func:`split_at_cusps`, at every cusp and at ``cuts_s``)
    and each leg gets its own controller, switched at the cut instants on the fleet clock, as
    :func:`follow_trajectories` does in its blocking loop. Cutting at a mission's phase
    boundaries makes the end of a phase the end of a path, so a vehicle that arrives off its
    point keeps closing in on it until the next phase starts.

    Parameters
    ----------
    trajectories : Mapping[int, Trajectory]
        ``{vehicle_id: trajectory}`` on the fleet clock, seconds.
    follower : callable
        ``follower(leg) -> controller`` for one leg ``{vehicle_id: Trajectory}``, e.g.
        ``lambda leg: SyncFollower(leg, spec=fleet.spec)``; a controller maps
        ``(poses, time_s)`` to commands.
    cuts_s : sequence of float
        More instants to start a new leg at (fleet clock, seconds).

    Attributes
    ----------
    legs : list of dict
    cuts : list of float
        The instants at which leg ``k + 1`` takes over from leg ``k``.
    leg : int
        The leg being followed.
    last : object
        The commands of the latest tick.
    """

    def __init__(self, trajectories: Mapping[int, Trajectory], follower: Callable, cuts_s: Sequence[float] = ()) -> None:
        if not isinstance(trajectories, Mapping) or not trajectories:
            raise ValueError("trajectories must be a non-empty mapping {vehicle_id: Trajectory}")
        self.end_time_s = max(tr.end_time_s for tr in trajectories.values())
        self.cuts = cut_times(trajectories, cuts_s)
        self.legs = split_at_cusps(trajectories, cuts_s)
        self._make = follower
        self.leg = 0
        self.follower = follower(self.legs[0])
        self.last = None

    def __call__(self, poses, time_s: float):
        """The commands at fleet time ``time_s`` (seconds) from the current leg's controller."""
        while self.leg < len(self.cuts) and time_s >= self.cuts[self.leg]:
            self.leg += 1
            self.follower = self._make(self.legs[self.leg])
        self.last = self.follower(poses, time_s)
        return self.last


def follow_trajectories(fleet, trajectories: Mapping[int, Trajectory], hz: float = 30.0, extra_s: float = 3.0,
                        follower: Callable | None = None, on_tick: Callable | None = None) -> float:
    """Drive ``fleet`` along ``trajectories`` (fleet-clock times) with the synchronized follower.

    Parameters
    ----------
    fleet : Fleet
        Anything with ``poses()``, ``drive(...)``, ``run(hz, seconds)`` and ``time`` (e.g. ``Fleet.sim``).
    trajectories : Mapping[int, Trajectory]
        ``{vehicle_id: trajectory}``, e.g. from :func:`mvp.planning.plan_trajectories`.
    hz : float
        Control rate, Hz.
    extra_s : float
        Time to keep controlling after the last trajectory ends (settling), seconds.
    follower : callable, optional
        ``follower(legs_trajectories) -> controller`` building the per-leg controller;
        default :class:`mvp.control.sync.SyncFollower` with the fleet's vehicle spec.
    on_tick : callable, optional
        Called as ``on_tick(fleet)`` after every control tick (e.g. to log errors).

    Returns
    -------
    float
        The fleet time when done, seconds.
    """
    from ..control.sync import SyncFollower

    if follower is None:
        follower = lambda trajs: SyncFollower(trajs, spec=fleet.spec)  # noqa: E731
    legs = LegFollower(trajectories, follower)
    seconds = legs.end_time_s + extra_s - fleet.time
    if seconds > 0:
        for _ in fleet.run(hz=hz, seconds=seconds):
            fleet.drive(legs(fleet.poses(), fleet.time))
            if on_tick is not None:
                on_tick(fleet)
    fleet.stop()
    return fleet.time
