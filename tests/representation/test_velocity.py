"""Velocities from positions: accuracy, filtering, online == offline, errors."""

import numpy as np
import pytest

from cablefx.config.errors import ConfigError, DataError
from cablefx.representation import OnlineVelocity, finite_difference

DT = 0.01


def _sine(noise=0.0, seed=0):
    t = np.arange(0, 3, DT)
    p = 0.1 * np.sin(2 * np.pi * t)[:, None, None] * np.ones((1, 5, 3))
    p = p + np.random.default_rng(seed).normal(scale=noise, size=p.shape)
    return t, p, 0.1 * 2 * np.pi * np.cos(2 * np.pi * t)


def test_central_difference_is_second_order_accurate():
    t, p, v_true = _sine()
    v = finite_difference(p, DT)
    assert v.shape == p.shape
    # Error of the central difference of a sine: v * (w dt)^2 / 6 = 1.6e-3 m/s here.
    assert np.abs(v[1:-1, 2, 1] - v_true[1:-1]).max() < 2e-3
    vb = finite_difference(p, DT, scheme="backward")
    assert vb[0].max() == 0.0
    np.testing.assert_allclose(vb[1:], np.diff(p, axis=0) / DT)


def test_lowpass_reduces_noise_and_keeps_the_signal():
    t, p, v_true = _sine(noise=2e-4)
    raw = finite_difference(p, DT)
    filt = finite_difference(p, DT, cutoff_hz=5.0)
    inner = slice(20, -20)
    err_raw = np.abs(raw[inner, 0, 0] - v_true[inner]).std()
    err_filt = np.abs(filt[inner, 0, 0] - v_true[inner]).std()
    assert err_filt < 0.3 * err_raw
    assert np.abs(filt[inner, 0, 0] - v_true[inner]).max() < 0.03  # zero-phase: no lag


def test_other_time_axis():
    _, p, _ = _sine()
    v0 = finite_difference(p, DT, cutoff_hz=8.0, scheme="backward")
    v1 = finite_difference(np.moveaxis(p, 0, 1), DT, axis=1, cutoff_hz=8.0, scheme="backward")
    np.testing.assert_allclose(np.moveaxis(v1, 1, 0), v0)


@pytest.mark.parametrize("cutoff", [None, 8.0])
def test_online_equals_offline_backward(cutoff):
    _, p, _ = _sine(noise=1e-4)
    online = OnlineVelocity(DT, cutoff_hz=cutoff)
    v_on = np.array([online.update(frame) for frame in p])
    v_off = finite_difference(p, DT, cutoff_hz=cutoff, scheme="backward")
    np.testing.assert_allclose(v_on, v_off, atol=1e-12)
    online.reset()
    assert np.all(online.update(p[5]) == 0)


def test_errors_name_the_problem():
    _, p, _ = _sine()
    with pytest.raises(ConfigError, match="Nyquist"):
        finite_difference(p, DT, cutoff_hz=60.0)
    with pytest.raises(ConfigError, match="dt"):
        finite_difference(p, 0.0)
    with pytest.raises(ConfigError, match="scheme"):
        finite_difference(p, DT, scheme="forward")
    with pytest.raises(DataError, match="at least 2 samples"):
        finite_difference(p[:1], DT)
    bad = p.copy()
    bad[3, 2, 0] = np.nan
    with pytest.raises(DataError, match="NaN"):
        finite_difference(bad, DT)
    online = OnlineVelocity(DT)
    online.update(p[0])
    with pytest.raises(DataError, match="shape changed"):
        online.update(p[0, :3])


def test_online_velocity_uses_the_actual_time_step():
    from cablefx.representation.missing import MissingPointFiller

    filler = MissingPointFiller(4, dt=0.05, tau=0.0)
    base = np.zeros((4, 3))
    base[:, 0] = np.linspace(0, 0.3, 4)
    filler.update(base, t=0.0)
    # measured at 10 Hz although the nominal rate is 20 Hz: 1 cm in 0.1 s is 0.1 m/s
    _, v = filler.update(base + [0.0, 0.0, 0.01], t=0.1)
    np.testing.assert_allclose(v[:, 2], 0.1)
