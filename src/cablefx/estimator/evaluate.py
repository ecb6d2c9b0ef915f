"""Evaluate a run directory on a data set: the paper's figures, a speed breakdown, latency."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.config.jsonio import atomic_write_text, write_json
from cablefx.estimator.feature_path import EPISODE_FEATURES
from cablefx.estimator.features import RIGID, build_run_xy

#: Bin edges of the episode mean speed, m/s (the issue's bins).
EPISODE_SPEED_BINS = (0.0, 0.15, 0.25, 0.4, float("inf"))
#: Bin edges of the clamp speed averaged over a ±0.5 s window, m/s; reaches the paper's 1 m/s.
WINDOW_SPEED_BINS = (0.0, 0.15, 0.25, 0.4, 0.6, 0.8, 1.2, float("inf"))
EVALUATION_JSON, EVALUATION_MD = "evaluation.json", "evaluation.md"


def _label(lo: float, hi: float) -> str:
    if lo == 0:
        return f"<= {hi:g}"
    return f"> {lo:g}" if hi == float("inf") else f"{lo:g}-{hi:g}"


def _breakdown(
    y: np.ndarray, pred: np.ndarray, speed: np.ndarray, edges: tuple[float, ...], a: float | None
) -> list[dict[str, Any]]:
    from cablefx.models.metrics import summary

    rows = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (speed > lo) & (speed <= hi) if lo > 0 else speed <= hi
        row: dict[str, Any] = {
            "bin": _label(lo, hi),
            "lo": lo,
            "hi": hi,
            "n_samples": int(sel.sum()),
        }
        if sel.any():
            s = summary(y[sel], pred[sel], a=a)
            row.update({k: s[k] for k in s if k != "n_samples"})
            row["mean_speed"] = float(speed[sel].mean())
        rows.append(row)
    return rows


def _percentiles(times: list[float]) -> dict[str, float]:
    us = np.asarray(times) * 1e6
    return {"p50_us": float(np.percentile(us, 50)), "p99_us": float(np.percentile(us, 99)),
            "n_calls": len(times)}  # fmt: skip


def latency(
    run_dir: Path, sample_positions: np.ndarray, sample_X: np.ndarray, model: Any, calls: int = 300
) -> dict[str, Any]:
    """Batch-1 latency of the estimator, one thread: ``predict`` and ``step``, torch and ONNX.

    Parameters
    ----------
    run_dir : Path
    sample_positions : ndarray, shape (K, m, 3)
        Consecutive feature-point frames, m (fed to ``step`` in turn).
    sample_X : ndarray, shape (1, *input_shape)
        One encoded sample, for models the estimator does not serve (``rigid``).
    model : CableEffectModel
    calls : int
        Timed calls per measurement (after 20 warm-up calls).

    Returns
    -------
    dict
        ``{"default": {"predict": {p50_us, p99_us, n_calls}, "step": {...}}, "onnx": ...}``.
    """
    import torch

    from cablefx.estimator.estimator import CableEffectEstimator

    prev = torch.get_num_threads()
    out: dict[str, Any] = {}
    try:
        torch.set_num_threads(1)
        if sample_positions is None:
            times = []
            for i in range(calls + 20):
                t0 = time.perf_counter()
                model.predict(sample_X)
                if i >= 20:
                    times.append(time.perf_counter() - t0)
            return {"model.predict": {"predict": _percentiles(times)}}
        paths = {"default": False}
        if (run_dir / "model.onnx").is_file():
            paths["onnx"] = True
        for name, use_onnx in paths.items():
            est = CableEffectEstimator.load(run_dir, onnx=use_onnx, threads=None)
            res: dict[str, Any] = {}
            vel = np.zeros_like(sample_positions[0])
            # A twist run needs the twist, a tool-axis run the orientation (and the twist with
            # velocities given); their values do not change the cost.
            tw = None if est.gripper_velocity == "difference" and not est.tool_axis else np.zeros(6)
            ori = np.array([1.0, 0.0, 0.0, 0.0]) if est.tool_axis else None
            times = []
            for i in range(calls + 20):
                p = sample_positions[i % len(sample_positions)]
                t0 = time.perf_counter()
                est.predict(p, vel, twist=tw, orientation=ori)
                if i >= 20:
                    times.append(time.perf_counter() - t0)
            res["predict"] = _percentiles(times)
            times = []
            for i in range(calls + 20):
                p = sample_positions[i % len(sample_positions)]
                t0 = time.perf_counter()
                est.step(i * est.dt, p, twist=tw, orientation=ori)
                if i >= 20:
                    times.append(time.perf_counter() - t0)
            res["step"] = _percentiles(times)
            out[name] = res
    finally:
        torch.set_num_threads(prev)
    return out


def evaluate(
    run_dir: str | os.PathLike[str],
    data_dir: str | os.PathLike[str],
    noise_mm: float = 0.0,
    missing: float = 0.0,
    split: str = "val",
    seed: int = 0,
    out_dir: str | os.PathLike[str] | None = None,
    latency_calls: int = 300,
) -> dict[str, Any]:
    """Evaluate a trained run on a data set and write ``evaluation.json`` / ``evaluation.md``.

    Parameters
    ----------
    run_dir : path
        A run directory written by ``train``.
    data_dir : path
        A data set. The run's own data set (same ``info`` hash) is split exactly as in training;
        another data set can only be evaluated with ``split="all"``.
    noise_mm : float
        Measurement noise σ applied at load time, mm (velocities then re-derived).
    missing : float
        Probability of a missing point per frame and node; filled by Eq. 4 (offline) before
        encoding.
    split : {"val", "train", "all"}
    seed : int
        Seeds the noise and missing points (the split is the run's, whatever the seed).
    out_dir : path, optional
        Where to write the reports (default ``run_dir``).
    latency_calls : int
        Timed batch-1 calls per latency figure (0 skips latency).

    Returns
    -------
    dict
        ``overall`` (``cablefx.models.metrics.summary``: loss, force/torque mean and max
        errors in N / N·m, Eq. 6 error ratios, accuracies), ``by_episode_speed``,
        ``by_window_speed`` (lists of the same per bin), ``low_speed`` (episodes ≤ 0.25 m/s),
        ``latency``, and the settings.
    """
    import cablefx.models as models
    from cablefx.estimator.estimator import read_run_config
    from cablefx.estimator.run_files import info_hash

    run = Path(run_dir)
    cfg = read_run_config(run)
    if split not in ("val", "train", "all"):
        raise ConfigError(f"split must be 'val', 'train' or 'all', got {split!r}")
    model = models.load(run / "model")
    same = info_hash(data_dir) == cfg.get("data", {}).get("info_hash")
    if split != "all" and not same:
        raise ConfigError(
            f"{data_dir} is not the data set {run} was trained on (info hash differs): only "
            "split='all' is meaningful there"
        )
    indices, eps, meta = _episodes(cfg, data_dir, same, split, noise_mm, missing, seed)
    # The feature path's offline mode: by construction the inputs step() computes (tested).
    X, y, info = build_run_xy(cfg, eps, meta)
    t0 = time.perf_counter()
    pred = model.predict(X)
    batch_s = time.perf_counter() - t0
    result: dict[str, Any] = {
        "run": str(run.resolve()),
        "data": str(Path(data_dir).resolve()),
        "model": cfg["model"],
        "representation": cfg["representation"],
        "m": len(cfg["node_indices"]),
        "split": split,
        "episodes": indices,
        "noise_mm": float(noise_mm),
        "missing": float(missing),
        "seed": int(seed),
        **_scores(y, pred, info, getattr(model, "a_", None)),
        "batch_predict_s": batch_s,
    }
    if latency_calls > 0:
        result["latency"] = _latency(run, cfg, eps[0], X, model, latency_calls)
    dest = Path(out_dir) if out_dir is not None else run
    dest.mkdir(parents=True, exist_ok=True)
    write_json(dest / EVALUATION_JSON, result, sort_keys=False)
    atomic_write_text(dest / EVALUATION_MD, markdown(result))
    return result


def _episodes(
    cfg: dict[str, Any],
    data_dir: str | os.PathLike[str],
    same: bool,
    split: str,
    noise_mm: float,
    missing: float,
    seed: int,
) -> tuple[list[int], list[dict[str, np.ndarray]], list[dict[str, Any]]]:
    """The evaluated episodes' indices, episode dicts and metadata, measured at load time.

    The run's own data set (``same``) is split with the run's validation fraction, so its
    recorded train/val indices name the same episodes; another data set is split at the
    default 0.2 (only ``split="all"`` is evaluated there).
    """
    from cablefx.data.load import load_dataset
    from cablefx.data.recording_info import require_target

    ds = load_dataset(
        data_dir,
        noise_mm=noise_mm,
        missing=missing,
        seed=seed,
        val_fraction=cfg["data"].get("val_fraction", 0.2) if same else 0.2,
        features=EPISODE_FEATURES,
    )
    require_target(ds.info, data_dir)
    if split == "all":
        indices = list(ds.episode_index)
    else:
        indices = [int(i) for i in cfg["data"][f"{split}_index"]]
    meta_of = dict(zip(ds.episode_index, ds.episode_meta, strict=True))
    return indices, [ds.episode(i) for i in indices], [meta_of[i] for i in indices]


def _scores(
    y: np.ndarray, pred: np.ndarray, info: dict[str, np.ndarray], a: float | None
) -> dict[str, Any]:
    """``overall``, ``low_speed`` (episodes ≤ 0.25 m/s, None if there are none) and the two
    speed breakdowns of predictions ``pred`` against targets ``y`` (N, 6), N and N·m."""
    from cablefx.models.metrics import summary

    low = info["episode_speed"] <= 0.25
    return {
        "overall": summary(y, pred, a=a),
        "low_speed": summary(y[low], pred[low], a=a) if low.any() else None,
        "by_episode_speed": _breakdown(y, pred, info["episode_speed"], EPISODE_SPEED_BINS, a),
        "by_window_speed": _breakdown(y, pred, info["window_speed"], WINDOW_SPEED_BINS, a),
    }


def _latency(
    run: Path, cfg: dict[str, Any], ep: dict[str, np.ndarray], X: np.ndarray, model: Any, calls: int
) -> dict[str, Any]:
    """:func:`latency` on the first evaluated episode's first (≤ 200) complete frames; ``{}``
    when it has none (a rigid run times ``model.predict`` on ``X[:1]`` instead)."""
    if cfg["representation"] == RIGID:
        return latency(run, None, X[:1], model, calls)
    frames = ep["node_pos"][: min(len(ep["node_pos"]), 200)][:, cfg["node_indices"]]
    # Latency is that of usable frames; drop those with missing points.
    frames = frames[~np.isnan(frames).any(axis=(1, 2))]
    if len(frames) == 0:
        return {}
    return latency(run, frames, X[:1], model, calls)


def _row(name: str, s: dict[str, Any] | None, n: int | None = None) -> str:
    if not s or "force_mae_N" not in s:
        return f"| {name} | {n or 0} | – | – | – | – | – | – | – |"
    return (
        f"| {name} | {s.get('n_samples', n)} | {s['force_mae_N']:.3f} | {s['force_max_N']:.2f} | "
        f"{s['torque_mae_Nm']:.4f} | {s['torque_max_Nm']:.3f} | "
        f"{100 * s['force_error_ratio']:.1f} % | {100 * s['torque_error_ratio']:.1f} % | "
        f"{100 * s['force_accuracy']:.1f} % / {100 * s['torque_accuracy']:.1f} % |"
    )


def markdown(result: dict[str, Any]) -> str:
    """The evaluation as a Markdown report."""
    head = (
        "| subset | samples | mean ‖F err‖ N | max ‖F err‖ N | mean ‖T err‖ N·m | max ‖T err‖ N·m "
        "| F error ratio | T error ratio | accuracy F / T |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
    )
    lines = [
        f"# Evaluation of {result['model']} ({result['representation']}, m = {result['m']})",
        "",
        f"Run `{result['run']}` on `{result['data']}`, split {result['split']} "
        f"({len(result['episodes'])} episodes), noise σ = {result['noise_mm']:g} mm, "
        f"missing p = {result['missing']:g}, seed {result['seed']}.",
        f"Paper loss (Eq. 3): {result['overall']['loss']:.4f}.",
        "",
        head,
        _row("all", result["overall"]),
        _row("episodes ≤ 0.25 m/s", result["low_speed"]),
        "",
        "## By episode mean speed (m/s)",
        "",
        head,
        *(_row(r["bin"], r if r["n_samples"] else None) for r in result["by_episode_speed"]),
        "",
        "## By clamp speed averaged over ±0.5 s (m/s)",
        "",
        head,
        *(_row(r["bin"], r if r["n_samples"] else None) for r in result["by_window_speed"]),
        "",
    ]
    lat = result.get("latency") or {}
    if lat:
        lines += ["## Batch-1 latency, one thread", "", "| path | call | p50 µs | p99 µs |",
                  "|---|---|---:|---:|"]  # fmt: skip
        for path, calls in lat.items():
            for call, t in calls.items():
                lines.append(f"| {path} | {call} | {t['p50_us']:.0f} | {t['p99_us']:.0f} |")
        lines.append("")
    return "\n".join(lines)
