"""Table 2: RCEN (EFM, configured points) trained and tested under measurement noise σ.

SNR of the training data, dB: ``20·log10(S / σ)`` with S the RMS of the measured feature-point
positions (the configured points but node 0, which the robot knows) about each training
episode's mean position, i.e. the cable motion the camera has to resolve. Noise is white
Gaussian on the positions; velocities are re-derived from the noisy positions (backward
difference), as in the paper.
"""

from __future__ import annotations

import math
import time
from typing import Any

from cablefx.experiments import _common as c
from cablefx.experiments._figures import save_figure

#: Columns of the table: one row per noise level σ (mm); MAE in N / N·m.
COLUMNS = [
    "noise",
    "snr_db",
    "train",
    "test",
    "test_force_mae_N",
    "test_torque_mae_Nm",
    "error_ratio_force",
    "error_ratio_torque",
    "epochs",
    "fit_s",
]


def run(ctx: Any) -> dict[str, Any]:
    """One training per σ of ``ctx.config["noise_mm"]``; loss and errors on noisy held-out data.

    Parameters
    ----------
    ctx : StageContext
        ``ctx.config``: ``noise_mm`` (list), ``representation``, ``max_epochs``, ``n_runs``,
        ``max_samples``, ``model_params``.

    Returns
    -------
    dict
        The result.json dict (with table.md/csv and table2.png).
    """
    cfg = ctx.config
    threads = c.set_threads(ctx)
    model = cfg.get("model", "rcen")
    rep = cfg.get("representation", "efm")
    params = c.sweep_params(ctx, model)
    n_max = int(cfg.get("max_samples", 0))
    nodes = c.node_indices(ctx, "configured")
    t0 = time.perf_counter()
    # The clean data once: the SNR's signal and every level's augmentation (which re-encodes
    # the clean positions) read the same arrays a reload per level would give.
    clean = c.load_split(ctx.data_dir, 0.0, ctx.seed)
    signal = c.rms_signal_mm(clean, nodes)
    rows, metrics = [], {}
    levels = [float(s) for s in cfg["noise_mm"]]
    augment = float(cfg.get("augment", 0.1))
    for k, sigma in enumerate(levels):
        ctx.progress(k / len(levels), f"sigma={sigma:g} mm")
        ds = clean if sigma == 0 else c.load_split(ctx.data_dir, sigma, ctx.seed)
        Xtr, ytr, _ = c.encode(ds, "train", nodes, rep, augment, ctx.seed, clean=clean.train)
        Xv, yv, _ = c.encode(ds, "val", nodes, rep)
        fit = c.fit_eval(model, params, c.subsample(Xtr, ytr, n_max, ctx.seed), (Xv, yv))
        snr = math.inf if sigma == 0 else 20 * math.log10(signal / sigma)
        tr, va = fit["train"], fit["val"]
        rows.append(
            [
                sigma,
                None if math.isinf(snr) else snr,
                tr["loss"],
                va["loss"],
                va["force_mae_N"],
                va["torque_mae_Nm"],
                va["force_error_ratio"],
                va["torque_error_ratio"],
                fit["epochs"],
                fit["fit_s"],
            ]
        )
        metrics[f"val_loss_sigma_{sigma:g}mm"] = va["loss"]
    metrics["rms_signal_mm"] = signal
    _figure(ctx, rows)
    budget = {
        "model": model,
        "representation": rep,
        "model_params": params,
        "max_samples": n_max,
        "threads": threads,
        "augmentation": f"{augment:g} x train, as cablefx train",
        "wall_s": time.perf_counter() - t0,
    }
    notes = (
        f"noise = σ in mm on every measured position (train and test); SNR = 20·log10(S/σ), "
        f"S = {signal:.1f} mm = RMS of the measured configured points about each training "
        "episode's mean (σ = 0: no SNR, clean). train/test = loss (Eq. 3)."
    )
    return c.result(
        ctx, "Table 2: RCEN under measurement noise", COLUMNS, rows, metrics, budget, notes
    )


def _figure(ctx: Any, rows: list[list[Any]]) -> None:
    plt = c.pyplot()
    # σ = 0 cannot sit on a log axis: it is drawn at a tenth of the smallest σ > 0.
    pos = [r[0] for r in rows if r[0] > 0]
    x0 = min(pos) / 10 if pos else 0.01
    xs = [r[0] if r[0] > 0 else x0 for r in rows]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(xs, [r[2] for r in rows], "o-", label="train")
    ax.plot(xs, [r[3] for r in rows], "s-", label="test (held-out episodes)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"noise σ, mm (σ = 0 drawn at {x0:g})")
    ax.set_ylabel("loss (Eq. 3)")
    ax.set_title("Table 2: RCEN loss vs measurement noise")
    ax.legend()
    save_figure(fig, ctx.out_dir / "table2.png", 110)
