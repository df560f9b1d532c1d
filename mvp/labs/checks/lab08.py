"""Self-checks of lab 08 (reciprocal velocity obstacles).

Exercise 1: ``orca_halfplane(p_a, v_a, p_b, v_b, combined_radius_m, tau_s) -> (point, normal)``, agent A's
ORCA half-plane ``{v : (v - point) . normal >= 0}`` of velocities (m/s) against agent B.
Exercise 2: ``closest_velocity(v_pref, halfplanes) -> v``, the velocity nearest ``v_pref`` inside one or two
half-planes ``[(point, normal), ...]``.
Exercise 3: ``point_twist(velocity_xy, theta, offset_m) -> (v, omega)``, the body twist moving the point
``offset_m`` ahead of the axle at ``velocity_xy``.
Exercise 4: ``point_thrusts(velocity_xy, theta, offset_m, spec, cap) -> (left, right)``, the wheel thrusts of
that twist, scaled down together when a wheel would exceed ``cap`` on either sign.

Ground truth: :func:`mvp.planning.orca_velocities` (exercises 1 and 2: the library's new velocity for two
and three agents is the closest point in the half-planes), :func:`orca_halfplane_reference` (the same
half-plane from the geometry of the truncated cone, for the hints), the separation of the two agents over
the time horizon (exercise 2), :func:`mvp.planning.holonomic_to_twist` with the motion of the point it
produces (exercise 3) and :func:`mvp.planning.velocities_to_thrusts` (exercise 4).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ...planning.orca import OrcaParams, holonomic_to_twist, orca_velocities, velocities_to_thrusts
from ...vehicle import MICRO_MVP, VehicleSpec, thrusts_to_twist
from . import call_student, fail, passed, require_pair

__all__ = ["check_orca_halfplane", "check_closest_velocity", "check_point_twist", "check_point_thrusts",
           "orca_halfplane_reference", "closest_velocity_reference", "closest_approach_m", "library_velocities",
           "halfplane_cases", "region"]

EX1 = "Exercise 1 (orca_halfplane)"
EX2 = "Exercise 2 (closest_velocity)"
EX3 = "Exercise 3 (point_twist)"
EX4 = "Exercise 4 (point_thrusts)"

_TOL = 1e-7  # m/s: answers are exact formulas, so only rounding separates them


# --------------------------------------------------------------------------------------------- references
def _vec(value, what: str) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (2,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be a finite 2-vector; got {value!r}")
    return v


def region(p_a, v_a, p_b, v_b, combined_radius_m: float, tau_s: float) -> str:
    """Nearest part of the cone's boundary to ``v_a - v_b``: ``"arc"`` (cut-off circle), ``"left"`` or ``"right"``."""
    p = _vec(p_b, "p_b") - _vec(p_a, "p_a")
    v = _vec(v_a, "v_a") - _vec(v_b, "v_b")
    w = v - p / tau_s
    wp = float(w @ p)
    if wp < 0.0 and wp * wp > combined_radius_m ** 2 * float(w @ w):
        return "arc"
    return "left" if p[0] * w[1] - p[1] * w[0] > 0.0 else "right"


