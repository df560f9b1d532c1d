"""ORCA: against an independent optimiser, against RVO2 (pyrvo, optional), compiled against numpy, the DDR mapping."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from mvp.arena import Arena
from mvp.planning.obstacles import BoxObstacle, CircleObstacle
from mvp.planning.orca import (OrcaParams, OrcaSim, _agent_lines, _half_planes, _lp2, _neighbours,
                               control_point_radius_m, holonomic_to_twist, orca_velocities, static_lines,
                               velocities_to_thrusts)
from mvp.planning.orca_kernel import solve_lines
from mvp.planning.orca_lp import solve_lines_numpy
from mvp.planning.scenarios import circle_swap
from mvp.testing import require_module
from mvp.vehicle import MICRO_MVP, thrusts_to_twist

RVO_DEMO = OrcaParams(time_step_s=0.25, neighbor_dist_m=15.0, max_neighbors=10, time_horizon_s=10.0,
                      time_horizon_obst_s=10.0, radius_m=1.5, max_speed_m_s=2.0)


def _random_state(n, seed, spacing=4.0):
    rng = np.random.default_rng(seed)
    k = int(math.ceil(math.sqrt(n)))
    grid = np.stack(np.meshgrid(np.arange(k), np.arange(k)), -1).reshape(-1, 2)[:n] * spacing
    pos = grid + rng.uniform(-0.3, 0.3, (n, 2)) * (spacing - 3.05)
    return pos, rng.normal(0, 1.0, (n, 2)), rng.normal(0, 1.5, (n, 2))


def _circle_jam(n=100, steps=300):
    ang = np.arange(n) * 2 * np.pi / n
    start = 60.0 * np.stack([np.cos(ang), np.sin(ang)], 1)
    sim = OrcaSim(start, -start, RVO_DEMO)
    for _ in range(steps):
        sim.step()
    return sim.pos, sim.vel, sim.preferred()


def _lines_and_feasible(pos, vel, pref, params):
    n = len(pos)
    idx, valid = _neighbours(pos, params)
    p, d = _agent_lines(pos, vel, np.full(n, params.radius_m), idx, valid, params)
    _, fail = _lp2(p[..., 0] + 1j * p[..., 1], d[..., 0] + 1j * d[..., 1], valid,
                   np.full(n, params.max_speed_m_s), pref[:, 0] + 1j * pref[:, 1])
    return p, d, valid, fail >= valid.shape[1]


def test_feasible_velocities_are_the_constrained_optimum():
    """Independent reference: SLSQP on min |v - v_pref|^2 over the same half-planes and speed disc."""
    pos, vel, pref = _random_state(30, 0)
    out = orca_velocities(pos, vel, pref, RVO_DEMO)
    p, d, valid, feasible = _lines_and_feasible(pos, vel, pref, RVO_DEMO)
    assert feasible.sum() >= 15
    for a in np.flatnonzero(feasible):
        lines = [(p[a, k], d[a, k]) for k in np.flatnonzero(valid[a])]
        cons = [{"type": "ineq", "fun": (lambda v, q=q, e=e: e[0] * (v[1] - q[1]) - e[1] * (v[0] - q[0]))}
                for q, e in lines]
        cons.append({"type": "ineq", "fun": lambda v: RVO_DEMO.max_speed_m_s ** 2 - v @ v})
        ref = minimize(lambda v: np.sum((v - pref[a]) ** 2), np.zeros(2), constraints=cons, method="SLSQP",
                       options={"ftol": 1e-12, "maxiter": 500})
        assert ref.success
        np.testing.assert_allclose(out[a], ref.x, atol=1e-4)


def _numpy_reference(pos, vel, pref, params):
    """orca_velocities with the numpy linear programs (the reference of the compiled ones)."""
    n = len(pos)
    point, direc, valid, num_obst = _half_planes(pos, vel, np.full(n, params.radius_m), params, None, (), 0.0)
    return solve_lines_numpy(point, direc, valid, num_obst, np.full(n, params.max_speed_m_s), pref)


def test_velocities_agree_with_rvo2():
    require_module("pyrvo", "pyrvo (RVO2 bindings) is the optional independent ORCA reference")
    import pyrvo

    states = [_random_state(30, s) for s in range(6)] + [_circle_jam(steps=100), _circle_jam()]
    checked = 0
    for pos, vel, pref in states:
        sim = pyrvo.RVOSimulator(RVO_DEMO.time_step_s, RVO_DEMO.neighbor_dist_m, RVO_DEMO.max_neighbors,
                                 RVO_DEMO.time_horizon_s, RVO_DEMO.time_horizon_obst_s, RVO_DEMO.radius_m,
                                 RVO_DEMO.max_speed_m_s)
        for q in pos:
            sim.add_agent((float(q[0]), float(q[1])))
        for i in range(len(pos)):
            sim.set_agent_velocity(i, (float(vel[i, 0]), float(vel[i, 1])))
            sim.set_agent_pref_velocity(i, (float(pref[i, 0]), float(pref[i, 1])))
        sim.do_step()
        ref = np.array([[sim.get_agent_velocity(i).x, sim.get_agent_velocity(i).y] for i in range(len(pos))])
        feasible = _lines_and_feasible(pos, vel, pref, RVO_DEMO)[3]
        for ours in (orca_velocities(pos, vel, pref, RVO_DEMO), _numpy_reference(pos, vel, pref, RVO_DEMO)):
            assert np.abs(ours - ref)[feasible].max() <= 1e-3
            assert np.abs(ours - ref).max() <= 2e-3   # the 3-D fallback too (RVO2 computes in float32)
        checked += int(feasible.sum())
    assert checked > 100


def _twin_cases():
    """Half-planes ``(point, direction, valid, num_obst, max_speed, pref)`` of varied scenes, many infeasible."""
    for seed in range(8):
        pos, vel, pref = _random_state(30, seed, spacing=3.3 if seed % 2 else 4.0)
        rng = np.random.default_rng(100 + seed)
        n = len(pos)
        radius, vmax = rng.uniform(1.2, 1.6, n), rng.uniform(1.0, 3.0, n)
        yield *_half_planes(pos, vel, radius, RVO_DEMO, None, (), 0.0), vmax, pref
    for steps in (100, 300):
        pos, vel, pref = _circle_jam(steps=steps)
        n = len(pos)
        yield *_half_planes(pos, vel, np.full(n, RVO_DEMO.radius_m), RVO_DEMO, None, (), 0.0), \
            np.full(n, RVO_DEMO.max_speed_m_s), pref
    # a crowd in the arena around obstacles: static lines at the front, some agents pressed into walls
    arena = Arena()
    params = OrcaParams(radius_m=0.06, max_speed_m_s=0.1)
    obstacles = [CircleObstacle(0.75, 0.45, 0.08), BoxObstacle(0.2, 0.6, 0.3, 0.7)]
    starts, goals, _ = circle_swap(20, arena, radius_m=0.38)
    sim = OrcaSim(starts, goals, params, arena=arena, obstacles=obstacles)
    rng = np.random.default_rng(7)
    for step in range(120):
        sim.step()
        if step % 8 == 0:
            vel = sim.vel + rng.normal(0, 0.05, sim.vel.shape)
            pos = sim.pos + rng.normal(0, 0.01, sim.pos.shape)
            yield *_half_planes(pos, vel, np.full(20, params.radius_m), params, arena, obstacles, 0.005), \
                np.full(20, params.max_speed_m_s), sim.preferred()


def test_compiled_programs_match_the_numpy_reference():
    """The compiled per-agent programs (RVO2's loops; plain Python without numba) and the numpy ones agree."""
    fallback = {0: 0, 1: 0}     # agents taking the 3-D program, without / with static lines
    for point, direc, valid, num_obst, vmax, pref in _twin_cases():
        compiled = solve_lines(point, direc, valid, num_obst, vmax, pref)
        reference = solve_lines_numpy(point, direc, valid, num_obst, vmax, pref)
        np.testing.assert_allclose(compiled, reference, rtol=0, atol=1e-9)
        P, D = point[..., 0] + 1j * point[..., 1], direc[..., 0] + 1j * direc[..., 1]
        fail = _lp2(P, D, valid, vmax, pref[:, 0] + 1j * pref[:, 1])[1]
        fallback[int(num_obst > 0)] += int((fail < valid.shape[1]).sum())
    assert fallback[0] >= 100 and fallback[1] >= 100
    # no neighbours at all: the preferred velocity clipped to the speed disc
    out = solve_lines(np.zeros((2, 0, 2)), np.zeros((2, 0, 2)), np.zeros((2, 0), bool), 0, np.array([1.0, 1.0]),
                      np.array([[3.0, 4.0], [0.3, 0.4]]))
    np.testing.assert_allclose(out, [[0.6, 0.8], [0.3, 0.4]])
    np.testing.assert_allclose(orca_velocities(np.zeros((1, 2)), np.zeros((1, 2)), [[3.0, 4.0]], RVO_DEMO),
                               [[1.2, 1.6]])
    assert orca_velocities(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2))).shape == (0, 2)


