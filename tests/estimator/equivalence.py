"""The equivalence check of issue 12, shared by the feature-path and tool-axis tests: streaming
``step()`` over every validation episode gives ``evaluate``'s per-frame predictions."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

import cablefx.models as M
from cablefx.data.load import load_dataset
from cablefx.estimator import CableEffectEstimator
from cablefx.estimator.feature_path import EPISODE_FEATURES
from cablefx.estimator.features import build_run_xy, quat_to_matrix

#: clean, noise σ = 2 mm, 15 % missing
CASES = [(0.0, 0.0), (2.0, 0.0), (0.0, 0.15)]


def stream_matches_evaluate(
    run: Path,
    data_dir: Path,
    noise: float,
    missing: float,
    prepare: Callable[[dict], dict] = lambda ep: ep,
    orientation: bool = False,
) -> int:
    """Assert that ``step`` (and, with ``orientation``, sequence ``predict``) reproduce what
    evaluate feeds the model, frame by frame (float32 tolerance); the frames compared."""
    cfg = json.loads((run / "config.json").read_text())
    ds = load_dataset(data_dir, noise_mm=noise, missing=missing, features=EPISODE_FEATURES)
    model = M.load(run / "model")
    est = CableEffectEstimator.load(run, on_insufficient="nan")
    compared = 0
    for i in cfg["data"]["val_index"]:
        ep = prepare(ds.episode(i))
        X, _, info = build_run_xy(cfg, [ep])  # what evaluate feeds the model
        offline = model.predict(X)
        est.reset()
        p = ep["node_pos"][:, list(est.node_indices)]
        tw, q, t = ep["clamp_twist"], ep["clamp_quat"], ep["time"]  # difference runs ignore tw
        extra = [{"orientation": q[k]} if orientation else {} for k in range(len(t))]
        streamed = np.array(
            [est.step(float(t[k]), f, twist=tw[k], **extra[k]) for k, f in enumerate(p)]
        )
        # Frames the stream refused are NaN there and absent offline; efm_seq: the stream
        # answers the first history − 1 frames that training drops.
        ok = np.isfinite(streamed).all(axis=1)
        assert ok[info["frame"]].all() and (ok.sum() - len(X)) in (0, cfg["history"] - 1)
        np.testing.assert_allclose(streamed[info["frame"]], offline, rtol=1e-4, atol=1e-4)
        if orientation:
            seq = est.predict(p, times=t, twist=tw, orientation=quat_to_matrix(q))
            np.testing.assert_allclose(seq[info["frame"]], offline, rtol=1e-4, atol=1e-4)
        compared += len(X)
    return compared
