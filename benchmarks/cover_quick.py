"""Issue 12's targets on a data set of the current generator: headline RCEN vs PLSR1 and the
generalization stage, through the real-time path (the train, fig8 and generalization stages'
own calls; no CNN / MLP / bi-LSTM, no noisy Table 3 runs).

Simulates ``EPISODES`` x ``DURATION`` s (seed 0; default: the quick preset), runs Algorithm 1
(m = 10, as the configure stage), trains PLSR1 and the headline RCEN with the quick budget
(``experiments.budget.PRESETS['quick']``: 30 epochs, cosine schedule), then prints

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

from cablefx.data.generate import generate
from cablefx.estimator.evaluate import evaluate
from cablefx.experiments import fig8
from cablefx.experiments import generalization as g
from cablefx.experiments._stages import _train, generalization_config, run_configure
from cablefx.experiments.budget import PRESETS as BUDGETS
from cablefx.experiments.pipeline import StageContext
from cablefx.sim.config import get_preset


def _ctx(root: Path, name: str, budget, workers: int, config=None) -> StageContext:
    out = root / name
    out.mkdir(parents=True, exist_ok=True)
    inputs = {n: root / n for n in ("simulate", "configure", "train")}
    return StageContext(name=name, out_dir=out, inputs=inputs, config=config or {},
                        budget=budget, results_dir=root, seed=0, workers=workers)  # fmt: skip


def slow_ratios(run: Path, data: Path, top: float = 0.25) -> tuple[float, float]:
    """RCEN's force / torque error ratios over the validation frames whose ±0.5 s window speed
    is <= ``top`` m/s (Fig. 9's first two bins together; the issue's "<= 0.25 m/s")."""
    from cablefx.experiments._headline import predict_val
    from cablefx.models.metrics import error_ratio

    p = predict_val(run, data)
    sel = np.asarray(p["info"]["window_speed"]) <= top
    return error_ratio(p["y"][sel], p["pred"][sel])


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
    run_configure(_ctx(root, "configure", budget, workers))
    wall["configure"] = time.time() - t0
    fc = root / "configure" / "feature_config.json"
    res = {}
    for name, (model, rep) in {"plsr1": ("plsr", "rf"), "rcen": ("rcen", "efm")}.items():
        t0 = time.time()
        run, _ = _train(_ctx(root, "train", budget, workers), name, root / "train" / name,
                        model=model, representation=rep, m=10, noise_mm=0.0,
                        headline=name == "rcen", feature_config=fc)  # fmt: skip
        wall[f"train {name}"] = time.time() - t0
        res[name] = evaluate(run, root / "simulate", latency_calls=0).get("overall")
        print(f"{name}: {wall[f'train {name}']:.0f} s, {res[name]}", flush=True)
    f8 = fig8.run(_ctx(root, "fig8", budget, workers, {"run": "rcen"}))["metrics"]
    slow = slow_ratios(root / "train" / "rcen", root / "simulate")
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
    gen = g.run(_ctx(root, "generalization", budget, workers, generalization_config(budget)))
    wall["generalization"] = time.time() - t0
    for row in gen["rows"]:
        print("generalization", row[0], row[1], f"v={row[3]:.3f} force x {row[6]:.3f} "
              f"torque x {row[9]:.3f} (force {row[4]:.4f} / {row[5]:.4f}, torque "
              f"{row[7]:.4f} / {row[8]:.4f})")  # fmt: skip
    print("wall s:", {k: round(v, 1) for k, v in wall.items()})


if __name__ == "__main__":
    main()