def test_holonomic_circle_swap_keeps_discs_apart():
    starts, goals, _ = circle_swap(12, Arena(), radius_m=0.38)
    params = OrcaParams(radius_m=0.05, max_speed_m_s=0.1)
    sim = OrcaSim(starts, goals, params, arena=Arena())
    arrived = sim.run(60.0)
    hist = np.stack(sim.history)
    d = np.linalg.norm(hist[:, :, None] - hist[:, None], axis=-1) + np.eye(12) * 1e9
    assert d.min() >= 2 * 0.05 - 2e-3
    assert arrived
    trajs = sim.trajectories(range(1, 13), start_time_s=1.0)
    np.testing.assert_allclose(trajs[3].points_m[-1], sim.pos[2])


def test_walls_and_obstacles_are_respected():
    arena = Arena()
    params = OrcaParams(radius_m=0.05, max_speed_m_s=0.1, time_horizon_obst_s=0.5)
    pos = np.array([[0.1, 0.45], [0.75, 0.45]])
    pref = np.array([[-0.1, 0.0], [0.1, 0.0]])
    ob = CircleObstacle(0.9, 0.45, 0.05)
    v = orca_velocities(pos, np.zeros((2, 2)), pref, params, arena=arena, obstacles=[ob])
    # the wall at x = 0 is 0.05 m beyond the disc: at most 0.1 m/s for 0.5 s
    assert v[0, 0] >= -(0.1 - 0.05) / 0.5 - 1e-9
    assert v[1, 0] <= (0.9 - 0.05 - 0.75 - 0.05) / 0.5 + 1e-9
    p, d = static_lines(pos, np.full(2, 0.05), params, arena, [ob])
    assert p.shape == (2, 5, 2)


