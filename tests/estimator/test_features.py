"""build_xy: shapes, history handling, filling, info, errors."""

from __future__ import annotations

import numpy as np
import pytest

from cablefx.config.errors import ConfigError
from cablefx.data.load import load_dataset
from cablefx.estimator.features import build_xy, quat_to_matrix


@pytest.fixture(scope="module")
def ds(data_dir):
    return load_dataset(data_dir)


def test_shapes_and_info(ds):
    nodes = [0, 2, 4, 6, 8, 10]
    X, y, info = build_xy(ds.episodes, nodes, "efm")
    n = sum(len(e["time"]) for e in ds.episodes)
    assert X.shape == (n, 6, 6, 9) and X.dtype == np.float32 and y.shape == (n, 6)
    np.testing.assert_array_equal(y, np.concatenate([e["wrench"] for e in ds.episodes]))
    assert set(info) == {"episode", "frame", "time", "episode_speed", "window_speed"}
    assert all(v.shape == (n,) for v in info.values())
    assert np.all(info["episode_speed"] > 0) and np.all(np.isfinite(info["window_speed"]))
    Xr, _, _ = build_xy(ds.episodes, nodes, "rf")
    assert Xr.shape == (n, 30)


def test_rigid_gives_rotations(ds):
    X, _, _ = build_xy(ds.episodes[:1], [0, 10], "rigid")
    np.testing.assert_allclose(X, np.broadcast_to(np.eye(3), X.shape), atol=1e-6)
    q = np.array([np.cos(0.3), 0, 0, np.sin(0.3)])  # 0.6 rad about z
    R = quat_to_matrix(q)
    np.testing.assert_allclose(R @ [1, 0, 0], [np.cos(0.6), np.sin(0.6), 0], atol=1e-12)


def test_history_drops_the_first_frames(ds):
    X, y, info = build_xy(ds.episodes, [0, 3, 6, 10], "efm_seq", history=4)
    per = len(ds.episodes[0]["time"]) - 3
    assert len(y) == per * len(ds.episodes)
    assert info["frame"][0] == 3
    np.testing.assert_array_equal(y[:per], ds.episodes[0]["wrench"][3:])
    with pytest.raises(ConfigError, match="efm_seq"):
        build_xy(ds.episodes, [0, 10], "efm", history=2)


def test_missing_points_are_filled(data_dir):
    ds = load_dataset(data_dir, missing=0.1)
    nodes = [0, 2, 4, 6, 8, 10]
    assert np.isnan(ds.episodes[0]["node_pos"][:, nodes]).any()
    X, _, _ = build_xy(ds.episodes, nodes, "efm")
    clean, _, _ = build_xy(load_dataset(data_dir).episodes, nodes, "efm")
    assert np.all(np.isfinite(X))
    # The fake cable is a parabola in arc length, which Eq. 4's Bézier reproduces well.
    assert np.median(np.abs(X - clean)) < 1e-3


def test_bad_arguments(ds):
    with pytest.raises(ConfigError, match="dt"):
        build_xy(ds.episodes, [0, 10], "rf", dt=0.1)
    with pytest.raises(ConfigError, match="increasing"):
        build_xy(ds.episodes, [3, 1], "rf")
    with pytest.raises(ConfigError, match="valid names"):
        build_xy(ds.episodes, [0, 10], "nope")
