"""The one feature path: offline = streaming, streaming at 1 kHz, twist modes, legacy runs."""

from __future__ import annotations

import json
import runpy
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from tests.estimator.equivalence import CASES, stream_matches_evaluate

import cablefx.models as M
from cablefx.config.errors import DataError
from cablefx.data.load import load_dataset
from cablefx.estimator import CableEffectEstimator, EstimatorInputError
from cablefx.estimator.feature_path import EPISODE_FEATURES, FeaturePath
from cablefx.estimator.features import build_run_xy
from cablefx.representation import MissingPointFiller, fill_missing


@pytest.fixture(scope="module")
def episode(data_dir):
    return load_dataset(data_dir).episodes[1]


@pytest.mark.parametrize(
    "run_name", ["twist_run", "rcen_run", "seq_run", "stack_run", "kalman_run", "kalman_seq_run"]
)
@pytest.mark.parametrize(("noise", "missing"), CASES)
def test_step_reproduces_evaluate_per_frame(request, data_dir, run_name, noise, missing):
    run = request.getfixturevalue(run_name)
    assert stream_matches_evaluate(run, data_dir, noise, missing) >= 30


def test_offline_fill_equals_streaming_filler(episode, plsr_run):
    """fill_missing (vectorised) and MissingPointFiller agree with backward differences."""
    est = CableEffectEstimator.load(plsr_run)
    p = episode["node_pos"][:, list(est.node_indices)].copy()
    rng = np.random.default_rng(0)
    p[:, 1:][rng.random(p[:, 1:, 0].shape) < 0.2] = np.nan
    t = episode["time"]
    off = fill_missing(p, times=t, tau=0.05, arc=est._arc, scheme="backward")
    filler = MissingPointFiller(est.n_points, est.dt, tau=0.05, arc=est._arc)
    on = [filler.update(f, t=float(tt)) for f, tt in zip(p, t, strict=True)]
    np.testing.assert_allclose(off.positions, np.array([o[0] for o in on]), atol=1e-12)
    np.testing.assert_allclose(off.velocities, np.array([o[1] for o in on]), atol=1e-9)


def test_one_khz_loop_differentiates_only_new_frames(rcen_run, episode):
    est = CableEffectEstimator.load(rcen_run)
    p = episode["node_pos"][:, list(est.node_indices)]
    at_frames = np.array([est.step(k * 0.04, f) for k, f in enumerate(p[:10])])  # 25 Hz
    est.reset()
    ticks = []
    for i in range(int(10 * 40)):  # 1 kHz ticks, a frame every 40th
        t = i * 1e-3
        k, r = divmod(i, 40)
        ticks.append(est.step(t, p[k], frame_time=k * 0.04) if r == 0 else est.step(t))
    ticks = np.array(ticks)
    np.testing.assert_allclose(ticks[::40], at_frames, rtol=1e-6, atol=1e-6)
    for k in range(10):  # between frames: the cached estimate, not a zero-velocity one
        assert (ticks[40 * k : 40 * k + 40] == at_frames[k]).all()
    # The same frame re-sent with its old frame_time is "no new frame" too.
    assert (est.step(1.0, p[20], frame_time=9 * 0.04) == at_frames[9]).all()


def test_no_frame_yet(rcen_run):
    est = CableEffectEstimator.load(rcen_run)
    with pytest.raises(EstimatorInputError, match="no camera frame yet"):
        est.step(0.0)
    lenient = CableEffectEstimator.load(rcen_run, on_insufficient="nan")
    assert np.isnan(lenient.step(0.0)).all() and not lenient.last_valid


def test_frame_time_rules(rcen_run, episode):
    est = CableEffectEstimator.load(rcen_run)
    p = episode["node_pos"][:, list(est.node_indices)]
    with pytest.raises(DataError, match="from the future"):
        est.step(0.0, p[0], frame_time=0.1)
    est.step(0.1, p[0], frame_time=0.05)
    with pytest.raises(DataError, match="before the last frame"):
        est.step(0.2, p[1], frame_time=0.01)


