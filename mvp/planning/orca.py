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

The module is split along its jobs:

- :mod:`.orca_lines`: :class:`OrcaParams`, the neighbour search and the
  half-planes (steps 1 and 2, numpy, all agents at once);
- :mod:`.orca_lp`: the linear programs in numpy, vectorized over agents (the
  readable reference), and :mod:`.orca_kernel`: the same programs compiled with
  numba, one agent after another as RVO2 runs them (used when numba is
  installed; the tests hold the two to the same velocities and both to RVO2);
- :mod:`.orca_ddr`: control points, planar velocity to twist and thrusts;
- :mod:`.orca_giveway`: :class:`GiveWay`, the deadlock breaker of :class:`OrcaController`;
- here: :func:`orca_velocities`, the offline :class:`OrcaSim` and the online
  :class:`OrcaController` (vehicles parked on their goals step aside for a vehicle
  that has stopped making progress).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..arena import Arena
from ..vehicle import MICRO_MVP, VehicleSpec
from .obstacles import Obstacle
from .orca_ddr import control_point_radius_m, control_points, holonomic_to_twist, velocities_to_thrusts
from .orca_giveway import GiveWay, _GiveWayState, _make_way  # noqa: F401 (the private names: tests import them here)
from .orca_kernel import HAVE_NUMBA, solve_lines
from .orca_lines import OrcaParams, _agent_lines, _neighbours, static_lines
from .orca_lp import _lp2, solve_lines_numpy  # noqa: F401 (_lp2: tests import it here)

__all__ = ["OrcaParams", "GiveWay", "orca_velocities", "OrcaSim", "OrcaController", "holonomic_to_twist",
           "velocities_to_thrusts", "control_points", "control_point_radius_m", "static_lines"]

# the linear programs: compiled where numba is installed, else the numpy reference (same results)
_solve_lines = solve_lines if HAVE_NUMBA else solve_lines_numpy


def orca_velocities(positions_m, velocities_m_s, pref_velocities_m_s, params: OrcaParams = OrcaParams(),
                    radii_m=None, max_speeds_m_s=None, arena: Arena | None = None,
                    obstacles: Sequence[Obstacle] = (), static_margin_m: float = 0.0) -> np.ndarray:
    """New collision-avoiding velocities for ``N`` disc agents (one ORCA step, no position update).

    The half-planes are built in numpy for all agents at once; the linear programs
    run compiled (:mod:`mvp.planning.orca_kernel`) where numba is installed, else in
    numpy (:mod:`mvp.planning.orca_lp`), with the same results.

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
    point, direc, mask, num_obst = _half_planes(pos, vel, radius, params, arena, obstacles, static_margin_m)
    return _solve_lines(point, direc, mask, num_obst, np.ascontiguousarray(vmax), np.ascontiguousarray(pref))


def _half_planes(pos, vel, radius, params, arena, obstacles, static_margin_m):
    """Every agent's half-planes ``(point, direction (N, L, 2), valid (N, L), num_obst)``, static ones first."""
    n = len(pos)
    idx, valid = _neighbours(pos, params)
    a_point, a_dir = _agent_lines(pos, vel, radius, idx, valid, params)
    s_point, s_dir = static_lines(pos, radius + float(static_margin_m), params, arena, obstacles)
    num_obst = s_point.shape[1]
    if not num_obst:
        return a_point, a_dir, valid, 0
    point = np.concatenate([s_point, a_point], axis=1)
    direc = np.concatenate([s_dir, a_dir], axis=1)
    mask = np.concatenate([np.ones((n, num_obst), bool), valid], axis=1)
    return point, direc, mask, num_obst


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