def orca_halfplane_reference(p_a, v_a, p_b, v_b, combined_radius_m: float, tau_s: float,
                             responsibility: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Agent A's ORCA half-plane against B, ``{v : (v - point) . normal >= 0}`` (m/s), from the cone's geometry.

    The velocity obstacle of A induced by B for the horizon ``tau_s`` is the cone from
    the origin tangent to the disc of radius ``combined_radius_m`` about ``p = p_b - p_a``,
    cut off by the disc of radius ``r / tau`` about ``p / tau``. ``u`` goes from the relative
    velocity ``v_a - v_b`` to the nearest point of that boundary (the cut-off arc, or the
    line of the nearer leg), ``normal`` is the boundary's outward unit normal there, and A
    takes ``responsibility`` (one half) of ``u``: ``point = v_a + responsibility * u``.

    Parameters
    ----------
    p_a, v_a, p_b, v_b : array_like, shape (2,)
        Positions (m) and velocities (m/s) of A and B.
    combined_radius_m : float
        Sum of the two radii, m (> 0, less than the distance between the agents).
    tau_s : float
        Time horizon, s (> 0).
    responsibility : float
        Share of ``u`` that A takes (0.5 reciprocal; 1 as if B kept its velocity).

    Returns
    -------
    tuple of numpy.ndarray
        ``(point, normal)``, each shape (2,).
    """
    pa, pb, va, vb = _vec(p_a, "p_a"), _vec(p_b, "p_b"), _vec(v_a, "v_a"), _vec(v_b, "v_b")
    r, tau = float(combined_radius_m), float(tau_s)
    if not (math.isfinite(tau) and tau > 0):
        raise ValueError(f"tau_s must be a time horizon > 0 s; got {tau_s!r}")
    p = pb - pa
    dist = math.hypot(*p)
    if not (math.isfinite(r) and 0 < r < dist):
        raise ValueError(f"combined_radius_m must be in (0, {dist}) m (the agents must not overlap); got {r!r}")
    v = va - vb
    kind = region(pa, va, pb, vb, r, tau)
    if kind == "arc":
        w = v - p / tau
        length = math.hypot(*w)
        normal = w / length
        u = (r / tau - length) * normal
    else:
        alpha = math.asin(r / dist)                 # the cone's half-angle
        phi = math.atan2(p[1], p[0])
        turn = alpha if kind == "left" else -alpha
        leg = np.array([math.cos(phi + turn), math.sin(phi + turn)])
        normal = np.array([-leg[1], leg[0]]) if kind == "left" else np.array([leg[1], -leg[0]])
        u = (v @ leg) * leg - v                     # onto the leg's line
    return va + responsibility * u, normal


def _violation(v: np.ndarray, halfplanes) -> np.ndarray:
    """How far (m/s) ``v`` lies outside each half-plane (<= 0 inside)."""
    return np.array([-(v - q) @ n for q, n in halfplanes])


def closest_velocity_reference(v_pref, halfplanes) -> np.ndarray:
    """The velocity nearest ``v_pref`` in the intersection of half-planes ``[(point, normal), ...]`` (m/s).

    The nearest point of a convex polygon is ``v_pref`` itself, its projection onto one
    edge's line, or a vertex (two lines crossing); the nearest feasible candidate wins.
    Raises ValueError when the half-planes have no common point.
    """
    pref = _vec(v_pref, "v_pref")
    hps = [(_vec(q, "point"), _vec(n, "normal") / math.hypot(*n)) for q, n in halfplanes]
    candidates = [pref]
    for q, n in hps:
        candidates.append(pref - ((pref - q) @ n) * n)
    for (q1, n1), (q2, n2) in itertools.combinations(hps, 2):
        det = n1[0] * n2[1] - n1[1] * n2[0]
        if abs(det) > 1e-12:
            b = np.array([q1 @ n1, q2 @ n2])
            candidates.append(np.linalg.solve(np.array([n1, n2]), b))
    feasible = [c for c in candidates if (_violation(c, hps) <= 1e-12 * (1 + np.abs(c).sum())).all()]
    if not feasible:
        raise ValueError("the half-planes have no common point")
    return min(feasible, key=lambda c: float((c - pref) @ (c - pref)))


def closest_approach_m(p_a, v_a, p_b, v_b, tau_s: float) -> float:
    """Smallest distance (m) between two points moving at constant velocities over ``[0, tau_s]``."""
    p = _vec(p_b, "p_b") - _vec(p_a, "p_a")
    dv = _vec(v_b, "v_b") - _vec(v_a, "v_a")
    speed_sq = float(dv @ dv)
    t = 0.0 if speed_sq == 0 else min(max(-float(p @ dv) / speed_sq, 0.0), tau_s)
    return float(math.hypot(*(p + t * dv)))


def library_velocities(positions_m, velocities_m_s, pref_m_s, combined_radius_m: float, tau_s: float) -> np.ndarray:
    """:func:`mvp.planning.orca_velocities` for equal discs, every agent a neighbour, no speed limit in effect."""
    params = OrcaParams(time_step_s=0.1, neighbor_dist_m=1e3, max_neighbors=10, time_horizon_s=tau_s,
                        radius_m=combined_radius_m / 2, max_speed_m_s=1e3)
    return orca_velocities(np.asarray(positions_m, float), np.asarray(velocities_m_s, float),
                           np.asarray(pref_m_s, float), params)


def halfplane_cases(count: int = 40, rng: np.random.Generator | int = 8) -> list[tuple]:
    """Random pairs ``(p_a, v_a, p_b, v_b, combined_radius_m, tau_s)`` in lab units (m, m/s, s), apart.

    The first cases are hand-made (head-on on the arc, on each leg, already diverging); the
    rest are random with speeds up to 0.15 m/s, so every part of the boundary is met.
    """
    rng = np.random.default_rng(rng)
    z = np.zeros(2)
    cases = [
        (z, np.array([0.1, 0.0]), np.array([0.3, 0.0]), np.array([-0.1, 0.0]), 0.1, 2.0),        # head-on: arc
        (z, np.array([0.1, 0.03]), np.array([0.3, 0.0]), np.array([-0.1, 0.0]), 0.1, 0.5),       # left leg
        (z, np.array([0.1, -0.03]), np.array([0.3, 0.0]), np.array([-0.1, 0.0]), 0.1, 0.5),      # right leg
        (np.array([0.4, 0.2]), np.array([-0.05, 0.0]), np.array([0.6, 0.2]), np.array([0.05, 0.0]), 0.11, 1.5),
        (np.array([0.2, 0.3]), np.array([0.0, 0.1]), np.array([0.2, 0.5]), np.zeros(2), 0.1, 3.0),
    ]
    while len(cases) < count:
        r = float(rng.uniform(0.06, 0.12))
        dist = float(rng.uniform(1.1, 4.0)) * r
        ang = float(rng.uniform(-math.pi, math.pi))
        p_a = rng.uniform(0.1, 1.2, 2)
        p_b = p_a + dist * np.array([math.cos(ang), math.sin(ang)])
        v_a, v_b = rng.uniform(-0.15, 0.15, 2), rng.uniform(-0.15, 0.15, 2)
        tau = float(rng.choice([0.5, 1.0, 1.5, 2.0, 4.0]))
        cases.append((p_a, v_a, p_b, v_b, r, tau))
    return cases


# --------------------------------------------------------------------------------------------- exercise 1
def _student_halfplane(exercise, f, name, case):
    p_a, v_a, p_b, v_b, r, tau = case
    got = call_student(exercise, f, name, p_a.copy(), v_a.copy(), p_b.copy(), v_b.copy(), r, tau)
    if not (isinstance(got, (tuple, list)) and len(got) == 2):
        fail(exercise, f"{name} should return a pair (point, normal) of 2-vectors, got {type(got).__name__} "
             f"{got!r:.60}", "end the function with `return point, normal`"
             + (" (did you forget the `return`?)" if got is None else ""))
    point = _vector(exercise, got[0], "the point")
    normal = _vector(exercise, got[1], "the normal")
    return point, normal


def _vector(exercise, value, what) -> np.ndarray:
    """The student's 2-vector as an array, or a :class:`LabCheckError` saying what came back."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (2,):
        fail(exercise, f"{what} should be a 2-vector (x, y), got {type(value).__name__} {value!r:.60}",
             "return numpy arrays of shape (2,) or pairs of numbers"
             + (" (did you forget the `return`?)" if value is None else ""))
    if not np.all(np.isfinite(arr)):
        fail(exercise, f"{what} is {_fmt(arr)}, not finite", "look for a division by zero (a zero-length vector?)")
    return arr


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:+.4f}" for x in np.asarray(v, float)) + ")"


