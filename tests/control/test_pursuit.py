"""Pure pursuit: hand-computed geometry, the thrust cap, reverse, the target behind, goals, missing vehicles."""

import math

import numpy as np
import pytest

from mvp.control.path import Path, circle, figure_eight, line
from mvp.control.pursuit import (PurePursuit, PursuitParams, cusp_vertices, lookahead_point, pursue_one,
                                 pursuit_curvature)
from mvp.geometry import Pose
from mvp.vehicle import MICRO_MVP, integrate_ddr, saturate_thrusts, thrusts_to_twist


def test_curvature_of_hand_computed_circles():
    # target straight to the left at 0.5 m: a half circle of radius 0.25 -> kappa 4
    assert pursuit_curvature(0.0, 0.0, 0.0, 0.0, 0.5) == pytest.approx(4.0)
    # heading up (+y), target at (0.1, 0.1): circle centred (0.1, 0) of radius 0.1, turning right
    assert pursuit_curvature(0.0, 0.0, math.pi / 2, 0.1, 0.1) == pytest.approx(-10.0)
    # straight ahead: no turn
    assert pursuit_curvature(1.0, 2.0, 0.3, 1.0 + math.cos(0.3), 2.0 + math.sin(0.3)) == pytest.approx(0.0, abs=1e-12)
    # the target on the vehicle gives 0, not NaN
    assert pursuit_curvature(0.0, 0.0, 0.0, 0.0, 0.0) == 0.0


def test_lookahead_point_on_an_offset_line():
    # vehicle at the origin, path y = 0.1: the look-ahead circle l = 0.2 cuts it at x = sqrt(0.2^2 - 0.1^2)
    pp = PurePursuit({1: line([0.0, 0.1], [1.0, 0.1])}, PursuitParams(lookahead_m=0.2))
    pp({1: Pose(0.0, 0.0, 0.0)})
    assert np.allclose(pp.last_target_m[0], [math.sqrt(0.03), 0.1])
    assert pp.last_curvature_1_m[0] == pytest.approx(2 * 0.1 / 0.2**2)  # 5 1/m


def test_on_a_circle_the_pursuit_curvature_is_the_circles():
    # a chord of length l on a circle of radius R has lateral offset l^2 / (2R): kappa = 1/R exactly
    R = 0.25
    pp = PurePursuit({1: circle((0.0, 0.0), R, spacing_m=0.002)}, PursuitParams(lookahead_m=0.05))
    pp({1: Pose(R, 0.0, math.pi / 2)})
    assert pp.last_curvature_1_m[0] == pytest.approx(1.0 / R, rel=1e-3)
    assert np.hypot(*pp.last_target_m[0]) == pytest.approx(R, abs=1e-4)


def test_far_off_the_path_it_aims_a_lookahead_further_along():
    # closest point (0.02, 0); 0.3 m off the path, so the target is l = 0.05 m further along it
    pp = PurePursuit({1: line([0.0, 0.0], [1.0, 0.0], spacing_m=0.01)}, PursuitParams(lookahead_m=0.05))
    pp({1: Pose(0.02, 0.3, 0.0)})
    assert np.allclose(pp.last_target_m[0], [0.07, 0.0], atol=1e-9)


def test_the_cap_never_changes_the_curvature():
    params = PursuitParams(lookahead_m=0.2, speed_m_s=0.5, cap=0.7)   # 0.5 m/s is far beyond the vehicle
    pp = PurePursuit({1: line([0.0, 0.1], [1.0, 0.1])}, params)
    cmd = pp({1: Pose(0.0, 0.0, 0.0)})
    left, right = cmd[1]
    assert max(abs(left), abs(right)) == pytest.approx(0.7)
    v, w = thrusts_to_twist(left, right)
    assert w / v == pytest.approx(5.0)                    # still the 5 1/m arc
    # and it is exactly mvp.vehicle.saturate_thrusts of the ideal pair
    ideal_l, ideal_r, _ = pursue_one(Pose(0.0, 0.0, 0.0), pp.last_target_m[0], 0.5 / MICRO_MVP.max_speed_m_s, params)
    assert np.allclose(cmd[1], saturate_thrusts(ideal_l, ideal_r, 0.7))


def test_a_slow_command_is_not_capped():
    pp = PurePursuit({1: line([0.0, 0.0], [1.0, 0.0])}, PursuitParams(speed_m_s=0.05, cap=0.7))
    left, right = pp({1: Pose(0.0, 0.0, 0.0)})[1]
    assert left == pytest.approx(right) == pytest.approx(0.05 / MICRO_MVP.max_speed_m_s)


