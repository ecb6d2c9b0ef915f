"""train(): the run directory, resumability, round trip, evaluation and ONNX export."""

from __future__ import annotations

import json

import numpy as np
import pytest
from tests.estimator.conftest import PLSR

import cablefx.models as M
from cablefx import CableEffectEstimator
from cablefx.config.errors import ConfigError
from cablefx.data.load import load_dataset
from cablefx.estimator.evaluate import evaluate
from cablefx.estimator.export import export_run_onnx
from cablefx.estimator.features import build_xy
from cablefx.estimator.training import train


def test_run_directory_layout(rcen_run):
    names = {p.name for p in rcen_run.iterdir()}
    assert {"config.json", "feature_config.json", "metrics.json", "history.json", "model"} <= names
    assert not [n for n in names if n.endswith("cablefx-tmp")]
    cfg = json.loads((rcen_run / "config.json").read_text())
    for key in ("cablefx_version", "node_indices", "representation", "history", "dt",
                "cable_length", "model_params", "data", "timing", "input_shape"):  # fmt: skip
        assert key in cfg
    assert len(cfg["data"]["info_hash"]) == 64 and cfg["m"] == 6
    assert cfg["n_augmented_samples"] == round(0.1 * cfg["n_train_samples"])
    assert cfg["augment_noise_mm"] == 1.0
    metrics = json.loads((rcen_run / "metrics.json").read_text())
    assert {"train", "val"} == set(metrics) and "force_error_ratio" in metrics["val"]
    hist = json.loads((rcen_run / "history.json").read_text())
    assert len(hist["val_loss"]) >= 1


def test_round_trip_gives_identical_predictions(rcen_run, data_dir):
    cfg = json.loads((rcen_run / "config.json").read_text())
    ds = load_dataset(data_dir)
    ep = ds.episode(cfg["data"]["val_index"][0])
    X, _, _ = build_xy([ep], cfg["node_indices"], "efm", gripper_velocity=cfg["gripper_velocity"])
    model = M.load(rcen_run / "model")
    est = CableEffectEstimator.load(rcen_run)
    nodes = list(est.node_indices)
    # The sequence through the estimator is the feature path build_xy used: same inputs.
    got = est.predict(ep["node_pos"][:, nodes], times=ep["time"])
    np.testing.assert_array_equal(got, model.predict(X))
    np.testing.assert_array_equal(M.load(rcen_run / "model").predict(X), model.predict(X))


def test_finished_run_is_not_redone_unless_forced(plsr_run, data_dir):
    stamp = (plsr_run / "config.json").stat().st_mtime_ns
    assert train(data_dir, plsr_run, model="plsr", representation="rf", m=6) == plsr_run
    assert (plsr_run / "config.json").stat().st_mtime_ns == stamp


def test_force_and_refusals(tmp_path, data_dir):
    out = tmp_path / "run"
    train(data_dir, out, model="rigid", progress=False)
    first = json.loads((out / "config.json").read_text())["created_unix"]
    train(data_dir, out, model="rigid", progress=False, force=True)
    assert json.loads((out / "config.json").read_text())["created_unix"] > first
    assert json.loads((out / "config.json").read_text())["representation"] == "rigid"
    assert evaluate(out, data_dir, latency_calls=3)["overall"]["n_samples"] > 0
    with pytest.raises(ConfigError, match="clamp orientation"):
        CableEffectEstimator.load(out)
    other = tmp_path / "other"
    other.mkdir()
    with pytest.raises(ConfigError, match="not a finished"):
        train(data_dir, other, model="plsr")
    with pytest.raises(ConfigError, match="unknown"):
        train(data_dir, tmp_path / "x", model="nope")
    assert not (tmp_path / "x").exists()


def test_all_nodes_and_noise(tmp_path, data_dir):
    out = train(data_dir, tmp_path / "all", model="plsr", representation="rf", m="all",
                noise_mm=0.5, missing=0.05, n_components=3)  # fmt: skip
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["node_indices"] == list(range(11)) and cfg["augment_noise_mm"] == 0.5