def _describe_case(case) -> str:
    p_a, v_a, p_b, v_b, r, tau = case
    return (f"for A at {_fmt(p_a)} m moving {_fmt(v_a)} m/s, B at {_fmt(p_b)} m moving {_fmt(v_b)} m/s, "
            f"r_A + r_B = {r:.3f} m, tau = {tau:g} s")


_POINT_MISTAKES = [
    (lambda v_a, v_b, u: v_a + u, "you added all of u: with reciprocity A takes only half, point = v_A + u / 2"),
    (lambda v_a, v_b, u: v_a - u / 2, "u points from the relative velocity to the boundary: point = v_A + u / 2, "
                                      "not minus"),
    (lambda v_a, v_b, u: u / 2, "the half-plane goes through v_A + u / 2: you left out A's own velocity v_A"),
    (lambda v_a, v_b, u: v_a - v_b + u / 2, "start from A's own velocity v_A, not from the relative velocity "
                                            "v_A - v_B"),
    (lambda v_a, v_b, u: v_a, "the line must be moved by half of u from v_A (point = v_A + u / 2)"),
]
"""Wrong points a student may give with the right normal, as functions of ``(v_a, v_b, u)``, with their hints."""


def _point_mistake(answers) -> str | None:
    """The hint of the one mistake in :data:`_POINT_MISTAKES` that explains every wrong line with a right normal."""
    relevant = []
    for case, point, normal in answers:
        want_point, want_normal = orca_halfplane_reference(*case)
        if np.allclose(normal, want_normal, atol=1e-6):
            relevant.append((case[1], case[3], 2 * (want_point - case[1]), float(normal @ point), normal))
    for mistake, hint in _POINT_MISTAKES:
        if relevant and all(abs(float(n @ mistake(v_a, v_b, u)) - given) <= 1e-6
                            for v_a, v_b, u, given, n in relevant):
            return hint
    return None


