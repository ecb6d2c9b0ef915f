"""Issue 12's targets on a data set of the current generator: headline RCEN vs PLSR1 and the
generalization stage, through the real-time path (the train, fig8 and generalization stages'
own calls; no CNN / MLP / bi-LSTM, no noisy Table 3 runs).

Simulates ``EPISODES`` x ``DURATION`` s (seed 0; default: the quick preset), or takes an
existing data set (``--data DIR``: linked as ``OUT/simulate``, nothing simulated); runs
Algorithm 1 (m = 10, as the configure stage) unless ``--feature-config`` names its result;
trains PLSR1 and the headline RCEN with the quick budget
(``experiments.budget.PRESETS['quick']``: 30 epochs, cosine schedule, as the train stage
passes it), with the tool axis as a model input when ``--tool-axis`` is given (the runs are
then named ``plsr1_axis`` / ``rcen_axis``); ``--baseline TRAIN`` copies that train stage's
``plsr1`` and ``rcen`` runs in beside them (trained on the same data set) so both are measured
in the same run. Then it prints, for every run pair,

* Fig. 8's error ratios (the validation episode nearest 0.25 m/s), the ratios over the
  validation frames at window speeds <= 0.25 m/s (Fig. 9's first two bins) and the whole
  validation split's force / torque error ratios (the train stage's ``evaluate``);
* RCEN's mean force error below PLSR1's (Table 3's clean reduction);
* where RCEN's whole-split error is: the validation frames' force / torque error ratio by
  clamp speed and by clamp acceleration (``clamp_twist`` differenced at the frame rate), each
  bin's share of the frames and of the summed force error;
* the generalization stage's rows for every run (its default config: 4 families x 2 x 10 s);
* every stage's wall time.

    python benchmarks/cover_quick.py OUT [EPISODES] [DURATION] [WORKERS]
        [--data DIR] [--feature-config FILE] [--tool-axis] [--baseline TRAIN] [--threads N]
        [--epochs E] [--no-generalization] [--representation R --history T] [--suffix S]
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

import numpy as np

from cablefx.data import load_dataset
from cablefx.data.generate import generate
from cablefx.estimator.evaluate import evaluate
from cablefx.estimator.training import train
from cablefx.experiments import fig8, fig9
from cablefx.experiments import generalization as g
from cablefx.experiments.budget import PRESETS as BUDGETS
from cablefx.experiments.pipeline import StageContext
from cablefx.representation import configure_feature_points
from cablefx.sim.config import get_preset

M = 10


def _ctx(root: Path, name: str, budget, workers: int, config=None) -> StageContext:
    out = root / name
    out.mkdir(parents=True, exist_ok=True)
    inputs = {n: root / n for n in ("simulate", "configure", "train")}
    return StageContext(name=name, out_dir=out, inputs=inputs, config=config or {},
                        budget=budget, results_dir=root, seed=0, workers=workers)  # fmt: skip


def pooled(rows: list[tuple[float, float, float]]) -> tuple[float, float]:
    """Force / torque error ratios of the union of speed bins given as (frames, force ratio,
    torque ratio): Eq. 6 is a mean over frames, so the frame-weighted mean of the bins."""
    n, f, t = (np.array(c, dtype=float) for c in zip(*rows, strict=True))
    return float(n @ f / n.sum()), float(n @ t / n.sum())


def slow_ratios(ctx: StageContext, top: float = 0.25) -> tuple[float, float]:
    """RCEN's force / torque error ratios over the validation frames whose ±0.5 s window speed
    is <= ``top`` m/s: Fig. 9's bins up to ``top`` pooled."""
    res = fig9.run(ctx)
    col = {name: k for k, name in enumerate(res["columns"])}
    rows = [r for r in res["rows"] if float(str(r[col["bin_m_s"]]).split("–")[-1]) <= top]
    return pooled([(r[col["n_samples"]], r[col["error_ratio_force"]],
                    r[col["error_ratio_torque"]]) for r in rows])  # fmt: skip


