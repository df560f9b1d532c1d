"""Self-checks of lab 09 (state estimation with an EKF).

The lab's filter has the state ``[x, y, theta, v, omega]`` (metres, radians, m/s, rad/s).

Exercise 1: ``ekf_predict(state, dt_s) -> (mean, F)``, the constant-twist arc of the DDR model and its
5x5 Jacobian.
Exercise 2: ``ekf_update(state, P, z, R) -> (state, P)``, the Kalman update with a camera pose
``z = (x, y, theta)`` and a wrapped heading innovation.
Exercise 3: ``ekf_tick(ekf, thrusts, z, t_z, t_now) -> (pose, covariance)``, one control tick: fold in
a camera pose taken at ``t_z`` (or none, in a dropout) and report the estimate at ``t_now``.

Ground truth: :func:`mvp.vehicle.integrate_ddr` and central differences of it (exercise 1), the
information form of the Kalman update (exercise 2, an algebraically independent route), and the
simulator's true poses with the library's :class:`mvp.tracking.FilterBank` on the same camera frames
(exercise 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...fleet import Fleet
from ...geometry import Pose, wrap_angle
from ...tracking.filter import FilterBank, FilterConfig
from ...vehicle import integrate_ddr
from . import call_student, fail, passed, require_pair

__all__ = ["reference_predict", "midpoint_jacobian", "numerical_jacobian", "reference_update", "LibraryFilter", "Tick", "loop_thrusts", "record_drive",
           "pose_errors", "check_ekf_predict", "check_ekf_update", "check_ekf_tick"]

EX1 = "Exercise 1 (ekf_predict)"
EX2 = "Exercise 2 (ekf_update)"
EX3 = "Exercise 3 (ekf_tick)"

_STATE_NAMES = ("x", "y", "theta", "v", "omega")


# ------------------------------------------------------------------------------------------------ references
def reference_predict(state, dt_s: float) -> np.ndarray:
    """The predicted mean: the pose moved along the exact DDR arc at the state's twist, the twist kept."""
    x, y, th, v, w = (float(s) for s in state)
    nx, ny, nt = integrate_ddr(x, y, th, v, w, dt_s)
    return np.array([nx, ny, nt, v, w])


def midpoint_jacobian(state, dt_s: float) -> np.ndarray:
    """The lab's Jacobian of the arc: exact in theta and v, the omega column without terms of order (omega dt)^2."""
    x, y, th, v, w = (float(s) for s in state)
    nx, ny, _ = integrate_ddr(x, y, th, v, w, dt_s)
    h = th + 0.5 * w * dt_s
    F = np.eye(5)
    F[0, 2], F[1, 2] = -(ny - y), nx - x
    F[0, 3], F[1, 3] = dt_s * math.cos(h), dt_s * math.sin(h)
    F[0, 4], F[1, 4] = -0.5 * dt_s * (ny - y), 0.5 * dt_s * (nx - x)
    F[2, 4] = dt_s
    return F