def _halfplane_hint(f, cases, case, point, normal, want_point, want_normal) -> str:
    kind = region(*case)
    p_a, v_a, p_b, v_b, r, tau = case
    for swapped, hint in (((p_b, v_a, p_a, v_b, r, tau), "p = p_B - p_A points from A to B; you used p_A - p_B"),
                          ((p_a, v_b, p_b, v_a, r, tau), "the relative velocity is v = v_A - v_B; you used v_B - v_A")):
        q, n = orca_halfplane_reference(*swapped)
        if np.allclose(normal, n, atol=1e-6) and abs(float(n @ point) - float(n @ q)) <= 1e-6:
            return hint
    length = math.hypot(*normal)
    if abs(length - 1) > 1e-6 and length > 0 and np.allclose(normal / length, want_normal, atol=1e-6):
        return f"your normal points the right way but has length {length:.4f}: divide it by its length"
    if np.allclose(normal, -want_normal, atol=1e-6):
        return ("your normal points into the velocity obstacle; the normal n points out of it, the way the "
                "relative velocity must change (and A's allowed velocities are on that side)")
    if np.allclose(normal, [want_normal[1], -want_normal[0]], atol=1e-6) or \
            np.allclose(normal, [-want_normal[1], want_normal[0]], atol=1e-6):
        return "your vector runs along the boundary line; return its normal (perpendicular to the line)"
    if np.allclose(normal, want_normal, atol=1e-6):
        hint = _point_mistake([(c, *_student_halfplane(EX1, f, "orca_halfplane", c)) for c in cases])
        if hint:
            return hint
        if kind != "arc":
            return ("the nearest boundary point is on a leg here: u = (v . l) l - v with l the leg's unit "
                    "direction, v = v_A - v_B")
        return ("the nearest boundary point is on the cut-off circle here: w = v - p / tau, "
                "u = (r / tau - |w|) w / |w|")
    if kind == "arc":
        return ("here the relative velocity is nearest the cut-off circle (centre p / tau, radius r / tau, "
                "p = p_B - p_A): n = w / |w| with w = v_A - v_B - p / tau")
    side = "left" if kind == "left" else "right"
    return (f"here the relative velocity is nearest the {side} leg of the cone: the leg makes the angle "
            f"asin(r / |p|) with p = p_B - p_A, and n is the leg's unit normal pointing out of the cone")


