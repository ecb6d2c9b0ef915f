"""Fig. 8: measured vs predicted cable wrench over one held-out episode (headline RCEN).

The episode is the validation episode whose mean manipulation speed is closest to
``speed_target`` (the paper's 0.25 m/s). Six panels (Fx, Fy, Fz, Tx, Ty, Tz: measured,
predicted, error) and the error norms; the metrics are the paper's: mean / max force and
torque error and the error ratio of Eq. 6 (averaged over time).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cablefx.experiments import _common as c
from cablefx.experiments._figures import save_figure
from cablefx.experiments._headline import headline_predictions


def run(ctx: Any) -> dict[str, Any]:
    """Plot one episode and tabulate its errors.

    Parameters
    ----------
    ctx : StageContext
        ``ctx.config``: ``run`` (train stage run, default rcen), ``speed_threshold`` (target
        mean speed, m/s).

    Returns
    -------
    dict
        The result.json dict (with table.md/csv and fig8.png).
    """
    from cablefx.models.metrics import summary

    cfg = ctx.config
    target = float(cfg.get("speed_threshold", 0.25))
    run_name, p = headline_predictions(ctx)
    # build_xy's episode speed: the metadata's mean_speed, else the mean clamp speed.
    ep_of = p["info"]["episode"]
    speeds = np.array(
        [float(p["info"]["episode_speed"][ep_of == j][0]) for j in range(len(p["episodes"]))]
    )
    k = int(np.nanargmin(np.abs(speeds - target)))
    sel = p["info"]["episode"] == k
    y, pred, t = p["y"][sel], p["pred"][sel], p["info"]["time"][sel]
    s = summary(y, pred, a=p["a"])
    overall = summary(p["y"], p["pred"], a=p["a"])
    metrics = {
        "episode": p["episodes"][k],
        "episode_mean_speed": speeds[k],
        "mean_force_error": s["force_mae_N"],
        "max_force_error": s["force_max_N"],
        "mean_torque_error": s["torque_mae_Nm"],
        "max_torque_error": s["torque_max_Nm"],
        "error_ratio_force": s["force_error_ratio"],
        "error_ratio_torque": s["torque_error_ratio"],
        "accuracy_force": s["force_accuracy"],
        "accuracy_torque": s["torque_accuracy"],
        "mean_abs_force": float(np.linalg.norm(y[:, :3], axis=1).mean()),
        "mean_abs_torque": float(np.linalg.norm(y[:, 3:], axis=1).mean()),
        "all_val_error_ratio_force": overall["force_error_ratio"],
        "all_val_error_ratio_torque": overall["torque_error_ratio"],
    }
    paper = {
        "mean_force_error": 0.503,
        "max_force_error": 1.272,
        "mean_torque_error": 0.087,
        "max_torque_error": 0.284,
    }
    rows = [[name, metrics[name], paper.get(name)] for name in metrics if name != "episode"]
    _figure(ctx, t, y, pred, metrics)
    notes = (
        f"validation episode {p['episodes'][k]} (mean speed {speeds[k]:.3f} m/s, closest "
        f"to {target:g} m/s) of run train/{run_name}; paper = its real-robot Fig. 8."
    )
    budget = {
        "run": run_name,
        "speed_target": target,
        "representation": p["config"]["representation"],
        "model_params": p["config"].get("model_params"),
    }
    return c.result(
        ctx,
        "Fig. 8: measured vs predicted wrench over one episode",
        ["metric", "ours", "paper"],
        rows,
        metrics,
        budget,
        notes,
    )


def _figure(ctx: Any, t: np.ndarray, y: np.ndarray, pred: np.ndarray, m: dict) -> None:
    plt = c.pyplot()
    names = ["Fx (N)", "Fy (N)", "Fz (N)", "Tx (N·m)", "Ty (N·m)", "Tz (N·m)"]
    fig, axes = plt.subplots(4, 2, figsize=(11, 8.5), sharex=True)
    t = t - t[0]
    for j in range(6):
        ax = axes[j % 3, j // 3]
        ax.plot(t, y[:, j], "k-", lw=1.2, label="measured")
        ax.plot(t, pred[:, j], "r--", lw=1.0, label="predicted")
        ax.plot(t, y[:, j] - pred[:, j], color="tab:blue", lw=0.8, label="error")
        ax.set_ylabel(names[j])
    fe = np.linalg.norm(y[:, :3] - pred[:, :3], axis=1)
    te = np.linalg.norm(y[:, 3:] - pred[:, 3:], axis=1)
    axes[3, 0].plot(t, fe, color="tab:blue")
    axes[3, 0].set_ylabel("‖F err‖ (N)")
    axes[3, 1].plot(t, te, color="tab:blue")
    axes[3, 1].set_ylabel("‖T err‖ (N·m)")
    for ax in axes[3]:
        ax.set_xlabel("time (s)")
    axes[0, 0].legend(loc="upper right", fontsize=8)
    fig.suptitle(
        f"Fig. 8: episode {m['episode']} ({m['episode_mean_speed']:.2f} m/s): "
        f"mean |F err| {m['mean_force_error']:.3f} N, mean |T err| "
        f"{m['mean_torque_error']:.3f} N·m, error ratio "
        f"{100 * m['error_ratio_force']:.1f} % / {100 * m['error_ratio_torque']:.1f} %"
    )
    save_figure(fig, ctx.out_dir / "fig8.png", 100)
