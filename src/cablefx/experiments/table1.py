"""Table 1: the same RCEN, same budget, on each cable representation.

Rows (paper): OF all / RF all / RF configured / FM configured / EFM configured. OF and RF are
flat vectors; they are given to the network as a (6, 1, n) map (the 6 components as channels,
the points along one row), so that every row uses the same convolutional network and only the
arrangement of the features differs.
"""

from __future__ import annotations

import time
from typing import Any

from cablefx.experiments import _common as c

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


def run(ctx: Any) -> dict[str, Any]:
    """Train one RCEN per representation row and tabulate train / val (test) loss and MAE.

    Parameters
    ----------
    ctx : StageContext
        ``ctx.config``: ``model`` (default rcen), ``rows`` [[repr, "all"|"configured"], ...],
        ``max_epochs``, ``n_runs``, ``max_samples`` (training frames per row), ``model_params``.

    Returns
    -------
    dict
        The result.json dict (also written, with table.md/csv and table1.png).
    """
    cfg = ctx.config
    threads = c.set_threads(ctx)
    model = cfg.get("model", "rcen")
    params = c.sweep_params(ctx, model)
    n_max = int(cfg.get("max_samples", 0))
    t0 = time.perf_counter()
    ds = c.load_split(ctx.data_dir, 0.0, ctx.seed)
    rows, metrics = [], {}
    for k, (rep, points) in enumerate(cfg["rows"]):
        ctx.progress(k / len(cfg["rows"]), f"{rep} {points}")
        nodes = c.node_indices(ctx, points)
        Xtr, ytr, _ = c.encode(
            ds, "train", nodes, _rep_for_map(rep), float(cfg.get("augment", 0.1)), ctx.seed
        )
        Xv, yv, _ = c.encode(ds, "val", nodes, _rep_for_map(rep))
        fit = c.fit_eval(model, params, c.subsample(Xtr, ytr, n_max, ctx.seed), (Xv, yv))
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
        "augmentation": f"{float(cfg.get('augment', 0.1)):g} x train, as cablefx train",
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
    fig.tight_layout()
    fig.savefig(ctx.out_dir / "table1.png", dpi=110)
    plt.close(fig)