def check_orca_halfplane(f) -> None:
    """Check ``f(p_a, v_a, p_b, v_b, combined_radius_m, tau_s)`` against the cone geometry and the library."""
    cases = halfplane_cases()
    rng = np.random.default_rng(3)
    for case in cases:
        point, normal = _student_halfplane(EX1, f, "orca_halfplane", case)
        want_point, want_normal = orca_halfplane_reference(*case)
        same = np.allclose(normal, want_normal, atol=1e-6) and abs(normal @ point - want_normal @ want_point) <= 1e-6
        if not same:
            fail(EX1, f"{_describe_case(case)}:\n  you gave point {_fmt(point)}, normal {_fmt(normal)}; "
                 f"expected the line through {_fmt(want_point)} with normal {_fmt(want_normal)} "
                 f"(nearest boundary part: {region(*case)})",
                 _halfplane_hint(f, cases, case, point, normal, want_point, want_normal))
        # the library's verdict: with one neighbour, A's new velocity is its preferred one projected onto the line
        p_a, v_a, p_b, v_b, r, tau = case
        pref = v_a + rng.normal(0.0, 0.08, 2)
        lib = library_velocities([p_a, p_b], [v_a, v_b], [pref, v_b], r, tau)[0]
        mine = closest_velocity_reference(pref, [(point, normal)])
        if not np.allclose(lib, mine, atol=1e-6):
            fail(EX1, f"{_describe_case(case)}: with the preferred velocity {_fmt(pref)} m/s, "
                 f"mvp.planning.orca_velocities picks {_fmt(lib)} m/s, but the closest velocity in your "
                 f"half-plane is {_fmt(mine)} m/s", "compare your half-plane with the equations of section 2")
    kinds = {region(*c) for c in cases}
    passed(EX1, f"Your half-planes match the truncated cone and mvp.planning.orca_velocities on {len(cases)} "
                f"pairs (nearest boundary part: {', '.join(sorted(kinds))}).")


# --------------------------------------------------------------------------------------------- exercise 2
def _student_velocity(f, pref, halfplanes) -> np.ndarray:
    got = call_student(EX2, f, "closest_velocity", pref.copy(), [(q.copy(), n.copy()) for q, n in halfplanes])
    return _vector(EX2, got, "the velocity")


def _ex2_cases() -> list[tuple[np.ndarray, list]]:
    """(v_pref, half-planes): inside, one violated, both violated (corner), projection violating the other."""
    e = np.eye(2)
    q = np.zeros(2)
    s = 1 / math.sqrt(2)
    cases = [
        (np.array([0.05, 0.02]), [(q, e[0])]),                                      # inside one
        (np.array([-0.05, 0.02]), [(q, e[0])]),                                     # outside one: projection
        (np.array([0.1, 0.0]), [(np.array([0.03, 0.01]), np.array([-s, -s]))]),     # slanted
        (np.array([0.05, 0.05]), [(q, e[0]), (q, e[1])]),                           # inside both
        (np.array([-0.05, 0.05]), [(q, e[0]), (q, e[1])]),                          # one violated
        (np.array([-0.05, -0.04]), [(q, e[0]), (q, e[1])]),                         # both: the corner
        (np.array([-0.1, 0.0]), [(q, e[0]), (np.array([0.0, 0.02]), np.array([s, -s]))]),   # projection violates
        (np.array([0.1, 0.0]), [(np.array([0.0, 0.02]), np.array([-s, -s])),
                                (q, np.array([-0.2, 1.0]) / math.hypot(0.2, 1.0))]),
    ]
    rng = np.random.default_rng(21)
    while len(cases) < 30:
        k = 1 + len(cases) % 2
        hps = []
        for _ in range(k):
            ang = rng.uniform(-math.pi, math.pi)
            hps.append((rng.uniform(-0.05, 0.05, 2), np.array([math.cos(ang), math.sin(ang)])))
        if k == 2 and abs(hps[0][1][0] * hps[1][1][1] - hps[0][1][1] * hps[1][1][0]) < 0.2:
            continue
        cases.append((rng.uniform(-0.12, 0.12, 2), hps))
    return cases