def test_target_behind_turns_in_place_the_short_way():
    params = PursuitParams(lookahead_m=0.05, spin_thrust=0.4)
    pp = PurePursuit({1: line([0.0, 0.0], [1.0, 0.01])}, params)
    # facing -x with the path ahead in +x and slightly up: clockwise is the shorter turn
    left, right = pp({1: Pose(0.0, 0.0, math.pi)})[1]
    assert left == pytest.approx(0.4) and right == pytest.approx(-0.4)
    # facing down-left, the target (about 0.2 rad from the vehicle) is 2.5 rad counter-clockwise
    pp = PurePursuit({1: line([0.0, 0.0], [1.0, 0.0])}, params)
    left, right = pp({1: Pose(0.0, -0.01, -2.3)})[1]
    assert left == pytest.approx(-0.4) and right == pytest.approx(0.4)


def test_reverse_drives_the_path_rear_first():
    params = PursuitParams(lookahead_m=0.05, reverse=True)
    pp = PurePursuit({1: line([0.5, 0.1], [1.0, 0.1])}, params)
    left, right = pp({1: Pose(0.5, 0.1, math.pi)})[1]        # facing away from the path direction
    assert left < 0 and right < 0 and left == pytest.approx(right)
    # offset below the path: the backwards arc brings it up towards the path while moving +x
    pp = PurePursuit({1: line([0.5, 0.1], [1.0, 0.1])}, params)
    left, right = pp({1: Pose(0.5, 0.08, math.pi)})[1]
    v, w = thrusts_to_twist(left, right)
    x, y, _ = integrate_ddr(0.5, 0.08, math.pi, v, w, 0.5)
    assert v < 0 and x > 0.5 and y > 0.08
    # forward mode with the same start would turn around instead
    pp = PurePursuit({1: line([0.5, 0.1], [1.0, 0.1])}, PursuitParams(lookahead_m=0.05))
    left, right = pp({1: Pose(0.5, 0.1, math.pi)})[1]
    assert left == pytest.approx(-right)


def _drive(pp, pose, seconds, dt=1 / 30):
    """Closed-form kinematic loop (ideal motors, perfect poses), independent of the simulator."""
    x, y, th = pose
    for _ in range(int(seconds / dt)):
        cmd = pp({1: Pose(x, y, th)})
        v, w = thrusts_to_twist(*cmd[1])
        x, y, th = integrate_ddr(x, y, th, v, w, dt)
    return (x, y, th), cmd


def test_the_goal_is_reached_and_the_vehicle_stops():
    pp = PurePursuit({1: line([0.1, 0.1], [0.6, 0.3], spacing_m=0.02)}, PursuitParams())
    (x, y, _), cmd = _drive(pp, (0.1, 0.05, 0.0), 12.0)
    assert cmd.done == (1,) and cmd[1] == (0.0, 0.0)
    assert math.hypot(x - 0.6, y - 0.3) <= pp.params.goal_tolerance_m
    pp.reset()
    assert not pp.done.any()


def test_figure_eight_is_followed_in_order_through_the_crossing():
    f = figure_eight((0.75, 0.45), 0.6, 0.25)
    pp = PurePursuit({1: f}, PursuitParams())
    start = f.points_m[0]
    heading = math.atan2(*(f.points_m[1] - start)[::-1])
    (x, y, _), _ = _drive(pp, (start[0], start[1], heading), 20.0)
    # 20 s at 0.1 m/s is 2 m of the 3.37 m lap, through the crossing and into the other lobe
    assert pp.progress_m[0] == pytest.approx(2.0, abs=0.05)
    assert np.allclose([x, y], f.point_at(pp.progress_m[0]), atol=0.01)


def test_missing_vehicles_get_stopped_and_reported():
    paths = {1: line([0, 0], [1, 0]), 2: line([0, 0.5], [1, 0.5])}
    pp = PurePursuit(paths, PursuitParams())
    pp({1: Pose(0.0, 0.0, 0.0), 2: Pose(0.0, 0.5, 0.0)})
    progress = pp.progress_m.copy()
    cmd = pp({1: Pose(0.01, 0.0, 0.0)})
    assert cmd.missing == (2,) and cmd[2] == (0.0, 0.0)
    assert cmd[1][0] > 0
    assert pp.progress_m[1] == progress[1] and np.isnan(cmd.cross_track_m[1])


def test_vectorized_follower_matches_the_one_vehicle_reference():
    rng = np.random.default_rng(3)
    paths, poses = {}, {}
    for vid in range(1, 13):
        pts = np.cumsum(rng.uniform(0.01, 0.05, (60, 2)) * [1, 1] * rng.choice([-1, 1], (60, 2)), axis=0)
        paths[vid] = Path(pts)
        i = rng.integers(0, 3)
        poses[vid] = Pose(*(pts[i] + rng.normal(0, 0.02, 2)), float(rng.uniform(-math.pi, math.pi)))
    params = PursuitParams(lookahead_m=0.06, search_ahead_m=0.1)
    pp = PurePursuit(paths, params)
    cmd = pp(poses)
    for row, vid in enumerate(paths):
        v = paths[vid].points_m
        arc = paths[vid].arc_lengths_m
        target, s, _, cross, _ = lookahead_point(v, arc, [poses[vid].x, poses[vid].y], 0.06, 0.0, 0.03, 0.1,
                                                 heading_rad=poses[vid].theta, cusp_release_m=params.goal_tolerance_m)
        assert np.allclose(pp.last_target_m[row], target, atol=1e-9)
        assert pp.progress_m[row] == pytest.approx(s, abs=1e-9)
        assert cmd.cross_track_m[row] == pytest.approx(cross, abs=1e-9)
        ideal = pursue_one(poses[vid], target, 0.1 / MICRO_MVP.max_speed_m_s, params)
        assert np.allclose(cmd[vid], saturate_thrusts(ideal[0], ideal[1], params.cap), atol=1e-9)


