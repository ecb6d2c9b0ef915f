"""Table 1: the same RCEN, same budget, on each cable representation.

Rows (paper): OF all / RF all / RF configured / FM configured / EFM configured. OF and RF are
flat vectors; they are given to the network as a (6, 1, n) map (the 6 components as channels,
the points along one row), so that every row uses the same convolutional network and only the
arrangement of the features differs.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from cablefx.experiments import _common as c
from cablefx.experiments._figures import save_figure

#: Columns of the table: one row per representation row; losses are Eq. 3, MAE in N / N·m.
COLUMNS = [
    "representation",
    "points",
    "input",
    "train",
    "test",
    "train_force_mae_N",
    "test_force_mae_N",
    "train_torque_mae_Nm",
    "test_torque_mae_Nm",
    "epochs",
    "fit_s",
]

LABELS = {"of": "OF", "rf": "RF", "fm": "FM", "efm": "EFM"}


def _rep_for_map(rep: str) -> str:
    return f"{rep}_map" if rep in ("of", "rf") else rep


def _same_run(
    ctx: Any,
    ds: Any,
    model: str,
    rep: str,
    nodes: list[int],
    params: dict[str, Any],
    augment: float,
    n_train: int,
    mirror: bool = False,
    yaw_deg: float = 0.0,
    tool_axis: bool = False,
) -> Path | str:
    """The ``train`` stage's run that *is* this row's training, or why there is none.

    The row may reuse run ``ctx.config["reuse_run"]`` (the headline RCEN) only when that run
    was specified exactly as the row would train: same model, representation, feature nodes,
    hyperparameters (epoch cap, runs, seed, schedule...), data set and split, clean data, the
    same augmentation, gripper velocity and every training frame. Its fitted network is then
    the one this row would fit (the same code on the same arrays; bit for bit when the thread
    count is the same too, see docs/experiments.md, "Wall time").

    Returns
    -------
    Path or str
        The run directory, or a short reason (shown in the result's budget).
    """
    from cablefx.estimator.feature_path import DEFAULT_GRIPPER_VELOCITY
    from cablefx.estimator.run_files import info_hash

    name = ctx.config.get("reuse_run")
    if not name or "train" not in ctx.inputs:
        return "no train-stage run to reuse"
    if rep in ("of", "rf"):
        return "its (6, 1, n) layout of a flat vector is Table 1's own"
    run = Path(ctx.run_dir(name))
    try:
        cfg = json.loads((run / "config.json").read_text())
    except (OSError, ValueError):
        return f"train/{name} has no readable config.json"
    want = {
        "model": model,
        "representation": rep,
        "node_indices": list(nodes),
        "model_params": json.loads(json.dumps(params)),
        "noise_mm": 0.0,
        "missing": 0.0,
        "augment": augment,
        "mirror": mirror,
        "yaw_augment_deg": float(yaw_deg),
        "tool_axis": bool(tool_axis),
        "seed": int(ctx.seed),
        "history": 1,
        "gripper_velocity": DEFAULT_GRIPPER_VELOCITY,
        "n_train_samples+n_augmented_samples+n_mirrored_samples": n_train,
        "data.info_hash": info_hash(ctx.data_dir),
        "data.train_index": list(ds.train_index),
        "data.val_index": list(ds.val_index),
    }
    data = cfg.get("data") or {}
    have = {k: cfg.get(k) for k in want}
    have["mirror"] = bool(cfg.get("mirror", False))  # runs made before it existed: False
    have["yaw_augment_deg"] = float(cfg.get("yaw_augment_deg", 0.0))
    have["tool_axis"] = bool(cfg.get("tool_axis", False))
    have["n_train_samples+n_augmented_samples+n_mirrored_samples"] = sum(
        cfg.get(k) or 0 for k in ("n_train_samples", "n_augmented_samples", "n_mirrored_samples")
    )
    for k in ("info_hash", "train_index", "val_index"):
        have[f"data.{k}"] = data.get(k)
    differ = [k for k in want if have[k] != want[k]]
    return f"train/{name} differs in {', '.join(differ)}" if differ else run


def run(ctx: Any) -> dict[str, Any]:
    """Train one RCEN per representation row and tabulate train / val (test) loss and MAE.

    Parameters
    ----------
    ctx : StageContext
        ``ctx.config``: ``model`` (default rcen), ``rows`` [[repr, "all"|"configured"], ...],
        ``max_epochs``, ``n_runs``, ``max_samples`` (training frames per row), ``model_params``,
        ``mirror`` (the training episodes' mirror images too, as ``train(..., mirror=True)``),
        ``yaw_augment_deg`` (per-batch rotations about the vertical, as ``train``'s),
        ``tool_axis`` (every row gets the clamp-axis point, as ``train(..., tool_axis=True)``).

    Returns
    -------
    dict
        The result.json dict (also written, with table.md/csv and table1.png).
    """
    from cablefx.estimator.training import yaw_augment

    cfg = ctx.config
    threads = c.set_threads(ctx)
    model = cfg.get("model", "rcen")
    params = c.sweep_params(ctx, model)
    n_max = int(cfg.get("max_samples", 0))
    t0 = time.perf_counter()
    ds = c.load_split(ctx.data_dir, 0.0, ctx.seed)
    augment = float(cfg.get("augment", 0.1))
    mirror = bool(cfg.get("mirror", False))
    yaw = float(cfg.get("yaw_augment_deg", 0.0))
    axis = bool(cfg.get("tool_axis", False))
    rows, metrics, reused = [], {}, {}
    for k, (rep, points) in enumerate(cfg["rows"]):
        ctx.progress(k / len(cfg["rows"]), f"{rep} {points}")
        nodes = c.node_indices(ctx, points)
        Xtr, ytr, _ = c.encode(
            ds, "train", nodes, _rep_for_map(rep), augment, ctx.seed, mirror=mirror, tool_axis=axis
        )
        Xv, yv, _ = c.encode(ds, "val", nodes, _rep_for_map(rep), tool_axis=axis)
        train_xy = c.subsample(Xtr, ytr, n_max, ctx.seed)
        n = len(train_xy[1])
        run = _same_run(ctx, ds, model, rep, nodes, params, augment, n, mirror, yaw, axis)
        if isinstance(run, Path):
            fit = c.eval_run(run, train_xy, (Xv, yv))
            reused[f"{rep} {points}"] = f"train/{run.name}"
        else:
            # OF/RF rows are (6, 1, n) maps: their triples lie along the channel axis too.
            aug = yaw_augment(model, rep, yaw, 0 if rep in ("of", "rf") else None)
            fit = c.fit_eval(model, params, train_xy, (Xv, yv), augment=aug)
            reused[f"{rep} {points}"] = f"trained here ({run})"
        label = f"{LABELS.get(rep, rep.upper())} {points}"
        tr, va = fit["train"], fit["val"]
        rows.append(
            [
                label,
                len(nodes),
                "x".join(map(str, Xtr.shape[1:])),
                tr["loss"],
                va["loss"],
                tr["force_mae_N"],
                va["force_mae_N"],
                tr["torque_mae_Nm"],
                va["torque_mae_Nm"],
                fit["epochs"],
                fit["fit_s"],
            ]
        )
        key = label.lower().replace(" ", "_")
        metrics[f"{key}_val_loss"] = va["loss"]
    _figure(ctx, rows)
    budget = {
        "model": model,
        "model_params": params,
        "max_samples": n_max,
        "threads": threads,
        "augmentation": f"{augment:g} x train, as cablefx train"
        + (f"; turned about the vertical by up to ±{yaw:g}° per batch" if yaw else ""),
        "tool_axis": axis,
        "trainings": reused,
        "wall_s": time.perf_counter() - t0,
    }
    notes = (
        "train/test = the paper's loss (Eq. 3) on the training frames used and on the held-out "
        "episodes; OF/RF are laid out as (6, 1, n) maps so the same network reads every row."
    )
    return c.result(
        ctx,
        "Table 1: cable representations (same RCEN, same budget)",
        COLUMNS,
        rows,
        metrics,
        budget,
        notes,
    )


def _figure(ctx: Any, rows: list[list[Any]]) -> None:
    plt = c.pyplot()
    import numpy as np

    labels = [r[0] for r in rows]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.bar(x - 0.2, [r[3] for r in rows], 0.4, label="train")
    ax.bar(x + 0.2, [r[4] for r in rows], 0.4, label="test (held-out episodes)")
    ax.set_xticks(x, labels, rotation=15)
    ax.set_ylabel("loss (Eq. 3)")
    ax.set_yscale("log")
    ax.set_title("Table 1: representation vs loss (RCEN)")
    ax.legend()
    save_figure(fig, ctx.out_dir / "table1.png", 110)
