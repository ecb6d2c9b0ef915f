"""A small real run of the generalization stage: legacy vs new-mix training set.

Simulates a training set (``EPISODES`` x ``DURATION`` s, seed 0) with the new motion mix or
with the legacy generator (chaotic only, tilt read from the orbit), runs the configure and
train stages' calls on it with a small budget (PLSR1 and RCEN, 16 channels, <= 12 epochs),
then the generalization stage with its default config (4 held-out families x 2 x 10 s, the same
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

import numpy as np

from cablefx.data import load_dataset
from cablefx.data.generate import generate
from cablefx.estimator.training import train
from cablefx.experiments import generalization as g
from cablefx.experiments.budget import ReproduceBudget
from cablefx.experiments.pipeline import StageContext
from cablefx.representation import configure_feature_points
from cablefx.sim.config import SimConfig

RCEN = {"channels": 16, "batch_size": 256, "lr": 2e-3, "lr_schedule": "cosine", "patience": 6}
RUNS = {"plsr1": ("plsr", "rf", {}, 5), "rcen": ("rcen", "efm", RCEN, 12)}
M = 10


def _configure_and_train(root: Path) -> None:
    """Algorithm 1 (m = 10) and the two runs, as the configure and train stages call them."""
    data = root / "simulate"
    ds = load_dataset(data, seed=0, features=["node_pos", "node_vel", "wrench"])
    fr = ds.frames("train", ["node_pos", "node_vel", "wrench"])
    fc = configure_feature_points(
        fr["node_pos"], fr["node_vel"], fr["wrench"], m=M, length=ds.config.cable.length,
        segments=np.asarray(fr["episode_index"]),
    )  # fmt: skip
    (root / "configure").mkdir(parents=True, exist_ok=True)
    fc.save(root / "configure" / "feature_config.json")
    for name, (model, rep, params, epochs) in RUNS.items():
        train(data, root / "train" / name, model=model, representation=rep, m=M, seed=0,
              max_epochs=epochs, feature_config=root / "configure" / "feature_config.json",
              threads=1, progress=False, **params)  # fmt: skip


def main() -> None:
    which = sys.argv[1] if len(sys.argv) > 1 else "new"
    n_ep = int(sys.argv[2]) if len(sys.argv) > 2 else 20
    dur = float(sys.argv[3]) if len(sys.argv) > 3 else 15.0
    root = Path(sys.argv[4] if len(sys.argv) > 4 else "/tmp/cablefx-generalization-small") / which
    new = SimConfig(n_episodes=n_ep, episode_duration=dur, seed=0, preset="quick")
    legacy = SimConfig.from_dict({**new.to_dict(), "trajectory": {"tilt": 0.35}})
    t0 = time.time()
    s = generate(new if which == "new" else legacy, root / "simulate", workers=1, progress=False)
    print(f"{which}: simulate {time.time() - t0:.0f} s, {s.n_finished} episodes", flush=True)
    t0 = time.time()
    _configure_and_train(root)
    print(f"{which}: configure + train {time.time() - t0:.0f} s", flush=True)
    config = {"families": list(g.FAMILIES), "episodes": 2, "seconds": 10.0, "runs": "all"}
    out = root / "generalization"
    out.mkdir(parents=True, exist_ok=True)
    inputs = {n: root / n for n in ("simulate", "configure", "train")}
    ctx = StageContext(name="generalization", out_dir=out, inputs=inputs, config=config,
                       budget=ReproduceBudget(preset="test"), results_dir=root, seed=0,
                       workers=1)  # fmt: skip
    t0 = time.time()
    res = g.run(ctx)
    print(f"{which}: generalization stage {time.time() - t0:.0f} s", flush=True)
    for row in res["rows"]:
        print(which, row)
    print({k: v for k, v in res["metrics"].items() if "indist_" in k})


if __name__ == "__main__":
    main()