def numerical_jacobian(fun, state, eps: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of ``fun`` (5-vector to 5-vector) at ``state``; heading differences wrapped."""
    state = np.asarray(state, float)
    J = np.zeros((5, 5))
    for j in range(5):
        step = np.zeros(5)
        step[j] = eps
        d = fun(state + step) - fun(state - step)
        d[2] = wrap_angle(d[2])
        J[:, j] = d / (2 * eps)
    return J


def reference_update(state, P, z, R) -> tuple[np.ndarray, np.ndarray]:
    """Kalman update with ``H = [I3 0]``, in information form: ``P+ = (P^-1 + H^T R^-1 H)^-1``."""
    state, P, R = np.asarray(state, float), np.asarray(P, float), np.asarray(R, float)
    H = np.hstack([np.eye(3), np.zeros((3, 2))])
    Ri = np.linalg.inv(R)
    P_new = np.linalg.inv(np.linalg.inv(P) + H.T @ Ri @ H)
    innovation = np.asarray(z, float) - state[:3]
    innovation[2] = wrap_angle(innovation[2])
    new = state + P_new @ H.T @ Ri @ innovation
    new[2] = wrap_angle(new[2])
    return new, P_new


class LibraryFilter:
    """The library's :class:`~mvp.tracking.FilterBank` for one vehicle, behind the interface ``ekf_tick`` uses.

    Attributes and methods are those of the lab's ``PoseEKF``: ``time_s`` (time the state refers to, s),
    ``predict_to(t_s, thrusts)``, ``correct(z)`` and ``predicted(t_s, thrusts) -> (state, P)``.

    Parameters
    ----------
    z : sequence of float
        First camera pose ``(x, y, theta)``, metres and radians.
    t_s : float
        Its capture time, seconds.
    config : FilterConfig
    """

    def __init__(self, z, t_s: float, config: FilterConfig = FilterConfig()) -> None:
        self.bank = FilterBank([1], config)
        self.bank.update(float(t_s), {1: tuple(float(c) for c in z)})

    @property
    def time_s(self) -> float:
        """Time the state refers to, seconds."""
        return float(self.bank.time_s[0])

    @property
    def state(self) -> np.ndarray:
        """``[x, y, theta, v, omega]``."""
        return self.bank.x[0].copy()

    @property
    def P(self) -> np.ndarray:
        """The state's 5x5 covariance."""
        return self.bank.P[0].copy()

    def predict_to(self, t_s: float, thrusts) -> None:
        """Advance the state to ``t_s`` seconds, the wheels commanded ``thrusts = (left, right)``."""
        self.bank.predict(float(t_s), None if thrusts is None else {1: tuple(thrusts)})

    def correct(self, z) -> None:
        """Fold in a camera pose taken at :attr:`time_s`."""
        self.bank.update(self.time_s, {1: tuple(float(c) for c in z)})

    def predicted(self, t_s: float, thrusts) -> tuple[np.ndarray, np.ndarray]:
        """``(state, P)`` predicted to ``t_s`` without changing the filter."""
        x, P = self.bank.predicted_state(float(t_s), None if thrusts is None else {1: tuple(thrusts)})
        return x[0], P[0]


@dataclass(frozen=True)
class Tick:
    """One control tick of a recorded drive.

    Attributes
    ----------
    t_now : float
        Fleet time of the tick, seconds.
    thrusts : tuple of float
        The wheel thrusts held since the previous tick (left, right).
    z : tuple of float or None
        The camera pose of vehicle 1 delivered at this tick, or None (a dropout).
    t_z : float or None
        Capture time of ``z``, seconds (one camera frame before ``t_now``).
    truth : Pose
        The true pose at ``t_now``.
    """

    t_now: float
    thrusts: tuple[float, float]
    z: tuple[float, float, float] | None
    t_z: float | None
    truth: Pose


def loop_thrusts(t_s: float) -> tuple[float, float]:
    """The drive of the exercise 3 check: loops to the left at a varying speed and curvature."""
    s = 0.42 + 0.12 * math.sin(0.6 * t_s)
    k = 0.10 + 0.06 * math.sin(0.9 * t_s + 1.0)
    return (s - k, s + k)


def record_drive(thrusts_of, seconds: float, seed: int = 11, start: Pose = Pose(0.75, 0.45, 2.5),
                 blackout_s: tuple[float, float] | None = None, hz: float = 30.0) -> list[Tick]:
    """Drive one simulated vehicle open loop with ``thrusts_of(t) -> (left, right)`` and record each tick.

    ``blackout_s = (start, end)`` hides the vehicle from the camera over that window of fleet time
    (a long dropout, as when a hand covers the tag).
    """
    ticks = []
    held = (0.0, 0.0)
    with Fleet.sim(1, seed=seed, start={1: start}) as fleet:
        for _ in fleet.run(hz=hz, seconds=seconds):
            now = fleet.time
            poses = fleet.poses()
            hidden = blackout_s is not None and blackout_s[0] <= now < blackout_s[1]
            seen = 1 in poses and not hidden
            z = tuple(poses[1]) if seen else None
            ticks.append(Tick(now, held, z, poses.stamps[1] if seen else None, fleet.true_poses()[1]))
            held = tuple(float(u) for u in thrusts_of(now))
            fleet.drive({1: held})
    return ticks


def pose_errors(truth: Pose, estimate) -> np.ndarray:
    """``truth - estimate`` as ``(dx m, dy m, dtheta rad)``, the heading difference wrapped."""
    return np.array([truth.x - estimate[0], truth.y - estimate[1], wrap_angle(truth.theta - estimate[2])])


def _rms(errors: np.ndarray) -> tuple[float, float]:
    """(position RMS in mm, heading RMS in degrees) of an (K, 3) array of errors."""
    return (1000 * math.sqrt(np.mean(errors[:, 0] ** 2 + errors[:, 1] ** 2)),
            math.degrees(math.sqrt(np.mean(errors[:, 2] ** 2))))


def _vector(exercise: str, value, n: int, what: str, hint: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        fail(exercise, f"{what} should be {n} numbers, got {type(value).__name__} {value!r:.60}", hint)
    if a.shape != (n,):
        fail(exercise, f"{what} should have shape ({n},), got shape {a.shape}", hint)
    if not np.all(np.isfinite(a)):
        fail(exercise, f"{what} holds NaN or infinity: {np.round(a, 4)}", "look for a division by zero")
    return a


def _matrix(exercise: str, value, n: int, what: str, hint: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        fail(exercise, f"{what} should be a {n}x{n} matrix, got {type(value).__name__}", hint)
    if a.shape != (n, n):
        fail(exercise, f"{what} should have shape ({n}, {n}), got shape {a.shape}", hint)
    if not np.all(np.isfinite(a)):
        fail(exercise, f"{what} holds NaN or infinity", "look for a division by zero")
    return a


# ------------------------------------------------------------------------------------------------ exercise 1
def _ex1_cases():
    rng = np.random.default_rng(9)
    cases = [((0.5, 0.4, 0.0, 0.1, 0.0), 1 / 60),        # straight ahead
             ((0.5, 0.4, 1.0, 0.08, 2.0), 1 / 60),       # turning left
             ((0.2, 0.7, 3.1, 0.1, 1.5), 0.05),          # heading crosses +pi
             ((1.0, 0.3, -2.0, -0.05, -3.0), 0.1),       # reversing, turning right
             ((0.6, 0.6, 0.7, 0.0, 4.0), 1 / 30)]        # spinning on the spot
    for _ in range(5):
        state = (*rng.uniform(0.1, 1.4, 2), rng.uniform(-math.pi, math.pi), rng.uniform(-0.15, 0.15),
                 rng.uniform(-4, 4))
        cases.append((state, float(rng.choice([1 / 60, 1 / 30, 0.05]))))
    return cases


def check_ekf_predict(f) -> None:
    """Check ``f(state, dt_s) -> (mean, F)`` against :func:`integrate_ddr` and central differences of it."""
    shape_hint = "end ekf_predict with `return mean, F`: mean has 5 entries, F is 5x5"
    for state, dt in _ex1_cases():
        s = np.array(state, float)
        out = call_student(EX1, f, "ekf_predict", s.copy(), dt)
        if not (isinstance(out, (tuple, list)) and len(out) == 2):
            fail(EX1, f"ekf_predict should return the pair (mean, F), got {type(out).__name__}", shape_hint)
        mean = _vector(EX1, out[0], 5, "the predicted mean", shape_hint)
        F = _matrix(EX1, out[1], 5, "the Jacobian F", shape_hint)
        want = reference_predict(s, dt)
        where = f"for state {np.round(s, 3).tolist()} and dt = {dt:.4f} s"
        d = mean - want
        d[2] = wrap_angle(d[2])
        if not np.allclose(d, 0.0, atol=1e-9):
            k = int(np.argmax(np.abs(d)))
            hint = ("move the pose along the arc: x, y, theta = integrate_ddr(x, y, theta, v, omega, dt_s); "
                    "v and omega stay as they are (the twist is constant over the step)")
            if k >= 3:
                hint = "the twist (v, omega) is constant in the prediction: copy it to the mean unchanged"
            elif np.allclose(mean[:2], s[:2] + dt * s[3] * np.array([math.cos(s[2]), math.sin(s[2])]), atol=1e-9):
                hint = ("that is an Euler step along the old heading; the exact arc moves along theta + omega dt / 2 "
                        "(use integrate_ddr)")
            fail(EX1, f"{where}: the mean's {_STATE_NAMES[k]} is {mean[k]:.6f}, expected {want[k]:.6f}", hint)
        if not -math.pi <= mean[2] < math.pi + 1e-12:
            fail(EX1, f"{where}: the predicted heading {mean[2]:.4f} rad is outside [-pi, pi)",
                 "wrap it: theta = mvp.geometry.wrap_angle(theta) (integrate_ddr already does)")
        want_F = numerical_jacobian(lambda q: reference_predict(q, dt), s)
        # each entry must match the numerical Jacobian, or the lab's form that drops terms of order (omega dt)^2
        tol = 1e-8 + 1e-3 * np.abs(want_F)
        bad = (np.abs(F - want_F) > tol) & (np.abs(F - midpoint_jacobian(s, dt)) > tol)
        if bad.any():
            i, j = (int(a) for a in np.argwhere(bad)[0])
            entry = f"dF[{i}, {j}] = d {_STATE_NAMES[i]}' / d {_STATE_NAMES[j]}"
            hint = ("differentiate the arc: with (dx, dy) = (x' - x, y' - y), d x'/d theta = -dy and "
                    "d y'/d theta = +dx; d x'/d v = dt cos(theta + omega dt/2); d theta'/d omega = dt")
            if math.isclose(F[i, j], -want_F[i, j], rel_tol=0.02) and abs(want_F[i, j]) > 1e-9:
                hint = "right size, wrong sign: turning the start heading left moves the end point to the left"
            elif abs(want_F[i, j]) > 1e-9 and abs(F[i, j]) < 1e-12:
                hint = f"this entry is missing (it is {want_F[i, j]:.6f}, not 0): the {_STATE_NAMES[j]} of the state moves {_STATE_NAMES[i]}"
            elif i == j:
                hint = "the diagonal of F is 1: each state variable carries over to itself"
            fail(EX1, f"{where}: {entry} is {F[i, j]:.6f}, expected {want_F[i, j]:.6f} (numerical differentiation)",
                 hint)
    passed(EX1, f"Your mean follows integrate_ddr and your F matches numerical differentiation on "
                f"{len(_ex1_cases())} cases.")


# ------------------------------------------------------------------------------------------------ exercise 2
def _random_covariance(rng) -> np.ndarray:
    scales = np.array([0.002, 0.002, 0.01, 0.05, 0.5])
    A = rng.normal(size=(5, 5)) * scales[:, None]
    return A @ A.T + np.diag((0.3 * scales) ** 2)


def _ex2_cases():
    rng = np.random.default_rng(21)
    R = np.diag([0.001 ** 2, 0.001 ** 2, 0.005 ** 2])
    cases = []
    for k in range(5):
        state = np.array([*rng.uniform(0.1, 1.4, 2), rng.uniform(-3, 3), rng.uniform(-0.1, 0.1), rng.uniform(-2, 2)])
        P = _random_covariance(rng)
        z = state[:3] + rng.normal(size=3) * [0.002, 0.002, 0.01]
        z[2] = wrap_angle(z[2])
        cases.append((state, P, z, R * (1 + k)))
    # across +-pi: the filter says 3.12 rad, the camera -3.13 rad (0.033 rad apart, not 6.25)
    P = np.diag([0.002 ** 2, 0.002 ** 2, 0.02 ** 2, 0.05 ** 2, 0.5 ** 2])
    cases.append((np.array([0.7, 0.4, 3.12, 0.08, 1.0]), P, np.array([0.701, 0.399, -3.13]), R))
    cases.append((np.array([0.3, 0.5, -3.13, 0.05, -1.0]), P, np.array([0.301, 0.5, 3.135]), R))
    return cases


def check_ekf_update(f) -> None:
    """Check ``f(state, P, z, R) -> (state, P)`` against the information form, including headings across +-pi."""
    shape_hint = "end ekf_update with `return state, P`: state has 5 entries, P is 5x5"
    for state, P, z, R in _ex2_cases():
        out = call_student(EX2, f, "ekf_update", state.copy(), P.copy(), z.copy(), R.copy())
        if not (isinstance(out, (tuple, list)) and len(out) == 2):
            fail(EX2, f"ekf_update should return the pair (state, P), got {type(out).__name__}", shape_hint)
        got = _vector(EX2, out[0], 5, "the updated state", shape_hint)
        got_P = _matrix(EX2, out[1], 5, "the updated P", shape_hint)
        want, want_P = reference_update(state, P, z, R)
        where = f"for theta = {state[2]:.3f} rad and a camera heading {z[2]:.3f} rad"
        d = got - want
        d[2] = wrap_angle(d[2])
        tol = np.array([1e-6, 1e-6, 1e-5, 1e-4, 1e-3])
        if np.any(np.abs(d) > tol):
            k = int(np.argmax(np.abs(d) / tol))
            hint = "y = z - state[:3] (heading wrapped), S = P[:3, :3] + R, K = P[:, :3] @ inv(S), state + K @ y"
            raw = z[2] - state[2]
            if abs(raw - wrap_angle(raw)) > 1:
                unwrapped_y = z - state[:3]
                K = P[:, :3] @ np.linalg.inv(P[:3, :3] + R)
                if np.allclose(got, state + K @ unwrapped_y, atol=1e-6) or abs(d[2]) > 0.5:
                    hint = (f"wrap the heading innovation: z_theta - theta = {raw:.3f} rad is really "
                            f"{wrap_angle(raw):.3f} rad (mvp.geometry.wrap_angle)")
            elif np.allclose(got, state, rtol=0.0, atol=1e-15):
                hint = "the state did not change: add the correction K @ y"
            fail(EX2, f"{where}: the updated {_STATE_NAMES[k]} is {got[k]:.6f}, expected {want[k]:.6f}", hint)
        if not -math.pi <= got[2] < math.pi + 1e-12:
            fail(EX2, f"{where}: the updated heading {got[2]:.4f} rad is outside [-pi, pi)",
                 "wrap the new heading too: state[2] = wrap_angle(state[2])")
        if not np.allclose(got_P, want_P, rtol=1e-4, atol=1e-4 * np.abs(want_P).max()):
            hint = "P_new = P - K @ P[:3, :] (that is (I - K H) P with H = [I3 0])"
            if np.allclose(got_P, P, rtol=1e-9):
                hint = "P did not change: a measurement makes the filter surer, P_new = P - K @ P[:3, :]"
            elif np.allclose(got_P, P + (P - want_P), rtol=1e-4, atol=1e-12):
                hint = "wrong sign: the measurement shrinks P, P_new = P - K @ P[:3, :]"
            fail(EX2, f"{where}: the updated P differs from the Kalman update (its variance of x is "
                      f"{got_P[0, 0]:.3e}, expected {want_P[0, 0]:.3e} m^2)", hint)
    passed(EX2, f"Your update matches the information form on {len(_ex2_cases())} cases, across +-pi too.")


# ------------------------------------------------------------------------------------------------ exercise 3
BLACKOUT_S = (4.0, 4.3)
"""The camera is blinded over this window of the exercise 3 drive (a 0.3 s dropout)."""


def _replay(exercise: str, f, make_filter, ticks: list[Tick], student: bool = True):
    """Run ``f`` (the student's tick, or the reference) over the recorded ticks; (K, 3) errors and rows used."""
    filt, errors, rows = None, [], []
    for k, tick in enumerate(ticks):
        z = tick.z
        if filt is None:
            if z is None:
                continue
            filt = make_filter(z, tick.t_z)
            z = None   # the first pose started the filter
        args = (filt, tick.thrusts, z, tick.t_z if z is not None else None, tick.t_now)
        out = call_student(exercise, f, "ekf_tick", *args) if student else f(*args)
        when = f"at t = {tick.t_now:.2f} s" + (" (the camera did not see the vehicle)" if z is None else "")
        hint = "return the estimate at t_now: `state, P = ekf.predicted(t_now, thrusts); return state[:3], P[:3, :3]`"
        if out is None:
            if z is None:
                hint = "in a dropout there is no z: skip the update, but still predict and return the estimate"
            fail(exercise, f"{when} ekf_tick returned None", hint)
        if not (isinstance(out, (tuple, list)) and len(out) == 2):
            fail(exercise, f"{when} ekf_tick should return the pair (pose, covariance), got {type(out).__name__}", hint)
        pose = _vector(exercise, out[0], 3, f"{when} the pose", hint)
        _matrix(exercise, out[1], 3, f"{when} the covariance", hint)
        errors.append(pose_errors(tick.truth, pose))
        rows.append(k)
    return np.array(errors), rows


def check_ekf_tick(f, make_filter=None, seconds: float = 8.0) -> None:
    """Run ``f(ekf, thrusts, z, t_z, t_now)`` on a simulated drive with camera noise, latency and a 0.3 s dropout.

    Parameters
    ----------
    f : callable
        The student's ``ekf_tick``.
    make_filter : callable, optional
        ``make_filter(z, t_s)`` builds the filter ``f`` drives (the lab's ``PoseEKF``); by default the
        library's filter (:class:`LibraryFilter`).
    seconds : float
        Length of the drive, seconds of fleet time.

    The estimate must beat the raw camera poses against ground truth, come close to the same filter
    driven the right way and to the library's ``FilterBank``, and bridge the dropout.
    """
    ticks = record_drive(loop_thrusts, seconds, blackout_s=BLACKOUT_S)
    make = LibraryFilter if make_filter is None else make_filter
    if make_filter is not None:
        _probe_filter(make_filter, ticks)
    errors, rows = _replay(EX3, f, make, ticks)
    raw = np.array([pose_errors(t.truth, t.z) for t in ticks if t.z is not None])
    ref_errors, _ = _replay(EX3, _reference_tick, make, ticks, student=False)
    lib_errors, _ = _replay(EX3, _reference_tick, LibraryFilter, ticks, student=False)
    mine, raw_rms, ref_rms, lib_rms = _rms(errors), _rms(raw), _rms(ref_errors), _rms(lib_errors)
    summary = (f"your filter {mine[0]:.2f} mm / {mine[1]:.2f} deg RMS, the camera {raw_rms[0]:.2f} mm / "
               f"{raw_rms[1]:.2f} deg, the library's FilterBank {lib_rms[0]:.2f} mm / {lib_rms[1]:.2f} deg")
    # 1. the dropout is bridged
    blind = [i for i, k in enumerate(rows) if BLACKOUT_S[0] <= ticks[k].t_now < BLACKOUT_S[1]]
    worst_mm = 1000 * float(np.max(np.hypot(errors[blind, 0], errors[blind, 1])))
    if worst_mm > 6.0:
        fail(EX3, f"during the {BLACKOUT_S[1] - BLACKOUT_S[0]:.1f} s dropout your estimate drifted {worst_mm:.1f} mm "
                  "from the truth", "with no camera pose, keep predicting with the model: ekf.predicted(t_now, thrusts)")
    # 2. the filter driven the right way: the student's tick must do as well as the reference tick on the same filter
    if mine[0] > 1.2 * ref_rms[0] + 0.05 or mine[1] > 1.2 * ref_rms[1] + 0.02:
        hint = ("predict the filter to the capture time t_z before correcting with z, then report the prediction "
                "to t_now")
        lag = _along_track_lag_mm(errors, rows, ticks)
        if 0.85 * raw_rms[0] <= mine[0] <= 1.15 * raw_rms[0]:
            hint = "that is about the raw camera's error: return the filter's estimate, not the measurement z"
        elif lag > 0.5:
            hint = (f"your estimate trails the vehicle by {lag:.1f} mm on average: z was taken at t_z, one frame "
                    "before t_now; report ekf.predicted(t_now, thrusts), not the state at t_z")
        fail(EX3, f"{summary}; the same filter driven the right way gives {ref_rms[0]:.2f} mm / {ref_rms[1]:.2f} deg",
             hint)
    # 3. the filter itself: better than the camera, and close to the library
    filter_hint = ("your ekf_tick drives the filter the right way, so the filter itself is off: run the checks of "
                   "exercises 1 and 2 again, and compare PoseEKF's noise levels with the camera's")
    if mine[0] >= raw_rms[0] or mine[1] >= raw_rms[1]:
        fail(EX3, f"{summary}: your filter is not better than the raw camera", filter_hint)
    if mine[0] > 1.5 * lib_rms[0] + 0.1 or mine[1] > 1.5 * lib_rms[1] + 0.05:
        fail(EX3, f"{summary}: more than 1.5 times the library's error", filter_hint)
    passed(EX3, f"Against ground truth: {summary}; the {BLACKOUT_S[1] - BLACKOUT_S[0]:.1f} s dropout was bridged "
                f"within {worst_mm:.1f} mm.")


def _probe_filter(make_filter, ticks: list[Tick]) -> None:
    """Fail with a clear message when the filter itself cannot run (exercises 1 and 2 not done, or crashing)."""
    first = next(t for t in ticks if t.z is not None)
    try:
        filt = make_filter(first.z, first.t_z)
        filt.predicted(first.t_z + 0.02, (0.3, 0.4))
        filt.predict_to(first.t_z + 0.02, (0.3, 0.4))
        filt.correct(first.z)
    except NotImplementedError:
        fail(EX3, "a function the filter calls is not written yet (ekf_predict or ekf_update still raises "
                  "NotImplementedError)", "finish exercises 1 and 2 first, and run their cells again")
    except Exception as exc:  # the student's filter crashed: report it with its type and text
        fail(EX3, f"the filter itself raised {type(exc).__name__}: {exc}",
             "run the checks of exercises 1 and 2 again; PoseEKF calls ekf_predict and ekf_update")


def _reference_tick(ekf, thrusts, z, t_z, t_now):
    if z is not None:
        ekf.predict_to(t_z, thrusts)
        ekf.correct(z)
    state, P = ekf.predicted(t_now, thrusts)
    return state[:3], P[:3, :3]


def _along_track_lag_mm(errors: np.ndarray, rows: list[int], ticks: list[Tick]) -> float:
    """Mean of the truth's lead along its heading over the estimate, mm (positive: the estimate trails)."""
    th = np.array([ticks[k].truth.theta for k in rows])
    return 1000 * float(np.mean(np.cos(th) * errors[:, 0] + np.sin(th) * errors[:, 1]))
