"""The ``train_noisy`` stage: every model of the ``train`` stage again at Table 3's noise.

Table 3's noisy half and the control benchmark's cable model (docs/drsmc.md) are these runs.
They need only the data set and the feature configuration, not the clean runs, so they are a
stage of their own that starts as soon as ``configure`` is done, beside ``train``. Inside
``table3`` (which reads the clean runs) they sat on the quick reproduce's longest chain,
simulate → train → table3 → control, and left one core idle behind it (docs/experiments.md,
"Wall time", part 9). Each run is ``estimator.training.train`` with σ = ``noisy_mm`` on the
training and validation positions (velocities re-derived) and exactly the train stage's
budget (epoch caps, runs, hyperparameters, 10 % augmentation), so that clean and noisy rows
of Table 3 are comparable.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from cablefx.experiments import _common as c
from cablefx.experiments.budget import in_method_order

#: Columns of the stage's table: one row per run.
COLUMNS = [
    "run",
    "model",
    "representation",
    "m",
    "noise",
    "train",
    "test",
    "mean_force_error",
    "epochs",
    "fit_s",
]


def run_label(name: str, sigma: float) -> str:
    """The folder name of run ``name`` trained at σ = ``sigma`` mm, e.g. ``rcen_sigma2mm``."""
    return f"{name}_sigma{float(sigma):g}mm"


def read_run(run: Path) -> dict[str, Any]:
    """A trained run's train/validation summaries, epochs and fit seconds (from its files)."""
    m = json.loads((run / "metrics.json").read_text())
    cfg = json.loads((run / "config.json").read_text())
    hist = json.loads((run / "history.json").read_text())
    return {
        "train": m["train"],
        "val": m["val"],
        "epochs": len(hist.get("val_loss", [])),
        "fit_s": cfg.get("timing", {}).get("wall_s"),
    }


def train_at_noise(ctx: Any, name: str, spec: Any, sigma: float) -> dict[str, Any]:
    """Train run ``name`` as the train stage does, at noise σ (mm), into
    ``ctx.out_dir/runs/<run_label>``; its :func:`read_run` summaries and ``source``.

    The call is the train stage's own (``_stages._train``: the budget's epoch caps, runs,
    hyperparameters, gripper velocity, mirror images and rotations), so the clean and the noisy
    runs differ in the noise alone."""
    from cablefx.experiments._stages import _train

    b = ctx.budget
    model, rep, m = spec
    fc = Path(ctx.inputs["configure"]) / (
        "feature_config.json" if int(m) == b.m else f"feature_config_m{m}.json"
    )
    out = Path(ctx.out_dir) / "runs" / run_label(name, sigma)
    path, _ = _train(
        ctx,
        name,
        out,
        model=model,
        representation=rep,
        m=int(m),
        noise_mm=sigma,
        headline=name == "rcen",
        feature_config=fc if model != "rigid" else None,
    )
    res = read_run(path)
    res["source"] = f"{ctx.name}/runs/{out.name}"
    return res


def specs_of(ctx: Any) -> dict[str, Any]:
    """``ctx.config["runs"]`` as {name: (model, representation, m)} (names: the budget's)."""
    specs = ctx.config["runs"]
    if not isinstance(specs, dict):
        specs = {k: ctx.budget.runs[k] for k in specs}
    return specs


def run(ctx: Any) -> dict[str, Any]:
    """Train every run of ``ctx.config["runs"]`` at σ = ``ctx.config["noisy_mm"]``.

    Parameters
    ----------
    ctx : StageContext
        ``ctx.config``: ``runs`` {name: [model, repr, m]} (or names of the budget's runs),
        ``noisy_mm`` (mm, > 0), ``run_params``; the epoch caps and runs are the budget's.

    Returns
    -------
    dict
        The result.json dict; the runs are in ``runs/<name>_sigma<σ>mm/``.
    """
    sigma = float(ctx.config["noisy_mm"])
    if not sigma > 0:
        raise ValueError(f"train_noisy: noisy_mm must be > 0 mm, got {sigma!r}")
    threads = c.set_threads(ctx)
    specs = specs_of(ctx)
    names = in_method_order(specs)
    t0 = time.perf_counter()
    rows, metrics = [], {}
    for k, name in enumerate(names):
        ctx.progress(k / len(names), f"{name} σ={sigma:g}")
        r = train_at_noise(ctx, name, specs[name], sigma)
        model, rep, m = specs[name]
        tr, va = r["train"], r["val"]
        rows.append(
            [name, model, rep, m, sigma, tr["loss"], va["loss"], va["force_mae_N"],
             r["epochs"], r["fit_s"]]
        )  # fmt: skip
        metrics[f"{name}_mean_force_error"] = va["force_mae_N"]
    budget = {
        "noisy_mm": sigma,
        "runs": "estimator.training.train with the train stage's budget",
        "threads": threads,
        "wall_s": time.perf_counter() - t0,
    }
    notes = (
        f"Every model of the train stage trained again with σ = {sigma:g} mm on the measured "
        "positions of the training and validation episodes (velocities re-derived). Table 3 "
        "reports them as its noisy half; the control benchmark's cable model is the RCEN."
    )
    title = f"Models trained at Table 3's noise (σ = {sigma:g} mm)"
    return c.result(ctx, title, COLUMNS, rows, metrics, budget, notes)