def _three_agents(rng) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float] | None:
    r = float(rng.uniform(0.08, 0.12))
    pos = [np.zeros(2)]
    for _ in range(2):
        ang = rng.uniform(-math.pi, math.pi)
        pos.append(float(rng.uniform(1.2, 2.5)) * r * np.array([math.cos(ang), math.sin(ang)]))
    pos = np.array(pos) + 0.5
    if np.hypot(*(pos[1] - pos[2])) <= 1.1 * r:
        return None
    vel = rng.uniform(-0.1, 0.1, (3, 2))
    pref = vel + rng.normal(0.0, 0.08, (3, 2))
    return pos, vel, pref, r, float(rng.choice([1.0, 2.0, 3.0]))


def check_closest_velocity(f) -> None:
    """Check ``f(v_pref, halfplanes)`` on hand-made cases, against the library, and that agents stay apart for tau."""
    cases = _ex2_cases()
    for pref, hps in cases:
        got = _student_velocity(f, pref, hps)
        want = closest_velocity_reference(pref, hps)
        if np.allclose(got, want, atol=_TOL):
            continue
        shown = (f"for v_pref = {_fmt(pref)} m/s and the half-planes "
                 + "; ".join(f"(v - {_fmt(q)}) . {_fmt(n)} >= 0" for q, n in hps)
                 + f": you gave {_fmt(got)} m/s, expected {_fmt(want)} m/s")
        outside = _violation(got, hps)
        projections = [pref - ((pref - q) @ n) * n for q, n in hps]
        if outside.max() > 1e-9:
            k = int(np.argmax(outside))
            hint = (f"your velocity is outside half-plane {k + 1} by {outside[k]:.4f} m/s: it must satisfy "
                    "(v - point) . normal >= 0 for every half-plane")
            if len(hps) == 2:
                hint += ("; when moving onto one line breaks the other half-plane, the answer is the corner where "
                         "the two lines cross")
            if np.allclose(got, pref, atol=_TOL):
                hint = "v_pref is outside a half-plane here: move it onto that half-plane's line (project it)"
            elif len(hps) == 2 and any(np.allclose(got, c, atol=_TOL) for c in projections):
                hint = ("after projecting onto one line, check the other half-plane too: when the projection "
                        "violates it, the answer is the corner where the two lines cross")
        elif np.allclose(got, pref - 2 * ((pref - hps[0][0]) @ hps[0][1]) * hps[0][1], atol=_TOL):
            hint = ("you reflected v_pref across the line; the closest point is the projection "
                    "(move by the distance once)")
        elif len(hps) == 2:
            hint = ("there is a closer velocity inside both half-planes: try v_pref, its projection onto each "
                    "line, and the corner, and keep the nearest that satisfies both")
        else:
            hint = "when v_pref satisfies the half-plane it is the answer; otherwise project it onto the line"
        fail(EX2, shown, hint)
    # against the library: agent 0 of three has two ORCA half-planes
    rng = np.random.default_rng(13)
    compared = 0
    while compared < 12:
        scene = _three_agents(rng)
        if scene is None:
            continue
        pos, vel, pref, r, tau = scene
        hps = [orca_halfplane_reference(pos[0], vel[0], pos[j], vel[j], r, tau) for j in (1, 2)]
        n1, n2 = hps[0][1], hps[1][1]
        if abs(n1[0] * n2[1] - n1[1] * n2[0]) < 0.05:
            continue                                    # nearly parallel lines: skip (may be infeasible)
        lib = library_velocities(pos, vel, pref, r, tau)[0]
        got = _student_velocity(f, pref[0], hps)
        if not np.allclose(got, lib, atol=1e-6):
            fail(EX2, f"three agents at {_fmt(pos[0])}, {_fmt(pos[1])}, {_fmt(pos[2])} m: "
                 f"mvp.planning.orca_velocities gives agent 0 the velocity {_fmt(lib)} m/s, your closest_velocity "
                 f"{_fmt(got)} m/s", "your function must handle two half-planes: check the corner case")
        compared += 1
    # reciprocity: both agents choose in their own half-plane, and they stay apart for the whole horizon
    pairs = halfplane_cases(20, rng=31)
    for case in pairs:
        p_a, v_a, p_b, v_b, r, tau = case
        pref_a, pref_b = v_a + (p_b - p_a), v_b + (p_a - p_b)              # both head for the other
        new_a = _student_velocity(f, pref_a, [orca_halfplane_reference(p_a, v_a, p_b, v_b, r, tau)])
        new_b = _student_velocity(f, pref_b, [orca_halfplane_reference(p_b, v_b, p_a, v_a, r, tau)])
        gap = closest_approach_m(p_a, new_a, p_b, new_b, tau)
        if gap < r - 1e-6:
            fail(EX2, f"{_describe_case(case)}: with your new velocities {_fmt(new_a)} and {_fmt(new_b)} m/s the "
                 f"two discs come within {gap:.4f} m < r_A + r_B = {r:.3f} m before tau",
                 "each agent's velocity must lie inside its own half-plane")
    passed(EX2, f"Your velocities match mvp.planning.orca_velocities on {len(cases)} cases and 12 groups of three "
                f"agents; with them, {len(pairs)} pairs heading for each other stay r_A + r_B apart for the whole "
                f"horizon.")


