"""The compiled physics step and the numpy reference give the same results."""

import numpy as np
import pytest

from mvp.sim import Simulator
from mvp.sim.kernel import HAVE_NUMBA
from mvp.testing import require_module


@pytest.mark.parametrize("n, seed", [(1, 0), (7, 1), (20, 2), (150, 3)])
def test_compiled_matches_numpy_reference(n, seed):
    require_module("numba", "compiles the simulator's physics step")
    assert HAVE_NUMBA
    sims = [Simulator(n, seed=seed, backend=b) for b in ("numpy", "compiled")]
    rng = np.random.default_rng(seed)
    for k in range(300):
        if k % 25 == 0:
            thrust = rng.uniform(-1, 1, (n, 2))
        for s in sims:
            s.thrust[:] = thrust
            s.step(0.01)
    a, b = sims
    assert np.allclose(a.x, b.x, atol=1e-9) and np.allclose(a.y, b.y, atol=1e-9)
    assert np.allclose(a.theta, b.theta, atol=1e-9)
    assert np.allclose(a.motors.speed_rad_s, b.motors.speed_rad_s, atol=1e-9)
    ea = [(e.time_s, e.vehicle, e.other) for e in a.events]
    eb = [(e.time_s, e.vehicle, e.other) for e in b.events]
    assert ea == eb
    if n >= 20:
        assert ea, "the scenario should include contacts"
    fa, fb = a.frame(), b.frame()  # the compiled step takes camera frames itself
    assert fa.time_s == fb.time_s and a.measure.frames_captured == b.measure.frames_captured
    assert np.allclose(fa.xyt, fb.xyt, atol=1e-9) and np.array_equal(fa.seen, fb.seen)


def test_compiled_matches_numpy_in_a_crowd():
    """300 vehicles pushed together in a small arena: many passes of contact resolution,
    walls, and camera frames inside steps longer than the frame period."""
    require_module("numba", "compiles the simulator's physics step")
    from mvp.arena import Arena

    sims = [Simulator(300, seed=5, arena=Arena(2.6, 2.6), dt_s=0.04, backend=b) for b in ("numpy", "compiled")]
    centre = np.array([1.3, 1.3])
    for k in range(120):
        for s in sims:
            heading = np.arctan2(centre[1] - s.y, centre[0] - s.x) - s.theta
            turn = np.clip(np.sin(heading), -0.5, 0.5)
            s.thrust[:] = np.stack([0.6 - turn, 0.6 + turn], axis=1).clip(-1, 1)
            s.step(0.01 if k % 10 else 0.04)  # a 40 ms step holds two 60 fps frames
    a, b = sims
    assert len(a.events) > 300, "the crowd should press vehicles together"
    assert [(e.time_s, e.vehicle, e.other) for e in a.events] == [(e.time_s, e.vehicle, e.other) for e in b.events]
    assert np.allclose(a.x, b.x, atol=1e-9) and np.allclose(a.y, b.y, atol=1e-9)
    assert np.allclose(a.frame().xyt, b.frame().xyt, atol=1e-9)
    assert a.measure.frames_captured == b.measure.frames_captured


def test_backend_validation():
    with pytest.raises(ValueError, match="backend"):
        Simulator(2, backend="gpu")


def test_compiled_frame_poses_match_numpy_twin():
    require_module("numba", "compiles the camera frame step")
    from mvp.sim.kernel import frame_poses
    from mvp.sim.measurement import _frame_poses_numpy

    rng = np.random.default_rng(0)
    x, y, x0, y0 = rng.uniform(0, 1.5, (4, 50))
    th, th0 = rng.uniform(-np.pi, np.pi, (2, 50))
    for noise in (rng.normal(0, 0.01, (50, 3)), np.zeros((0, 3))):
        for a in (0.0, 0.37, 1.0):
            got = frame_poses(x, y, th, x0, y0, th0, a, noise, np.empty((50, 3)))
            want = _frame_poses_numpy(x, y, th, x0, y0, th0, a, noise, np.empty((50, 3)))
            assert np.allclose(got, want, atol=1e-12)
            assert np.all((-np.pi <= got[:, 2]) & (got[:, 2] < np.pi))


def test_compiled_matches_numpy_after_a_pile_up():
    """200 vehicles teleported on top of each other: more close pairs than the compiled step's
    neighbour list holds at first, so it must grow it and still agree with the reference."""
    require_module("numba", "compiles the simulator's physics step")
    from mvp.arena import Arena
    from mvp.geometry import Pose

    rng = np.random.default_rng(9)
    pile = {vid: Pose(*rng.uniform(1.2, 1.6, 2), rng.uniform(-np.pi, np.pi)) for vid in range(1, 201)}
    sims = [Simulator(200, seed=9, arena=Arena(2.8, 2.8), backend=b) for b in ("numpy", "compiled")]
    for s in sims:
        s.place(pile)
    capacity = len(sims[1]._near)
    for _ in range(40):
        for s in sims:
            s.step(0.01)
    a, b = sims
    assert len(b._near) > capacity, "the pile-up should have outgrown the neighbour list"
    assert np.allclose(a.x, b.x, atol=1e-9) and np.allclose(a.y, b.y, atol=1e-9)
    assert [(e.vehicle, e.other) for e in a.events] == [(e.vehicle, e.other) for e in b.events]


def test_heading_cache_follows_edits_and_stays_exact():
    """The compiled step rotates each heading's cosine and sine instead of recomputing them:
    headings set from outside between steps are honoured, and after thousands of steps of
    turning the cached values are still the library's to within a few ulps."""
    require_module("numba", "compiles the simulator's physics step")
    from mvp.sim.kernel import kept_size

    n = 12
    sims = [Simulator(n, seed=8, backend=b) for b in ("numpy", "compiled")]
    rng = np.random.default_rng(8)
    for k in range(3000):
        if k % 40 == 0:
            thrust = rng.uniform(-1, 1, (n, 2))
        if k in (700, 701, 1500):  # headings edited in place, as a test or a lab might
            new = rng.uniform(-np.pi, np.pi, n)
            for s in sims:
                s.theta[:] = new
        for s in sims:
            s.thrust[:] = thrust
            s.step(0.01)
    a, b = sims
    assert np.allclose(a.x, b.x, atol=1e-9) and np.allclose(a.theta, b.theta, atol=1e-9)
    kept = b._kept
    assert kept.shape == (kept_size(n),)
    cached = kept[2 * n:5 * n].reshape(n, 3)
    np.testing.assert_array_equal(cached[:, 0], b.theta)
    np.testing.assert_allclose(cached[:, 1], np.cos(b.theta), rtol=0, atol=1e-14)
    np.testing.assert_allclose(cached[:, 2], np.sin(b.theta), rtol=0, atol=1e-14)
