"""Lab 04 (motor self-calibration): right answers pass, wrong answers fail with a message a student understands,
and the lab's sim -> real switch cell calibrates the hardware twin with the same code."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from mvp.labs import LabCheckError
from mvp.labs.checks import lab04
from mvp.testing import require_module, check_failure

REPO = Path(__file__).resolve().parents[2]
NOTEBOOK = REPO / "solutions" / "04-motor-self-calibration.ipynb"


# ------------------------------------------------------------------- reference answers (independent of the checks)
def spin_ok(t, x, y, th, r, L):
    th = np.unwrap(th)
    w = np.polyfit(t, th, 1)[0]
    # centre and radius of the small circle the axle midpoint moves on, by least squares
    k = len(t)
    a = np.zeros((2 * k, 3))
    a[:k, 0], a[k:, 1], a[:k, 2], a[k:, 2] = 1.0, 1.0, np.sin(th), -np.cos(th)
    rho = np.linalg.lstsq(a, np.concatenate([x, y]), rcond=None)[0][2]
    v = rho * w
    return (v - L * w / 2) / r, (v + L * w / 2) / r


def fit_ok(u, w, m):
    a, b = np.polyfit(np.abs(u), w * np.sign(u), 1)
    d = -b / a
    return a * (1 - d) / m, d


def calibrated_ok(il, ir, g, d):
    return tuple(0.0 if w == 0 else math.copysign(dd + (1 - dd) * abs(w) / gg, w)
                 for w, gg, dd in ((il, g[0], d[0]), (ir, g[1], d[1])))


failure = check_failure  # the LabCheckError a wrong answer must raise


@pytest.mark.parametrize("check, answer, name", [
    (lab04.check_spin_wheel_speeds, spin_ok, "Exercise 1 (spin_wheel_speeds)"),
    (lab04.check_fit_gain_deadband, fit_ok, "Exercise 2 (fit_gain_deadband)"),
    (lab04.check_calibrated_thrusts, calibrated_ok, "Exercise 3 (calibrated_thrusts)"),
])
def test_right_answers_pass_with_a_friendly_message(check, answer, name, capsys):
    check(answer)
    assert capsys.readouterr().out.startswith(f"Well done: {name} is correct.")


# ------------------------------------------------------------------ exercise 1, wrong answers
def test_assuming_a_perfect_spin_on_the_spot_is_caught():
    def no_v(t, x, y, th, r, L):
        w = np.polyfit(t, np.unwrap(th), 1)[0]
        return -L * w / 2 / r, L * w / 2 / r

    err = failure(lab04.check_spin_wheel_speeds, no_v)
    assert "the simulated wheels turned at" in err.problem
    assert "v != 0" in err.hint and "small circle" in err.hint


def test_swapped_wheels_are_named():
    err = failure(lab04.check_spin_wheel_speeds, lambda *a: spin_ok(*a)[::-1])
    assert "left and right are swapped" in err.hint


def test_rim_speeds_instead_of_wheel_speeds():
    err = failure(lab04.check_spin_wheel_speeds, lambda t, x, y, th, r, L: tuple(r * s for s in spin_ok(t, x, y, th, r, L)))
    assert "rim speeds in m/s" in err.hint and "divide by the wheel radius" in err.hint


def test_full_axle_instead_of_half():
    err = failure(lab04.check_spin_wheel_speeds, lambda t, x, y, th, r, L: spin_ok(t, x, y, th, r, 2 * L))
    assert "twice too large" in err.hint and "L/2" in err.hint


# ------------------------------------------------------------------ exercise 2, wrong answers
def test_gain_without_the_deadband_factor():
    def raw_slope(u, w, m):
        a, b = np.polyfit(np.abs(u), w * np.sign(u), 1)
        return a / m, -b / a

    err = failure(lab04.check_fit_gain_deadband, raw_slope)
    assert "gain 0.9 and deadband 0.08" in err.problem
    assert "gain = slope * (1 - d) / max" in err.hint


def test_a_line_through_the_origin_finds_no_deadband():
    err = failure(lab04.check_fit_gain_deadband,
                  lambda u, w, m: (np.dot(np.abs(u), w * np.sign(u)) / np.dot(u, u) / m, 0.0))
    assert "through the origin has no deadband" in err.hint


def test_a_negative_deadband_is_caught():
    err = failure(lab04.check_fit_gain_deadband, lambda u, w, m: (fit_ok(u, w, m)[0], -fit_ok(u, w, m)[1]))
    assert "wrong sign" in err.hint


def test_gain_and_deadband_returned_in_the_wrong_order():
    err = failure(lab04.check_fit_gain_deadband, lambda u, w, m: fit_ok(u, w, m)[::-1])
    assert "you gave gain 0.0800, deadband 0.9000" in err.problem
    assert "swapped" in err.hint


# ------------------------------------------------------------------ exercise 3, wrong answers
def test_multiplying_by_the_gain_instead_of_dividing():
    err = failure(lab04.check_calibrated_thrusts,
                  lambda il, ir, g, d: tuple(math.copysign(dd + (1 - dd) * abs(w) * gg, w)
                                             for w, gg, dd in ((il, g[0], d[0]), (ir, g[1], d[1]))))
    assert "divide by the gain" in err.hint


def test_forgetting_the_deadband():
    err = failure(lab04.check_calibrated_thrusts, lambda il, ir, g, d: (il / g[0], ir / g[1]))
    assert "you forgot the deadband" in err.hint
    assert "expected (0.5911, 0.4898)" in err.problem


def test_swapped_calibrations():
    err = failure(lab04.check_calibrated_thrusts, lambda il, ir, g, d: calibrated_ok(il, ir, g[::-1], d[::-1]))
    assert "calibrations are swapped" in err.hint


def test_a_standing_wheel_gets_no_deadband_thrust():
    def always_deadband(il, ir, g, d):
        return tuple(math.copysign(dd + (1 - dd) * abs(w) / gg, w)
                     for w, gg, dd in ((il, g[0], d[0]), (ir, g[1], d[1])))

    err = failure(lab04.check_calibrated_thrusts, always_deadband)
    assert "stand still gets thrust 0" in err.hint


# ------------------------------------------------------------------ the helpers the checks rely on
def test_spin_test_measures_the_true_turn_rate():
    import mvp

    with mvp.Fleet.sim(1, seed=3, faults=False) as fleet:
        samples = lab04.spin_test(fleet, 1, (-0.5, 0.5), seconds=1.0)
    spec = fleet.spec
    want = spec.wheel_radius_m * spec.max_wheel_speed_rad_s / spec.axle_length_m   # omega of Eq. (1) at u = 0.5 x 2
    slope = np.polyfit(samples[:, 0], np.unwrap(samples[:, 3]), 1)[0]
    assert slope == pytest.approx(want, rel=1e-3)
    assert np.all(np.diff(samples[:, 0]) > 0)          # each camera frame once, in order


def test_spin_test_rejects_a_test_shorter_than_its_settling_time():
    import mvp

    with mvp.Fleet.sim(1, seed=3) as fleet, pytest.raises(ValueError, match="settle_s"):
        lab04.spin_test(fleet, 1, (-0.5, 0.5), seconds=0.2)


# ------------------------------------------------------------------ the switch cell on the hardware twin
@pytest.mark.timeout(300)
def test_switch_cell_calibrates_the_twin_fleet(tmp_path):
    for module in ("nbclient", "ipykernel", "ipywidgets", "ipympl", "zmq"):
        require_module(module, "runs a lab against the hardware twin")
    from mvp.geometry import Pose
    from mvp.labs.execute import execute_on_twin

    start = {vid: Pose(0.3 + 0.18 * (vid - 1), 0.45, 0.0) for vid in range(1, 5)}
    run = execute_on_twin(NOTEBOOK, start, workdir=tmp_path)  # the kernel runs in tmp_path: files land there
    result, state, switch = run.result, run.vehicles, run.switch
    assert result.raised == {}, result.raised
    text = result.output_text(switch)
    # the rehearsal must pass; the real run's own report is printed too (its loop-rate figure depends on the
    # machine's load, so it is not asserted here)
    assert text.startswith("PRE-FLIGHT OK"), text
    assert "CalibrationSet({1: g=" in text, text
    files = sorted((tmp_path / "calibration").glob("vehicle-*.json"))
    assert [f.name for f in files] == [f"vehicle-{v}.json" for v in start]
    for f in files:
        wheels = json.loads(f.read_text())["wheels"]
        for side in ("left", "right"):        # ideal twin motors: the calibration must find gain 1, no deadband
            assert wheels[side]["gain"] == pytest.approx(1.0, abs=0.05), (f.name, wheels)
            assert wheels[side]["deadband"] < 0.04, (f.name, wheels)
    assert all(tuple(v["thrust"]) == (0.0, 0.0) for v in state.values()), "the vehicles stop after the program"
