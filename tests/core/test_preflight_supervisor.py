"""The pre-flight rehearsal predicts the real fleet's supervisor: collision guard and geofence."""

import math

import numpy as np

import mvp
from mvp.fleet.supervision import SafetyParams, guard_scales


def _head_on(fleet):
    """Vehicles 1 and 2 drive straight at each other; vehicle 3 stays parked far away."""
    for t in fleet.run(hz=30, seconds=1.5):
        fleet.drive({1: (0.5, 0.5), 2: (0.5, 0.5), 3: (0.0, 0.0)})


def _apart(fleet):
    for t in fleet.run(hz=30, seconds=1.5):
        fleet.drive({1: (-0.5, -0.5), 2: (-0.5, -0.5), 3: (0.0, 0.0)})


def _three(start_gap_m=0.3):
    def factory():
        fleet = mvp.Fleet.sim(3, seed=2, faults=False)
        cx, cy = fleet.arena.centre
        fleet.place({1: mvp.Pose(cx - start_gap_m / 2, cy, 0.0), 2: mvp.Pose(cx + start_gap_m / 2, cy, math.pi),
                     3: mvp.Pose(0.15, 0.15, 0.0)})
        return fleet
    return factory


def test_head_on_run_warns_that_the_guard_would_brake():
    report = mvp.preflight(_head_on, _three())
    guard = [w for w in report.warnings if "collision guard would brake" in w]
    assert guard and "vehicles 1 and 2" in guard[0], report.warnings
    assert not report.ok  # they also collide in the simulator: the verdict still fails on that


def test_the_warning_comes_when_the_guard_function_says_so():
    """Independent of the rehearsal's bookkeeping: the first warning time is the first tick at which
    guard_scales, given the true poses and the held commands, brakes the pair."""
    fleet = _three()()
    first = None
    for t in fleet.run(hz=30, seconds=1.5):
        fleet.drive({1: (0.5, 0.5), 2: (0.5, 0.5), 3: (0.0, 0.0)})
        frame = fleet.sim.frame()
        _scale, pairs = guard_scales(frame.xyt, fleet.sim.thrust, fleet.spec, SafetyParams())
        if pairs and first is None:
            first = fleet.time
    fleet.close()
    report = mvp.preflight(_head_on, _three())
    warning = next(w for w in report.warnings if "collision guard" in w)
    assert f"at t={first:.2f} s" in warning


def test_driving_apart_raises_no_guard_warning_and_none_without_the_supervisor():
    assert not [w for w in mvp.preflight(_apart, _three()).warnings if "guard" in w]
    report = mvp.preflight(_head_on, _three(), supervisor=None)
    assert not [w for w in report.warnings if "guard" in w]


def test_driving_at_the_wall_warns_of_the_geofence():
    def factory():
        fleet = mvp.Fleet.sim(1, seed=0, faults=False)
        fleet.place({1: mvp.Pose(fleet.arena.width_m - 0.15, fleet.arena.centre[1], 0.0)})
        return fleet

    def program(fleet):  # about 0.1 m/s: the disc reaches the fence in about a second
        for t in fleet.run(hz=30, seconds=2.0):
            fleet.drive({1: (0.6, 0.6)})

    report = mvp.preflight(program, factory)
    assert any("geofence would brake" in w and "vehicle 1" in w for w in report.warnings), report.warnings


def test_default_guard_sits_below_the_planners_clearance():
    from mvp.planning import HexGridSpec

    assert SafetyParams().guard_clearance_m < HexGridSpec().clearance_m
    assert np.isclose(SafetyParams().guard_clearance_m, 0.005)
