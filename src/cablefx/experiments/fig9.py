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
from cablefx.experiments._figures import save_figure
from cablefx.experiments._headline import headline_predictions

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
    edges = [float(e) for e in cfg.get("bins", WINDOW_SPEED_BINS)]
    run_name, p = headline_predictions(ctx)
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


#: The per-episode error fields drawn: ‖F err‖ mean, std (N); ‖T err‖ mean, std (N·m).
_EPISODE_KEYS = ("f_mean", "f_std", "t_mean", "t_std")


def _figure(ctx: Any, episodes: list[dict], rows: list[list[Any]]) -> None:
    plt = c.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    # The two views draw alike: ‖F err‖ and 10·‖T err‖ as mean ± std against speed.
    views = (
        ([e["speed"] for e in episodes], [[e[k] for e in episodes] for k in _EPISODE_KEYS], "",
         "episode mean speed (m/s)", "per validation episode, mean ± std"),
        ([r[0] for r in rows], [[r[i] for r in rows] for i in (3, 4, 5, 6)], "-",
         "clamp speed, ±0.5 s window (m/s)", "binned by window speed, mean ± std"),
    )  # fmt: skip
    for ax, (x, (fm, fs, tm, ts), line, xlabel, title) in zip(axes, views, strict=True):
        ax.errorbar(x, fm, fs, fmt="o" + line, capsize=3, label="‖F err‖ (N)")
        ax.errorbar(x, [10 * v for v in tm], [10 * v for v in ts], fmt="s" + line, capsize=3,
                    label="10·‖T err‖ (N·m)")  # fmt: skip
        ax.set_xlabel(xlabel)
        ax.set_title(title)
        ax.legend()
    fig.suptitle("Fig. 9: estimation error vs manipulation speed")
    save_figure(fig, ctx.out_dir / "fig9.png", 110)
