"""Lab 06 self-checks: right answers pass; wrong answers fail with the message a student sees."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from mvp.control import SyncFollower, SyncParams, Trajectory
from mvp.labs import LabCheckError
from mvp.labs.checks import lab06
from mvp.testing import check_failure


# ------------------------------------------------------------------- reference answers (independent of the checks)
def _arc(traj):
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(traj.points_m, axis=0), axis=1))])


def timing_ok(traj, t_s, progress_m):
    return t_s - float(np.interp(progress_m, _arc(traj), traj.times_s))


def sync_ok(v_ref, lag_m, late_s, sync, base_cap, vmax):
    speed = float(np.clip(v_ref + sync.gain_1_s * lag_m, 0.0, vmax))
    return speed, base_cap + (sync.max_cap - base_cap) * float(np.clip(late_s / sync.catch_up_s, 0.0, 1.0))


def hungarian_ok(starts, slots):
    cost = np.array([[float(np.sum((a - b[:2]) ** 2)) for b in slots] for a in starts])
    return list(linear_sum_assignment(cost)[1])


failure = check_failure  # the LabCheckError a wrong answer must raise


@pytest.mark.parametrize("check, answer, name", [
    (lab06.check_timing_error, timing_ok, "Exercise 1 (timing_error)"),
    (lab06.check_sync_law, sync_ok, "Exercise 2 (sync_law)"),
    (lab06.check_assign_hungarian, hungarian_ok, "Exercise 3 (assign_hungarian)"),
])
def test_right_answers_pass(check, answer, name, capsys):
    check(answer)
    assert capsys.readouterr().out.startswith(f"Well done: {name} is correct.")


# ------------------------------------------------------------------------------ the references the checks use
def test_schedule_time_inverts_the_schedule():
    traj = Trajectory(np.array([2.0, 4.0, 10.0]), np.array([[0.3, 0.3], [0.5, 0.3], [0.5, 0.6]]))
    # 0.2 m in 2 s, then 0.3 m in 6 s: 0.1 m is reached at 3 s, 0.35 m at 4 + 0.15 / 0.05 = 7 s
    assert lab06.schedule_time(traj, 0.1) == pytest.approx(3.0, abs=1e-6)
    assert lab06.schedule_time(traj, 0.35) == pytest.approx(7.0, abs=1e-6)
    assert lab06.schedule_time(traj, 0.0) == 2.0 and lab06.schedule_time(traj, 9.0) == 10.0


def test_brute_force_finds_the_known_optimum():
    starts = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    slots = np.array([[2.0, 0.1], [0.0, 0.1], [1.0, 0.1]])
    best, cost = lab06.brute_force_assignment(starts, slots)
    assert best == (1, 2, 0) and cost == pytest.approx(3 * 0.01)


def test_the_follower_measures_what_the_exercise_asks():
    """The follower's timing error on a vehicle placed part-way along is t minus when the schedule was there."""
    traj = Trajectory.from_path([[0.2, 0.4], [1.0, 0.4]], speed_m_s=0.1)
    from mvp.geometry import Pose

    follower = SyncFollower({1: traj}, SyncParams(sync=False))
    for x in np.linspace(0.2, 0.5, 31):       # let its progress catch up with a vehicle at x
        cmd = follower({1: Pose(float(x), 0.4, 0.0)}, 0.0)
    cmd = follower({1: Pose(0.5, 0.4, 0.0)}, 5.0)   # 0.3 m done at 5 s; the schedule was there at 3 s
    assert float(cmd.timing_error_s[0]) == pytest.approx(2.0, abs=0.05)


# ------------------------------------------------------------------------------------- exercise 1, wrong answers
def test_timing_error_with_the_wrong_sign():
    err = failure(lab06.check_timing_error, lambda traj, t, s: -timing_ok(traj, t, s))
    assert "wrong sign" in err.hint and "late must be positive" in err.hint
    assert "expected" in err.problem


def test_timing_error_in_metres():
    def metres(traj, t, s):
        follower = SyncFollower({0: traj})
        return float(follower.schedule(t)[0][0]) - s

    err = failure(lab06.check_timing_error, metres)
    assert "distance in metres" in err.hint


def test_timing_error_with_one_constant_speed():
    def constant(traj, t, s):
        return t - (traj.start_time_s + s * traj.duration_s / traj.length_m)

    err = failure(lab06.check_timing_error, constant)
    assert "one constant speed" in err.hint and "numpy.interp" in err.hint


def test_timing_error_without_the_start_time():
    def no_start(traj, t, s):
        return t - float(np.interp(s, _arc(traj), traj.times_s - traj.start_time_s))

    err = failure(lab06.check_timing_error, no_start)
    assert "start time" in err.hint


def test_timing_error_returning_nothing():
    err = failure(lab06.check_timing_error, lambda traj, t, s: None)
    assert "should be a number" in err.problem and "return" in err.hint


# ------------------------------------------------------------------------------------- exercise 2, wrong answers
def test_sync_law_with_a_fixed_cap():
    err = failure(lab06.check_sync_law, lambda v, lag, late, sp, c0, vmax: (sync_ok(v, lag, late, sp, c0, vmax)[0], c0))
    assert "cap" in err.problem and "more than base_cap" in err.hint


