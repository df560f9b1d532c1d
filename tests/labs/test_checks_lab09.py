"""Lab 09 (state estimation with an EKF): right answers pass, wrong answers fail with a message a student
understands, the checks' references agree with independent ones, and the lab's sim -> real switch cell runs
the student's filter on the hardware twin."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mvp.geometry import Pose, wrap_angle
from mvp.labs.checks import lab09
from mvp.testing import check_failure, require_module
from mvp.vehicle import MICRO_MVP, thrusts_to_twist

REPO = Path(__file__).resolve().parents[2]
NOTEBOOK = REPO / "solutions" / "09-state-estimation-with-an-ekf.ipynb"
failure = check_failure  # the LabCheckError a wrong answer must raise


# ------------------------------------------------------------------- reference answers (independent of the checks)
def arc(state, dt):
    """The constant-twist arc written out (no integrate_ddr)."""
    x, y, th, v, w = state
    a = w * dt
    chord = v * dt if a == 0 else v * dt * math.sin(a / 2) / (a / 2)
    h = th + a / 2
    return np.array([x + chord * math.cos(h), y + chord * math.sin(h), wrap_angle(th + a), v, w])


def predict_ok(state, dt):
    mean = arc(state, dt)
    dx, dy = mean[0] - state[0], mean[1] - state[1]
    h = state[2] + state[4] * dt / 2
    F = np.eye(5)
    F[0, 2], F[1, 2] = -dy, dx
    F[0, 3], F[1, 3] = dt * math.cos(h), dt * math.sin(h)
    F[0, 4], F[1, 4] = -dt * dy / 2, dt * dx / 2
    F[2, 4] = dt
    return mean, F


H = np.hstack([np.eye(3), np.zeros((3, 2))])


def update_ok(state, P, z, R):
    """Joseph form, for a third route to the same update."""
    y = np.asarray(z) - H @ state
    y[2] = wrap_angle(y[2])
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    new = state + K @ y
    new[2] = wrap_angle(new[2])
    IKH = np.eye(5) - K @ H
    return new, IKH @ P @ IKH.T + K @ R @ K.T


def tick_ok(ekf, thrusts, z, t_z, t_now):
    if z is not None:
        ekf.predict_to(t_z, thrusts)
        ekf.correct(z)
    state, P = ekf.predicted(t_now, thrusts)
    return state[:3], P[:3, :3]


class ReferenceEKF:
    """A small 5-state EKF with the interface of the lab's PoseEKF (written out here, not imported)."""

    def __init__(self, z, t_s, r_scale=1.0, accel=(0.15, 2.0), command=(0.03, 0.8)):
        self.R = r_scale * np.diag([0.001 ** 2, 0.001 ** 2, 0.005 ** 2])
        self.accel, self.command = np.square(accel), np.square(command)
        self.state = np.array([*z, 0.0, 0.0])
        self.P = np.diag([0.001 ** 2, 0.001 ** 2, 0.005 ** 2, 0.04, 16.0])
        self.time_s = t_s

    def predicted(self, t_s, thrusts):
        dt = t_s - self.time_s
        if dt <= 0:
            return self.state.copy(), self.P.copy()
        mean, F = predict_ok(self.state, dt)
        h = self.state[2] + self.state[4] * dt / 2
        G = np.array([[dt * dt / 2 * math.cos(h), 0], [dt * dt / 2 * math.sin(h), 0], [0, dt * dt / 2], [dt, 0], [0, dt]])
        P = F @ self.P @ F.T + G @ np.diag(self.accel) @ G.T
        Hc = np.hstack([np.zeros((2, 3)), np.eye(2)])
        K = P @ Hc.T @ np.linalg.inv(Hc @ P @ Hc.T + np.diag(self.command))
        mean = mean + K @ (np.array(thrusts_to_twist(*thrusts, MICRO_MVP)) - mean[3:])
        return mean, (np.eye(5) - K @ Hc) @ P

    def predict_to(self, t_s, thrusts):
        self.state, self.P = self.predicted(t_s, thrusts)
        self.time_s = max(self.time_s, t_s)

    def correct(self, z):
        self.state, self.P = update_ok(self.state, self.P, z, self.R)


