"""Self-checks: the right answer passes; a wrong answer fails with a message a student understands."""

from __future__ import annotations

import math

import pytest

from mvp.testing import check_failure

from mvp.labs.checks import lab00, lab01
from mvp.vehicle import MICRO_MVP


# ------------------------------------------------------------------- reference answers (independent of the checks)
def nearest_ok(poses, arena):
    cx, cy = arena.centre
    return min(poses, key=lambda v: (poses[v].x - cx) ** 2 + (poses[v].y - cy) ** 2)


def drive_ok(fleet, vid, thrust, seconds):
    a = fleet.poses()[vid]
    for _ in fleet.run(hz=30, seconds=seconds):
        fleet.drive({vid: (thrust, thrust)})
    b = fleet.poses()[vid]
    return math.dist((a.x, a.y), (b.x, b.y))


def twist_ok(wl, wr, r, L):
    return r * (wl + wr) / 2, r * (wr - wl) / L


def radius_ok(wl, wr, L):
    return math.inf if wl == wr else L / 2 * (wr + wl) / (wr - wl)


def dubins_ok(speed, radius, u, spec):
    w = u * speed / radius
    m, r, L = spec.max_wheel_speed_rad_s, spec.wheel_radius_m, spec.axle_length_m
    return (speed - w * L / 2) / r / m, (speed + w * L / 2) / r / m


failure = check_failure  # the LabCheckError a wrong answer must raise


@pytest.mark.parametrize("check, answer, name", [
    (lab00.check_nearest_to_centre, nearest_ok, "Exercise 1 (nearest_to_centre)"),
    (lab00.check_drive_forward, drive_ok, "Exercise 2 (drive_forward)"),
    (lab01.check_twist_from_wheels, twist_ok, "Exercise 1 (twist_from_wheels)"),
    (lab01.check_circle_radius, radius_ok, "Exercise 2 (circle_radius)"),
    (lab01.check_dubins_thrusts, dubins_ok, "Exercise 3 (dubins_thrusts)"),
])
def test_right_answers_pass_with_a_friendly_message(check, answer, name, capsys):
    check(answer)
    assert capsys.readouterr().out.startswith(f"Well done: {name} is correct.")


def test_a_stub_is_reported_as_not_written_yet():
    def stub(*args):
        raise NotImplementedError("Exercise: replace this line with your code")

    err = failure(lab01.check_circle_radius, stub)
    assert "circle_radius is not written yet" in str(err)
    assert "replace the `raise NotImplementedError(...)` line" in err.hint


def test_an_unwritten_helper_is_named_not_the_function_that_calls_it():
    def shape_goals(*args):
        raise NotImplementedError("Exercise: replace this line with your code")

    def circle_radius(*args):  # written, but built on an earlier exercise that is not
        return shape_goals(*args)

    err = failure(lab01.check_circle_radius, circle_radius)
    assert "shape_goals (which circle_radius calls) is not written yet" in str(err)


def test_a_crash_in_the_answer_is_shown_with_its_input():
    err = failure(lab01.check_twist_from_wheels, lambda wl, wr, r, L: wl / 0)
    assert "twist_from_wheels(5.0, 5.0, 0.016, 0.045) raised ZeroDivisionError" in str(err)


# ------------------------------------------------------------------------------------- lab 00, wrong answers
def test_nearest_to_the_corner_instead_of_the_centre():
    err = failure(lab00.check_nearest_to_centre, lambda poses, arena: min(poses, key=lambda v: math.hypot(poses[v].x, poses[v].y)))
    assert "nearer" in err.problem and "lower-left corner" in err.hint


def test_farthest_instead_of_nearest():
    cx = lambda poses, arena: max(poses, key=lambda v: math.hypot(poses[v].x - arena.centre[0], poses[v].y - arena.centre[1]))
    assert "farthest" in failure(lab00.check_nearest_to_centre, cx).hint


def test_returning_the_pose_instead_of_the_id():
    err = failure(lab00.check_nearest_to_centre, lambda poses, arena: poses[nearest_ok(poses, arena)])
    assert "returned a Pose" in err.problem and "not the pose itself" in err.hint


def test_forgetting_the_return():
    err = failure(lab00.check_drive_forward, lambda fleet, vid, thrust, seconds: drive_ok(fleet, vid, thrust, seconds) and None)
    assert "should be a number, got NoneType" in err.problem and "forget the `return`" in err.hint


def test_driving_without_the_run_loop():
    def no_loop(fleet, vid, thrust, seconds):
        fleet.drive({vid: (thrust, thrust)})
        return 0.08

    err = failure(lab00.check_drive_forward, no_loop)
    assert "did not move" in err.problem and "fleet.run" in err.hint


