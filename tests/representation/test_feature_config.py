"""Algorithm 1: VIP selection, the m0/m1 split, point placement, JSON, speed, errors."""

import json
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from sklearn.cross_decomposition import PLSRegression

from cablefx.config.errors import ConfigError, DataError
from cablefx.representation import FeatureConfig, configure_feature_points, place_points, vip_scores
from cablefx.representation.synthetic import manipulation_data


def independent_nodes(relevant, n=3000, n_nodes=21, seed=0):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, n_nodes, 3))
    v = rng.normal(size=(n, n_nodes, 3))
    w = np.zeros((n, 6))
    for j in relevant:
        w += np.concatenate([p[:, j], v[:, j]], axis=1) @ rng.normal(size=(6, 6))
    return p, v, w + rng.normal(scale=0.1, size=w.shape)


def test_vip_mean_square_is_one():
    p, v, w = independent_nodes([3])
    pls = PLSRegression(n_components=4).fit(np.concatenate([p, v], -1).reshape(len(p), -1), w)
    vip = vip_scores(pls)
    assert vip.shape == (126,)
    assert np.mean(vip**2) == pytest.approx(1.0)


def test_finds_the_informative_nodes_and_their_halves():
    relevant = [2, 4, 14]  # two in the gripper half [0, 10), one in the clamp half
    p, v, w = independent_nodes(relevant)
    cfg = configure_feature_points(p, v, w, m=6, length=1.1, segments=5, n_components=8)
    assert len(cfg.segment_selections) == 5
    for sel in cfg.segment_selections:
        assert set(sel) == set(relevant)
    assert cfg.m0 == pytest.approx(2 / 3) and cfg.m1 == pytest.approx(1 / 3)
    assert cfg.n_per_half == (4, 2)
    assert cfg.node_indices[0] == 0 and cfg.node_indices[-1] == 20
    assert sum(i < 10 for i in cfg.node_indices) == 4
    assert np.argsort(cfg.node_vip)[-3:].tolist() == sorted(relevant, key=lambda j: cfg.node_vip[j])


def test_segments_by_label():
    p, v, w = independent_nodes([5, 15], n=1200)
    labels = np.repeat([3, 1, 2], 400)
    cfg = configure_feature_points(p, v, w, m=5, segments=labels, n_components=6)
    assert len(cfg.segment_selections) == 3 and cfg.settings["segments"] == "labels"
    assert cfg.m0 == pytest.approx(0.5)


def test_equal_shares_give_uniform_points():
    idx, counts = place_points(51, 10, 0.5)
    assert counts == (5, 5)
    assert idx == tuple(int(x) for x in np.floor(np.linspace(0, 50, 10) + 0.5))
    assert place_points(51, 10, 0.7) == ((0, 4, 8, 12, 15, 19, 23, 30, 40, 50), (7, 3))


@given(st.integers(2, 60), st.integers(2, 60), st.floats(0, 1))
def test_placement_is_sorted_unique_and_keeps_both_ends(n_nodes, m, m0):
    if m > n_nodes:
        with pytest.raises(ConfigError, match="cannot be chosen"):
            place_points(n_nodes, m, m0)
        return
    idx, (n0, n1) = place_points(n_nodes, m, m0)
    assert len(idx) == m == n0 + n1 and len(set(idx)) == m and list(idx) == sorted(idx)
    assert idx[0] == 0 and idx[-1] == n_nodes - 1
    assert sum(i / (n_nodes - 1) < 0.5 for i in idx) == n0 >= 1 and n1 >= 1


def test_json_round_trip(tmp_path):
    p, v, w = independent_nodes([1, 9], n=600)
    cfg = configure_feature_points(p, v, w, m=4, segments=2)
    path = cfg.save(tmp_path / "features.json")
    data = json.loads(path.read_text())
    assert data["format"].startswith("cablefx.feature_config") and data["settings"]["segments"] == 2
    back = FeatureConfig.load(path)
    assert back == cfg and back.m == 4
    np.testing.assert_allclose(back.arc_positions, np.array(cfg.node_indices) / 20 * 1.1)
    assert back.select(p).shape == (600, 4, 3)
    path.write_text(json.dumps({"format": "other"}))
    with pytest.raises(ConfigError, match="format"):
        FeatureConfig.load(path)
    del data["node_vip"]
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match="node_vip"):
        FeatureConfig.load(path)


def test_realistic_size_is_fast():
    p, v, w = manipulation_data(n_samples=20_000, n_nodes=51)
    start = time.perf_counter()
    cfg = configure_feature_points(p, v, w, m=10, length=1.1, segments=10)
    elapsed = time.perf_counter() - start
    assert elapsed < 15.0, elapsed  # ~0.4 s on 2 cores; the requirement is 60 s
    assert cfg.m == 10 and cfg.node_indices[0] == 0 and cfg.node_indices[-1] == 50
    assert cfg.m0 + cfg.m1 == pytest.approx(1.0)


def test_errors_name_the_problem():
    p, v, w = independent_nodes([1], n=200)
    with pytest.raises(DataError, match=r"wrench must be shaped \(200, 6\)"):
        configure_feature_points(p, v, w[:, :3], m=4)
    with pytest.raises(DataError, match="both be shaped"):
        configure_feature_points(p, v[:, :5], w, m=4)
    bad = w.copy()
    bad[3, 2] = np.nan
    with pytest.raises(DataError, match="wrench holds 1 NaN"):
        configure_feature_points(p, v, bad, m=4)
    with pytest.raises(ConfigError, match=r"m must lie in \[2, 21\]"):
        configure_feature_points(p, v, w, m=30)
    with pytest.raises(DataError, match="segments"):
        configure_feature_points(p, v, w, m=4, segments=150)
    with pytest.raises(DataError, match="labels"):
        configure_feature_points(p, v, w, m=4, segments=np.zeros(10))
