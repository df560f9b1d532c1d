"""Lab 08 self-checks: right answers pass; wrong answers fail with a message a student understands.

The checks' references are tested here against independent ground truth: the nearest point of the velocity
obstacle's boundary found by dense sampling (membership by the closest approach over the horizon, no cone
formula), the library's ORCA velocities, and scipy's constrained optimiser.
"""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest
from scipy.optimize import LinearConstraint, minimize

from mvp.labs.checks import lab08
from mvp.testing import check_failure

failure = check_failure  # the LabCheckError a wrong answer must raise


# ------------------------------------------------------------------- reference answers (independent of the checks)
def halfplane_ok(p_a, v_a, p_b, v_b, r, tau, share=0.5, legs_only=False):
    """ORCA half-plane with complex numbers: the legs are p rotated by +-asin(r / |p|)."""
    p = complex(*(np.asarray(p_b) - np.asarray(p_a)))
    v = complex(*(np.asarray(v_a) - np.asarray(v_b)))
    w = v - p / tau
    dot = (w * p.conjugate()).real
    if not legs_only and dot < 0 and dot ** 2 > r * r * abs(w) ** 2:
        n = w / abs(w)
        u = (r / tau - abs(w)) * n
    else:
        left = (p.conjugate() * w).imag > 0
        turn = cmath.exp(1j * math.asin(r / abs(p)) * (1 if left else -1))
        leg = p / abs(p) * turn
        n = leg * (1j if left else -1j)
        u = (v * leg.conjugate()).real * leg - v
    point = complex(*v_a) + share * u
    return np.array([point.real, point.imag]), np.array([n.real, n.imag])


def closest_ok(v_pref, halfplanes):
    """Brute force on candidates, written differently: loop over subsets of active lines."""
    pref = np.asarray(v_pref, float)
    hps = [(np.asarray(q, float), np.asarray(n, float)) for q, n in halfplanes]

    def feasible(x):
        return all(float((x - q) @ n) >= -1e-12 for q, n in hps)

    best = pref if feasible(pref) else None
    for q, n in hps:
        x = pref + max(0.0, -float((pref - q) @ n)) * n
        if feasible(x) and (best is None or np.sum((x - pref) ** 2) < np.sum((best - pref) ** 2)):
            best = x
    for i in range(len(hps)):
        for j in range(i + 1, len(hps)):
            a = np.array([hps[i][1], hps[j][1]])
            if abs(np.linalg.det(a)) < 1e-12:
                continue
            x = np.linalg.solve(a, [hps[i][0] @ hps[i][1], hps[j][0] @ hps[j][1]])
            if feasible(x) and (best is None or np.sum((x - pref) ** 2) < np.sum((best - pref) ** 2)):
                best = x
    return best


def twist_ok(vel, theta, offset):
    heading = complex(math.cos(theta), math.sin(theta))
    body = complex(*vel) / heading                   # the velocity in the body frame
    return body.real, body.imag / offset


def thrusts_ok(vel, theta, offset, spec, cap, mode="right"):
    v, w = twist_ok(vel, theta, offset)
    top = spec.wheel_radius_m * spec.max_wheel_speed_rad_s
    left, right = (v - w * spec.axle_length_m / 2) / top, (v + w * spec.axle_length_m / 2) / top
    if mode == "raw":
        return left, right
    if mode == "clip":
        return float(np.clip(left, -cap, cap)), float(np.clip(right, -cap, cap))
    peak = max(left, right) if mode == "positive" else max(abs(left), abs(right))
    k = min(1.0, cap / peak) if peak > 0 else 1.0
    return left * k, right * k


