"""What a training run records: its ``config.json`` and its fit metrics.

``training.train`` hands the record to ``run_files.write_run``, which adds the ``files``;
``run_config`` reads it back.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from cablefx import __version__
from cablefx.estimator.feature_path import FILL_TAU
from cablefx.estimator.run_files import RUN_FORMAT, RUN_FORMAT_VERSION, info_hash
from cablefx.estimator.training_samples import _Samples, _Settings, run_arc
from cablefx.perception.tracking import TrackerConfig


def _fit_metrics(est: Any, xy: _Samples) -> dict[str, Any]:
    """Summaries of the fitted model on its training frames (augmentation left out) and on
    the validation frames."""
    from cablefx.models.metrics import summary

    a = getattr(est, "a_", None)
    n = xy.n_train
    return {
        "train": summary(xy.y[:n], est.predict(xy.X[:n]), a=a),
        "val": summary(xy.y_val, est.predict(xy.X_val), a=a),
    }


def _run_record(
    s: _Settings,
    ds: Any,
    fc: Any,
    xy: _Samples,
    model: str,
    params: dict[str, Any],
    est: Any,
    timing: dict[str, Any],
) -> dict[str, Any]:
    """The run's ``config.json`` (less its ``files``, which ``run_files.write_run`` adds)."""
    return {
        "format": RUN_FORMAT,
        "format_version": RUN_FORMAT_VERSION,
        "cablefx_version": __version__,
        "created_unix": time.time(),
        "data": {
            "path": str(Path(s.data_dir).resolve()),
            "info_hash": info_hash(s.data_dir),
            "n_episodes": len(ds.episodes),
            "train_index": list(ds.train_index),
            "val_index": list(ds.val_index),
            "val_fraction": s.val_fraction,
            "fps": ds.fps,
        },
        "model": model,
        "model_params": params,
        "representation": s.representation,
        "history": int(s.history),
        "dt": 1.0 / ds.fps,
        "cable_length": ds.cable_length,
        "n_nodes": ds.n_nodes,
        "node_indices": list(fc.node_indices),
        **_recording_record(ds, fc),
        "m": len(fc.node_indices),
        "input_shape": list(est.input_shape_),
        "noise_mm": float(s.noise_mm),
        "missing": float(s.missing),
        **({"camera_model": ds.camera_model.to_dict()} if ds.camera_model is not None else {}),
        "augment": float(s.augment),
        "augment_noise_mm": xy.aug_noise if xy.n_aug else 0.0,
        "seed": int(s.seed),
        "n_train_samples": xy.n_train,
        "n_augmented_samples": xy.n_aug,
        "mirror": bool(s.mirror),
        "n_mirrored_samples": xy.n_mirror,
        "yaw_augment_deg": float(s.yaw_augment_deg),
        "n_val_samples": len(xy.y_val),
        # The truth: every velocity is re-derived from the (noisy) positions by the feature
        # path; node 0 from the twist only in "twist" mode.
        "velocities": "backward difference of the measured positions over the frame times",
        "gripper_velocity": s.gripper_velocity,
        "point_filter": s.point_filter,
        **({"tracker": TrackerConfig().to_dict()} if s.point_filter == "kalman" else {}),
        "tool_axis": s.tool_axis,
        **({"tool_axis_length_m": _tool_length(ds, fc)} if s.tool_axis else {}),
        "fill_tau_s": FILL_TAU,
        "timing": timing,
    }


def _tool_length(ds: Any, fc: Any) -> float:
    """The tool-axis point's distance from the gripper, m, as the feature path drew it."""
    from cablefx.estimator.tool_axis import tool_length

    arc = run_arc(ds, fc.node_indices)
    nodes = fc.node_indices
    return tool_length(nodes, ds.n_nodes, ds.cable_length, None if arc is None else arc)


def _recording_record(ds: Any, fc: Any) -> dict[str, Any]:
    """config.json's entries of a run trained on a recording (none for a simulated set): the
    feature points' arc lengths, m (Eq. 4 fills on them), and what the points are."""
    if ds.recording is None:
        return {}
    names = ("clamp", *ds.recording.markers)
    return {
        "arc_lengths": run_arc(ds, fc.node_indices),
        "feature_points": [names[i] for i in fc.node_indices],
        "feature_point_source": fc.settings.get("source"),
    }
