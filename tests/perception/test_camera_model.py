"""Camera measurement model: fit → JSON → apply round trip on synthetic rendered episodes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cablefx.config.errors import ConfigError
from cablefx.perception.camera_model import CameraModel, compare, fit

NODES = (2, 4, 6)
EYE = (2.0, 0.0, 0.0)


def _rendered(seed: int, n: int = 400, period: float = 1 / 30, lag: float = 0.005) -> dict:
    """A synthetic 'rendered' episode: 9 nodes on a line along y moving at a speed that ramps
    from 0 to 1 m/s; frames every ``period`` s read by 20 Hz records; the camera misses a
    point with probability 0.6 × speed and errs by 4 mm × speed (+ 0.2 mm), both known."""
    rng = np.random.default_rng(seed)
    t = 0.05 * np.arange(1, n + 1)
    speed = np.linspace(0.0, 1.0, n)
    y0 = np.linspace(0, 0.8, 9)
    pos = np.zeros((n, 9, 3))
    pos[..., 1] = y0
    pos[..., 0] = np.cumsum(speed * 0.05)[:, None]  # the cable moves along x, across the view
    vel = np.zeros_like(pos)
    vel[..., 0] = speed[:, None]
    k = np.floor((t - lag) / period)
    ct = k * period
    idx = list(NODES)
    truth = pos[:, idx]  # slow enough that the interpolation to ct does not matter here
    mag = (0.2 + 4.0 * speed)[:, None] * 1e-3 * np.abs(rng.standard_normal((n, len(idx))))
    d = rng.standard_normal((n, len(idx), 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    meas = truth + mag[..., None] * d
    meas[rng.random((n, len(idx))) < 0.6 * speed[:, None]] = np.nan
    # Records reporting the same frame repeat it exactly.
    _, first, inv = np.unique(ct, return_index=True, return_inverse=True)
    return {
        "time": t,
        "node_pos": pos,
        "node_vel": vel,
        "camera_time": ct,
        "camera_pos": meas[first][inv],
        "camera_true_pos": truth[first][inv],
    }


def test_fit_recovers_timing_dropout_and_error_growth(tmp_path):
    ep = _rendered(0)
    model = fit([ep], NODES, EYE)
    assert model.period == pytest.approx(1 / 30, rel=1e-6)
    # Records every 50 ms only bound the lag: any value in [5, 16.7] ms picks the same
    # frames; the fit takes the upper bound (the smallest age seen).
    assert 0.005 - 1e-9 <= model.lag <= 1 / 60 + 1e-9
    np.testing.assert_allclose(model.frame_times(ep["time"]), ep["camera_time"], atol=1e-9)
    drop = np.asarray(model.dropout)[:, 0]
    err = np.asarray(model.error_mm)[:, 0, 10]  # medians per speed bin
    assert drop[0] < 0.1 and drop[-2] > 0.35  # 0.6 × speed: ~0 at rest, ~0.45–0.6 at 0.75–1
    own = np.asarray(model.counts)[:, 0] >= 30  # bins fitted from their own samples
    assert own.sum() >= 6 and (np.diff(err[own]) > 0).all()  # the error grows with speed
    path = model.save(tmp_path / "cm.json")
    assert CameraModel.load(path) == model


def test_apply_round_trip_matches_held_out_distributions():
    """Fitted on one synthetic episode, applied to another's truth: per speed bin the missing
    rate and the error median agree with the held-out 'rendered' ones."""
    model = fit([_rendered(0)], NODES, EYE)
    held = _rendered(1)
    rows = [np.arange(len(held["time"]))]
    table = compare(model, [held], rows, seed=3)
    assert len(table) >= 5
    for r in table:
        if r["n_rendered"] < 60:
            continue
        assert abs(r["rendered_missing"] - r["model_missing"]) < 0.15
        assert r["model_p50_mm"] == pytest.approx(r["rendered_p50_mm"], rel=0.35, abs=0.15)


def test_apply_repeats_a_frame_and_is_seeded():
    model = fit([_rendered(0)], NODES, EYE)
    ep = {k: v for k, v in _rendered(2).items() if k in ("time", "node_pos", "node_vel")}
    a, b = dict(ep), dict(ep)
    model.apply(a, np.random.default_rng(5))
    model.apply(b, np.random.default_rng(5))
    np.testing.assert_array_equal(a["camera_pos"], b["camera_pos"])
    same = np.flatnonzero(np.diff(a["camera_time"]) == 0)
    assert len(same) == 0 or np.array_equal(
        a["camera_pos"][same], a["camera_pos"][same + 1], equal_nan=True
    )


def test_load_refuses_tampered_or_foreign_json(tmp_path):
    model = fit([_rendered(0)], NODES, EYE)
    d = model.to_dict()
    bad = dict(d, dropout=[[1.5] * len(d["view_edges"])] * len(d["speed_edges"]))
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(ConfigError, match="probabilities"):
        CameraModel.load(tmp_path / "bad.json")
    (tmp_path / "other.json").write_text(json.dumps({"format": "something"}))
    with pytest.raises(ConfigError, match="not a camera model"):
        CameraModel.load(tmp_path / "other.json")
    (tmp_path / "cut.json").write_text(json.dumps(d)[:50])
    with pytest.raises(ConfigError, match="cannot read"):
        CameraModel.load(tmp_path / "cut.json")
