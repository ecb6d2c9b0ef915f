"""Predictions of a trained run on its held-out episodes, shared by Fig. 8 and Fig. 9."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def predict_val(run_dir: Path, data_dir: Path, noise_mm: float = 0.0, seed: int = 0) -> dict:
    """Predict the run's validation episodes through the deployed feature path.

    Returns
    -------
    dict
        ``y``, ``pred`` (N, 6); ``info`` (build_xy's per-sample arrays); ``episodes`` (data set
        indices of the validation episodes); ``meta`` (their metadata); ``a`` (torque scale);
        ``config`` (the run's config.json); ``time`` (N,) s.
    """
    import cablefx.models as models
    from cablefx.data.load import load_dataset
    from cablefx.estimator.estimator import read_run_config
    from cablefx.estimator.feature_path import EPISODE_FEATURES
    from cablefx.estimator.features import build_run_xy

    run = Path(run_dir)
    cfg = read_run_config(run)
    model = models.load(run / "model")
    ds = load_dataset(
        data_dir,
        noise_mm=noise_mm,
        seed=seed,
        val_fraction=cfg["data"].get("val_fraction", 0.2),
        features=EPISODE_FEATURES,
    )
    meta_of = dict(zip(ds.episode_index, ds.episode_meta, strict=True))
    idx = [int(i) for i in cfg["data"]["val_index"]]
    eps = [ds.episode(i) for i in idx]
    meta = [meta_of[i] for i in idx]
    # The feature path's offline mode = what the deployed step() computes, frame for frame.
    X, y, info = build_run_xy(cfg, eps, meta)
    return {
        "y": y,
        "pred": np.asarray(model.predict(X)),
        "info": info,
        "episodes": idx,
        "meta": meta,
        "a": getattr(model, "a_", None),
        "config": cfg,
    }


def headline_predictions(ctx: Any) -> tuple[str, dict]:
    """The stage's run (``ctx.config["run"]``, default rcen) and its validation predictions.

    Sets the stage's thread count first (:func:`_common.set_threads`), then
    :func:`predict_val` on the run's directory with the stage seed, no extra noise.

    Returns
    -------
    run_name : str
    predictions : dict
        As :func:`predict_val`.
    """
    from cablefx.experiments import _common as c

    run_name = ctx.config.get("run", "rcen")
    c.set_threads(ctx)
    return run_name, predict_val(ctx.run_dir(run_name), ctx.data_dir, seed=ctx.seed)
