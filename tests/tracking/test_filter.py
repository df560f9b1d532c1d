"""The per-vehicle EKF: velocity estimate, outlier rejection, reacquisition, dropout bridging, lost, commands."""

import math

import numpy as np
import pytest

from mvp.geometry import wrap_angle
from mvp.tracking.filter import FilterBank, FilterConfig
from mvp.vehicle import MICRO_MVP, integrate_ddr, thrusts_to_twist

DT = 1 / 60


def _arc(v, w, n, x0=(0.5, 0.4, 0.3)):
    x, y, t = x0
    out = []
    for _ in range(n):
        out.append((x, y, t))
        x, y, t = (float(a) for a in integrate_ddr(x, y, t, v, w, DT))
    return out


def _run(fb, truth, rng, noise=(0.0005, 0.004), skip=(), t0=0.0, commands=None):
    est = []
    for k, (x, y, t) in enumerate(truth):
        time_s = t0 + k * DT
        fb.expire(time_s)
        fb.predict(time_s, commands)
        z = {} if k in skip else {0: (x + rng.normal(0, noise[0]), y + rng.normal(0, noise[0]), t + rng.normal(0, noise[1]))}
        acc = fb.update(time_s, z)
        est.append(fb.estimate(0, time_s, 0 in acc))
    return est


def test_velocity_estimate_on_an_arc():
    rng = np.random.default_rng(0)
    v, w = 0.12, 0.8
    fb = FilterBank([0])
    est = _run(fb, _arc(v, w, 120), rng)
    assert est[-1].seen
    assert est[-1].v_m_s == pytest.approx(v, abs=0.01)
    assert est[-1].omega_rad_s == pytest.approx(w, abs=0.1)


def test_filter_reduces_noise():
    rng = np.random.default_rng(1)
    truth = _arc(0.1, 0.5, 150)
    est = _run(FilterBank([0]), truth, rng, noise=(0.001, 0.01))
    err = [math.hypot(e.pose.x - t[0], e.pose.y - t[1]) for e, t in zip(est[30:], truth[30:])]
    assert np.sqrt(np.mean(np.square(err))) < 0.001 * 0.8  # better than the raw 1 mm noise per axis (1.4 mm radial)


def test_single_outlier_is_rejected():
    rng = np.random.default_rng(2)
    truth = _arc(0.1, 0.0, 60)
    fb = FilterBank([0])
    est = _run(fb, truth[:40], rng)
    # a misread 8 cm away for one frame
    k = 40
    fb.expire(k * DT)
    fb.predict(k * DT)
    acc = fb.update(k * DT, {0: (truth[k][0] + 0.08, truth[k][1], truth[k][2])})
    e = fb.estimate(0, k * DT, 0 in acc)
    assert not e.seen and e.pose is not None
    assert math.hypot(e.pose.x - truth[k][0], e.pose.y - truth[k][1]) < 0.003
    assert est[-1].seen


def test_teleport_is_reacquired_after_a_few_frames():
    """Picked up and put down elsewhere: after `reacquire_after` consistent frames the filter restarts there."""
    rng = np.random.default_rng(3)
    fb = FilterBank([0], FilterConfig(reacquire_after=3))
    _run(fb, _arc(0.0, 0.0, 20), rng)
    moved = _arc(0.0, 0.0, 6, x0=(1.2, 0.7, -2.0))
    est = _run(fb, moved, rng, t0=20 * DT)
    assert [e.seen for e in est[:2]] == [False, False]
    assert est[2].seen and math.hypot(est[2].pose.x - 1.2, est[2].pose.y - 0.7) < 0.003
    assert all(e.seen for e in est[3:])