def test_holonomic_to_twist_moves_the_control_point_exactly():
    rng = np.random.default_rng(2)
    theta = rng.uniform(-np.pi, np.pi, 50)
    vel = rng.normal(0, 0.1, (50, 2))
    off = 0.02
    v, w = holonomic_to_twist(vel, theta, off)
    point_velocity = (v[:, None] * np.stack([np.cos(theta), np.sin(theta)], 1)
                      + (w * off)[:, None] * np.stack([-np.sin(theta), np.cos(theta)], 1))
    np.testing.assert_allclose(point_velocity, vel, atol=1e-12)


def test_thrusts_saturate_on_both_signs_keeping_direction():
    rng = np.random.default_rng(3)
    theta = rng.uniform(-np.pi, np.pi, 200)
    vel = rng.normal(0, 0.3, (200, 2))        # far beyond the wheels' reach, every direction
    off = 0.01
    left, right = velocities_to_thrusts(vel, theta, off, MICRO_MVP, cap=0.7)
    assert np.all(np.abs(left) <= 0.7 + 1e-12) and np.all(np.abs(right) <= 0.7 + 1e-12)
    assert np.any(left < -0.5) and np.any(right < -0.5) and np.any(left > 0.5)
    v, w = thrusts_to_twist(left, right, MICRO_MVP)
    got = (v[:, None] * np.stack([np.cos(theta), np.sin(theta)], 1)
           + (w * off)[:, None] * np.stack([-np.sin(theta), np.cos(theta)], 1))
    cross = got[:, 0] * vel[:, 1] - got[:, 1] * vel[:, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-9)
    assert np.all(np.sum(got * vel, axis=1) > 0)
    assert control_point_radius_m(MICRO_MVP, 0.0) == pytest.approx(MICRO_MVP.bounding_radius_m)


def test_bad_orca_input():
    with pytest.raises(ValueError, match="radius_m"):
        OrcaParams(radius_m=-1)
    with pytest.raises(ValueError, match="velocities_m_s"):
        orca_velocities(np.zeros((3, 2)), np.zeros((2, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="offset_m"):
        holonomic_to_twist(np.zeros((1, 2)), np.zeros(1), 0.0)


def test_give_way_settings_are_checked():
    from mvp.planning import GiveWay
    from mvp.planning.orca import OrcaController

    with pytest.raises(ValueError, match="stuck_after_s"):
        GiveWay(stuck_after_s=0)
    with pytest.raises(ValueError, match="speed_fraction"):
        GiveWay(speed_fraction=1.5)
    with pytest.raises(TypeError, match="give_way"):
        OrcaController({1: (0.5, 0.5)}, give_way="yes")
    with pytest.raises(ValueError, match="wall_margin_m"):
        OrcaController({1: (0.5, 0.5)}, wall_margin_m=-0.01)


def test_parked_vehicles_make_way_for_a_walled_in_one():
    """A vehicle making no progress is found stuck; the parked vehicle ahead on its line steps off the line."""
    from mvp.planning.orca import GiveWay, OrcaController, _GiveWayState, _make_way

    params = OrcaParams(time_step_s=0.1, radius_m=0.05, max_speed_m_s=0.1)
    gw = GiveWay(stuck_after_s=1.0, hold_s=3.0)
    state = _GiveWayState(3)
    pts = np.array([[0.30, 0.06], [0.50, 0.09], [0.40, 0.45]])
    goals = np.array([[0.70, 0.06], [0.50, 0.09], [0.40, 0.45]])
    dist = np.hypot(*(goals - pts).T)
    pref = np.array([[0.1, 0.0], [0.0, 0.0], [0.0, 0.0]])
    stuck = state.update(dist, 0.0, gw)
    assert not stuck.any()
    stuck = state.update(dist, 1.5, gw)          # no progress for 1.5 s: vehicle 0 is stuck
    assert stuck.tolist() == [True, False, False]
    out = _make_way(pts, goals, dist, pref, stuck, gw, params)
    np.testing.assert_allclose(out[0], pref[0])
    assert out[1, 1] > 0 and abs(out[1, 0]) < 1e-9        # ahead on its line: steps up, off the line
    assert np.hypot(*out[1]) == pytest.approx(gw.speed_fraction * params.max_speed_m_s)
    np.testing.assert_allclose(out[2], [0.0, 0.0])         # out of range: stays
    assert state.update(dist, 10.0, gw).tolist() == [True, False, False]   # found again after another wait
    assert OrcaController({1: (0.5, 0.5)}, give_way=None).give_way.enabled is False