@pytest.mark.parametrize("check, answer, name", [
    (lab08.check_orca_halfplane, halfplane_ok, "Exercise 1 (orca_halfplane)"),
    (lab08.check_closest_velocity, closest_ok, "Exercise 2 (closest_velocity)"),
    (lab08.check_point_twist, twist_ok, "Exercise 3 (point_twist)"),
    (lab08.check_point_thrusts, thrusts_ok, "Exercise 4 (point_thrusts)"),
])
def test_right_answers_pass_with_a_friendly_message(check, answer, name, capsys):
    check(answer)
    assert capsys.readouterr().out.startswith(f"Well done: {name} is correct.")


def test_answers_as_lists_and_tuples_are_accepted(capsys):
    lab08.check_orca_halfplane(lambda *a: tuple(list(x) for x in halfplane_ok(*a)))
    lab08.check_closest_velocity(lambda v, h: list(closest_ok(v, h)))
    assert capsys.readouterr().out.count("Well done") == 2


# ----------------------------------------------------------------------------- the ground truth the checks use
def _boundary_distance(p, r, tau, v, samples=200001):
    """Distance (m/s) from v to the boundary of the truncated cone, by dense sampling of the boundary."""
    dist = math.hypot(*p)
    alpha, phi = math.asin(r / dist), math.atan2(p[1], p[0])
    tangent = math.sqrt(dist * dist - r * r) / tau            # where the legs meet the cut-off circle
    t = np.linspace(tangent, tangent + 2.0, samples)[:, None]
    pts = [t * np.array([math.cos(phi + s * alpha), math.sin(phi + s * alpha)]) for s in (-1, 1)]
    ang = phi + math.pi + np.linspace(-(math.pi / 2 - alpha), math.pi / 2 - alpha, samples)
    pts.append(np.asarray(p) / tau + r / tau * np.stack([np.cos(ang), np.sin(ang)], 1))
    return min(float(np.hypot(*(q - v).T).min()) for q in pts)


def test_reference_u_reaches_the_nearest_boundary_point_from_inside_the_obstacle():
    rng = np.random.default_rng(0)
    checked = {"arc": 0, "left": 0, "right": 0}
    while min(checked.values()) < 6:
        r, tau = rng.uniform(0.06, 0.12), float(rng.choice([0.5, 1.0, 2.0]))
        a = rng.uniform(-math.pi, math.pi)
        p = rng.uniform(1.2, 4.0) * r * np.array([math.cos(a), math.sin(a)])
        v = rng.uniform(-0.3, 0.3, 2)
        if lab08.closest_approach_m(np.zeros(2), v, p, np.zeros(2), tau) >= r:
            continue                                        # only velocities inside the obstacle
        kind = lab08.region(np.zeros(2), v, p, np.zeros(2), r, tau)
        point, normal = lab08.orca_halfplane_reference(np.zeros(2), v, p, np.zeros(2), r, tau)
        u = 2 * (point - v)
        assert math.hypot(*u) == pytest.approx(_boundary_distance(p, r, tau, v), abs=2e-5)
        assert math.hypot(*normal) == pytest.approx(1.0)
        # v + u is on the boundary; a step along n leaves the obstacle, a step against it enters it
        assert lab08.closest_approach_m(np.zeros(2), v + u, p, np.zeros(2), tau) == pytest.approx(r, abs=1e-9)
        assert lab08.closest_approach_m(np.zeros(2), v + u + 1e-4 * normal, p, np.zeros(2), tau) > r
        assert lab08.closest_approach_m(np.zeros(2), v + u - 1e-4 * normal, p, np.zeros(2), tau) < r
        checked[kind] += 1


def test_reference_half_plane_is_the_one_orca_velocities_uses():
    rng = np.random.default_rng(1)
    for case in lab08.halfplane_cases(200, rng=5):
        p_a, v_a, p_b, v_b, r, tau = case
        point, normal = lab08.orca_halfplane_reference(*case)
        np.testing.assert_allclose(point, halfplane_ok(*case)[0], atol=1e-12)
        np.testing.assert_allclose(normal, halfplane_ok(*case)[1], atol=1e-12)
        pref = v_a + rng.normal(0.0, 0.1, 2)
        lib = lab08.library_velocities([p_a, p_b], [v_a, v_b], [pref, v_b], r, tau)[0]
        offset = float((pref - point) @ normal)
        np.testing.assert_allclose(lib, pref - min(offset, 0.0) * normal, atol=1e-9)


