"""Does the training generator's support cover the held-out families? (references, no physics)

Draws the joint references and fixture positions of a training configuration exactly as
``run_episode`` does (``episode_trajectory``, then the fixture draw), and of every held-out
family of ``cablefx.experiments.generalization`` (``heldout_config``, seed as the stage's),
samples the clamp every 50 ms (the 20 Hz recording) by forward kinematics and describes each
frame by its speed, acceleration, height, distance to the fixture and tilts about x and y.
Prints, per held-out family and pair of descriptors, the share of its frames in 2-D cells
(``PAIRS``) that hold fewer than ``MIN_CELL`` training frames: outside the training support.

    python benchmarks/bench_support.py [--episodes 40] [--duration 25] [--previous]

``--previous`` draws the training set as the generator did before the per-episode region,
tilt window and fixture height (the box (0.45, 0, 0.33) ± (0.25, 0.45, 0.20) m, fixture z
fixed at -0.30 m).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from cablefx.config.errors import SimulationError
from cablefx.experiments import generalization as g
from cablefx.robot.kinematics import fk_batch, flange_to_clamp
from cablefx.sim import episode as ep
from cablefx.sim.config import SimConfig
from cablefx.sim.orientation import tool_angles

NAMES = ("speed m/s", "acc m/s²", "z m", "fixture dist m", "tilt x °", "tilt y °")
#: Pairs of descriptors and their cell sizes: (speed, acceleration), (height, fixture
#: distance), (tilt x, tilt y).
PAIRS = (((0, 1), (0.1, 1.0)), ((2, 3), (0.03, 0.03)), ((4, 5), (3.0, 3.0)))
MIN_CELL = 20  # a cell with fewer training frames (of ~20,000) counts as outside the support


def outside(train: np.ndarray, held: np.ndarray) -> list[float]:
    """Per pair, the share of held-out frames in 2-D cells with < MIN_CELL training frames."""
    out = []
    for pair, size in PAIRS:

        def key(x: np.ndarray, pair=pair, size=size) -> np.ndarray:
            return np.floor(x[:, pair[0]] / size[0]) * 1e6 + np.floor(x[:, pair[1]] / size[1])

        cells, counts = np.unique(key(train), return_counts=True)
        dense = set(cells[counts >= MIN_CELL].tolist())
        out.append(float(np.mean([k not in dense for k in key(held).tolist()])))
    return out


def frames(config: SimConfig) -> tuple[np.ndarray, int]:
    """(K, 6) frame descriptors of every episode that builds, and the discarded count."""
    out, lost = [], 0
    for i in range(config.n_episodes):
        try:
            tr, _, rng, _ = ep.episode_trajectory(config, i)
        except SimulationError:
            lost += 1
            continue
        fx = config.fixture
        fix = np.asarray(fx.center) + np.asarray(fx.half_size) * rng.uniform(-1, 1, 3)
        k = int(round(0.05 / config.sim.timestep))
        pose = fk_batch(tr.q[::k]) @ flange_to_clamp()
        p = pose[:, :3, 3]
        v = np.gradient(p, 0.05, axis=0)
        a = np.gradient(v, 0.05, axis=0)
        ang = np.degrees(tool_angles(pose[:, :3, :3]))
        d = np.linalg.norm(p - fix, axis=1)
        out.append(np.column_stack([np.linalg.norm(v, axis=1), np.linalg.norm(a, axis=1),
                                    p[:, 2], d, ang[:, 0], ang[:, 1]]))  # fmt: skip
    return np.vstack(out), lost


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--duration", type=float, default=25.0)
    ap.add_argument("--previous", action="store_true")
    args = ap.parse_args()
    cfg = SimConfig(n_episodes=args.episodes, episode_duration=args.duration, seed=0)
    if args.previous:
        cfg = cfg.replace(
            trajectory=replace(cfg.trajectory, **g.HELDOUT_BASE),
            fixture=replace(cfg.fixture, **g.HELDOUT_FIXTURE),
        )
    train, lost = frames(cfg)
    label = "previous" if args.previous else "current"
    print(f"training ({label}): {args.episodes} x {args.duration:g} s, {lost} discarded, "
          f"{len(train)} frames; p5/p50/p95 " + "; ".join(
              f"{n} {np.percentile(train[:, j], 5):.2f}/{np.median(train[:, j]):.2f}/"
              f"{np.percentile(train[:, j], 95):.2f}" for j, n in enumerate(NAMES)))  # fmt: skip
    for fam in g.FAMILIES:
        held, _ = frames(g.heldout_config(cfg, fam, 2, 10.0, 0))
        sv, zd, tt = (100 * x for x in outside(train, held))
        print(
            f"  {fam:15s} {len(held)} frames outside the support: (speed, acc) {sv:4.1f} %, "
            f"(z, fixture dist) {zd:4.1f} %, (tilt x, tilt y) {tt:4.1f} %"
        )


if __name__ == "__main__":
    main()
