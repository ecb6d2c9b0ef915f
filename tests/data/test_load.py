"""load_dataset: clean equality, split, noise, re-derived velocities, missing points, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cablefx.config.errors import DataError
from cablefx.data import derive_velocities, load_dataset, split_episodes
from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate


@pytest.fixture
def big_dir(tmp_path, config):
    """10 episodes x 200 frames: enough samples for the statistics."""
    cfg = config.replace(n_episodes=10, episode_duration=10.0)
    out = tmp_path / "big"
    generate(cfg, out, workers=1, progress=False, episode_fn=FakeEpisode())
    return out, cfg


def test_clean_load_equals_stored_data(dataset_dir, config):
    ds = load_dataset(dataset_dir, velocity_filter="simulator")
    assert len(ds) == 6 and ds.config == config and ds.fps == 20.0
    assert ds.stats["n_frames"] == 120
    for i in range(6):
        ref = FakeEpisode()(config, i).arrays
        ep = ds.episode(i)
        assert set(ep) == set(ref)
        for name, a in ref.items():
            assert ep[name].dtype == np.float64
            np.testing.assert_array_equal(ep[name], a)


def test_split_is_by_episode_80_20_and_deterministic(big_dir):
    out, _ = big_dir
    ds = load_dataset(out, seed=5)
    assert len(ds.val_index) == 2 and len(ds.train_index) == 8
    assert sorted(ds.train_index + ds.val_index) == list(range(10))
    assert not set(ds.train_index) & set(ds.val_index)
    assert all(e is ds.episode(i) for e, i in zip(ds.val, ds.val_index, strict=True))
    again = load_dataset(out, seed=5, noise_mm=1.0, missing=0.1)
    assert again.val_index == ds.val_index  # the split does not depend on the noise
    splits = {tuple(load_dataset(out, seed=s).val_index) for s in range(6)}
    assert len(splits) > 1
    fr = ds.frames("val")
    assert set(np.unique(fr["episode_index"])) == set(ds.val_index)
    assert len(fr["time"]) == 2 * 200
    assert len(ds.frames("train")["wrench"]) == 8 * 200


def test_split_edge_cases():
    assert split_episodes(range(100), 0.2, 0)[1].__len__() == 20
    assert split_episodes([7], 0.2, 0) == ([7], [])
    assert len(split_episodes(range(3), 0.2, 0)[1]) == 1
    assert split_episodes(range(4), 0.0, 0) == ([0, 1, 2, 3], [])


@pytest.mark.parametrize("sigma_mm", [0.5, 5.0])
def test_noise_statistics_and_rederived_velocities(big_dir, sigma_mm):
    out, _ = big_dir
    clean = load_dataset(out)
    noisy = load_dataset(out, noise_mm=sigma_mm, seed=1)
    d = noisy.frames()["node_pos"] - clean.frames()["node_pos"]
    assert np.all(d[:, 0] == 0)  # node 0: robot kinematics, no noise
    err = d[:, 1:]
    assert abs(err.mean()) < 0.05 * sigma_mm * 1e-3
    assert err.std() == pytest.approx(sigma_mm * 1e-3, rel=0.03)
    # White: no correlation between consecutive frames.
    e = err.reshape(len(err), -1)
    assert abs(np.corrcoef(e[1:].ravel(), e[:-1].ravel())[0, 1]) < 0.05
    for i in noisy.episode_index:
        ep, ref = noisy.episode(i), clean.episode(i)
        dt = np.diff(ep["time"])[:, None, None]
        np.testing.assert_allclose(
            ep["node_vel"][1:, 1:], np.diff(ep["node_pos"][:, 1:], axis=0) / dt
        )
        np.testing.assert_array_equal(ep["node_vel"][0, 1:], ep["node_vel"][1, 1:])
        np.testing.assert_array_equal(ep["node_vel"][:, 0], ref["node_vel"][:, 0])
        np.testing.assert_array_equal(ep["wrench"], ref["wrench"])  # only positions are measured
    # Finite-difference noise: sigma_v = sqrt(2) sigma / dt on top of the clean differences.
    fr, cf = noisy.frames(), clean.frames()
    dv = fr["node_vel"] - derive_velocities(cf["node_pos"], cf["time"])
    dv = dv[np.diff(fr["episode_index"], prepend=-1) == 0][:, 1:]  # not the episodes' frame 0
    assert dv.std() == pytest.approx(np.sqrt(2) * sigma_mm * 1e-3 * 20.0, rel=0.03)


def test_noise_is_deterministic_given_seed(dataset_dir):
    a = load_dataset(dataset_dir, noise_mm=1.0, missing=0.2, seed=4).frames()
    b = load_dataset(dataset_dir, noise_mm=1.0, missing=0.2, seed=4).frames()
    c = load_dataset(dataset_dir, noise_mm=1.0, missing=0.2, seed=5).frames()
    np.testing.assert_array_equal(a["node_pos"], b["node_pos"])
    np.testing.assert_array_equal(a["node_vel"], b["node_vel"])
    assert not np.array_equal(a["node_pos"], c["node_pos"], equal_nan=True)


def test_missing_fraction(big_dir):
    out, _ = big_dir
    ds = load_dataset(out, missing=0.15, seed=2, velocity_filter="simulator")
    pos, vel = ds.frames()["node_pos"], ds.frames()["node_vel"]
    gone = np.isnan(pos).any(axis=2)
    assert np.array_equal(gone, np.isnan(pos).all(axis=2))  # a point is missing as a whole
    assert not gone[:, 0].any()  # the gripper node is never missing
    assert gone[:, 1:].mean() == pytest.approx(0.15, abs=0.01)
    # With the simulator's velocities kept, only the missing points lose theirs.
    assert np.array_equal(np.isnan(vel).any(axis=2), gone)
    clean = load_dataset(out).frames()
    np.testing.assert_array_equal(pos[~gone], clean["node_pos"][~gone])
    # Same missing pattern at every noise level.
    noisy = load_dataset(out, missing=0.15, seed=2, noise_mm=2.0).frames()["node_pos"]
    assert np.array_equal(np.isnan(noisy).any(axis=2), gone)


def test_velocity_filter_central(dataset_dir):
    ds = load_dataset(dataset_dir, velocity_filter="central")
    ep = ds.episode(0)
    np.testing.assert_allclose(
        ep["node_vel"][:, 1:], np.gradient(ep["node_pos"][:, 1:], ep["time"], axis=0)
    )


def test_derive_velocities_backward():
    t = np.arange(5) * 0.05
    pos = np.zeros((5, 2, 3))
    pos[:, :, 0] = (t**2)[:, None]
    v = derive_velocities(pos, t)
    np.testing.assert_allclose(v[1:, :, 0], np.repeat((np.diff(t**2) / 0.05)[:, None], 2, 1))
    np.testing.assert_allclose(v[0], v[1])


def test_load_subset_of_features(dataset_dir):
    ds = load_dataset(dataset_dir, features=["wrench", "node_pos"])
    assert set(ds.episodes[0]) == {"time", "wrench", "node_pos"}
    with pytest.raises(DataError, match="unknown features"):
        load_dataset(dataset_dir, features=["bogus"])


# -- errors -------------------------------------------------------------------------------------


def _edit_info(root, **changes):
    p = root / "meta/info.json"
    info = json.loads(p.read_text())
    for k, v in changes.items():
        if callable(v):
            v(info)
        else:
            info[k] = v
    p.write_text(json.dumps(info))


def test_not_a_dataset(tmp_path):
    with pytest.raises(DataError, match="not a cablefx data set"):
        load_dataset(tmp_path)


def test_corrupt_info(dataset_dir):
    (dataset_dir / "meta/info.json").write_text('{"format": ')
    with pytest.raises(DataError, match="not valid JSON"):
        load_dataset(dataset_dir)


def test_unknown_schema_version(dataset_dir):
    _edit_info(dataset_dir, schema_version=99)
    with pytest.raises(DataError, match="schema_version 99"):
        load_dataset(dataset_dir)


def test_mismatched_feature_shape(dataset_dir):
    _edit_info(dataset_dir, features=lambda i: i["features"]["node_pos"].update(shape=[6, 3]))
    with pytest.raises(DataError, match="'node_pos' has shape"):
        load_dataset(dataset_dir)


def test_config_disagrees_with_node_count(dataset_dir):
    _edit_info(dataset_dir, config=lambda i: i["config"]["cable"].update(n_segments=9))
    with pytest.raises(DataError, match="n_nodes"):
        load_dataset(dataset_dir)


def test_invalid_config_in_info(dataset_dir):
    _edit_info(dataset_dir, config=lambda i: i["config"]["cable"].update(mass=-1))
    with pytest.raises(DataError, match="invalid config"):
        load_dataset(dataset_dir)


def test_corrupt_parquet(dataset_dir):
    (dataset_dir / "data/episode_000003.parquet").write_bytes(b"PAR1 garbage")
    with pytest.raises(DataError, match="episode_000003"):
        load_dataset(dataset_dir)


def test_missing_episode_file(dataset_dir):
    (dataset_dir / "data/episode_000002.parquet").unlink()
    with pytest.raises(DataError, match="missing"):
        load_dataset(dataset_dir)


def test_parquet_with_wrong_schema(dataset_dir, tmp_path, config):
    other = tmp_path / "other"
    generate(
        config.replace(cable=config.cable.__class__(n_segments=6)),
        other,
        workers=1,
        progress=False,
        episode_fn=FakeEpisode(),
    )
    (dataset_dir / "data/episode_000001.parquet").write_bytes(
        (other / "data/episode_000001.parquet").read_bytes()
    )
    with pytest.raises(DataError, match="truncated or replaced"):
        load_dataset(dataset_dir)
    # With a record that matches the foreign file, the schema check still catches it.
    _rerecord(dataset_dir, 1)
    with pytest.raises(DataError, match="node_pos"):
        load_dataset(dataset_dir)


def _rerecord(root, index):
    """Make episode ``index``'s record match its (edited) file: size and SHA-256."""
    from cablefx.data.format import sha256_file

    p = root / "meta/episodes.jsonl"
    recs = [json.loads(line) for line in p.read_text().splitlines()]
    for rec in recs:
        if rec["index"] == index:
            f = root / rec["file"]
            rec["bytes"], rec["sha256"] = f.stat().st_size, sha256_file(f)
    p.write_text("".join(json.dumps(r) + "\n" for r in recs))