def test_twist_modes(data_dir, tmp_path, rcen_run, episode):
    from cablefx.estimator.training import train

    run = train(data_dir, tmp_path / "tw", model="plsr", representation="efm", m=6,
                progress=False, n_components=4)  # fmt: skip
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["gripper_velocity"] == "twist" and "simulator" not in cfg["velocities"]  # default
    est = CableEffectEstimator.load(run)
    p = episode["node_pos"][:, list(est.node_indices)]
    tw = episode["clamp_twist"]
    # The refusal says how to get a twist (the robot's Jacobian) or how to need none.
    how = r"twist=.*cablefx\.robot\.jacobian\(q\) @ qd.*--gripper-velocity difference"
    with pytest.raises(DataError, match=how):
        est.predict(p)
    with pytest.raises(DataError, match=how):
        est.step(0.0, p[0])
    fresh = CableEffectEstimator.load(run)  # the refused step left no trace
    first = est.step(0.0, p[0], twist=tw[0])
    np.testing.assert_array_equal(first, fresh.step(0.0, p[0], twist=tw[0]))
    X, _, _ = build_run_xy(cfg, [episode])
    np.testing.assert_allclose(
        est.predict(p, twist=tw), M.load(run / "model").predict(X), rtol=1e-5, atol=1e-5
    )
    # A "difference" run validates a twist and ignores it: node 0 is differenced as trained.
    diff = CableEffectEstimator.load(rcen_run)
    pd = episode["node_pos"][:, list(diff.node_indices)]
    np.testing.assert_array_equal(diff.predict(pd, twist=tw), diff.predict(pd))
    with pytest.raises(DataError, match="twist must be shaped"):
        diff.predict(pd, twist=tw[:3])


def test_twist_training_needs_clamp_twist(data_dir, tmp_path, episode, monkeypatch):
    import cablefx.data.load as load
    from cablefx.estimator.features import build_xy
    from cablefx.estimator.training import train

    no_twist = {k: v for k, v in episode.items() if k != "clamp_twist"}
    with pytest.raises(DataError, match="--gripper-velocity difference"):
        build_xy([no_twist], [0, 2, 5, 10], "efm")
    bad = dict(episode, clamp_twist=np.full_like(episode["clamp_twist"], np.nan))
    with pytest.raises(DataError, match="finite"):
        build_xy([bad], [0, 2, 5, 10], "efm")
    build_xy([no_twist], [0, 2, 5, 10], "efm", gripper_velocity="difference")  # needs none

    real = load.load_dataset

    def without_twist(*args, **kwargs):
        ds = real(*args, **kwargs)
        for ep in ds.episodes:
            ep["clamp_twist"] = np.full_like(ep["clamp_twist"], np.nan)
        return ds

    monkeypatch.setattr(load, "load_dataset", without_twist)
    with pytest.raises(DataError, match="no finite clamp_twist.*--gripper-velocity difference"):
        train(data_dir, tmp_path / "r", model="plsr", representation="efm", m=6,
              progress=False, n_components=4)  # fmt: skip
    assert not (tmp_path / "r").exists()


def test_legacy_run_loads_and_warns(rcen_run, tmp_path, episode):
    old = tmp_path / "old"
    shutil.copytree(rcen_run, old)
    cfg = json.loads((old / "config.json").read_text())
    del cfg["gripper_velocity"]
    cfg["velocities"] = "simulator"
    (old / "config.json").write_text(json.dumps(cfg))
    est = CableEffectEstimator.load(old)
    assert est.gripper_velocity == "legacy"
    p = episode["node_pos"][:, list(est.node_indices)]
    with pytest.warns(UserWarning, match="saved before gripper_velocity"):
        fallback = est.predict(p)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with_twist = est.predict(p, twist=episode["clamp_twist"])
    assert np.isfinite(fallback).all() and np.isfinite(with_twist).all()
    assert not np.allclose(fallback, with_twist)  # node 0 from the twist changes the input


