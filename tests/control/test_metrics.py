"""Positioning metrics on synthetic signals with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from cablefx.config.errors import ConfigError
from cablefx.control.metrics import clamp_position_error, clamp_positions, positioning_metrics
from cablefx.robot import clamp_pose


def test_metrics_of_a_damped_overshoot():
    t = np.arange(0, 2.0001, 1e-3)
    target = np.array([0.5, 0.0, 0.3])
    start = np.array([0.3, 0.0, 0.3])
    # x(t) = target + 0.2 m * (-cos(10 t) e^{-3 t}) along x, plus a 0.05 mm final offset.
    x = target[0] - 0.2 * np.cos(10 * t) * np.exp(-3 * t) + 5e-5
    pos = np.stack([x, np.zeros_like(t), np.full_like(t, 0.3)], axis=1)
    m = positioning_metrics(t, pos, target, 0.0, 2.0, start=start, tol_mm=1.0)
    assert m.steady_error_mm == pytest.approx(np.abs(x[t >= 1.8] - target[0]).mean() * 1e3)
    past = (x - target[0]).max() * 1e3
    assert m.overshoot_mm == pytest.approx(past)
    assert m.overshoot_pct == pytest.approx(100 * past / 200.0)
    dist = np.abs(x - target[0]) * 1e3
    last_out = np.nonzero(dist > 1.0)[0][-1]
    assert m.settling_time_s == pytest.approx(t[last_out + 1])
    assert m.rms_error_mm == pytest.approx(np.sqrt(np.mean(dist**2)))


def test_never_settles_is_nan_and_short_segment_refused():
    t = np.linspace(0, 1, 11)
    pos = np.zeros((11, 3))
    m = positioning_metrics(t, pos, np.array([1.0, 0, 0]), 0.0, 1.0)
    assert np.isnan(m.settling_time_s)
    assert m.overshoot_mm == 0.0
    with pytest.raises(ConfigError, match="fewer than two"):
        positioning_metrics(t, pos, np.zeros(3), 2.0, 3.0)


def test_clamp_positions_match_kinematics():
    q = np.random.default_rng(0).uniform(-2, 2, (4, 6))
    np.testing.assert_allclose(clamp_positions(q)[2], clamp_pose(q[2])[:3, 3])
    np.testing.assert_allclose(clamp_position_error(q, q[0])[0], 0.0)
    assert clamp_position_error(q, q).max() == 0.0


def test_rms_during_the_move_counts_the_move_and_its_transient_only():
    t = np.arange(0, 3.0001, 1e-3)
    ref = np.zeros((len(t), 3))
    pos = ref.copy()
    pos[(t >= 0.5) & (t <= 1.0), 0] = 2e-3  # 2 mm during the move
    pos[t > 2.0, 0] = 1e-3  # 1 mm long after the arrival (the hold)
    m = positioning_metrics(t, pos, np.zeros(3), 0.5, 3.0, ref_pos=ref, t_arrive=1.0, transient=0.5)
    # [0.5, 1.5] s: 501 samples at 2 mm of 1001
    assert m.rms_move_mm == pytest.approx(2.0 * np.sqrt(501 / 1001), rel=1e-9)
    assert m.rms_error_mm < m.rms_move_mm
    assert np.isnan(positioning_metrics(t, pos, np.zeros(3), 0.5, 3.0).rms_move_mm)
    with pytest.raises(ConfigError, match="outside the segment"):
        positioning_metrics(t, pos, np.zeros(3), 0.5, 3.0, t_arrive=4.0)
    with pytest.raises(ConfigError, match="transient"):
        positioning_metrics(t, pos, np.zeros(3), 0.5, 3.0, t_arrive=1.0, transient=-1.0)