def test_record_pointing_outside_data_dir(dataset_dir):
    p = dataset_dir / "meta/episodes.jsonl"
    lines = p.read_text().splitlines()
    rec = json.loads(lines[0])
    rec["file"] = "../../etc/passwd"
    p.write_text("\n".join([json.dumps(rec), *lines[1:]]) + "\n")
    with pytest.raises(DataError, match="invalid file name"):
        load_dataset(dataset_dir)


def test_corrupt_episode_line(dataset_dir):
    p = dataset_dir / "meta/episodes.jsonl"
    lines = p.read_text().splitlines()
    p.write_text("\n".join([lines[0], "{oops", *lines[1:]]) + "\n")
    with pytest.raises(DataError, match="line 2"):
        load_dataset(dataset_dir)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"noise_mm": -1.0},
        {"missing": 1.5},
        {"val_fraction": 1.0},
        {"velocity_filter": "magic"},
        {"seed": -1},
    ],
)
def test_bad_options(dataset_dir, kwargs):
    with pytest.raises(DataError):
        load_dataset(dataset_dir, **kwargs)


def _synthetic_camera_model(n_nodes: int):
    """A camera model on the interior nodes: 30 Hz, half the points lost, 2 mm errors."""
    from cablefx.perception.camera_model import LEVELS, SPEED_EDGES, VIEW_EDGES, CameraModel

    ns, nv = len(SPEED_EDGES), len(VIEW_EDGES)
    return CameraModel(
        nodes=tuple(range(1, n_nodes - 1)),
        eye=(2.0, 0.0, 0.0),
        period=1 / 30,
        phase=0.0,
        lag=0.005,
        speed_edges=SPEED_EDGES,
        view_edges=VIEW_EDGES,
        dropout=((0.5,) * nv,) * ns,
        error_mm=(((2.0,) * len(LEVELS),) * nv,) * ns,
        counts=((100,) * nv,) * ns,
    )