@pytest.mark.parametrize("check, answer, name", [
    (lab09.check_ekf_predict, predict_ok, "Exercise 1 (ekf_predict)"),
    (lab09.check_ekf_update, update_ok, "Exercise 2 (ekf_update)"),
    (lab09.check_ekf_tick, tick_ok, "Exercise 3 (ekf_tick)"),
    (lambda f: lab09.check_ekf_tick(f, ReferenceEKF), tick_ok, "Exercise 3 (ekf_tick)"),
])
def test_right_answers_pass_with_a_friendly_message(check, answer, name, capsys):
    check(answer)
    assert capsys.readouterr().out.startswith(f"Well done: {name} is correct.")


# ------------------------------------------------------------------ exercise 1, wrong answers
def with_F(change):
    def answer(state, dt):
        mean, F = predict_ok(state, dt)
        change(F, state, dt)
        return mean, F
    return answer


def test_a_wrong_sign_of_the_heading_column_is_named():
    def flip(F, state, dt):
        F[0, 2] = -F[0, 2]
    err = failure(lab09.check_ekf_predict, with_F(flip))
    assert "dF[0, 2] = d x' / d theta" in err.problem
    assert "wrong sign" in err.hint


def test_a_missing_turn_rate_entry_is_named():
    def drop(F, state, dt):
        F[2, 4] = 0.0
    err = failure(lab09.check_ekf_predict, with_F(drop))
    assert "dF[2, 4] = d theta' / d omega" in err.problem
    assert "this entry is missing" in err.hint


def test_an_euler_step_is_not_the_arc():
    def euler(state, dt):
        x, y, th, v, w = state
        mean = np.array([x + v * dt * math.cos(th), y + v * dt * math.sin(th), wrap_angle(th + w * dt), v, w])
        return mean, predict_ok(state, dt)[1]
    err = failure(lab09.check_ekf_predict, euler)
    assert "Euler step along the old heading" in err.hint


def test_an_unwrapped_heading_is_caught():
    def unwrapped(state, dt):
        mean, F = predict_ok(state, dt)
        mean[2] = state[2] + state[4] * dt
        return mean, F
    err = failure(lab09.check_ekf_predict, unwrapped)
    assert "outside [-pi, pi)" in err.problem and "wrap_angle" in err.hint


def test_returning_only_the_mean_says_what_to_return():
    err = failure(lab09.check_ekf_predict, lambda state, dt: predict_ok(state, dt)[0])
    assert "(mean, F)" in err.problem and "return mean, F" in err.hint


# ------------------------------------------------------------------ exercise 2, wrong answers
def test_an_unwrapped_heading_innovation_is_caught_across_pi():
    def no_wrap(state, P, z, R):
        K = P[:, :3] @ np.linalg.inv(P[:3, :3] + R)
        new = state + K @ (np.asarray(z) - state[:3])
        new[2] = wrap_angle(new[2])
        return new, P - K @ P[:3, :]
    err = failure(lab09.check_ekf_update, no_wrap)
    assert "camera heading -3.130 rad" in err.problem
    assert "wrap the heading innovation" in err.hint and "-6.250 rad is really 0.033 rad" in err.hint


def test_a_covariance_left_unchanged_is_caught():
    err = failure(lab09.check_ekf_update, lambda state, P, z, R: (update_ok(state, P, z, R)[0], P))
    assert "the updated P differs" in err.problem and "P did not change" in err.hint


def test_a_gain_without_the_inverse_is_caught():
    def no_inverse(state, P, z, R):
        y = np.asarray(z) - state[:3]
        y[2] = wrap_angle(y[2])
        K = P[:, :3] @ (P[:3, :3] + R)
        return state + K @ y, P - K @ P[:3, :]
    err = failure(lab09.check_ekf_update, no_inverse)
    assert "the updated" in err.problem and "K = P[:, :3] @ inv(S)" in err.hint


