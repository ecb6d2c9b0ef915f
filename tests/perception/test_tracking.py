"""Marker tracking: the filter equals filterpy's, gating, the cable's geometry, gaps, time."""

from __future__ import annotations

import numpy as np
import pytest

from cablefx.config.errors import ConfigError, DataError
from cablefx.perception.tracking import (
    GATED,
    GEOMETRY,
    LOST,
    MEASURED,
    PREDICTED,
    MarkerTracker,
    TrackerConfig,
)

ARC = np.array([0.0, 0.2, 0.4, 0.6])  # m along the cable


def _line(t: np.ndarray, v: float = 0.3) -> np.ndarray:
    """(T, 4, 3) markers on a straight cable along x, translating along y at v m/s."""
    p = np.zeros((len(t), len(ARC), 3))
    p[..., 0] = ARC
    p[..., 1] = v * t[:, None]
    return p


def _times(n: int, seed: int = 0) -> np.ndarray:
    return np.cumsum(np.random.default_rng(seed).uniform(0.03, 0.07, n))


@pytest.mark.parametrize("model", ["cv", "ca"])
def test_estimates_equal_filterpy(model):
    """Without rejections the vectorised filter is the textbook one, on irregular times."""
    filterpy = pytest.importorskip("filterpy.kalman")
    from filterpy.common import Q_continuous_white_noise

    cfg = TrackerConfig(model=model, sigma=1e-3, q=2.0, gate=0.9999, max_gap=1.0)
    k = 2 if model == "cv" else 3
    t = _times(30)
    rng = np.random.default_rng(1)
    z = _line(t) + np.sin(t)[:, None, None] * 0.02 + rng.normal(0, 1e-3, (len(t), len(ARC), 3))
    tr = MarkerTracker(ARC, cfg)
    ours = [tr.update(z[i], t[i]) for i in range(len(t))]
    assert all((o.status == MEASURED).all() for o in ours)
    for i in range(len(ARC)):
        kf = filterpy.KalmanFilter(dim_x=3 * k, dim_z=3)
        kf.x = np.r_[z[0, i], np.zeros(3 * k - 3)]
        kf.P = np.diag([1e-6] * 3 + [cfg.v0**2] * 3 + [(cfg.v0 / 0.1) ** 2] * 3 * (k - 2))
        kf.R = np.eye(3) * cfg.sigma**2
        kf.H = np.hstack([np.eye(3), np.zeros((3, 3 * k - 3))])
        for j in range(1, len(t)):
            dt = t[j] - t[j - 1]
            f = np.eye(k) + np.eye(k, k=1) * dt
            if k == 3:
                f[0, 2] = dt * dt / 2
            kf.F = np.kron(f, np.eye(3))
            kf.Q = Q_continuous_white_noise(k, dt, cfg.q, block_size=3, order_by_dim=False)
            kf.predict()
            kf.update(z[j, i])
            np.testing.assert_allclose(ours[j].positions[i], kf.x[:3], atol=1e-12)
            np.testing.assert_allclose(ours[j].velocities[i], kf.x[3:6], atol=1e-9)


def test_filter_velocities_beat_differences():
    """On noisy constant-velocity motion the filter's velocity error is far below the raw
    difference's (the issue: a 3 mm error differentiated over 50 ms is 60 mm/s)."""
    t = np.arange(80) * 0.05
    rng = np.random.default_rng(2)
    z = _line(t) + rng.normal(0, 2e-3, (len(t), len(ARC), 3))
    # Tracking index sqrt(q dt³)/σ ≈ 0.3: a smoothing filter (larger q trusts the points more).
    tr = MarkerTracker(ARC, TrackerConfig(sigma=2e-3, q=0.005))
    v = np.array([tr.update(z[i], t[i]).velocities for i in range(len(t))])[20:]
    diff = (np.diff(z, axis=0) / 0.05)[19:]
    truth = np.array([0.0, 0.3, 0.0])
    err_kf = np.linalg.norm(v - truth, axis=-1).mean()
    err_diff = np.linalg.norm(diff - truth, axis=-1).mean()
    assert err_kf < 0.3 * err_diff