def test_half_plane_cases_meet_every_part_of_the_boundary_and_never_overlap():
    cases = lab08.halfplane_cases()
    assert {lab08.region(*c) for c in cases} == {"arc", "left", "right"}
    assert sum(lab08.region(*c) != "arc" for c in cases) >= 6
    assert all(math.hypot(*(c[2] - c[0])) > c[4] for c in cases)
    inside = [lab08.closest_approach_m(c[0], c[1], c[2], c[3], c[5]) < c[4] for c in cases]
    assert any(inside) and not all(inside)                   # some pairs would collide, some would not


def test_closest_velocity_reference_is_the_constrained_optimum():
    rng = np.random.default_rng(2)
    compared = 0
    for _ in range(60):
        k = int(rng.integers(1, 4))
        hps = []
        for _ in range(k):
            a = rng.uniform(-math.pi, math.pi)
            hps.append((rng.uniform(-0.05, 0.05, 2), np.array([math.cos(a), math.sin(a)])))
        pref = rng.uniform(-0.15, 0.15, 2)
        try:
            got = lab08.closest_velocity_reference(pref, hps)
        except ValueError:
            continue                                            # empty intersection: nothing to compare
        # in cm/s, so that the optimiser's tolerances suit the numbers
        normals = np.array([n for _, n in hps])
        bounds = np.array([100 * q @ n for q, n in hps])
        ref = minimize(lambda x: np.sum((x - 100 * pref) ** 2), 100 * pref, jac=lambda x: 2 * (x - 100 * pref),
                       hess=lambda x: 2 * np.eye(2), method="trust-constr",
                       constraints=[LinearConstraint(normals, bounds, np.inf)], options={"gtol": 1e-12, "xtol": 1e-12})
        assert ref.status in (1, 2), ref.message
        np.testing.assert_allclose(100 * got, ref.x, atol=1e-3)        # the optimiser stops near the optimum
        assert np.all(normals @ (100 * got) >= bounds - 1e-9)           # ours is feasible, and no worse
        assert np.sum((100 * got - 100 * pref) ** 2) <= ref.fun + 1e-9
        compared += 1
    assert compared >= 40


def test_closest_approach_matches_dense_sampling():
    rng = np.random.default_rng(4)
    for _ in range(20):
        p_a, v_a, p_b, v_b = (rng.normal(0, 0.2, 2) for _ in range(4))
        tau = rng.uniform(0.5, 3.0)
        t = np.linspace(0.0, tau, 100001)[:, None]
        sampled = np.hypot(*((p_b + t * v_b) - (p_a + t * v_a)).T).min()
        assert lab08.closest_approach_m(p_a, v_a, p_b, v_b, tau) == pytest.approx(sampled, abs=1e-6)


def test_reference_refuses_overlapping_discs_and_bad_horizons():
    with pytest.raises(ValueError, match="combined_radius_m"):
        lab08.orca_halfplane_reference((0, 0), (0, 0), (0.05, 0), (0, 0), 0.1, 1.0)
    with pytest.raises(ValueError, match="tau_s"):
        lab08.orca_halfplane_reference((0, 0), (0, 0), (0.5, 0), (0, 0), 0.1, 0.0)
    with pytest.raises(ValueError, match="no common point"):
        lab08.closest_velocity_reference((0, 0), [((0.1, 0), (1, 0)), ((-0.1, 0), (-1, 0))])


# ------------------------------------------------------------------------------------- exercise 1, wrong answers
def test_halfplane_with_all_of_u():
    err = failure(lab08.check_orca_halfplane, lambda *a: halfplane_ok(*a, share=1.0))
    assert "expected the line through" in err.problem and "you gave point" in err.problem
    assert "you added all of u: with reciprocity A takes only half" in err.hint


