"""Shared helpers of the paper's experiment stages (Tables 1–3, Figs. 6, 8, 9, timing).

The sweeps train models directly (``build_xy`` + ``cablefx.models.make``) rather than through
``estimator.training.train``: the data set is loaded once per noise level, the training frames
can be sub-sampled to the sweep budget, and a flat representation can be laid out as a 1-row map
so that Table 1 compares every representation with the same convolutional network.
"""

from __future__ import annotations

import csv
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.jsonio import write_json

#: Columns of the per-split loss / error summaries written by the sweeps.
SUMMARY_KEYS = ("loss", "force_mae_N", "torque_mae_Nm", "force_error_ratio", "torque_error_ratio")


def set_threads(ctx: Any) -> int:
    """Torch intra-op threads = the stage's ``ctx.workers`` (default all cores): the pipeline
    gives a stage that shares the cores its share (1 of 2), as more threads than free cores
    made the training several times slower when another process competed (docs/experiments.md,
    "Wall time")."""
    import torch

    n = int(getattr(ctx, "workers", None) or os.cpu_count() or 1)
    torch.set_num_threads(n)
    return n


def node_indices(ctx: Any, points: str = "configured") -> list[int]:
    """The configured feature nodes (Algorithm 1), or every node for ``points="all"``."""
    from cablefx.representation import FeatureConfig

    fc = FeatureConfig.load(ctx.feature_config)
    if points == "all":
        return list(range(fc.n_nodes))
    return list(fc.node_indices)


def load_split(data_dir: Path, noise_mm: float, seed: int) -> Any:
    """The data set with measurement noise, split 80–20 by episode exactly as ``train`` does."""
    from cablefx.data.load import load_dataset
    from cablefx.estimator.feature_path import EPISODE_FEATURES

    return load_dataset(data_dir, noise_mm=noise_mm, seed=seed, features=EPISODE_FEATURES)


