"""The tool (clamp) axis as one more feature point: geometry, equivalence, refusals, old runs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from tests.estimator.equivalence import CASES, stream_matches_evaluate

import cablefx.models as M
from cablefx.config.errors import ConfigError, DataError
from cablefx.data.load import load_dataset
from cablefx.estimator import CableEffectEstimator
from cablefx.estimator.feature_path import EPISODE_FEATURES, FeaturePath
from cablefx.estimator.features import build_run_xy, quat_to_matrix
from cablefx.estimator.tool_axis import axis_of_quat, check_orientation, fast_axis


def _turning(ep: dict) -> dict:
    """The episode with a clamp that rolls and pitches (the fake physics holds it fixed), its
    twist's ω consistent with that motion: the axis point then really moves."""
    t = ep["time"]
    ax, ay = 0.4 * np.sin(2.0 * t), 0.3 * np.cos(1.3 * t)
    # Rotation about x then y, as quaternions (w x y z).
    qx = np.stack([np.cos(ax / 2), np.sin(ax / 2), 0 * t, 0 * t], 1)
    qy = np.stack([np.cos(ay / 2), 0 * t, np.sin(ay / 2), 0 * t], 1)
    w1, x1, y1, z1 = qy.T
    w2, x2, y2, z2 = qx.T
    quat = np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2],
                    1)  # fmt: skip
    twist = np.array(ep["clamp_twist"], dtype=float)
    twist[:, 3:] = np.c_[np.gradient(ax, t), np.gradient(ay, t), np.zeros_like(t)]
    return dict(ep, clamp_quat=quat, clamp_twist=twist)


@pytest.fixture(scope="module")
def episode(data_dir):
    return _turning(load_dataset(data_dir, features=EPISODE_FEATURES).episodes[1])


def test_run_records_the_axis_and_one_more_point(axis_diff_run, plsr_run):
    cfg = json.loads((axis_diff_run / "config.json").read_text())
    old = json.loads((plsr_run / "config.json").read_text())
    assert cfg["tool_axis"] is True and old["tool_axis"] is False
    # The arc length from the gripper to feature point 1 (11 nodes on a 2.2 m cable).
    spacing = cfg["cable_length"] / (cfg["n_nodes"] - 1)
    assert cfg["tool_axis_length_m"] == pytest.approx(cfg["node_indices"][1] * spacing)
    assert cfg["node_indices"] == old["node_indices"]
    # RF holds 6 numbers per point relative to the gripper: one point more, 6 more.
    assert cfg["input_shape"] == [old["input_shape"][0] + 6]


def test_axis_point_geometry(episode):
    """Point 1 is p₀ + d·x̂; its velocity v₀ + ω × d·x̂ (twist) or its difference."""
    nodes, d = [0, 3, 6, 10], 0.25
    p = episode["node_pos"][:, nodes]
    t, tw = episode["time"], episode["clamp_twist"]
    axis = axis_of_quat(episode["clamp_quat"])
    np.testing.assert_allclose(axis, quat_to_matrix(episode["clamp_quat"])[:, :, 0], atol=1e-12)
    path = FeaturePath("rf", nodes, 0.05, tool_axis=True, tool_length=d)
    pf, vf = path.states(p, t, tw, axis=axis)
    assert pf.shape == (len(t), 5, 3)
    np.testing.assert_allclose(pf[:, 1], p[:, 0] + d * axis)
    np.testing.assert_allclose(pf[:, [0, 2, 3, 4]], p)
    np.testing.assert_allclose(vf[:, 1], tw[:, :3] + d * np.cross(tw[:, 3:], axis))
    diff = FeaturePath("rf", nodes, 0.05, gripper_velocity="difference", tool_axis=True,
                       tool_length=d)  # fmt: skip
    _, vd = diff.states(p, t, None, axis=axis)
    np.testing.assert_allclose(vd[1:, 1], np.diff(pf[:, 1], axis=0) / np.diff(t)[:, None])
    assert (vd[0, 1] == 0).all()
    with pytest.raises(DataError, match="orientation="):
        path.states(p, t, tw)


