"""Generalization: each trained model on held-out motions, through the real-time path.

Held-out families (``FAMILIES``), simulated here with a seed disjoint from the training data
(``HELDOUT_SEED + seed``; the training episodes draw from ``default_rng([seed, i])``):

* ``smooth_curves``: Lissajous / figure-eight curves only;
* ``point_to_point``: straight moves with rests and reversals only;
* ``shifted_region``: chaotic motion in a box shifted 12 cm down (towards the fixture) and
  made smaller, so part of it lies below the training box;
* ``edge_tilt``: chaotic and smooth motion with every orientation knot tilted by 80-100 % of
  the configured range about both axes (the edge of the training orientations).

Each model of the ``train`` stage is loaded as a controller would,
``CableEffectEstimator.load(run).predict(positions_sequence)`` (the real-time path: the
estimator differentiates the positions itself), and its error ratio (Eq. 6) on each family is
set beside the in-distribution ratio at matched speed: the same model on the validation
episodes of its training set, per clamp-speed bin, weighted by the family's own speed
distribution (:mod:`cablefx.experiments.matched`), with a 90 % interval from resampling whole
episodes and, as a diagnostic, the reference matched on the clamp's acceleration too. See
docs/experiments.md, "Generalization".
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cablefx.data.coverage import clamp_motion
from cablefx.experiments import _common as c
from cablefx.experiments._figures import save_figure
from cablefx.experiments.matched import Frames, bootstrap_interval, matched_reference

HELDOUT_SEED = 1_000_003  # + the stage seed: disjoint from every training seed in use
#: Held-out family -> TrajectoryConfig changes (on the training set's configuration).
FAMILIES: dict[str, dict[str, Any]] = {
    "smooth_curves": {"motions": (("lissajous", 1.0),)},
    "point_to_point": {"motions": (("point_to_point", 1.0),)},
    "shifted_region": {
        "motions": (("chaotic", 1.0),),
        "center": (0.45, 0.0, 0.21),
        "half_size": (0.15, 0.27, 0.12),
    },
    "edge_tilt": {"motions": (("chaotic", 0.5), ("lissajous", 0.5)), "tilt_floor": 0.8},
}
#: What every held-out family starts from, whatever the training set drew: the workspace box
#: and fixture box of the data sets issue 12 was measured on, no per-episode region or edge-held
#: tilt. The families are fixed definitions, so a change to the training distribution is
#: measured on the same held-out motions (bit for bit: the same draws, the same seed).
HELDOUT_BASE: dict[str, Any] = {
    "center": (0.45, 0.0, 0.33),
    "half_size": (0.25, 0.45, 0.2),
    "region_scale": (1.0, 1.0),
    "tilt_edge": 0.0,
}
HELDOUT_FIXTURE: dict[str, Any] = {"center": (0.4, 0.0, -0.3), "half_size": (0.12, 0.15, 0.0)}
FEATURES = ["time", "node_pos", "wrench", "clamp_twist", "clamp_quat"]


def heldout_config(train_config: Any, family: str, episodes: int, seconds: float, seed: int):
    """The SimConfig of one held-out family: the training set's cable, physics and speed
    range, ``HELDOUT_BASE``/``HELDOUT_FIXTURE`` and the family's motion, ``episodes`` x
    ``seconds`` s."""
    from dataclasses import replace

    from cablefx.sim.config import LEGACY_TRAJECTORY

    traj = train_config.trajectory
    if traj.orientation == "orbit":  # a legacy training set: held-out motions use the new draw
        defaults = type(traj)()
        legacy = {k: getattr(defaults, k) for k in LEGACY_TRAJECTORY}
        traj = replace(traj, **legacy, tilt=defaults.tilt)
    traj = replace(traj, **{**HELDOUT_BASE, **FAMILIES[family]})
    return train_config.replace(
        trajectory=traj,
        fixture=replace(train_config.fixture, **HELDOUT_FIXTURE),
        n_episodes=int(episodes),
        episode_duration=float(seconds),
        seed=HELDOUT_SEED + int(seed),
        preset="custom",
    )


def simulate_families(ctx: Any, families: list[str]) -> dict[str, Path]:
    """Generate every held-out family into ``ctx.out_dir/heldout/<family>``."""
    from cablefx.data.generate import generate
    from cablefx.data.load import load_dataset

    base = load_dataset(ctx.data_dir, features=["time", "node_pos"]).config
    out = {}
    for k, fam in enumerate(families):
        ctx.progress(k / (len(families) + 1), f"simulate {fam}")
        cfg = heldout_config(base, fam, ctx.config["episodes"], ctx.config["seconds"], ctx.seed)
        out[fam] = Path(ctx.out_dir) / "heldout" / fam
        generate(cfg, out[fam], workers=ctx.workers, progress=False)
    return out


def _predict(estimator: Any, episodes: list[dict]) -> list[Frames]:
    """Each episode predicted as one time sequence: its frames with speed and acceleration.

    The frame times, the gripper twist and the clamp orientation go with the positions, as a
    controller passes them (a twist-trained run needs the twist, a tool-axis run the
    orientation; the other runs validate and ignore them)."""
    out = []
    nodes = list(estimator.node_indices)
    for ep in episodes:
        estimator.reset()
        w = estimator.predict(
            ep["node_pos"][:, nodes],
            times=ep["time"],
            twist=ep["clamp_twist"],
            orientation=ep["clamp_quat"],
        )
        speed, accel = clamp_motion(ep["time"], ep["clamp_twist"])
        out.append(Frames(np.asarray(ep["wrench"], float), np.asarray(w, float), speed, accel))
    return out


def _runs(ctx: Any) -> list[str]:
    """Trained runs to evaluate: every feature-point estimator of the train stage (the
    rigid-payload baseline reads the clamp orientation, not feature points: no real-time
    estimator path exists for it)."""
    from cablefx.estimator.estimator import read_run_config

    train = Path(ctx.inputs["train"])
    wanted = ctx.config.get("runs")
    names = sorted(p.name for p in train.iterdir() if (p / "config.json").is_file())
    names = [n for n in names if read_run_config(train / n)["representation"] != "rigid"]
    return [n for n in names if wanted in (None, "all") or n in wanted]


def _validation(run_dir: Path, data_dir: Path) -> list[dict]:
    from cablefx.data.load import load_dataset
    from cablefx.estimator.estimator import read_run_config

    cfg = read_run_config(run_dir)
    ds = load_dataset(
        data_dir, val_fraction=cfg["data"].get("val_fraction", 0.2), features=FEATURES
    )
    return [ds.episode(int(i)) for i in cfg["data"]["val_index"]]


COLUMNS = [
    "run",
    "held-out family",
    "frames",
    "mean speed (m/s)",
    "mean |a| (m/s²)",
    "force error ratio",
    "in-dist. force (matched speed)",
    "force ×",
    "force × 90 % interval",
    "torque error ratio",
    "in-dist. torque (matched speed)",
    "torque ×",
    "torque × 90 % interval",
    "force × (speed and |a| matched)",
    "torque × (speed and |a| matched)",
    "speed coverage",
]
BOOTSTRAP_RESAMPLES = 500


def family_row(name: str, fam: str, held: list[Frames], ref: list[Frames], seed: int):
    """One table row and its metrics: ``name``'s error ratios on the family ``held`` against
    the in-distribution episodes ``ref`` (speed-matched, with an episode-bootstrap interval,
    and speed-and-acceleration matched as a diagnostic)."""
    from cablefx.models.metrics import error_ratio

    h, r = Frames.concat(held), Frames.concat(ref)
    rf, rt = error_ratio(h.y, h.p)
    mf, mt, cov = matched_reference(r.y, r.p, r.speed, h.speed)
    af, at, _ = matched_reference(r.y, r.p, r.speed, h.speed, r.accel, h.accel)
    ci = bootstrap_interval(held, ref, BOOTSTRAP_RESAMPLES, seed)
    row = [name, fam, len(h.y), float(h.speed.mean()), float(h.accel.mean()), rf, mf, rf / mf]
    row += [_interval(ci[0]), rt, mt, rt / mt, _interval(ci[1]), rf / af, rt / at, cov]
    metrics = {
        f"{name}_{fam}_force_ratio": rf,
        f"{name}_{fam}_torque_ratio": rt,
        f"{name}_{fam}_force_vs_indist": rf / mf,
        f"{name}_{fam}_torque_vs_indist": rt / mt,
        f"{name}_{fam}_force_vs_indist_hi": float(ci[0, 1]),
        f"{name}_{fam}_torque_vs_indist_hi": float(ci[1, 1]),
        f"{name}_{fam}_force_vs_indist_accel": rf / af,
        f"{name}_{fam}_torque_vs_indist_accel": rt / at,
    }
    return row, metrics, ci


def _interval(lo_hi: np.ndarray) -> str:
    return f"{lo_hi[0]:.2f}–{lo_hi[1]:.2f}"


def run(ctx: Any) -> dict[str, Any]:
    """Simulate the held-out families, evaluate every trained model, tabulate and plot.

    Parameters
    ----------
    ctx : StageContext
        ``ctx.config``: ``families`` (names of ``FAMILIES``), ``episodes`` per family,
        ``seconds`` per episode, ``runs`` ('all' or a list of train-stage run names).

    Returns
    -------
    dict
        The result.json dict (with table.md/csv, generalization.png and coverage.png).
    """
    from cablefx.data.coverage import plot_coverage
    from cablefx.data.load import load_dataset
    from cablefx.estimator import CableEffectEstimator
    from cablefx.models.metrics import error_ratio

    families = list(ctx.config.get("families", FAMILIES))
    unknown = [f for f in families if f not in FAMILIES]
    if unknown:
        from cablefx.config.errors import ConfigError

        raise ConfigError(f"unknown held-out families {unknown}; valid: {list(FAMILIES)}")
    c.set_threads(ctx)
    dirs = simulate_families(ctx, families)
    heldout = {f: load_dataset(d, features=FEATURES) for f, d in dirs.items()}
    rows, metrics, intervals = [], {}, []
    for k, name in enumerate(_runs(ctx)):
        ctx.progress((len(families) + k / 10) / (len(families) + 1), f"evaluate {name}")
        est = CableEffectEstimator.load(Path(ctx.inputs["train"]) / name)
        ref = _predict(est, _validation(est.run_dir, ctx.data_dir))
        r = Frames.concat(ref)
        in_f, in_t = error_ratio(r.y, r.p)
        metrics[f"{name}_indist_force_ratio"], metrics[f"{name}_indist_torque_ratio"] = in_f, in_t
        for fam, ds in heldout.items():
            held = _predict(est, [ds.episode(i) for i in ds.episode_index])
            row, m, ci = family_row(name, fam, held, ref, ctx.seed)
            rows.append(row)
            metrics.update(m)
            intervals.append(ci)
    _figure(ctx, rows, intervals)
    plot_coverage(ctx.data_dir, Path(ctx.out_dir) / "coverage.png")
    budget = {k: ctx.config.get(k) for k in ("families", "episodes", "seconds", "runs")}
    return c.result(
        ctx, "Generalization to held-out motions", COLUMNS, rows, metrics, budget, _notes(ctx)
    )


def _notes(ctx: Any) -> str:
    return (
        "Eq. 6 error ratios through CableEffectEstimator.predict(positions sequence); "
        "'×' = held-out / in-distribution at matched speed (validation episodes of the training "
        "set, per speed bin, weighted by the family's speed distribution; 'speed coverage' = "
        "share of the family's frames with a reference bin). '90 % interval': "
        f"{BOOTSTRAP_RESAMPLES} resamples of whole episodes, held-out and reference alike. "
        "'(speed and |a| matched)': the reference binned by clamp speed and acceleration too, "
        "a diagnostic of how much of a × is the family's harder turns. Held-out seed "
        f"{HELDOUT_SEED} + {ctx.seed}; {ctx.config['episodes']} x {ctx.config['seconds']:g} s "
        "per family. coverage.png: the training set's coverage histograms."
    )


def _figure(ctx: Any, rows: list[list[Any]], intervals: list[np.ndarray]) -> None:
    """Bars of the × figures per family and run, with their 90 % bootstrap intervals."""
    plt = c.pyplot()
    runs = list(dict.fromkeys(r[0] for r in rows))
    fams = list(dict.fromkeys(r[1] for r in rows))
    at = {(r[0], r[1]): (r, ci) for r, ci in zip(rows, intervals, strict=True)}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    width = 0.8 / max(len(runs), 1)
    col_of = {"force": COLUMNS.index("force ×"), "torque": COLUMNS.index("torque ×")}
    for k, (ax, title) in enumerate(zip(axes, ("force", "torque"), strict=True)):
        for j, run_name in enumerate(runs):
            got = [at.get((run_name, f)) for f in fams]
            vals = np.array([g[0][col_of[title]] if g else np.nan for g in got], float)
            ci = np.array([g[1][k] if g else (np.nan, np.nan) for g in got], float)
            err = np.clip(np.stack([vals - ci[:, 0], ci[:, 1] - vals]), 0, None)
            x = np.arange(len(fams)) + j * width
            ax.bar(x, vals, width, label=run_name, yerr=err, capsize=2, error_kw={"lw": 0.7})
        ax.axhline(1.0, color="k", lw=0.8)
        ax.axhline(1.3, color="r", ls="--", lw=0.8, label="1.3× target")
        ax.set_xticks(np.arange(len(fams)) + 0.4 - width / 2, fams, rotation=15)
        ax.set_title(f"{title}: held-out / in-distribution, matched speed")
    axes[0].set_ylabel("× in-distribution (whiskers: 90 % interval)")
    axes[1].legend(fontsize=8, ncol=2)
    save_figure(fig, Path(ctx.out_dir) / "generalization.png", 100)