def test_outlier_is_gated_and_ignored():
    t = np.arange(30) * 0.05
    z = _line(t)
    # A smooth motion model (small q): at 20 Hz the default q = 2 m²/s³ lets the prediction
    # wander ~13 mm, and a gate that wide would pass a 30 mm outlier.
    cfg = TrackerConfig(sigma=1e-3, q=0.05)
    clean = MarkerTracker(ARC, cfg)
    ref = [clean.update(z[i], t[i]) for i in range(len(t))]
    z = z.copy()
    z[20, 2, 2] += 0.03  # 30 mm off along z: within the cable's slack, far outside the gate
    tr = MarkerTracker(ARC, cfg)
    out = [tr.update(z[i], t[i]) for i in range(len(t))]
    assert (out[21].status == MEASURED).all()  # the next true detection passes again
    assert out[20].status[2] == GATED and (np.delete(out[20].status, 2) == MEASURED).all()
    # A gated point is predicted: the estimate stays within 1 mm of the clean filter's.
    assert np.linalg.norm(out[20].positions[2] - ref[20].positions[2]) < 1e-3


def test_impossible_detection_is_rejected_by_the_cable_geometry():
    """On the first frame (no track yet, so no gate) a marker 0.5 m from both neighbours,
    0.2 m of cable away, cannot be right; its neighbours are kept."""
    z = _line(np.zeros(1))[0]
    z[1] += [0.0, 0.5, 0.0]
    tr = MarkerTracker(ARC)
    out = tr.update(z, 0.0)
    assert out.status.tolist() == [MEASURED, GEOMETRY, MEASURED, MEASURED]
    assert np.isnan(out.positions[1]).all()


def test_lost_marker_predicted_up_to_max_gap_then_nan_then_reacquired():
    cfg = TrackerConfig(sigma=1e-3, max_gap=0.12)
    t = np.arange(40) * 0.05
    z = _line(t)
    z[20:25, 3] = np.nan  # 5 frames = 0.25 s without marker 3
    tr = MarkerTracker(ARC, cfg)
    out = [tr.update(z[i], t[i]) for i in range(len(t))]
    status = [o.status[3] for o in out[20:26]]
    assert status == [PREDICTED, PREDICTED, LOST, LOST, LOST, MEASURED]
    # Predicted at constant velocity: within 1 mm of the truth after 0.1 s.
    truth = _line(t)
    assert np.linalg.norm(out[21].positions[3] - truth[21, 3]) < 1e-3
    assert np.isnan(out[22].positions[3]).all() and np.isnan(out[22].velocities[3]).all()
    np.testing.assert_allclose(out[25].positions[3], truth[25, 3], atol=1e-9)


def test_times_shapes_and_rollback():
    tr = MarkerTracker(ARC)
    z = _line(np.zeros(1))[0]
    tr.update(z, 0.0)
    snap = tr.snapshot()
    a = tr.update(z + [0, 0.01, 0], 0.05)
    with pytest.raises(DataError, match="after"):
        tr.update(z, 0.05)
    with pytest.raises(DataError, match="shape"):
        tr.update(z[:2], 0.1)
    tr.restore(snap)
    b = tr.update(z + [0, 0.01, 0], 0.05)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.velocities, b.velocities)


def test_config_is_validated():
    with pytest.raises(ConfigError, match="model must be one of"):
        TrackerConfig(model="imm")
    with pytest.raises(ConfigError, match="gate must be one of"):
        TrackerConfig(gate=0.5)
    with pytest.raises(ConfigError, match="sigma must be a positive"):
        TrackerConfig(sigma=float("nan"))
    with pytest.raises(ConfigError, match="unknown tracker settings"):
        TrackerConfig.from_dict({"sigmaa": 1.0})
    cfg = TrackerConfig(model="ca", q=5.0)
    assert TrackerConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match="strictly increasing"):
        MarkerTracker([0.0, 0.0, 1.0])