@pytest.mark.parametrize("run_name", ["axis_run", "axis_diff_run", "axis_seq_run"])
@pytest.mark.parametrize(("noise", "missing"), CASES)
def test_step_reproduces_evaluate_with_the_axis(request, data_dir, run_name, noise, missing):
    """Streaming step() with orientation= gives evaluate's per-frame predictions (float32):
    twist and difference runs, and an efm_seq run through the marker tracker."""
    run = request.getfixturevalue(run_name)
    compared = stream_matches_evaluate(run, data_dir, noise, missing, _turning, orientation=True)
    assert compared >= 30


def test_orientation_changes_the_estimate(axis_run, episode):
    est = CableEffectEstimator.load(axis_run)
    p = episode["node_pos"][:, list(est.node_indices)]
    tw, t = episode["clamp_twist"], episode["time"]
    upright = np.tile([1.0, 0.0, 0.0, 0.0], (len(t), 1))
    a = est.predict(p, times=t, twist=tw, orientation=episode["clamp_quat"])
    b = est.predict(p, times=t, twist=tw, orientation=upright)
    assert np.abs(a - b).max() > 1e-4


def test_axis_run_refuses_without_orientation_and_keeps_no_state(axis_run, episode):
    est = CableEffectEstimator.load(axis_run)
    p = episode["node_pos"][:, list(est.node_indices)]
    tw, q = episode["clamp_twist"], episode["clamp_quat"]
    with pytest.raises(DataError, match=r"tool axis: pass orientation="):
        est.predict(p, times=episode["time"], twist=tw)
    with pytest.raises(DataError, match=r"tool axis: pass orientation="):
        est.predict(p[0], twist=tw[0])
    with pytest.raises(DataError, match=r"tool axis: pass orientation="):
        est.step(0.0, p[0], twist=tw[0])
    with pytest.raises(DataError, match="orientation must be shaped"):
        est.step(0.0, p[0], twist=tw[0], orientation=q[0, :3])
    fresh = CableEffectEstimator.load(axis_run)
    first = est.step(0.0, p[0], twist=tw[0], orientation=q[0])
    np.testing.assert_array_equal(first, fresh.step(0.0, p[0], twist=tw[0], orientation=q[0]))
    with pytest.raises(DataError, match="pass twist="):  # velocities given: ω is needed too
        est.predict(p[:3], np.zeros_like(p[:3]), orientation=q[:3])
    w = est.predict(p[:3], np.zeros_like(p[:3]), twist=tw[:3], orientation=q[:3])
    assert w.shape == (3, 6) and np.isfinite(w).all()
    meas = np.full(6, 1.0)
    np.testing.assert_allclose(
        est.decouple(meas, p[0], twist=tw[0], orientation=q[0]),
        meas - est.predict(p[0], twist=tw[0], orientation=q[0]),
    )


def test_orientation_validation():
    quat = np.array([np.cos(0.2), np.sin(0.2), 0.0, 0.0])
    np.testing.assert_allclose(check_orientation(quat, None), quat_to_matrix(quat)[:, 0])
    np.testing.assert_allclose(check_orientation(quat_to_matrix(quat), None), [1.0, 0.0, 0.0])
    assert check_orientation(np.tile(quat, (4, 1)), 4).shape == (4, 3)
    bad = {
        "orientation must be shaped": np.zeros(3),
        "off unit norm": 2 * quat,
        "not a rotation": np.diag([1.0, 1.0, -1.0]),
        "must be finite": np.array([np.nan, 0.0, 0.0, 1.0]),
    }
    for msg, value in bad.items():
        with pytest.raises(DataError, match=msg):
            check_orientation(value, None)
    for value in (quat, quat_to_matrix(quat)):  # step's scalar fast path: the same axis
        np.testing.assert_allclose(fast_axis(value), check_orientation(value, None), atol=1e-15)
    for msg, value in bad.items():  # and the same refusals
        with pytest.raises(DataError, match=msg):
            fast_axis(value)
    with pytest.raises(DataError, match=r"\(5, 4\)"):
        check_orientation(np.tile(quat, (4, 1)), 5)
    with pytest.raises(DataError, match="real"):
        check_orientation(np.array(["a", "b", "c", "d"]), None)


