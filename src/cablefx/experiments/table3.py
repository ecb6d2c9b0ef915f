"""Table 3 / Fig. 6: rigid, PLSR0, PLSR1, MLP, CNN, bi-LSTM and RCEN on clean and noisy data.

The clean half reuses the ``train`` stage's runs (their ``metrics.json``: train and held-out
validation summaries); a run the train stage did not leave is trained here with the sweep
budget. The noisy half trains every model again on data with σ = ``noisy_mm`` (train and
test), with the sweep budget (epoch cap, sub-sampled training frames).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from cablefx.experiments import _common as c

LABELS = {
    "rigid": "rigid",
    "plsr0": "PLSR0",
    "plsr1": "PLSR1",
    "mlp": "MLP",
    "cnn": "CNN",
    "bilstm": "bi-LSTM",
    "rcen": "RCEN",
}
ORDER = ("rigid", "plsr0", "plsr1", "mlp", "cnn", "bilstm", "rcen")


def _nodes(ctx: Any, m: int) -> list[int]:
    from cablefx.representation import FeatureConfig

    name = "feature_config.json" if m == ctx.config.get("m", 10) else f"feature_config_m{m}.json"
    return list(FeatureConfig.load(Path(ctx.inputs["configure"]) / name).node_indices)


def _params(ctx: Any, run: str, model: str) -> dict[str, Any]:
    params = dict(ctx.config.get("run_params", {}).get(run, {}))
    if model in ("mlp", "cnn", "bilstm", "rcen"):
        params.update(
            max_epochs=int(ctx.config["max_epochs"]),
            n_runs=int(ctx.config["n_runs"]),
            seed=int(ctx.seed),
            progress=False,
        )
    return params


def _clean_from_train(ctx: Any, run: str) -> dict[str, Any] | None:
    path = Path(ctx.inputs.get("train", "/nonexistent")) / run / "metrics.json"
    if not path.is_file():
        return None
    m = json.loads(path.read_text())
    cfg = json.loads((path.parent / "config.json").read_text())
    return {
        "train": m["train"],
        "val": m["val"],
        "source": f"train/{run}",
        "fit_s": cfg.get("timing", {}).get("fit_wall_s"),
    }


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
    specs = cfg["runs"]
    if not isinstance(specs, dict):
        specs = {k: ctx.budget.runs[k] for k in specs}
    names = [n for n in ORDER if n in specs] + [n for n in specs if n not in ORDER]
    n_max = int(cfg.get("max_samples", 0))
    sigma = float(cfg["noisy_mm"])
    t0 = time.perf_counter()
    data = {0.0: c.load_split(ctx.data_dir, 0.0, ctx.seed)}
    results: dict[tuple[str, float], dict[str, Any]] = {}
    steps = [(n, s) for s in (0.0, sigma) for n in names]
    for k, (name, s) in enumerate(steps):
        ctx.progress(k / len(steps), f"{name} σ={s:g}")
        model, rep, m = specs[name]
        if s == 0.0:
            reused = _clean_from_train(ctx, name)
            if reused is not None:
                results[(name, s)] = reused
                continue
        if s not in data:
            data[s] = c.load_split(ctx.data_dir, s, ctx.seed)
        rep = "rigid" if model == "rigid" else rep
        nodes = _nodes(ctx, int(m))
        Xtr, ytr, _ = c.encode(data[s], "train", nodes, rep)
        Xv, yv, _ = c.encode(data[s], "val", nodes, rep)
        fit = c.fit_eval(
            model, _params(ctx, name, model), c.subsample(Xtr, ytr, n_max, ctx.seed), (Xv, yv)
        )
        fit["source"] = "trained here (sweep budget)"
        results[(name, s)] = fit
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
    columns = [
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
    _figure(ctx, rows, sigma)
    budget = {
        "noisy_mm": sigma,
        "max_samples": n_max,
        "threads": threads,
        "max_epochs": cfg["max_epochs"],
        "n_runs": cfg["n_runs"],
        "run_params": cfg.get("run_params", {}),
        "wall_s": time.perf_counter() - t0,
    }
    notes = (
        f"noise = σ (mm) in training and test data; clean rows reuse the train stage's "
        f"runs; noisy rows are trained here with ≤ {cfg['max_epochs']} epochs on ≤ {n_max} "
        "frames. mean_force_error = mean ‖F_err‖ on held-out episodes, N."
    )
    return c.result(
        ctx,
        "Table 3 / Fig. 6: estimation performance of the methods",
        columns,
        rows,
        metrics,
        budget,
        notes,
    )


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
    fig.tight_layout()
    fig.savefig(ctx.out_dir / "fig6.png", dpi=110)
    plt.close(fig)