def test_an_unwrapped_updated_heading_is_caught():
    def out_of_range(state, P, z, R):
        new, P_new = update_ok(state, P, z, R)
        if new[2] < -3.0:
            new[2] += 2 * math.pi      # the same direction, outside [-pi, pi)
        return new, P_new
    err = failure(lab09.check_ekf_update, out_of_range)
    assert "outside [-pi, pi)" in err.problem and "wrap the new heading" in err.hint


def test_a_growing_covariance_is_a_wrong_sign():
    def plus(state, P, z, R):
        new, P_new = update_ok(state, P, z, R)
        return new, P + (P - P_new)
    err = failure(lab09.check_ekf_update, plus)
    assert "wrong sign" in err.hint


# ------------------------------------------------------------------ exercise 3, wrong answers
def test_returning_the_camera_pose_is_caught_in_the_dropout():
    def raw(ekf, thrusts, z, t_z, t_now):
        return (None if z is None else z), np.eye(3)
    err = failure(lab09.check_ekf_tick, raw)
    assert "the camera did not see the vehicle" in err.problem
    assert "predict" in err.hint


def test_the_raw_camera_with_holding_the_filter_in_dropouts_is_not_better():
    def raw_or_predict(ekf, thrusts, z, t_z, t_now):
        pose, P = tick_ok(ekf, thrusts, z, t_z, t_now)
        return (pose if z is None else np.array(z)), P
    err = failure(lab09.check_ekf_tick, raw_or_predict)
    assert "the same filter driven the right way gives" in err.problem
    assert "not the measurement z" in err.hint


def test_reporting_the_estimate_at_the_capture_time_is_the_latency():
    def at_capture(ekf, thrusts, z, t_z, t_now):
        if z is not None:
            ekf.predict_to(t_z, thrusts)
            ekf.correct(z)
        return ekf.state[:3].copy(), ekf.P[:3, :3].copy()
    err = failure(lab09.check_ekf_tick, lambda *a: at_capture(*a) if a[2] is not None else tick_ok(*a))
    assert "the same filter driven the right way gives" in err.problem
    assert "trails the vehicle" in err.hint and "t_now" in err.hint


def test_returning_none_in_a_dropout_is_named():
    def none_when_blind(ekf, thrusts, z, t_z, t_now):
        return None if z is None else tick_ok(ekf, thrusts, z, t_z, t_now)
    err = failure(lab09.check_ekf_tick, none_when_blind)
    assert "returned None" in err.problem and "in a dropout there is no z" in err.hint


def test_a_filter_that_distrusts_the_camera_is_blamed_on_the_filter_not_the_tick():
    err = failure(lambda f: lab09.check_ekf_tick(f, lambda z, t: ReferenceEKF(z, t, r_scale=400.0)), tick_ok)
    assert "your filter is not better than the raw camera" in err.problem
    assert "your ekf_tick drives the filter the right way" in err.hint


def test_a_filter_that_trusts_its_model_too_much_is_far_from_the_library():
    slow = lambda z, t: ReferenceEKF(z, t, accel=(0.005, 0.05), command=(0.3, 3.0))
    err = failure(lambda f: lab09.check_ekf_tick(f, slow), tick_ok)
    assert "library's error" in err.problem or "not better than the raw camera" in err.problem
    assert "your ekf_tick drives the filter the right way" in err.hint


def test_a_filter_whose_exercises_are_not_done_says_so():
    class Unfinished(ReferenceEKF):
        def predicted(self, t_s, thrusts):
            raise NotImplementedError("Exercise: replace this line with your code")
    err = failure(lambda f: lab09.check_ekf_tick(f, Unfinished), tick_ok)
    assert "is not written yet" in err.problem and "ekf_predict or ekf_update" in err.problem
    assert "finish exercises 1 and 2 first" in err.hint


# ------------------------------------------------------------------ the references the checks rely on
def test_the_midpoint_jacobian_is_close_to_the_numerical_one():
    rng = np.random.default_rng(2)
    for _ in range(20):
        state = np.array([*rng.uniform(0, 1, 2), rng.uniform(-3, 3), rng.uniform(-0.2, 0.2), rng.uniform(-4, 4)])
        J = lab09.numerical_jacobian(lambda s: arc(s, 1 / 30), state)
        assert np.allclose(lab09.midpoint_jacobian(state, 1 / 30), J, rtol=0, atol=1e-3 / 30)   # O((omega dt)^2)
        assert np.allclose(predict_ok(state, 1 / 30)[1], lab09.midpoint_jacobian(state, 1 / 30), atol=1e-12)