def test_axis_needs_node0_and_valid_settings():
    with pytest.raises(ConfigError, match="node 0"):
        FeaturePath("efm", [1, 3, 5], 0.05, gripper_velocity="difference", tool_axis=True,
                    n_nodes=11)  # fmt: skip
    with pytest.raises(ConfigError, match="n_nodes"):
        FeaturePath("efm", [0, 3, 5], 0.05, tool_axis=True)
    with pytest.raises(ConfigError, match="True or False"):
        FeaturePath("efm", [0, 3, 5], 0.05, tool_axis="yes", n_nodes=11)


def _edited(run: Path, tmp_path: Path, name: str, **changes) -> Path:
    out = Path(shutil.copytree(run, tmp_path / name))
    cfg = json.loads((out / "config.json").read_text())
    for key, value in changes.items():
        if value is None:
            cfg.pop(key, None)
        else:
            cfg[key] = value
    (out / "config.json").write_text(json.dumps(cfg))
    return out


def test_runs_without_the_key_serve_as_before(rcen_run, tmp_path, episode):
    """A run saved before tool_axis was recorded: no axis, orientation validated and ignored."""
    old = _edited(rcen_run, tmp_path, "old", tool_axis=None)
    est, now = CableEffectEstimator.load(old), CableEffectEstimator.load(rcen_run)
    assert est.tool_axis is False
    p = episode["node_pos"][:, list(est.node_indices)]
    t = episode["time"]
    np.testing.assert_array_equal(est.predict(p, times=t), now.predict(p, times=t))
    np.testing.assert_array_equal(
        est.predict(p, times=t, orientation=episode["clamp_quat"]), est.predict(p, times=t)
    )
    with pytest.raises(DataError, match="off unit norm"):
        est.predict(p, times=t, orientation=2 * episode["clamp_quat"])
    X, _, _ = build_run_xy(json.loads((old / "config.json").read_text()), [episode])
    np.testing.assert_allclose(est.predict(p, times=t), M.load(old / "model").predict(X),
                               rtol=1e-5, atol=1e-5)  # fmt: skip


def test_tampered_axis_record_is_refused(axis_run, axis_diff_run, tmp_path):
    with pytest.raises(ConfigError, match="'tool_axis' must be true or false"):
        CableEffectEstimator.load(_edited(axis_run, tmp_path, "a", tool_axis="yes"))
    with pytest.raises(ConfigError, match="tool_axis_length_m"):
        CableEffectEstimator.load(_edited(axis_run, tmp_path, "b", tool_axis_length_m=None))
    # The axis removed: RF's input is one point (6 numbers) longer than the record says. (EFM's
    # helix can hold m and m + 1 points in the same map: m = 6 and 7 both fill 2 × 3 cells.)
    with pytest.raises(ConfigError, match="input_shape"):
        CableEffectEstimator.load(_edited(axis_diff_run, tmp_path, "c", tool_axis=False))


def test_axis_run_exports_to_onnx(axis_run, tmp_path, episode):
    from cablefx.estimator.export import export_run_onnx

    run = Path(shutil.copytree(axis_run, tmp_path / "run"))
    _, err = export_run_onnx(run)
    assert err < 1e-4
    torch_est, ort_est = CableEffectEstimator.load(run), CableEffectEstimator.load(run, onnx=True)
    p = episode["node_pos"][:, list(torch_est.node_indices)]
    kw = dict(times=episode["time"], twist=episode["clamp_twist"],
              orientation=episode["clamp_quat"])  # fmt: skip
    np.testing.assert_allclose(ort_est.predict(p, **kw), torch_est.predict(p, **kw),
                               rtol=1e-4, atol=1e-4)  # fmt: skip