def test_camera_model_at_load_time(dataset_dir, tmp_path):
    """The model's frames, losses and errors replace the truth as a rendered camera's would;
    seeded; refused with the noise options and for nodes the cable does not have."""
    clean = load_dataset(dataset_dir, velocity_filter="simulator")
    n = clean.episodes[0]["node_pos"].shape[1]
    model = _synthetic_camera_model(n)
    path = model.save(tmp_path / "cm.json")
    ds = load_dataset(dataset_dir, camera_model=path, seed=4)
    again = load_dataset(dataset_dir, camera_model=model, seed=4)
    ep, ref = ds.episodes[0], clean.episodes[0]
    inner = list(model.nodes)
    seen = np.isfinite(ep["node_pos"][:, inner]).all(axis=-1)
    assert 0.35 < 1 - seen[1:].mean() < 0.65  # half lost (first record: no frame yet)
    np.testing.assert_array_equal(ep["node_pos"][:, [0, n - 1]], ref["node_pos"][:, [0, n - 1]])
    np.testing.assert_array_equal(ep["node_pos"], again.episodes[0]["node_pos"], strict=True)
    assert np.all(np.diff(ep["frame_time"][np.isfinite(ep["frame_time"])]) >= 0)
    assert (ep["time"] - ep["frame_time"] >= 0.005 - 1e-9)[np.isfinite(ep["frame_time"])].all()
    assert ds.camera_model == model
    with pytest.raises(DataError, match="camera_model takes no"):
        load_dataset(dataset_dir, camera_model=model, noise_mm=1.0)
    with pytest.raises(DataError, match="interior nodes"):
        load_dataset(dataset_dir, camera_model=_synthetic_camera_model(n + 3))
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(DataError, match="not a camera model"):
        load_dataset(dataset_dir, camera_model=tmp_path / "bad.json")