# --------------------------------------------------------------------------------------------- exercise 3
def _twist_cases() -> list[tuple[np.ndarray, float, float]]:
    rng = np.random.default_rng(4)
    cases = [(np.array([0.1, 0.0]), 0.0, 0.01), (np.array([0.0, 0.05]), 0.0, 0.02),
             (np.array([-0.08, 0.0]), 0.0, 0.01), (np.array([0.03, -0.04]), 2.5, 0.015)]
    cases += [(rng.normal(0, 0.08, 2), float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0.005, 0.04)))
              for _ in range(10)]
    return cases


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-9)


def check_point_twist(f) -> None:
    """Check ``f(velocity_xy, theta, offset_m)`` against :func:`mvp.planning.holonomic_to_twist` and the motion."""
    for vel, theta, offset in _twist_cases():
        got = call_student(EX3, f, "point_twist", vel.copy(), theta, offset)
        v, w = require_pair(EX3, got, "the twist (v, omega)")
        want_v, want_w = (float(x) for x in holonomic_to_twist(vel, theta, offset))
        if _close(v, want_v) and _close(w, want_w):
            continue
        c, s = math.cos(theta), math.sin(theta)
        moved = v * np.array([c, s]) + w * offset * np.array([-s, c])
        hint = ("v = cos(theta) vx + sin(theta) vy (the part along the heading), "
                "omega = (-sin(theta) vx + cos(theta) vy) / offset")
        if _close(v, want_w) and _close(w, want_v):
            hint = "v and omega are swapped: return (v, omega)"
        elif _close(v, want_v) and _close(w, want_w * offset):
            hint = "omega * offset is the point's sideways speed; divide by offset_m to get omega in rad/s"
        elif _close(v, want_v) and _close(w, -want_w):
            hint = "omega has the wrong sign: a velocity to the vehicle's left (positive sideways part) turns it left"
        elif _close(v, want_v) and _close(w, want_w * offset ** 2):
            hint = "divide the sideways speed by offset_m, do not multiply"
        fail(EX3, f"for the velocity {_fmt(vel)} m/s at heading {theta:.3f} rad, offset {offset} m: you gave "
             f"v = {v:.4f} m/s, omega = {w:.4f} rad/s, expected v = {want_v:.4f} m/s, omega = {want_w:.4f} rad/s "
             f"(with yours the point moves at {_fmt(moved)} m/s)", hint)
    passed(EX3, "With your twist the point ahead of the axle moves exactly at the velocity ORCA chose, "
                "on all 14 cases.")


# --------------------------------------------------------------------------------------------- exercise 4
def _thrust_cases() -> list[tuple[np.ndarray, float, float, float]]:
    rng = np.random.default_rng(6)
    cases = [(np.array([0.05, 0.0]), 0.0, 0.01, 0.7),           # slow, straight ahead: no saturation
             (np.array([0.3, 0.0]), 0.0, 0.01, 0.7),            # too fast forward
             (np.array([-0.3, 0.0]), 0.0, 0.01, 0.7),           # too fast backward: saturation on the negative side
             (np.array([0.0, 0.05]), 0.0, 0.01, 0.7),           # sideways: a spin
             (np.array([-0.2, -0.05]), 0.4, 0.02, 0.5)]
    cases += [(rng.normal(0, 0.15, 2), float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0.005, 0.03)),
               float(rng.choice([0.5, 0.7, 1.0]))) for _ in range(12)]
    return cases