def test_short_dropout_bridged_long_dropout_lost():
    rng = np.random.default_rng(4)
    cfg = FilterConfig(max_bridge_s=0.2)
    truth = _arc(0.1, 0.3, 100)
    skip = set(range(40, 50)) | set(range(60, 100))  # 10 frames (0.17 s), then 40 frames (0.67 s)
    est = _run(FilterBank([0], cfg), truth, rng, skip=skip)
    for k in range(40, 50):
        e = est[k]
        assert not e.seen and e.bridged and e.pose is not None
        assert math.hypot(e.pose.x - truth[k][0], e.pose.y - truth[k][1]) < 0.003  # predicted, not the old pose
        assert e.age_s == pytest.approx((k - 39) * DT)
    assert est[50].seen
    lost = [est[k] for k in range(60, 100) if (k - 59) * DT > cfg.max_bridge_s + 1e-9]
    assert lost and all(e.pose is None and not e.seen for e in lost)
    # the old pose is never reported once lost
    assert all(e.pose is None for e in lost)


def test_commanded_thrusts_improve_the_prediction_through_a_dropout():
    """Vehicle at rest, commanded to drive off, not seen: with the commands the bridged pose follows it."""
    rng = np.random.default_rng(5)
    left, right = 0.6, 0.8
    v, w = thrusts_to_twist(left, right, MICRO_MVP)
    still = [(0.5, 0.5, 0.0)] * 30
    moving = _arc(v, w, 12, x0=still[-1])
    truth = still + moving
    skip = set(range(30, 42))
    plain = _run(FilterBank([0]), truth, np.random.default_rng(5), skip=skip)
    cmds = [None] * 30 + [{0: (left, right)}] * 12
    fb = FilterBank([0])
    est = []
    for k, (x, y, t) in enumerate(truth):
        fb.expire(k * DT)
        fb.predict(k * DT, cmds[k])
        z = {} if k in skip else {0: (x + rng.normal(0, 5e-4), y + rng.normal(0, 5e-4), t + rng.normal(0, 4e-3))}
        acc = fb.update(k * DT, z)
        est.append(fb.estimate(0, k * DT, 0 in acc))
    k = 41
    err_plain = math.hypot(plain[k].pose.x - truth[k][0], plain[k].pose.y - truth[k][1])
    err_cmd = math.hypot(est[k].pose.x - truth[k][0], est[k].pose.y - truth[k][1])
    assert err_cmd < 0.3 * err_plain
    assert abs(wrap_angle(est[k].pose.theta - truth[k][2])) < abs(wrap_angle(plain[k].pose.theta - truth[k][2]))


def test_many_vehicles_are_independent():
    rng = np.random.default_rng(6)
    fb = FilterBank([3, 5, 9])
    for k in range(10):
        fb.expire(k * DT)
        fb.predict(k * DT)
        acc = fb.update(k * DT, {3: (0.1, 0.1, 0.0), 9: (1.0 + rng.normal(0, 1e-4), 0.5, 1.0)})
    assert acc == {3, 9}
    assert fb.estimate(5, 9 * DT, False).pose is None
    assert fb.estimate(3, 9 * DT, True).pose.x == pytest.approx(0.1, abs=1e-3)


def test_config_validation():
    with pytest.raises(ValueError, match="max_bridge_s"):
        FilterConfig(max_bridge_s=-1)
    with pytest.raises(ValueError, match="gate_chi2"):
        FilterConfig(gate_chi2=0)
    with pytest.raises(ValueError, match="reacquire_after"):
        FilterConfig(reacquire_after=0)


def test_predicted_state_is_what_predict_would_do_and_changes_nothing():
    bank = FilterBank([4, 9])
    for k, (x, y, t) in enumerate(_arc(0.2, 1.5, 30)):
        bank.predict(k * DT, {4: (0.4, 0.5)})
        bank.update(k * DT, {4: (x, y, t), 9: (x + 0.3, y, t)})
    before = bank.x.copy(), bank.P.copy(), bank.time_s.copy()
    t_ahead, commands = 30 * DT + 0.05, {4: (0.6, 0.3)}
    x, P = bank.predicted_state(t_ahead, commands)
    for now, then in zip((bank.x, bank.P, bank.time_s), before):
        np.testing.assert_array_equal(now, then)
    bank.predict(t_ahead, commands)
    np.testing.assert_allclose(x, bank.x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(P, bank.P, rtol=0, atol=1e-15)
    assert not np.allclose(P[0], before[1][0]), "the covariance grows over the prediction"