def test_halfplane_through_half_of_u_alone():
    def no_own_velocity(*a):
        point, normal = halfplane_ok(*a)
        return point - np.asarray(a[1]), normal

    err = failure(lab08.check_orca_halfplane, no_own_velocity)
    assert "you left out A's own velocity v_A" in err.hint


def test_halfplane_from_the_relative_velocity():
    def relative(*a):
        point, normal = halfplane_ok(*a)
        return point - np.asarray(a[3]), normal

    err = failure(lab08.check_orca_halfplane, relative)
    assert "not from the relative velocity v_A - v_B" in err.hint


def test_halfplane_with_p_from_b_to_a():
    def reversed_p(p_a, v_a, p_b, v_b, r, tau):
        return halfplane_ok(p_b, v_a, p_a, v_b, r, tau)

    err = failure(lab08.check_orca_halfplane, reversed_p)
    assert "you used p_A - p_B" in err.hint


def test_halfplane_normal_pointing_into_the_obstacle():
    def inward(*a):
        point, normal = halfplane_ok(*a)
        return point, -normal

    err = failure(lab08.check_orca_halfplane, inward)
    assert "normal points into the velocity obstacle" in err.hint


def test_halfplane_direction_instead_of_normal():
    def along(*a):
        point, normal = halfplane_ok(*a)
        return point, np.array([normal[1], -normal[0]])

    err = failure(lab08.check_orca_halfplane, along)
    assert "runs along the boundary line; return its normal" in err.hint


def test_halfplane_normal_not_unit():
    def long(*a):
        point, normal = halfplane_ok(*a)
        return point, 3 * normal

    err = failure(lab08.check_orca_halfplane, long)
    assert "has length 3.0000: divide it by its length" in err.hint


def test_halfplane_without_the_cut_off_circle():
    err = failure(lab08.check_orca_halfplane, lambda *a: halfplane_ok(*a, legs_only=True))
    assert "nearest boundary part: arc" in err.problem and "cut-off circle" in err.hint


def test_halfplane_returning_nothing():
    err = failure(lab08.check_orca_halfplane, lambda *a: None)
    assert "should return a pair (point, normal)" in err.problem and "forget the `return`" in err.hint


# ------------------------------------------------------------------------------------- exercise 2, wrong answers
def test_closest_velocity_that_ignores_the_half_planes():
    err = failure(lab08.check_closest_velocity, lambda v, h: np.asarray(v, float))
    assert "you gave" in err.problem and "project it" in err.hint


def test_closest_velocity_projecting_onto_the_first_line_only():
    def first_only(v, hps):
        q, n = hps[0]
        v = np.asarray(v, float)
        return v - min(0.0, float((v - q) @ n)) * n

    err = failure(lab08.check_closest_velocity, first_only)
    assert "outside half-plane 2" in err.hint or "check the other half-plane too" in err.hint


def test_closest_velocity_reflecting_instead_of_projecting():
    def reflect(v, hps):
        v = np.asarray(v, float)
        for q, n in hps:
            v = v - 2 * min(0.0, float((v - q) @ n)) * n
        return v

    err = failure(lab08.check_closest_velocity, reflect)
    assert "reflected v_pref across the line" in err.hint


def test_closest_velocity_projecting_in_turn_without_the_corner():
    def in_turn(v, hps):
        v = np.asarray(v, float)
        for q, n in hps:
            v = v - min(0.0, float((v - q) @ n)) * n
        return v

    err = failure(lab08.check_closest_velocity, in_turn)
    assert "expected" in err.problem and "corner" in err.hint


def test_closest_velocity_returning_a_scalar():
    err = failure(lab08.check_closest_velocity, lambda v, h: 0.0)
    assert "the velocity should be a 2-vector" in err.problem