def configure(root: Path) -> Path:
    """Algorithm 1 (m = 10) on the training split, as the configure stage calls it."""
    ds = load_dataset(root / "simulate", seed=0, features=["node_pos", "node_vel", "wrench"])
    fr = ds.frames("train", ["node_pos", "node_vel", "wrench"])
    step = max(1, -(-len(fr["wrench"]) // BUDGETS["quick"].configure_max_samples))
    sl = slice(None, None, step)
    fc = configure_feature_points(
        fr["node_pos"][sl], fr["node_vel"][sl], fr["wrench"][sl], m=M,
        length=ds.config.cable.length, segments=np.asarray(fr["episode_index"][sl]),
    )  # fmt: skip
    (root / "configure").mkdir(parents=True, exist_ok=True)
    fc.save(root / "configure" / "feature_config.json")
    return root / "configure" / "feature_config.json"


#: Bins of where the error is: clamp speed (m/s) and clamp acceleration (m/s²).
SPEED_BINS = (0.0, 0.15, 0.25, 0.4, 0.6, 0.8, np.inf)
ACC_BINS = (0.0, 1.0, 3.0, 6.0, np.inf)


def error_bins(run: Path, data: Path) -> list[str]:
    """Lines of RCEN's validation error by clamp speed and acceleration (real-time path)."""
    from cablefx.estimator import CableEffectEstimator
    from cablefx.models.metrics import error_ratio

    est = CableEffectEstimator.load(run)
    cfg = est.config
    ds = load_dataset(data, val_fraction=cfg["data"].get("val_fraction", 0.2), features=g.FEATURES)
    eps = [ds.episode(int(i)) for i in cfg["data"]["val_index"]]
    nodes = list(est.node_indices)
    p = np.concatenate(
        [est.predict(e["node_pos"][:, nodes], times=e["time"], twist=e["clamp_twist"],
                     orientation=e["clamp_quat"]) for e in eps]
    )  # fmt: skip
    y = np.concatenate([e["wrench"] for e in eps])
    v = np.concatenate([np.linalg.norm(e["clamp_twist"][:, :3], axis=1) for e in eps])
    acc = np.concatenate(
        [np.linalg.norm(np.gradient(e["clamp_twist"][:, :3], e["time"], axis=0), axis=1)
         for e in eps]
    )  # fmt: skip
    ferr = np.linalg.norm(y[:, :3] - p[:, :3], axis=1)
    lines = [f"{run.name}: whole split force / torque {error_ratio(y, p)}"]
    for label, x, edges in (("speed m/s", v, SPEED_BINS), ("|a| m/s^2", acc, ACC_BINS)):
        b = np.digitize(x, edges[1:-1])
        for k in range(len(edges) - 1):
            sel = b == k
            if not sel.any():
                continue
            rf, rt = error_ratio(y[sel], p[sel])
            lines.append(
                f"  {label} {edges[k]:g}-{edges[k + 1]:g}: frames {sel.mean():6.1%}, force "
                f"error share {ferr[sel].sum() / ferr.sum():6.1%}, mean |F err| "
                f"{ferr[sel].mean():.3f} N, force {rf:.4f}, torque {rt:.4f}"
            )
    return lines


def _args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("episodes", type=int, nargs="?")
    ap.add_argument("duration", type=float, nargs="?")
    ap.add_argument("workers", type=int, nargs="?", default=2)
    ap.add_argument("--data", type=Path, help="an existing data set: nothing is simulated")
    ap.add_argument("--feature-config", type=Path, help="Algorithm 1's result to use as is")
    ap.add_argument("--tool-axis", action="store_true", help="train with the tool axis")
    ap.add_argument("--baseline", type=Path, help="a train stage whose plsr1/rcen to compare")
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default workers)")
    ap.add_argument(
        "--epochs",
        type=int,
        default=None,
        help="the headline RCEN's epochs (default: the quick budget's, 30)",
    )
    ap.add_argument("--no-generalization", action="store_true")
    ap.add_argument(
        "--representation",
        default="efm",
        help="the headline RCEN's representation (default efm; e.g. efm_seq with --history)",
    )
    ap.add_argument("--history", type=int, default=1, help="frames per efm_seq sample")
    ap.add_argument("--suffix", default="", help="appended to the trained runs' names")
    return ap.parse_args()


def _data(a: argparse.Namespace, root: Path, wall: dict) -> float:
    """``OUT/simulate`` (simulated, or linked to ``--data``); the episodes' duration, s."""
    cfg = get_preset("quick")
    sim = root / "simulate"
    if a.data is not None:
        if not sim.exists():
            sim.symlink_to(a.data.resolve(), target_is_directory=True)
        return float(load_dataset(sim, features=["time"]).config.episode_duration)
    n_ep = a.episodes or cfg.n_episodes
    dur = a.duration or cfg.episode_duration
    t0 = time.time()
    s = generate(cfg.replace(n_episodes=n_ep, episode_duration=dur), sim, workers=a.workers,
                 progress=False)  # fmt: skip
    wall["simulate"] = time.time() - t0
    print(f"simulate: {s.n_finished}/{n_ep} x {dur:g} s, {wall['simulate']:.0f} s", flush=True)
    return dur


def train_quick(
    sim: Path,
    out: Path,
    name: str,
    model: str,
    rep: str,
    fc: Path,
    *,
    epochs: int | None = None,
    threads: int = 1,
    seed: int = 0,
    overrides: dict | None = None,
    **extra,
) -> float:
    """Train run ``name`` ("rcen": the headline budget, else the other models') at the quick
    train stage's budget into ``out``: its ``run_params`` updated by ``overrides``, ``epochs``
    replacing the headline's; ``extra`` goes to ``train``. Prints and returns the wall s."""
    budget, head = BUDGETS["quick"], name == "rcen"
    t0 = time.time()
    train(sim, out, model=model, representation=rep, m=M, seed=seed, feature_config=fc,
          threads=threads, n_runs=budget.headline_runs if head else budget.model_runs,
          max_epochs=(epochs or budget.headline_max_epochs) if head else budget.model_max_epochs,
          gripper_velocity=budget.gripper_velocity, progress=False,
          **extra, **{**budget.run_params.get(name, {}), **(overrides or {})})  # fmt: skip
    wall = time.time() - t0
    print(f"train {out.name}: {wall:.0f} s", flush=True)
    return wall


def _train_runs(a: argparse.Namespace, root: Path, fc: Path, wall: dict) -> list[tuple]:
    """(plsr1 name, rcen name) pairs to compare: the baseline's copied in, the trained ones."""
    pairs = []
    if a.baseline is not None:
        for name in ("plsr1", "rcen"):
            dst = root / "train" / name
            if not dst.exists():
                shutil.copytree(a.baseline / name, dst)
                for p in [dst, *dst.rglob("*")]:  # a read-only results tree: writable copies
                    p.chmod(p.stat().st_mode | 0o200)
        pairs.append(("plsr1", "rcen"))
    suffix = ("_axis" if a.tool_axis else "") + a.suffix
    for name, (model, rep) in {"plsr1": ("plsr", "rf"), "rcen": ("rcen", a.representation)}.items():
        wall[f"train {name}{suffix}"] = train_quick(
            root / "simulate", root / "train" / f"{name}{suffix}", name, model, rep, fc,
            epochs=a.epochs, threads=a.threads or a.workers, noise_mm=0.0,
            history=a.history if name == "rcen" else 1, tool_axis=a.tool_axis,
        )  # fmt: skip
    pairs.append((f"plsr1{suffix}", f"rcen{suffix}"))
    return pairs


def _report_pair(root: Path, plsr: str, rcen: str, workers: int) -> None:
    budget = BUDGETS["quick"]
    res = {n: evaluate(root / "train" / n, root / "simulate", latency_calls=0)["overall"]
           for n in (plsr, rcen)}  # fmt: skip
    f8 = fig8.run(_ctx(root, f"fig8_{rcen}", budget, workers, {"run": rcen}))["metrics"]
    slow = slow_ratios(_ctx(root, f"fig9_{rcen}", budget, workers, {"run": rcen}))
    red = 1 - res[rcen]["force_mae_N"] / res[plsr]["force_mae_N"]
    print(
        f"{rcen} vs {plsr}: fig8 (episode {f8['episode']}, {f8['episode_mean_speed']:.3f} "
        f"m/s): force {f8['error_ratio_force']:.4f}, torque {f8['error_ratio_torque']:.4f}; "
        f"whole split: force {res[rcen]['force_error_ratio']:.4f}, torque "
        f"{res[rcen]['torque_error_ratio']:.4f}; windows <= 0.25 m/s (Fig. 9's bins): force "
        f"{slow[0]:.4f}, torque {slow[1]:.4f}; below PLSR1: {red:.4f} "
        f"({res[rcen]['force_mae_N']:.3f} vs {res[plsr]['force_mae_N']:.3f} N; {plsr} whole "
        f"split force {res[plsr]['force_error_ratio']:.4f})",
        flush=True,
    )
    print("\n".join(error_bins(root / "train" / rcen, root / "simulate")), flush=True)


def main() -> None:
    a = _args()
    root = a.out
    root.mkdir(parents=True, exist_ok=True)
    wall: dict[str, float] = {}
    dur = _data(a, root, wall)
    t0 = time.time()
    if a.feature_config is not None:
        (root / "configure").mkdir(parents=True, exist_ok=True)
        fc = root / "configure" / "feature_config.json"
        shutil.copyfile(a.feature_config, fc)
    else:
        fc = configure(root)
    wall["configure"] = time.time() - t0
    pairs = _train_runs(a, root, fc, wall)
    for plsr, rcen in pairs:
        _report_pair(root, plsr, rcen, a.workers)
    if len(pairs) > 1:  # the new RCEN against the baseline PLSR1 too
        _report_pair(root, pairs[0][0], pairs[-1][1], a.workers)
    if a.no_generalization:
        print("wall s:", {k: round(v, 1) for k, v in wall.items()})
        return
    t0 = time.time()
    config = {"families": list(g.FAMILIES), "episodes": 2, "seconds": min(10.0, dur), "runs": "all"}
    budget = BUDGETS["quick"]
    gen = g.run(_ctx(root, "generalization", budget, a.workers, config))  # the stage's default
    wall["generalization"] = time.time() - t0
    for row in gen["rows"]:
        print("generalization", row[0], row[1], f"v={row[3]:.3f} force x {row[6]:.3f} "
              f"torque x {row[9]:.3f} (force {row[4]:.4f} / {row[5]:.4f}, torque "
              f"{row[7]:.4f} / {row[8]:.4f})")  # fmt: skip
    print("wall s:", {k: round(v, 1) for k, v in wall.items()})


if __name__ == "__main__":
    main()