def encode(
    ds: Any,
    split: str,
    nodes: Sequence[int],
    representation: str,
    augment: float = 0.0,
    seed: int = 0,
    clean: list[dict[str, np.ndarray]] | None = None,
    mirror: bool = False,
    tool_axis: bool = False,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """X, y, info of one split, through the feature path ``train`` uses. ``of``/``rf`` given as
    ``"of_map"``/``"rf_map"`` become (N, 6, 1, m) maps: the same vector, points along one row,
    so a 2-D network can read it.

    ``augment`` > 0 (training split) appends ``cablefx train``'s augmentation, through the same
    function (``estimator.training.augment_samples``) with the same noise rule; ``info`` then
    covers the un-augmented samples only. The augmentation re-encodes the *clean* training
    episodes: ``clean`` gives them (``load_split(root, 0, seed).train``, loaded once by a
    caller that encodes many noise levels), else they are loaded here when ``ds`` is noisy.
    ``mirror`` (training split) appends the episodes' mirror images after that, as ``train``
    does (``estimator.training.mirror_samples``). ``tool_axis`` adds the clamp-axis point as
    ``train(..., tool_axis=True)`` does (its distance from the cable's length and the points'
    arc positions, as there).
    """
    from cablefx.estimator.features import build_xy
    from cablefx.estimator.training import augment_noise_mm, augment_samples, mirror_samples
    from cablefx.estimator.training_samples import run_arc

    flat = representation.endswith("_map")
    rep = representation[: -len("_map")] if flat else representation
    eps = ds.train if split == "train" else ds.val
    idx = ds.train_index if split == "train" else ds.val_index
    meta_of = dict(zip(ds.episode_index, ds.episode_meta, strict=True))

    axis = {"tool_axis": True, "arc": run_arc(ds, nodes)} if tool_axis else {}
    length = float(ds.cable_length)

    def build(e: list, ix: Sequence[int] | None = None) -> Any:
        meta = None if ix is None else [meta_of[i] for i in ix]
        return build_xy(e, nodes, rep, 1, 1.0 / ds.fps, meta, cable_length=length, **axis)

    X, y, info = build(eps, idx)
    if augment > 0 and split == "train":
        noise = augment_noise_mm(ds.noise_mm)
        if ds.noise_mm == 0:
            clean = ds.train
        elif clean is None:
            clean = load_split(ds.root, 0.0, ds.seed).train
        Xa, ya, _ = augment_samples(clean, ds.train_index, noise, augment, seed, build)
        X, y = np.concatenate([X, Xa]), np.concatenate([y, ya])
    if mirror and split == "train":
        Xm, ym, _ = mirror_samples(eps, idx, build)
        X, y = np.concatenate([X, Xm]), np.concatenate([y, ym])
    if flat:  # [p1, v1, ..., pm, vm] → channels = the 6 components, width = the points
        X = np.ascontiguousarray(X.reshape(len(X), -1, 6).transpose(0, 2, 1)[:, :, None, :])
    return X, y, info


def subsample(X: np.ndarray, y: np.ndarray, n_max: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """At most ``n_max`` training frames, drawn without replacement (sorted, reproducible)."""
    if n_max <= 0 or len(y) <= n_max:
        return X, y
    pick = np.sort(np.random.default_rng(seed).choice(len(y), n_max, replace=False))
    return X[pick], y[pick]


def fit_eval(
    model: str,
    params: dict[str, Any],
    train_xy: tuple[np.ndarray, np.ndarray],
    val_xy: tuple[np.ndarray, np.ndarray],
    eval_train: tuple[np.ndarray, np.ndarray] | None = None,
    augment: Any = None,
) -> dict[str, Any]:
    """Fit one model (validation split for early stopping) and summarise both splits;
    ``augment`` (a per-batch augmentation, e.g. ``estimator.training.yaw_augment``'s) goes to
    ``fit``.

    Returns
    -------
    dict
        ``train`` and ``val``: ``cablefx.models.metrics.summary`` dicts; ``fit_s``; ``epochs``.
    """
    import cablefx.models as models
    from cablefx.models.metrics import summary

    est = models.make(model, **params)
    t0 = time.perf_counter()
    est.fit(
        train_xy[0],
        train_xy[1],
        val_xy[0],
        val_xy[1],
        **({} if augment is None else {"augment": augment}),
    )
    fit_s = time.perf_counter() - t0
    a = getattr(est, "a_", None)
    Xt, yt = eval_train if eval_train is not None else train_xy
    hist = getattr(est, "history_", {}) or {}
    return {
        "train": summary(yt, est.predict(Xt), a=a),
        "val": summary(val_xy[1], est.predict(val_xy[0]), a=a),
        "fit_s": fit_s,
        "epochs": len(hist.get("val_loss", [])),
        "model": est,
    }


def eval_run(
    run_dir: Path,
    train_xy: tuple[np.ndarray, np.ndarray],
    val_xy: tuple[np.ndarray, np.ndarray],
) -> dict[str, Any]:
    """:func:`fit_eval`'s summary of an already trained run (``cablefx train``'s directory)
    instead of a new fit: its model evaluated on these splits, its recorded epochs and fit time.

    Parameters
    ----------
    run_dir : Path
        A finished run whose model takes these X arrays.
    train_xy, val_xy : (ndarray, ndarray)
        X (N, ...) as the run's model takes it and y (N, 6), N and N·m.

    Returns
    -------
    dict
        As :func:`fit_eval`; ``fit_s`` is the run's recorded fit wall time, s.
    """
    import json

    from cablefx.estimator.run_config import read_run
    from cablefx.models.metrics import summary

    cfg, est, _ = read_run(Path(run_dir))
    a = getattr(est, "a_", None)
    hist = json.loads((Path(run_dir) / "history.json").read_text())
    return {
        "train": summary(train_xy[1], est.predict(train_xy[0]), a=a),
        "val": summary(val_xy[1], est.predict(val_xy[0]), a=a),
        "fit_s": (cfg.get("timing") or {}).get("fit_wall_s"),
        "epochs": len(hist.get("val_loss", [])),
        "model": est,
    }


def rms_signal_mm(ds: Any, nodes: Sequence[int]) -> float:
    """RMS of the training positions of the measured feature points (node 0, known from the
    robot, left out) about each episode's mean, mm: the motion a camera must resolve."""
    sq, n = 0.0, 0
    meas = [i for i in nodes if i != 0]
    for ep in ds.train:
        p = ep["node_pos"][:, meas]
        p = p[np.isfinite(p).all(axis=(1, 2))]
        d = p - p.mean(axis=0, keepdims=True)
        sq += float(np.sum(d**2))
        n += d.size
    return float(np.sqrt(sq / max(n, 1)) * 1e3)


def fmt(v: Any) -> Any:
    """Numbers rounded for tables (4 significant digits)."""
    if isinstance(v, float):
        return float(f"{v:.4g}") if np.isfinite(v) else None
    return v


def write_tables(out_dir: Path, columns: list[str], rows: list[list[Any]]) -> None:
    """``table.md`` (pipe table) and ``table.csv`` beside ``result.json``."""
    rows = [[fmt(v) for v in r] for r in rows]
    with open(out_dir / "table.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        w.writerows(rows)
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join("–" if v is None else str(v) for v in r) + " |" for r in rows]
    (out_dir / "table.md").write_text("\n".join(lines) + "\n")


def result(
    ctx: Any,
    title: str,
    columns: list[str],
    rows: list[list[Any]],
    metrics: dict[str, Any],
    budget: dict[str, Any],
    notes: str = "",
) -> dict[str, Any]:
    """Write table.md/csv and result.json per the results-folder contract; return the dict."""
    out = Path(ctx.out_dir)
    write_tables(out, columns, rows)
    res = {
        "experiment": ctx.name,
        "title": title,
        "columns": columns,
        "rows": [[fmt(v) for v in r] for r in rows],
        "metrics": {k: fmt(v) for k, v in metrics.items()},
        "figures": sorted(p.name for p in out.glob("*.png")),
        "notes": notes,
        "budget": budget,
    }
    write_json(out / "result.json", res, sort_keys=False)
    return res


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (stages run headless)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def sweep_params(ctx: Any, model: str) -> dict[str, Any]:
    """Hyperparameters of a sweep training of ``model``: the budget's per-model settings, the
    sweep epoch cap and run count, the stage seed, no progress bar."""
    cfg = ctx.config
    params = dict(cfg.get("model_params", {}).get(model, {}))
    if model in ("mlp", "cnn", "bilstm", "rcen"):
        params.update(
            max_epochs=int(cfg["max_epochs"]),
            n_runs=int(cfg["n_runs"]),
            seed=int(ctx.seed),
            progress=False,
        )
    return params