@pytest.mark.parametrize(
    "kwargs",
    [dict(lookahead_m=0.0), dict(lookahead_m=float("nan")), dict(cap=0.0), dict(cap=1.2), dict(speed_m_s=-0.1),
     dict(turn_in_place_rad=4.0), dict(spin_thrust=0.0)],
)
def test_bad_parameters_raise(kwargs):
    with pytest.raises(ValueError):
        PursuitParams(**kwargs)


def test_bad_follower_inputs_raise():
    with pytest.raises(ValueError, match="non-empty"):
        PurePursuit({})
    with pytest.raises(TypeError, match="Path"):
        PurePursuit({1: "a path"})
    for bad, match in ((np.zeros((0, 2)), "empty"), ([[0.2, 0.3]], "at least two"), ([[0, 0], [np.nan, 1]], "finite"),
                       ([[0, 0], [0, 0], [1, 0]], "duplicate")):
        with pytest.raises(ValueError, match=match):
            PurePursuit({1: bad})


def test_plain_waypoint_arrays_are_open_paths():
    pp = PurePursuit({1: [[0.0, 0.1], [1.0, 0.1]]}, PursuitParams(lookahead_m=0.2))
    pp({1: Pose(0.0, 0.0, 0.0)})
    assert pp.last_curvature_1_m[0] == pytest.approx(5.0)


def test_on_a_folded_path_the_heading_picks_the_leg():
    """Out to x = 0.3 and back on the same line: at x = 0.28 the way out (s = 0.28) and the way
    back (s = 0.32) are both 0 m away; facing +x it is the way out, facing -x the way back."""
    v = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.0]])
    arc = np.array([0.0, 0.3, 0.6])
    out = lookahead_point(v, arc, [0.28, 0.0], 0.04, 0.27, 0.03, 0.06, heading_rad=0.0)
    back = lookahead_point(v, arc, [0.28, 0.0], 0.04, 0.29, 0.03, 0.06, heading_rad=math.pi)
    assert out[1] == pytest.approx(0.28) and out[2] == 0
    assert back[1] == pytest.approx(0.32) and back[2] == 1


def test_the_progress_point_never_leaves_the_search_window():
    """On the way back (segment 1) the nearest point to a vehicle at x = 0.1 is s = 0.5, but the
    last progress was 0.31: the new one may be at most search_ahead (6 cm) further."""
    v = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.0]])
    arc = np.array([0.0, 0.3, 0.6])
    _t, s, j, cross, _ = lookahead_point(v, arc, [0.1, 0.0], 0.04, 0.31, 0.03, 0.06, heading_rad=math.pi)
    assert j == 1 and s == pytest.approx(0.37) and cross == pytest.approx(0.13)


def test_cusps_are_turns_of_more_than_a_right_angle_across_repeated_waypoints():
    v = np.array([[0, 0], [1, 0], [1, 0], [0.5, 0.1], [0.4, 0.6], [0.4, 1.0], [0.5, 1.0], [0.4, 1.01]], dtype=float)
    # 1: nearly back the way it came, through a repeated waypoint (the repeat itself is not one);
    # 3 and 4: gentle; 5: a right angle exactly (not more); 6: back again
    assert np.flatnonzero(cusp_vertices(v)).tolist() == [1, 6]


def test_the_target_waits_at_a_cusp_until_the_progress_reaches_it():
    v = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.0]])
    arc = np.array([0.0, 0.3, 0.6])
    at_cusp = lookahead_point(v, arc, [0.27, 0.0], 0.04, 0.26, 0.03, 0.06, heading_rad=0.0, cusp_release_m=0.01)
    assert at_cusp[0].tolist() == [0.3, 0.0] and not at_cusp[4]
    cut = lookahead_point(v, arc, [0.27, 0.0], 0.04, 0.26, 0.03, 0.06, heading_rad=0.0)
    assert cut[0][0] == pytest.approx(0.23)  # without: round the cusp, 4 cm behind the vehicle on the way back
    released = lookahead_point(v, arc, [0.295, 0.0], 0.04, 0.29, 0.03, 0.06, heading_rad=0.0, cusp_release_m=0.01)
    assert released[0][0] < 0.295  # within 1 cm of it: aim beyond, back along the way it came