def test_sync_law_pulling_the_wrong_way():
    def backwards(v, lag, late, sp, c0, vmax):
        return float(np.clip(v - sp.gain_1_s * lag, 0.0, vmax)), sync_ok(v, lag, late, sp, c0, vmax)[1]

    err = failure(lab06.check_sync_law, backwards)
    assert "wrong sign" in err.hint and "speed up" in err.hint


def test_sync_law_driving_backwards_when_far_ahead():
    def unclipped(v, lag, late, sp, c0, vmax):
        return min(v + sp.gain_1_s * lag, vmax), sync_ok(v, lag, late, sp, c0, vmax)[1]

    err = failure(lab06.check_sync_law, unclipped)
    assert "not drive backwards" in err.hint


def test_sync_law_lowering_the_cap_when_early():
    def symmetric(v, lag, late, sp, c0, vmax):
        return sync_ok(v, lag, late, sp, c0, vmax)[0], min(c0 + (sp.max_cap - c0) * late / sp.catch_up_s, sp.max_cap)

    err = failure(lab06.check_sync_law, symmetric)
    assert "early vehicle keeps base_cap" in err.hint


def test_sync_law_cap_above_its_maximum():
    def no_limit(v, lag, late, sp, c0, vmax):
        return sync_ok(v, lag, late, sp, c0, vmax)[0], c0 + (sp.max_cap - c0) * max(late / sp.catch_up_s, 0.0)

    err = failure(lab06.check_sync_law, no_limit)
    assert "never goes above max_cap" in err.hint


def test_sync_law_returning_one_number():
    err = failure(lab06.check_sync_law, lambda v, lag, late, sp, c0, vmax: v)
    assert "pair of two numbers" in err.problem


# ------------------------------------------------------------------------------------- exercise 3, wrong answers
def test_assignment_with_plain_distances():
    def plain(starts, slots):
        cost = np.linalg.norm(np.asarray(starts)[:, None, :] - np.asarray(slots)[None, :, :2], axis=2)
        return list(linear_sum_assignment(cost)[1])

    err = failure(lab06.check_assign_hungarian, plain)
    assert "plain distances" in err.hint and "squared" in err.hint
    assert "trying all permutations" in err.problem


def test_greedy_assignment():
    def greedy(starts, slots):
        free, out = list(range(len(slots))), []
        for a in starts:
            j = min(free, key=lambda k: float(np.sum((a - slots[k][:2]) ** 2)))
            free.remove(j)
            out.append(j)
        return out

    err = failure(lab06.check_assign_hungarian, greedy)
    assert "greedy" in err.hint


def test_identity_assignment():
    err = failure(lab06.check_assign_hungarian, lambda starts, slots: list(range(len(starts))))
    assert "vehicle i in slot i" in err.hint


def test_assignment_reusing_a_slot():
    err = failure(lab06.check_assign_hungarian, lambda starts, slots: [0] * len(starts))
    assert "its own slot" in err.hint


def test_assignment_returning_the_row_indices():
    def rows(starts, slots):
        cost = ((np.asarray(starts)[:, None, :] - np.asarray(slots)[None, :, :2]) ** 2).sum(axis=2)
        return list(linear_sum_assignment(cost)[0])

    err = failure(lab06.check_assign_hungarian, rows)
    assert "costs" in err.problem


def test_brute_force_agrees_with_every_permutation_listed():
    rng = np.random.default_rng(0)
    a, b = rng.uniform(0, 1, (4, 2)), rng.uniform(0, 1, (5, 2))
    costs = [sum(float(np.sum((a[i] - b[p[i]]) ** 2)) for i in range(4)) for p in itertools.permutations(range(5), 4)]
    assert lab06.brute_force_assignment(a, b)[1] == pytest.approx(min(costs))


# ------------------------------------------------------------------------- the switch cell, on the hardware twin
@pytest.mark.timeout(300)
def test_switch_cell_brings_the_twin_fleet_onto_the_circle():
    """With MVP_REAL_FLEET=1 the switch cell rehearses, then drives six twin vehicles from a row onto the circle."""
    from pathlib import Path

    from mvp.testing import require_module

    for module in ("nbclient", "ipykernel", "ipywidgets", "ipympl", "zmq"):
        require_module(module, "runs lab 06 against the hardware twin")
    from mvp.geometry import Pose
    from mvp.labs.execute import execute_on_twin

    notebook = Path(__file__).resolve().parents[2] / "solutions" / "06-synchronized-following-and-formations.ipynb"
    start = {vid: Pose(0.3 + 0.15 * (vid - 1), 0.45, 0.0) for vid in range(1, 7)}
    run = execute_on_twin(notebook, start)
    result, state, switch = run.result, run.vehicles, run.switch
    assert result.raised == {}, result.raised
    text = result.output_text(switch)
    assert text.count("PRE-FLIGHT OK") == 2, text      # the rehearsal, then the real run's own report
    radii = [float(np.hypot(v["x"] - 0.75, v["y"] - 0.45)) for v in state.values()]
    assert len(radii) == 6 and all(abs(r - 0.3) < 0.04 for r in radii), radii   # all six on the dance circle
    assert all(v["thrust"] == [0.0, 0.0] for v in state.values())                # and stopped at the end
