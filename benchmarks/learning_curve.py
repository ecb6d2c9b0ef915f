"""Issue 12's learning curve: the headline RCEN's real-time-path errors against the number of
training episodes, on one fixed validation split.

``DATA`` is a data set of the current generator with more episodes than the quick preset (e.g.
``cablefx simulate --preset quick --episodes 160``). Episode ``i`` depends only on
``(seed, i)``, so its first 80 episodes are the quick preset's data set bit for bit. Every arm
validates on the quick split's 16 validation episodes (``split_episodes(range(80), 0.2, 0)``)
and trains on the quick split's 64 training episodes plus the next ``N - 64`` episodes from 80
on, so arms differ only in how much they see. The split is fixed by replacing
``cablefx.data.load.split_episodes`` in this process (a measurement device, not an API): the
train, evaluate, fig9 and generalization calls are the stages' own.

Algorithm 1 runs once on the quick training split (as the configure stage), unless
``--feature-config`` names its result. Per arm it prints the whole validation split's force /
torque error ratios, the ratios at window speeds <= 0.25 m/s, RCEN's mean force error below
PLSR1's (trained on the same episodes), the error by clamp speed / acceleration, the
generalization stage's rows (its default config) and the wall times.

    python benchmarks/learning_curve.py DATA OUT N [--epochs E] [--threads T]
        [--feature-config FILE] [--no-generalization] [--channels C] [--seed S]

An OUT that already holds a trained run reuses it (an interrupted arm resumes): give every
arm its own OUT.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import cablefx.data.load as load  # noqa: E402
import cover_quick as cq  # noqa: E402
from cablefx.experiments import generalization as g  # noqa: E402
from cablefx.experiments.budget import PRESETS as BUDGETS  # noqa: E402

QUICK_EPISODES = 80
_SPLIT = load.split_episodes  # the original, before any replacement


def fixed_split(n_train: int):
    """A ``split_episodes`` replacement: the quick split's validation, ``n_train`` training."""
    q_train, q_val = _SPLIT(range(QUICK_EPISODES), 0.2, 0)

    def split(indices, val_fraction, seed):
        if not set(range(QUICK_EPISODES)) <= set(indices):
            return _SPLIT(indices, val_fraction, seed)  # another data set (the held-out ones)
        extra = [i for i in sorted(indices) if i >= QUICK_EPISODES]
        need = n_train - len(q_train)
        if need > len(extra):
            raise SystemExit(f"the data set has {len(extra)} extra episodes, {need} needed")
        return sorted(q_train + extra[: max(need, 0)])[:n_train], list(q_val)

    return split


def arm_root(root: Path, data: Path, feature_config: Path | None) -> tuple[Path, Path | None]:
    """Make an arm's OUT: ``data`` linked as its simulate stage, a given feature config copied
    as its configure stage's. Returns (the simulate folder, the feature config or None)."""
    root.mkdir(parents=True, exist_ok=True)
    sim = root / "simulate"
    if not sim.exists():
        sim.symlink_to(data.resolve(), target_is_directory=True)
    if feature_config is None:
        return sim, None
    (root / "configure").mkdir(parents=True, exist_ok=True)
    fc = root / "configure" / "feature_config.json"
    shutil.copyfile(feature_config, fc)
    return sim, fc


def train_pair(
    root: Path,
    sim: Path,
    fc: Path,
    epochs: int | None = None,
    channels: int | None = None,
    seed: int = 0,
    threads: int = 1,
    **extra,
) -> dict[str, float]:
    """Train PLSR1 (RF) and the headline RCEN (EFM) on ``sim`` at the quick budget into
    ``root/train/{plsr1,rcen}`` (``epochs`` / ``channels`` override RCEN's; ``extra`` goes to
    both ``train`` calls, but ``yaw_augment_deg`` only to RCEN's: PLSR is fitted in closed
    form); a run that is already there is kept (a resumed arm). Returns the wall seconds per
    training."""
    wall: dict[str, float] = {}
    for name, model, rep in (("plsr1", "plsr", "rf"), ("rcen", "rcen", "efm")):
        if (root / "train" / name / "metrics.json").exists():
            continue  # trained by an earlier call with the same OUT (the arm is resumed)
        over = {"channels": channels} if name == "rcen" and channels else None
        kw = {k: v for k, v in extra.items() if name == "rcen" or k != "yaw_augment_deg"}
        wall[f"train {name}"] = cq.train_quick(
            sim,
            root / "train" / name,
            name,
            model,
            rep,
            fc,
            epochs=epochs,
            threads=threads,
            seed=seed,
            overrides=over,
            **kw,
        )
    return wall


def generalization(root: Path) -> None:
    """Run the generalization stage (its default config) on ``root``'s runs; print its rows."""
    config = {"families": list(g.FAMILIES), "episodes": 2, "seconds": 10.0, "runs": "all"}
    gen = g.run(cq._ctx(root, "generalization", BUDGETS["quick"], 1, config))
    for row in gen["rows"]:
        print("generalization", row[0], row[1], f"v={row[3]:.3f} force x {row[6]:.3f} "
              f"torque x {row[9]:.3f} (force {row[4]:.4f} / {row[5]:.4f}, torque "
              f"{row[7]:.4f} / {row[8]:.4f})")  # fmt: skip


def _args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("n_train", type=int, help="training episodes (the quick split has 64)")
    ap.add_argument("--epochs", type=int, default=None, help="RCEN epochs (quick budget: 30)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--channels", type=int, default=None, help="RCEN channels (quick: 16)")
    ap.add_argument("--seed", type=int, default=0, help="training seed (the split stays fixed)")
    ap.add_argument("--feature-config", type=Path)
    ap.add_argument("--no-generalization", action="store_true")
    return ap.parse_args()


def main() -> None:
    a = _args()
    root = a.out
    load.split_episodes = fixed_split(a.n_train)
    sim, fc = arm_root(root, a.data, a.feature_config)
    wall: dict[str, float] = {}
    if fc is None:
        t0 = time.time()
        load.split_episodes = fixed_split(64)  # Algorithm 1 on the quick training split
        fc = cq.configure(root)
        load.split_episodes = fixed_split(a.n_train)
        wall["configure"] = time.time() - t0
    wall.update(train_pair(root, sim, fc, a.epochs, a.channels, a.seed, a.threads))
    cq._report_pair(root, "plsr1", "rcen", 1)
    if not a.no_generalization:
        t0 = time.time()
        generalization(root)
        wall["generalization"] = time.time() - t0
    print("wall s:", {k: round(v, 1) for k, v in wall.items()})


if __name__ == "__main__":
    main()
