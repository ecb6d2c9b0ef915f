"""Fig. 9: estimation error against manipulation speed (headline RCEN, held-out episodes).

Two views: per validation episode (its mean clamp speed, mean ± std of ‖F_err‖ and ‖T_err‖
over its frames) and binned by the clamp speed averaged over a ±0.5 s window (the binning of
``estimator.evaluate``), which reaches the fastest moments of the data. The paper uses the
trajectory time scale; we use speed in m/s directly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cablefx.experiments import _common as c
from cablefx.experiments._headline import predict_val

#: Columns of the table: one row per window-speed bin.
COLUMNS = [
    "speed",
    "bin_m_s",
    "n_samples",
    "force_err_mean",
    "force_err_std",
    "torque_err_mean",
    "torque_err_std",
    "error_ratio_force",
    "error_ratio_torque",
    "accuracy_force",
    "accuracy_torque",
]


def run(ctx: Any) -> dict[str, Any]:
    """Error vs speed table (per speed bin) and figure; accuracy at the top speed bin.

    Parameters
    ----------
    ctx : StageContext
        ``ctx.config``: ``run`` (default rcen), ``bins`` (window-speed bin edges, m/s).

    Returns
    -------
    dict
        The result.json dict (with table.md/csv and fig9.png).
    """
    from cablefx.estimator.evaluate import WINDOW_SPEED_BINS

    cfg = ctx.config
    run_name = cfg.get("run", "rcen")
    edges = [float(e) for e in cfg.get("bins", WINDOW_SPEED_BINS)]
    c.set_threads(ctx)
    p = predict_val(ctx.run_dir(run_name), ctx.data_dir, seed=ctx.seed)
    y, pred = p["y"], p["pred"]
    fe = np.linalg.norm(y[:, :3] - pred[:, :3], axis=1)  # (N,) ‖F err‖, N
    te = np.linalg.norm(y[:, 3:] - pred[:, 3:], axis=1)  # (N,) ‖T err‖, N·m
    episodes = _episode_errors(p, fe, te)
    rows = _bin_rows(p, fe, te, edges)
    metrics = _metrics(p, episodes, rows)
    _figure(ctx, episodes, rows)
    (ctx.out_dir / "episodes.json").write_text(__import__("json").dumps(episodes, indent=2))
    notes = (
        "speed = mean clamp speed in each ±0.5 s window bin, m/s; low_speed_* = windows "
        "≤ 0.25 m/s, low_episode_speed_* = episodes with mean speed ≤ 0.25 m/s; "
        "episodes.json has the per-episode mean ± std."
    )
    budget = {"run": run_name, "bins": edges, "n_val_episodes": len(episodes)}
    return c.result(
        ctx,
        "Fig. 9: error vs manipulation speed (held-out episodes)",
        COLUMNS,
        rows,
        metrics,
        budget,
        notes,
    )


def _episode_errors(p: dict, fe: np.ndarray, te: np.ndarray) -> list[dict[str, Any]]:
    """Per validation episode: its mean speed (m/s), mean ± std of ‖F err‖ (N) and ‖T err‖
    (N·m) over its frames, and its force/torque accuracies (``predict_val``'s ``p``)."""
    from cablefx.models.metrics import summary

    y, pred, info = p["y"], p["pred"], p["info"]
    episodes = []
    for k, idx in enumerate(p["episodes"]):
        sel = info["episode"] == k
        s = summary(y[sel], pred[sel], a=p["a"])
        episodes.append(
            {
                "episode": idx,
                "speed": float(info["episode_speed"][sel][0]),
                "f_mean": float(fe[sel].mean()),
                "f_std": float(fe[sel].std()),
                "t_mean": float(te[sel].mean()),
                "t_std": float(te[sel].std()),
                "acc_f": s["force_accuracy"],
                "acc_t": s["torque_accuracy"],
            }
        )
    return episodes


def _bin_rows(p: dict, fe: np.ndarray, te: np.ndarray, edges: list[float]) -> list[list[Any]]:
    """One :data:`COLUMNS` row per non-empty window-speed bin (``edges`` in m/s; a bin is
    (lo, hi], the first [0, hi])."""
    from cablefx.models.metrics import summary

    y, pred, ws = p["y"], p["pred"], p["info"]["window_speed"]
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (ws > lo) & (ws <= hi) if lo > 0 else ws <= hi
        if not sel.any():
            continue
        s = summary(y[sel], pred[sel], a=p["a"])
        rows.append(
            [
                float(ws[sel].mean()),
                f"{lo:g}–{hi:g}",
                int(sel.sum()),
                float(fe[sel].mean()),
                float(fe[sel].std()),
                float(te[sel].mean()),
                float(te[sel].std()),
                s["force_error_ratio"],
                s["torque_error_ratio"],
                s["force_accuracy"],
                s["torque_accuracy"],
            ]
        )
    return rows


def _metrics(p: dict, episodes: list[dict], rows: list[list[Any]]) -> dict[str, Any]:
    """The top bin's accuracy, the fastest speeds, the low-speed error ratios (windows and
    episodes ≤ 0.25 m/s) and the episode speed / force error correlation."""
    from cablefx.models.metrics import summary

    y, pred, info = p["y"], p["pred"], p["info"]
    ws = info["window_speed"]
    top = rows[-1]
    low = ws <= 0.25
    s_low = summary(y[low], pred[low], a=p["a"]) if low.any() else None
    ep_low = info["episode_speed"] <= 0.25
    s_eplow = summary(y[ep_low], pred[ep_low], a=p["a"]) if ep_low.any() else None
    sp_f = np.array([[e["speed"], e["f_mean"]] for e in episodes])
    # Pearson r of episode speed vs mean force error (None when it is undefined).
    corr = float(np.corrcoef(sp_f.T)[0, 1]) if len(sp_f) > 2 and sp_f.std(0).all() else None
    return {
        "top_bin_mean_speed": top[0],
        "top_bin_accuracy_force": top[9],
        "top_bin_accuracy_torque": top[10],
        "max_window_speed": float(ws.max()),
        "max_episode_speed": max(e["speed"] for e in episodes),
        "low_speed_error_ratio_force": s_low["force_error_ratio"] if s_low else None,
        "low_speed_error_ratio_torque": s_low["torque_error_ratio"] if s_low else None,
        "low_episode_speed_error_ratio_force": s_eplow["force_error_ratio"] if s_eplow else None,
        "low_episode_speed_error_ratio_torque": s_eplow["torque_error_ratio"] if s_eplow else None,
        "corr_episode_speed_force_error": corr,
    }


def _figure(ctx: Any, episodes: list[dict], rows: list[list[Any]]) -> None:
    plt = c.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    sp = [e["speed"] for e in episodes]
    axes[0].errorbar(
        sp,
        [e["f_mean"] for e in episodes],
        [e["f_std"] for e in episodes],
        fmt="o",
        capsize=3,
        label="‖F err‖ (N)",
    )
    axes[0].errorbar(
        sp,
        [10 * e["t_mean"] for e in episodes],
        [10 * e["t_std"] for e in episodes],
        fmt="s",
        capsize=3,
        label="10·‖T err‖ (N·m)",
    )
    axes[0].set_xlabel("episode mean speed (m/s)")
    axes[0].set_title("per validation episode, mean ± std")
    axes[0].legend()
    x = [r[0] for r in rows]
    axes[1].errorbar(
        x, [r[3] for r in rows], [r[4] for r in rows], fmt="o-", capsize=3, label="‖F err‖ (N)"
    )
    axes[1].errorbar(
        x,
        [10 * r[5] for r in rows],
        [10 * r[6] for r in rows],
        fmt="s-",
        capsize=3,
        label="10·‖T err‖ (N·m)",
    )
    axes[1].set_xlabel("clamp speed, ±0.5 s window (m/s)")
    axes[1].set_title("binned by window speed, mean ± std")
    axes[1].legend()
    fig.suptitle("Fig. 9: estimation error vs manipulation speed")
    fig.tight_layout()
    fig.savefig(ctx.out_dir / "fig9.png", dpi=110)
    plt.close(fig)
