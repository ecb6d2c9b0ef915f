"""Tracking differentiator and extended state observer on their own."""

from __future__ import annotations

import numpy as np
import pytest

from cablefx.config.errors import ConfigError
from cablefx.control import ExtendedStateObserver, TrackingDifferentiator, fhan
from cablefx.control.observers import eso_gain

DT = 0.001


@pytest.mark.parametrize("bandwidth", [50.0, 200.0, 600.0])
def test_eso_gain_places_all_poles(bandwidth):
    h = DT
    a = np.array([[1.0, h, 0.5 * h * h], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
    gain = eso_gain(h, bandwidth)
    err = (np.eye(3) - np.outer(gain, [1.0, 0.0, 0.0])) @ a
    poly = np.poly(err)
    np.testing.assert_allclose(poly, np.poly(np.full(3, np.exp(-bandwidth * h))), atol=1e-9)


def test_eso_converges_on_constant_disturbance():
    """qdd = u + d with a known constant d: d̂ within 1 % after ~10/ω_o."""
    bw = 200.0
    eso = ExtendedStateObserver(DT, bw)
    d = np.array([3.0, -12.0, 0.5, 40.0, -7.0, 1e-3])  # rad/s²
    q, qd = np.zeros(6), np.zeros(6)
    eso.reset(q, qd)
    u_prev = np.zeros(6)
    hist = []
    for k in range(300):
        u = 2.0 * np.sin(0.01 * k + np.arange(6))  # arbitrary known input
        # Exact double-integrator step with u and d constant over the period.
        q = q + DT * qd + 0.5 * DT * DT * (u_prev + d)
        qd = qd + DT * (u_prev + d)
        z = eso.step(q, u_prev)
        hist.append(z[2].copy())
        u_prev = u
    settle = int(round(10 / bw / DT))  # 50 ticks
    err = np.abs(np.array(hist[settle:]) - d)
    assert np.all(err <= 0.01 * np.abs(d) + 1e-6)
    np.testing.assert_allclose(eso.disturbance, d, rtol=1e-6, atol=1e-9)


def test_td_step_bounded_and_reaches():
    r, step = 30.0, np.array([0.2, -0.5, 1.0, 0.0, 0.05, -0.01])
    td = TrackingDifferentiator(DT, r)
    td.reset(np.zeros(6))
    xs, vs, acc = [], [], []
    for _ in range(1500):
        x1, x2, a = td.step(step)
        xs.append(x1)
        vs.append(x2)
        acc.append(a)
    xs, vs, acc = map(np.array, (xs, vs, acc))
    assert np.abs(acc).max() <= r + 1e-9
    # Time-optimal bang-bang: peak speed sqrt(r |step|), arrival after 2 sqrt(|step|/r).
    assert np.all(np.abs(vs).max(axis=0) <= np.sqrt(r * np.abs(step)) + r * DT + 1e-9)
    t_arrive = 2 * np.sqrt(np.abs(step).max() / r)
    k = int(np.ceil(t_arrive / DT)) + 20
    np.testing.assert_allclose(xs[k:], np.broadcast_to(step, xs[k:].shape), atol=1e-9)
    overshoot = np.max((xs - step) * np.sign(step), axis=0)
    assert np.all(overshoot <= r * DT * DT)


def test_td_ramp_tracks_with_braking_distance_lag():
    """Han's TD sees the ramp as a set point: it follows c²/(2r) behind, at the ramp's rate."""
    r, rate = 30.0, np.array([0.5, -1.0, 2.0, 0.1, 0.0, -0.3])  # rad/s
    td = TrackingDifferentiator(DT, r)
    td.reset(np.zeros(6))
    for k in range(2000):
        x1, x2, acc = td.step(rate * (k + 1) * DT)
        assert np.abs(acc).max() <= r + 1e-9
    target = rate * 2000 * DT
    np.testing.assert_allclose(x2, rate, atol=1e-6)
    lag = np.abs(target - x1)
    assert np.all(lag <= rate**2 / (2 * r) + 2 * np.abs(rate) * DT + 1e-9)


def test_td_ramp_with_known_derivative_has_no_lag():
    r, rate = 30.0, np.array([0.5, -1.0, 2.0, 0.1, 0.0, -0.3])
    td = TrackingDifferentiator(DT, r)
    td.reset(np.zeros(6))
    for k in range(1000):
        x1, x2, _ = td.step(rate * (k + 1) * DT, rate)
    np.testing.assert_allclose(x2, rate, atol=1e-9)
    assert np.all(np.abs(rate * 1000 * DT - x1) <= 2 * np.abs(rate) * DT + 1e-9)


def test_fhan_is_bounded_and_zero_at_rest():
    rng = np.random.default_rng(0)
    x1, x2 = rng.normal(0, 10, 1000), rng.normal(0, 10, 1000)
    out = fhan(x1, x2, 5.0, 0.01)
    assert np.abs(out).max() <= 5.0 + 1e-12
    assert fhan(np.zeros(1), np.zeros(1), 5.0, 0.01)[0] == 0.0


def test_bad_parameters_refused():
    with pytest.raises(ConfigError, match="bandwidth"):
        ExtendedStateObserver(DT, -1.0)
    with pytest.raises(ConfigError, match="r must be positive"):
        TrackingDifferentiator(DT, 0.0)