# ------------------------------------------------------------------------------------- exercise 3, wrong answers
def test_twist_swapped():
    err = failure(lab08.check_point_twist, lambda vel, th, off: twist_ok(vel, th, off)[::-1])
    assert "v and omega are swapped" in err.hint


def test_twist_without_dividing_by_the_offset():
    err = failure(lab08.check_point_twist, lambda vel, th, off: (twist_ok(vel, th, off)[0],
                                                                 twist_ok(vel, th, off)[1] * off))
    assert "divide by offset_m" in err.hint and "the point moves at" in err.problem


def test_twist_with_the_wrong_turn_sign():
    err = failure(lab08.check_point_twist, lambda vel, th, off: (twist_ok(vel, th, off)[0],
                                                                 -twist_ok(vel, th, off)[1]))
    assert "omega has the wrong sign" in err.hint


def test_twist_that_ignores_the_heading():
    err = failure(lab08.check_point_twist, lambda vel, th, off: (vel[0], vel[1] / off))
    assert "heading 2.500 rad" in err.problem and "cos(theta) vx + sin(theta) vy" in err.hint


# ------------------------------------------------------------------------------------- exercise 4, wrong answers
def test_thrusts_without_saturation():
    err = failure(lab08.check_point_thrusts, lambda *a: thrusts_ok(*a, mode="raw"))
    assert "cap 0.7" in err.problem and "scale both thrusts by the same factor" in err.hint


def test_thrusts_clipped_wheel_by_wheel():
    err = failure(lab08.check_point_thrusts, lambda *a: thrusts_ok(*a, mode="clip"))
    assert "clipping each wheel on its own changes their ratio" in err.hint


def test_thrusts_saturated_only_forward():
    err = failure(lab08.check_point_thrusts, lambda *a: thrusts_ok(*a, mode="positive"))
    assert "(-0.3000, +0.0000) m/s" in err.problem and "saturate on both signs" in err.hint


def test_thrusts_swapped():
    err = failure(lab08.check_point_thrusts, lambda *a: thrusts_ok(*a)[::-1])
    assert "left and right are swapped" in err.hint



# ------------------------------------------------------------------------------ the switch to the real fleet
@pytest.mark.timeout(300)
def test_switch_cell_drives_the_twin_fleet_towards_the_opposite_side_and_stops():
    """With MVP_REAL_FLEET=1 the switch cell rehearses, connects to the hardware twin and runs the swap there."""
    from pathlib import Path

    from mvp.testing import require_module

    for module in ("nbclient", "ipykernel", "ipywidgets", "ipympl", "zmq"):
        require_module(module, "runs lab 08 against the hardware twin")
    from mvp.arena import Arena
    from mvp.geometry import Pose
    from mvp.labs.execute import execute_on_twin
    from mvp.planning.scenarios import circle_swap

    starts, _, headings = circle_swap(8, Arena(), radius_m=0.38)
    start = {k + 1: Pose(float(s[0] - 0.01 * math.cos(h)), float(s[1] - 0.01 * math.sin(h)), float(h))
             for k, (s, h) in enumerate(zip(starts, headings))}
    notebook = Path(__file__).resolve().parents[2] / "solutions" / "08-reciprocal-velocity-obstacles.ipynb"
    run = execute_on_twin(notebook, start)
    result, state, switch = run.result, run.vehicles, run.switch
    assert result.raised == {}, result.raised
    assert result.output_text(switch).count("PRE-FLIGHT OK") == 2     # the rehearsal, then the real run's report
    centre = np.array(Arena().centre)
    for vid, pose in start.items():
        v = state[str(vid)]
        before = math.dist((pose.x, pose.y), centre)
        after = math.dist((v["x"], v["y"]), centre)
        assert after < before - 0.05, f"vehicle {vid} did not drive towards the centre"
        assert tuple(v["thrust"]) == (0.0, 0.0), "the vehicles stop after the program"
