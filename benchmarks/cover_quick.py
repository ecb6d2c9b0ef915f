"""Issue 12's targets on a data set of the current generator: headline RCEN vs PLSR1 and the
generalization stage, through the real-time path (the train, fig8 and generalization stages'
own calls; no CNN / MLP / bi-LSTM, no noisy Table 3 runs).

Simulates ``EPISODES`` x ``DURATION`` s (seed 0; default: the quick preset), runs Algorithm 1
(m = 10, as the configure stage), trains PLSR1 and the headline RCEN with the quick budget
(``experiments.budget.PRESETS['quick']``: 30 epochs, cosine schedule, as the train stage
passes it), then prints

* Fig. 8's error ratios (the validation episode nearest 0.25 m/s), the ratios over the
  validation frames at window speeds <= 0.25 m/s (Fig. 9's first two bins) and the whole
  validation split's force / torque error ratios (the train stage's ``evaluate``);
* RCEN's mean force error below PLSR1's (Table 3's clean reduction);
* the generalization stage's rows for both runs (its default config: 4 families x 2 x 10 s);
* every stage's wall time.

    python benchmarks/cover_quick.py OUT [EPISODES] [DURATION] [WORKERS]
"""

from __future__ import annotations

import sys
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


def slow_ratios(ctx: StageContext, top: float = 0.25) -> tuple[float, float]:
    """RCEN's force / torque error ratios over the validation frames whose ±0.5 s window speed
    is <= ``top`` m/s: Fig. 9's bins up to ``top`` pooled (Eq. 6 is a mean over frames, so the
    frame-weighted mean of the bins is the ratio of their union)."""
    res = fig9.run(ctx)
    col = {name: k for k, name in enumerate(res["columns"])}
    rows = [r for r in res["rows"] if float(str(r[col["bin_m_s"]]).split("–")[-1]) <= top]
    n = np.array([r[col["n_samples"]] for r in rows], dtype=float)
    f = np.array([r[col["error_ratio_force"]] for r in rows], dtype=float)
    t = np.array([r[col["error_ratio_torque"]] for r in rows], dtype=float)
    return float(n @ f / n.sum()), float(n @ t / n.sum())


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


def main() -> None:
    root = Path(sys.argv[1])
    cfg = get_preset("quick")
    n_ep = int(sys.argv[2]) if len(sys.argv) > 2 else cfg.n_episodes
    dur = float(sys.argv[3]) if len(sys.argv) > 3 else cfg.episode_duration
    workers = int(sys.argv[4]) if len(sys.argv) > 4 else 2
    budget = BUDGETS["quick"]
    wall = {}
    t0 = time.time()
    s = generate(cfg.replace(n_episodes=n_ep, episode_duration=dur), root / "simulate",
                 workers=workers, progress=False)  # fmt: skip
    wall["simulate"] = time.time() - t0
    print(f"simulate: {s.n_finished}/{n_ep} x {dur:g} s, {wall['simulate']:.0f} s", flush=True)
    t0 = time.time()
    fc = configure(root)
    wall["configure"] = time.time() - t0
    res = {}
    for name, (model, rep) in {"plsr1": ("plsr", "rf"), "rcen": ("rcen", "efm")}.items():
        t0 = time.time()
        head = name == "rcen"  # the train stage's budget of each run
        run = train(root / "simulate", root / "train" / name, model=model, representation=rep,
                    m=M, noise_mm=0.0, seed=0, feature_config=fc, threads=workers,
                    n_runs=budget.headline_runs if head else budget.model_runs,
                    max_epochs=budget.headline_max_epochs if head else budget.model_max_epochs,
                    gripper_velocity=budget.gripper_velocity, progress=False,
                    **budget.run_params.get(name, {}))  # fmt: skip
        wall[f"train {name}"] = time.time() - t0
        res[name] = evaluate(run, root / "simulate", latency_calls=0).get("overall")
        print(f"{name}: {wall[f'train {name}']:.0f} s, {res[name]}", flush=True)
    f8 = fig8.run(_ctx(root, "fig8", budget, workers, {"run": "rcen"}))["metrics"]
    slow = slow_ratios(_ctx(root, "fig9", budget, workers, {"run": "rcen"}))
    red = 1 - res["rcen"]["force_mae_N"] / res["plsr1"]["force_mae_N"]
    print(
        f"fig8 (episode {f8['episode']}, {f8['episode_mean_speed']:.3f} m/s): force "
        f"{f8['error_ratio_force']:.4f}, torque {f8['error_ratio_torque']:.4f}; whole split: "
        f"force {res['rcen']['force_error_ratio']:.4f}, torque "
        f"{res['rcen']['torque_error_ratio']:.4f}; windows <= 0.25 m/s (Fig. 9's bins): force "
        f"{slow[0]:.4f}, torque {slow[1]:.4f}; below PLSR1: {red:.4f}",
        flush=True,
    )
    t0 = time.time()
    config = {"families": list(g.FAMILIES), "episodes": 2, "seconds": min(10.0, dur), "runs": "all"}
    gen = g.run(_ctx(root, "generalization", budget, workers, config))  # the stage's default
    wall["generalization"] = time.time() - t0
    for row in gen["rows"]:
        print("generalization", row[0], row[1], f"v={row[3]:.3f} force x {row[6]:.3f} "
              f"torque x {row[9]:.3f} (force {row[4]:.4f} / {row[5]:.4f}, torque "
              f"{row[7]:.4f} / {row[8]:.4f})")  # fmt: skip
    print("wall s:", {k: round(v, 1) for k, v in wall.items()})


if __name__ == "__main__":
    main()
