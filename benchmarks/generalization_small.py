"""A small real run of the generalization stage: legacy vs new-mix training set.

Simulates a training set (``EPISODES`` x ``DURATION`` s, seed 0) with the new motion mix or
with the legacy generator (chaotic only, tilt read from the orbit), runs the configure and
train stages on it with a small budget (PLSR1 and RCEN, 16 channels, <= 12 epochs), then the
generalization stage with its default config (4 held-out families x 2 x 10 s, the same
held-out motions for both), and prints the stage's rows. Writes under OUT (default
/tmp/cablefx-generalization-small/<which>).

    python benchmarks/generalization_small.py new|legacy [EPISODES 20] [DURATION 15] [OUT]

Columns printed: run, family, frames, mean speed, force ratio, matched in-dist force, force x,
torque ratio, matched in-dist torque, torque x, speed coverage.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from cablefx.data.generate import generate
from cablefx.experiments import generalization as g
from cablefx.experiments._budget import ReproduceBudget
from cablefx.experiments._stages import experiment_config, run_configure, run_train
from cablefx.experiments.pipeline import StageContext
from cablefx.sim.config import SimConfig

RCEN = {"channels": 16, "batch_size": 256, "lr": 2e-3, "lr_schedule": "cosine", "patience": 6}


def main() -> None:
    which = sys.argv[1] if len(sys.argv) > 1 else "new"
    n_ep = int(sys.argv[2]) if len(sys.argv) > 2 else 20
    dur = float(sys.argv[3]) if len(sys.argv) > 3 else 15.0
    root = Path(sys.argv[4] if len(sys.argv) > 4 else "/tmp/cablefx-generalization-small") / which
    new = SimConfig(n_episodes=n_ep, episode_duration=dur, seed=0, preset="quick")
    legacy = SimConfig.from_dict({**new.to_dict(), "trajectory": {"tilt": 0.35}})
    cfg = new if which == "new" else legacy
    b = ReproduceBudget(
        preset="test",
        m=10,
        headline_max_epochs=12,
        model_max_epochs=5,
        runs={"plsr1": ("plsr", "rf", 10), "rcen": ("rcen", "efm", 10)},
        run_params={"rcen": RCEN},
        n_episodes=n_ep,
        episode_duration=dur,
    )

    def ctx(name: str, config: dict) -> StageContext:
        out = root / name
        out.mkdir(parents=True, exist_ok=True)
        inputs = {s: root / s for s in ("simulate", "configure", "train")}
        return StageContext(name=name, out_dir=out, inputs=inputs, config=config, budget=b,
                            results_dir=root, seed=0, workers=1)  # fmt: skip

    t0 = time.time()
    s = generate(cfg, root / "simulate", workers=1, progress=False)
    print(f"{which}: simulate {time.time() - t0:.0f} s, {s.n_finished} episodes", flush=True)
    t0 = time.time()
    run_configure(ctx("configure", {}))
    run_train(ctx("train", {}))
    print(f"{which}: configure + train {time.time() - t0:.0f} s", flush=True)
    t0 = time.time()
    res = g.run(ctx("generalization", experiment_config("generalization", b)))
    print(f"{which}: generalization stage {time.time() - t0:.0f} s", flush=True)
    for row in res["rows"]:
        print(which, row)
    print({k: v for k, v in res["metrics"].items() if "indist_" in k})


if __name__ == "__main__":
    main()