def _raw_thrusts(vel, theta, offset, spec):
    v, w = (float(x) for x in holonomic_to_twist(vel, theta, offset))
    r, L, m = spec.wheel_radius_m, spec.axle_length_m, spec.max_wheel_speed_rad_s
    return np.array([(v - 0.5 * L * w) / r / m, (v + 0.5 * L * w) / r / m])


def check_point_thrusts(f, spec: VehicleSpec = MICRO_MVP) -> None:
    """Check ``f(velocity_xy, theta, offset_m, spec, cap)`` against :func:`mvp.planning.velocities_to_thrusts`."""
    for vel, theta, offset, cap in _thrust_cases():
        got = np.array(require_pair(EX4, call_student(EX4, f, "point_thrusts", vel.copy(), theta, offset, spec, cap),
                                    "the thrusts (left, right)"))
        want = np.array([float(x) for x in velocities_to_thrusts(vel, theta, offset, spec, cap)])
        if np.allclose(got, want, rtol=1e-6, atol=1e-9):
            continue
        raw = _raw_thrusts(vel, theta, offset, spec)
        peak_pos = max(raw.max(), 0.0)
        hint = ("wheel speeds (v -/+ L omega / 2) / r, thrusts = wheel speed / max_wheel_speed_rad_s; when either "
                "|thrust| exceeds cap, scale both by cap / max(|left|, |right|)")
        if np.allclose(got, raw, rtol=1e-6, atol=1e-9) and raw.min() < -cap and raw.max() <= cap:
            hint = ("saturate on both signs: here a backward thrust exceeds the cap; compare max(|left|, |right|) "
                    "with the cap")
        elif np.allclose(got, raw, rtol=1e-6, atol=1e-9):
            hint = ("a wheel exceeds the cap here: scale both thrusts by the same factor cap / max(|left|, |right|) "
                    "so the point still moves in the chosen direction")
        elif np.allclose(got, np.clip(raw, -cap, cap), rtol=1e-6, atol=1e-9):
            hint = ("clipping each wheel on its own changes their ratio and so the direction the point moves; "
                    "scale both by one factor instead")
        elif peak_pos > 0 and np.allclose(got, raw * min(1.0, cap / peak_pos), rtol=1e-6, atol=1e-9):
            hint = "saturate on both signs: compare max(|left|, |right|) with the cap, backward thrusts too"
        elif np.allclose(got, want[::-1], rtol=1e-6, atol=1e-9):
            hint = "left and right are swapped: turning left (omega > 0) needs the right wheel faster"
        elif np.allclose(got, raw * spec.max_wheel_speed_rad_s, rtol=1e-6, atol=1e-9):
            hint = "those are wheel speeds in rad/s: divide by spec.max_wheel_speed_rad_s to get thrusts"
        fail(EX4, f"for the velocity {_fmt(vel)} m/s at heading {theta:.3f} rad, offset {offset} m, cap {cap}: "
             f"you gave ({got[0]:.4f}, {got[1]:.4f}), expected ({want[0]:.4f}, {want[1]:.4f})", hint)
    # the point moves in the direction asked for, even when saturated
    vel, theta, offset, cap = np.array([-0.25, 0.12]), 1.0, 0.01, 0.7
    left, right = require_pair(EX4, call_student(EX4, f, "point_thrusts", vel.copy(), theta, offset, spec, cap),
                               "the thrusts (left, right)")
    v, w = thrusts_to_twist(left, right, spec)
    c, s = math.cos(theta), math.sin(theta)
    moved = float(v) * np.array([c, s]) + float(w) * offset * np.array([-s, c])
    angle = math.degrees(math.atan2(moved[0] * vel[1] - moved[1] * vel[0], moved @ vel))
    passed(EX4, f"Asked for {_fmt(vel)} m/s (beyond the cap), the point moves at {_fmt(moved)} m/s: "
                f"{math.hypot(*moved) / math.hypot(*vel):.0%} of the speed, {abs(angle):.1e} deg off the direction.")