def test_evaluate_writes_reports(plsr_run, data_dir, tmp_path):
    r = evaluate(plsr_run, data_dir, latency_calls=5)
    assert (plsr_run / "evaluation.json").is_file() and (plsr_run / "evaluation.md").is_file()
    for key in ("loss", "force_mae_N", "force_max_N", "torque_mae_Nm", "force_error_ratio",
                "force_accuracy"):  # fmt: skip
        assert np.isfinite(r["overall"][key])
    assert sum(b["n_samples"] for b in r["by_episode_speed"]) == r["overall"]["n_samples"]
    assert r["latency"]["default"]["step"]["p99_us"] > 0
    cfg = json.loads((plsr_run / "config.json").read_text())
    assert r["episodes"] == cfg["data"]["val_index"]
    r2 = evaluate(plsr_run, data_dir, noise_mm=1.0, missing=0.1, out_dir=tmp_path, latency_calls=0)
    assert (tmp_path / "evaluation.md").read_text().startswith("# Evaluation of plsr")
    assert r2["overall"]["force_mae_N"] != r["overall"]["force_mae_N"]


def test_onnx_export_and_estimator(rcen_run, data_dir):
    path, diff = export_run_onnx(rcen_run)
    assert path.is_file() and diff <= 1e-5
    ds = load_dataset(data_dir)
    a = CableEffectEstimator.load(rcen_run)
    b = CableEffectEstimator.load(rcen_run, onnx=True)
    p = ds.episodes[0]["node_pos"][:, list(a.node_indices)]
    np.testing.assert_allclose(b.predict(p), a.predict(p), atol=1e-5)


def test_mirror_images_double_the_training_samples(tmp_path, data_dir, plsr_run):
    out = train(data_dir, tmp_path / "mirror", mirror=True, progress=False,
                gripper_velocity="difference", **PLSR)  # fmt: skip
    cfg = json.loads((out / "config.json").read_text())
    base = json.loads((plsr_run / "config.json").read_text())
    assert cfg["mirror"] is True and base["mirror"] is False and base["n_mirrored_samples"] == 0
    assert cfg["n_mirrored_samples"] == cfg["n_train_samples"] == base["n_train_samples"]
    assert cfg["n_val_samples"] == base["n_val_samples"]  # the validation stays as measured
    with pytest.raises(ConfigError, match="mirror must be True or False"):
        train(data_dir, tmp_path / "bad", mirror="yes", **PLSR)
    assert not (tmp_path / "bad").exists()


def test_yaw_augmentation_is_recorded_and_changes_the_fit(tmp_path, data_dir):
    mlp = dict(model="mlp", representation="efm", m=6, hidden=[16], max_epochs=2, threads=1,
               gripper_velocity="difference", progress=False)  # fmt: skip
    plain = train(data_dir, tmp_path / "plain", **mlp)
    turned = train(data_dir, tmp_path / "yaw", yaw_augment_deg=180, **mlp)
    cfg = json.loads((turned / "config.json").read_text())
    base = json.loads((plain / "config.json").read_text())
    assert cfg["yaw_augment_deg"] == 180.0 and base["yaw_augment_deg"] == 0.0
    assert cfg["n_train_samples"] == base["n_train_samples"]  # the same samples per epoch
    a = json.loads((plain / "history.json").read_text())["train_loss"]
    b = json.loads((turned / "history.json").read_text())["train_loss"]
    assert a != b


@pytest.mark.parametrize(
    "kw, needle",
    [
        (dict(PLSR, yaw_augment_deg=30), "mini-batches"),
        (dict(model="rigid", yaw_augment_deg=30), "mini-batches"),
        (dict(model="mlp", representation="rf", yaw_augment_deg=-5), r"\[0, 180\]"),
        (dict(model="mlp", representation="rf", yaw_augment_deg=270), r"\[0, 180\]"),
        (dict(model="mlp", representation="rf", yaw_augment_deg="30"), r"\[0, 180\]"),
        (dict(model="mlp", representation="rf", yaw_augment_deg=True), r"\[0, 180\]"),
    ],
)
def test_yaw_augmentation_refusals_come_before_any_work(tmp_path, data_dir, kw, needle):
    with pytest.raises(ConfigError, match=needle):
        train(data_dir, tmp_path / "bad", progress=False, **kw)
    assert not (tmp_path / "bad").exists()