def test_feature_path_refuses_twist_without_node0():
    from cablefx.config.errors import ConfigError

    with pytest.raises(ConfigError, match="node 0"):
        FeaturePath("efm", [1, 3, 5], 0.05, gripper_velocity="twist")


def test_streaming_example_runs(twist_run, data_dir):
    path = Path(__file__).parents[2] / "examples" / "streaming_loop.py"
    ns = runpy.run_path(str(path))
    out = ns["run_loop"](str(twist_run), str(data_dir), seconds=0.3)
    assert out.shape == (300, 6) and np.isfinite(out).all()
    assert (out[1:50] == out[0]).all()  # frames at 20 Hz: the cache between them


@pytest.mark.parametrize("run_name", ["twist_run", "seq_run", "kalman_run"])
def test_camera_frame_times_offline_equals_stream(request, episode, run_name):
    """Points captured at their own times (a 30 Hz camera read by 20 Hz records, with some
    frames repeated): offline differences over the capture times and repeats the last new
    frame's input, exactly as step(t, points, frame_time=) with its cached estimate."""
    run = request.getfixturevalue(run_name)
    cfg = json.loads((run / "config.json").read_text())
    est = CableEffectEstimator.load(run, on_insufficient="nan")
    t = episode["time"]
    ft = np.floor((t - 0.01) * 30.0) / 30.0  # the last 30 Hz frame before each record
    ft[5:8] = ft[4]  # a stalled camera: three records repeat frame 4
    ep = dict(episode, frame_time=ft)
    X, _, info = build_run_xy(cfg, [ep])
    offline = M.load(run / "model").predict(X)
    p = ep["node_pos"][:, list(est.node_indices)]
    tw = ep["clamp_twist"]
    streamed = np.array(
        [est.step(float(t[k]), p[k], twist=tw[k], frame_time=float(ft[k])) for k in range(len(t))]
    )
    np.testing.assert_allclose(streamed[info["frame"]], offline, rtol=1e-4, atol=1e-4)
    rows = list(info["frame"])
    assert {5, 6, 7} <= set(rows) and (offline[rows.index(6)] == offline[rows.index(4)]).all()
    # Differencing over the record times instead would give other inputs: the times matter.
    X_rec, _, _ = build_run_xy(cfg, [episode])
    assert not np.allclose(X_rec[: len(X)], X)


def test_kalman_run_records_its_filter_and_changes_the_inputs(kalman_run, rcen_run, data_dir):
    """The tracker is recorded in config.json and really changes what the model sees."""
    cfg = json.loads((kalman_run / "config.json").read_text())
    assert cfg["point_filter"] == "kalman" and cfg["tracker"]["model"] == "cv"
    ds = load_dataset(data_dir, noise_mm=2.0, features=EPISODE_FEATURES)
    ep = ds.episode(cfg["data"]["val_index"][0])
    X_k, _, _ = build_run_xy(cfg, [ep])
    X_d, _, _ = build_run_xy({**cfg, "point_filter": "difference"}, [ep])
    assert X_k.shape == X_d.shape and not np.allclose(X_k, X_d)
    assert CableEffectEstimator.load(kalman_run).path.point_filter == "kalman"


def test_kalman_refused_without_n_nodes_and_unknown_filter():
    from cablefx.config.errors import ConfigError

    with pytest.raises(ConfigError, match="n_nodes"):
        FeaturePath("efm", [0, 2, 4], 0.05, point_filter="kalman")
    with pytest.raises(ConfigError, match="point_filter must be one of"):
        FeaturePath("efm", [0, 2, 4], 0.05, point_filter="median")
    with pytest.raises(ConfigError, match="unknown tracker settings"):
        FeaturePath("efm", [0, 2, 4], 0.05, point_filter="kalman", n_nodes=5, tracker={"x": 1})
