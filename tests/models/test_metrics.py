"""The paper's error measures on hand-checked values."""

from __future__ import annotations

import numpy as np
import pytest

from cablefx.config.errors import DataError
from cablefx.models import metrics


def _y(F, T):
    return np.concatenate([np.asarray(F, float), np.asarray(T, float)], axis=1)


def test_force_and_torque_errors_are_vector_norms():
    t = _y([[3.0, 0, 0], [0, 0, 0]], [[0, 1.0, 0], [0, 0, 0]])
    p = _y([[0.0, 4, 0], [0, 0, 0]], [[0, 1.0, 0], [0, 0, 2]])
    np.testing.assert_allclose(metrics.force_errors(t, p), [5.0, 0.0])
    assert metrics.mean_force_error(t, p) == 2.5
    assert metrics.max_force_error(t, p) == 5.0
    assert metrics.mean_torque_error(t, p) == 1.0
    assert metrics.max_torque_error(t, p) == 2.0


def test_error_ratio_and_accuracy():
    t = _y([[10.0, 0, 0], [0, 20, 0]], [[1.0, 0, 0], [0, 2, 0]])
    p = _y([[11.0, 0, 0], [0, 18, 0]], [[1.0, 0, 0], [0, 2.2, 0]])
    fr, tr = metrics.error_ratio(t, p)
    assert fr == pytest.approx((0.1 + 0.1) / 2)
    assert tr == pytest.approx((0.0 + 0.1) / 2)
    fa, ta = metrics.accuracy(t, p)
    assert (fa, ta) == pytest.approx((0.9, 0.95))


def test_error_ratio_floor_guards_near_zero_signals():
    t = _y([[10.0, 0, 0], [1e-9, 0, 0]], [[1.0, 0, 0], [1.0, 0, 0]])
    p = _y([[10.0, 0, 0], [0.1, 0, 0]], [[1.0, 0, 0], [1.0, 0, 0]])
    fr, _ = metrics.error_ratio(t, p)  # floor = 5 % of mean ‖F‖ = 0.25 N
    assert fr == pytest.approx(0.5 * (0.1 - 1e-9) / 0.25)
    assert metrics.error_ratio(t, p, floor=0.0)[0] > 1e6
    zero = np.zeros((3, 6))
    assert np.isfinite(metrics.error_ratio(zero, zero + 1.0))[0]


def test_paper_loss_matches_the_training_loss():
    import torch

    from cablefx.models.trainer import wrench_loss

    rng = np.random.default_rng(0)
    t, p = rng.normal(size=(50, 6)) * 5, rng.normal(size=(50, 6)) * 5
    a, k = 7.0, 0.5
    s = np.array([1, 1, 1, a, a, a])
    ref = float(wrench_loss(torch.tensor(p * s), torch.tensor(t * s), k))
    assert metrics.paper_loss(t, p, a, k) == pytest.approx(ref, rel=1e-9)
    assert metrics.paper_loss(t, t, a, k) == pytest.approx(0.0, abs=1e-12)


def test_scale_factor():
    y = _y([[3.0, 4, 0], [0, 0, 10]], [[0.5, 0, 0], [0, 0, 1]])
    assert metrics.wrench_scale_factor(y) == pytest.approx(15 / 1.5)
    with pytest.raises(DataError, match="torques are zero"):
        metrics.wrench_scale_factor(_y([[1.0, 0, 0]], [[0.0, 0, 0]]))


def test_summary_keys_and_validation():
    y = np.random.default_rng(1).normal(size=(20, 6))
    s = metrics.summary(y, y + 0.1)
    assert s["n_samples"] == 20 and s["force_accuracy"] == 1 - s["force_error_ratio"]
    assert set(s) >= {"loss", "force_mae_N", "torque_max_Nm", "torque_accuracy"}
    with pytest.raises(DataError, match=r"\(N, 6\)"):
        metrics.summary(y, y[:, :3])
    with pytest.raises(DataError, match="finite"):
        metrics.summary(y, y * np.nan)
