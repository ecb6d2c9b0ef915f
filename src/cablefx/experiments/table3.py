"""Table 3 / Fig. 6: rigid, PLSR0, PLSR1, MLP, CNN, bi-LSTM and RCEN on clean and noisy data.

The clean half reuses the ``train`` stage's runs (their ``metrics.json``: train and held-out
validation summaries), the noisy half the ``train_noisy`` stage's: every model again through
``estimator.training.train`` with σ = ``noisy_mm`` on the training and validation positions
(velocities re-derived) and exactly the train stage's budget (epoch caps, runs,
hyperparameters, 10 % augmentation), so that clean and noisy rows are comparable
(:mod:`cablefx.experiments.train_noisy`). A run either stage did not leave is trained here
the same way.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from cablefx.experiments import _common as c
from cablefx.experiments._figures import save_figure
from cablefx.experiments.budget import METHOD_ORDER, in_method_order
from cablefx.experiments.train_noisy import read_run, run_label, specs_of, train_at_noise

LABELS = {
    "rigid": "rigid",
    "plsr0": "PLSR0",
    "plsr1": "PLSR1",
    "mlp": "MLP",
    "cnn": "CNN",
    "bilstm": "bi-LSTM",
    "rcen": "RCEN",
}
ORDER = METHOD_ORDER  # the paper's order of the methods (budget.py)
#: Columns of the table: one row per method and noise level.
COLUMNS = [
    "method",
    "noise",
    "representation",
    "m",
    "train",
    "test",
    "train_force_mae_N",
    "mean_force_error",
    "mean_torque_error",
    "error_ratio_force",
    "error_ratio_torque",
    "source",
    "fit_s",
]


def _nodes(ctx: Any, m: int) -> list[int]:
    from cablefx.representation import FeatureConfig

    name = "feature_config.json" if m == ctx.config.get("m", 10) else f"feature_config_m{m}.json"
    return list(FeatureConfig.load(Path(ctx.inputs["configure"]) / name).node_indices)


def _from_stage(ctx: Any, stage: str, folder: str, run: str) -> dict[str, Any] | None:
    """Run ``run`` as stage ``stage`` left it in ``<stage>/<folder>``, or None without it."""
    path = Path(ctx.inputs.get(stage, "/nonexistent")) / folder / run
    if not (path / "metrics.json").is_file():
        return None
    res = read_run(path)
    res["source"] = "/".join(p for p in (stage, folder, run) if p)
    return res


def run(ctx: Any) -> dict[str, Any]:
    """Tabulate train/test loss and mean force error of every model, clean and noisy.

    Parameters
    ----------
    ctx : StageContext
        ``ctx.config``: ``runs`` {name: [model, repr, m]} (or names of the budget's runs),
        ``noisy_mm``, ``max_epochs``, ``n_runs``, ``max_samples``, ``run_params``.

    Returns
    -------
    dict
        The result.json dict (with table.md/csv and fig6.png).
    """
    cfg = ctx.config
    threads = c.set_threads(ctx)
    specs = specs_of(ctx)
    names = in_method_order(specs)
    sigma = float(cfg["noisy_mm"])
    t0 = time.perf_counter()
    results = _collect(ctx, names, specs, sigma)
    rows, metrics = _rows_and_metrics(results, names, specs, sigma)
    _figure(ctx, rows, sigma)
    b = ctx.budget
    budget = {
        "noisy_mm": sigma,
        "noisy_runs": "estimator.training.train with the train stage's budget",
        "headline_max_epochs": b.headline_max_epochs,
        "model_max_epochs": b.model_max_epochs,
        "n_runs": [b.headline_runs, b.model_runs],
        "run_params": cfg.get("run_params", b.run_params),
        "threads": threads,
        "wall_s": time.perf_counter() - t0,
    }
    notes = (
        "noise = σ (mm) on the measured positions in training and test data (velocities "
        "re-derived); clean rows reuse the train stage's runs, noisy rows the train_noisy "
        "stage's, trained with the same budget. mean_force_error = mean ‖F_err‖ on "
        "held-out episodes, N."
    )
    return c.result(
        ctx,
        "Table 3 / Fig. 6: estimation performance of the methods",
        COLUMNS,
        rows,
        metrics,
        budget,
        notes,
    )


def _collect(
    ctx: Any, names: list[str], specs: dict[str, Any], sigma: float
) -> dict[tuple[str, float], dict[str, Any]]:
    """Every run's train/val summaries keyed by (name, σ mm): the clean ones from the train
    stage and the noisy ones from the train_noisy stage where they left them, the rest
    trained here (clean first, then noisy)."""
    results: dict[tuple[str, float], dict[str, Any]] = {}
    steps = [(n, s) for s in (0.0, sigma) for n in names]
    for k, (name, s) in enumerate(steps):
        ctx.progress(k / len(steps), f"{name} σ={s:g}")
        if s == 0.0:
            reused = _from_stage(ctx, "train", "", name)
        else:
            reused = _from_stage(ctx, "train_noisy", "runs", run_label(name, s))
        results[(name, s)] = reused or train_at_noise(ctx, name, specs[name], s)
    return results


def _rows_and_metrics(
    results: dict[tuple[str, float], dict[str, Any]],
    names: list[str],
    specs: dict[str, Any],
    sigma: float,
) -> tuple[list[list[Any]], dict[str, Any]]:
    """The :data:`COLUMNS` rows (clean block, then noisy) and the metrics: each run's held-out
    mean force error (N) and RCEN's reduction of it against PLSR1, clean and noisy."""
    rows, metrics = [], {}
    for s in (0.0, sigma):
        for name in names:
            r = results[(name, s)]
            tr, va = r["train"], r["val"]
            rows.append(
                [
                    LABELS.get(name, name),
                    s,
                    specs[name][1],
                    specs[name][2],
                    tr["loss"],
                    va["loss"],
                    tr["force_mae_N"],
                    va["force_mae_N"],
                    va["torque_mae_Nm"],
                    va["force_error_ratio"],
                    va["torque_error_ratio"],
                    r["source"],
                    r.get("fit_s"),
                ]
            )
            tag = "clean" if s == 0 else "noisy"
            metrics[f"{name}_{tag}_mean_force_error"] = va["force_mae_N"]
    for tag in ("clean", "noisy"):
        p1, rc = (
            metrics.get(f"plsr1_{tag}_mean_force_error"),
            metrics.get(f"rcen_{tag}_mean_force_error"),
        )
        if p1 and rc is not None:
            metrics[f"rcen_vs_plsr1_force_error_reduction_{tag}"] = 1 - rc / p1
    return rows, metrics


def _figure(ctx: Any, rows: list[list[Any]], sigma: float) -> None:
    import numpy as np

    plt = c.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for ax, s in zip(axes, (0.0, sigma), strict=True):
        sel = [r for r in rows if r[1] == s]
        x = np.arange(len(sel))
        ax.bar(x - 0.2, [r[4] for r in sel], 0.4, label="train")
        ax.bar(x + 0.2, [r[5] for r in sel], 0.4, label="test")
        ax.set_xticks(x, [r[0] for r in sel], rotation=30)
        ax.set_yscale("log")
        ax.set_title("clean measurement" if s == 0 else f"noisy measurement (σ = {s:g} mm)")
    axes[0].set_ylabel("loss (Eq. 3)")
    axes[0].legend()
    fig.suptitle("Fig. 6: training and test loss per method")
    save_figure(fig, ctx.out_dir / "fig6.png", 110)