def test_driving_every_vehicle():
    def everyone(fleet, vid, thrust, seconds):
        a = fleet.poses()[vid]
        for _ in fleet.run(hz=30, seconds=seconds):
            fleet.drive({v: (thrust, thrust) for v in fleet.ids})
        b = fleet.poses()[vid]
        return math.dist((a.x, a.y), (b.x, b.y))

    err = failure(lab00.check_drive_forward, everyone)
    assert "moved too" in err.problem


def test_computing_v_times_t_instead_of_measuring():
    def ideal(fleet, vid, thrust, seconds):
        for _ in fleet.run(hz=30, seconds=seconds):
            fleet.drive({vid: (thrust, thrust)})
        return thrust * fleet.spec.max_speed_m_s * seconds

    err = failure(lab00.check_drive_forward, ideal)
    assert "actually moved" in err.problem and "an ideal vehicle would cover" in err.hint


# ------------------------------------------------------------------------------------- lab 01, wrong answers
def test_twist_with_the_turn_sign_flipped():
    err = failure(lab01.check_twist_from_wheels, lambda wl, wr, r, L: (r * (wl + wr) / 2, r * (wl - wr) / L))
    assert "wrong sign" in err.hint and "omega_r - omega_l" in err.hint
    assert "expected" in err.problem


def test_twist_without_the_half():
    err = failure(lab01.check_twist_from_wheels, lambda wl, wr, r, L: (r * (wl + wr), r * (wr - wl) / L))
    assert "twice too large" in err.hint and "divide by 2" in err.hint


def test_twist_divided_by_half_the_axle():
    err = failure(lab01.check_twist_from_wheels, lambda wl, wr, r, L: (r * (wl + wr) / 2, r * (wr - wl) / (L / 2)))
    assert "divide by L (the full axle)" in err.hint


def test_twist_returns_one_number():
    err = failure(lab01.check_twist_from_wheels, lambda wl, wr, r, L: r * (wl + wr) / 2)
    assert "pair of two numbers" in err.problem


def test_radius_with_the_wrong_sign_is_caught_by_the_simulator():
    err = failure(lab01.check_circle_radius, lambda wl, wr, L: math.inf if wl == wr else L / 2 * (wr + wl) / (wl - wr))
    assert "the simulated vehicle drove a circle of radius" in err.problem
    assert "wrong sign" in err.hint


def test_radius_with_the_full_axle():
    err = failure(lab01.check_circle_radius, lambda wl, wr, L: math.inf if wl == wr else L * (wr + wl) / (wr - wl))
    assert "twice too large" in err.hint and "L/2" in err.hint


def test_radius_dividing_by_zero_on_a_straight_line():
    err = failure(lab01.check_circle_radius, lambda wl, wr, L: L / 2 * (wr + wl) / (wr - wl))
    assert "ZeroDivisionError" in err.problem and "math.inf" in err.hint


def test_radius_zero_instead_of_infinity():
    err = failure(lab01.check_circle_radius, lambda wl, wr, L: 0.0 if wl == wr else L / 2 * (wr + wl) / (wr - wl))
    assert "infinite radius" in err.problem


def test_dubins_with_left_and_right_swapped():
    err = failure(lab01.check_dubins_thrusts, lambda s, R, u, spec: dubins_ok(s, R, u, spec)[::-1])
    assert "swapped" in err.hint


def test_dubins_returning_wheel_speeds():
    m = MICRO_MVP.max_wheel_speed_rad_s
    err = failure(lab01.check_dubins_thrusts, lambda s, R, u, spec: tuple(m * x for x in dubins_ok(s, R, u, spec)))
    assert "wheel speeds in rad/s" in err.hint


def test_error_text_is_what_the_notebook_shows():
    err = failure(lab01.check_circle_radius, lambda wl, wr, L: 1.0)
    text = str(err)
    assert text.startswith("Exercise 2 (circle_radius): for omega_l=3.0, omega_r=6.0 rad/s you gave R = 1.0000 m")
    assert "\n  Hint: R = (L / 2) * (omega_r + omega_l) / (omega_r - omega_l)" in text


def test_simulated_radius_matches_the_closed_form():
    L = MICRO_MVP.axle_length_m
    for wl, wr in [(2.0, 5.0), (6.0, 1.0)]:
        assert lab01.simulated_radius(wl, wr) == pytest.approx(L / 2 * (wr + wl) / (wr - wl), rel=1e-6)
    with pytest.raises(ValueError, match="top speed"):
        lab01.simulated_radius(20.0, 1.0)


def test_fit_circle_recovers_a_known_circle():
    t = [0.1 * k for k in range(20)]
    pts = [(1 + 0.3 * math.cos(a), -2 + 0.3 * math.sin(a)) for a in t]
    cx, cy, r = lab01.fit_circle(pts)
    assert (cx, cy, r) == pytest.approx((1, -2, 0.3), abs=1e-9)
    with pytest.raises(ValueError, match="K >= 3"):
        lab01.fit_circle([(0, 0), (1, 1)])