def test_the_information_form_equals_the_joseph_form():
    rng = np.random.default_rng(3)
    for _ in range(10):
        A = rng.normal(size=(5, 5))
        P = A @ A.T * 1e-4 + np.eye(5) * 1e-6
        state = np.array([0.5, 0.5, 3.1, 0.1, 1.0])
        z = np.array([0.501, 0.499, -3.1])
        R = np.diag([1e-6, 1e-6, 2.5e-5])
        got, got_P = lab09.reference_update(state, P, z, R)
        want, want_P = update_ok(state, P, z, R)
        assert np.allclose(got, want, atol=1e-10) and np.allclose(got_P, want_P, atol=1e-12)


def test_recorded_camera_poses_are_one_frame_old_and_the_blackout_hides_the_vehicle():
    ticks = lab09.record_drive(lab09.loop_thrusts, 2.0, blackout_s=(1.0, 1.2))
    seen = [t for t in ticks if t.z is not None]
    assert len(ticks) == 60
    assert all(abs(t.t_now - t.t_z - 1 / 60) < 1e-6 for t in seen[1:])   # the first: the camera's primed start
    assert not any(t.z is not None for t in ticks if 1.0 <= t.t_now < 1.2)
    # the camera is within a few mm of the truth (noise plus one frame of motion)
    assert max(math.hypot(t.truth.x - t.z[0], t.truth.y - t.z[1]) for t in seen) < 0.01


def test_the_library_filter_adapter_predicts_without_changing_its_state():
    f = lab09.LibraryFilter((0.5, 0.5, 0.0), 0.0)
    before = f.state
    state, P = f.predicted(0.5, (0.5, 0.5))
    assert np.array_equal(f.state, before) and f.time_s == 0.0
    v, _ = thrusts_to_twist(0.5, 0.5, MICRO_MVP)
    assert state[3] == pytest.approx(v, rel=0.2) and state[0] > 0.5     # the command set it moving
    assert P.shape == (5, 5) and P[0, 0] > 0


def test_pose_errors_wrap_the_heading():
    e = lab09.pose_errors(Pose(0.0, 0.0, 3.14), (0.001, -0.002, -3.14))
    assert e[0] == pytest.approx(-0.001) and e[1] == pytest.approx(0.002)
    assert e[2] == pytest.approx(2 * 3.14 - 2 * math.pi)


# ------------------------------------------------------------------ the switch cell on the hardware twin
@pytest.mark.timeout(300)
def test_switch_cell_runs_the_students_filter_on_the_twin_fleet(tmp_path):
    for module in ("nbclient", "ipykernel", "ipywidgets", "ipympl", "zmq"):
        require_module(module, "runs a lab against the hardware twin")
    from mvp.labs.execute import execute_on_twin

    start = {vid: Pose(0.3 + 0.18 * (vid - 1), 0.45, 0.0) for vid in range(1, 5)}
    run = execute_on_twin(NOTEBOOK, start, workdir=tmp_path)  # the kernel runs in tmp_path: files land there
    result, state, switch = run.result, run.vehicles, run.switch
    assert result.raised == {}, result.raised
    text = result.output_text(switch)
    assert text.startswith("PRE-FLIGHT OK"), text
    line = next(s for s in text.splitlines() if s.startswith("real fleet: mean NIS"))
    frames = int(line.split(" % of ")[1].split()[0])
    assert frames >= 4 * 10, line          # every vehicle's filter took in new frames from the pose stream
    nis = float(line.split("mean NIS ")[1].split()[0])
    assert 0 < nis < 100, line             # the headings crossed +-pi many times: an unwrapped filter gives ~1e6
    assert all(tuple(v["thrust"]) == (0.0, 0.0) for v in state.values()), "the vehicles stop after the program"
