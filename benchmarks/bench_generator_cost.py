"""Physics cost per simulated second: the new motion mix against the legacy chaotic generator.

Runs ``run_episode`` for episodes 0..n-1 of both configurations (same cable, physics, size and
seed), interleaved episode by episode (new, legacy, new, ...) so that the host's drifting speed
hits both alike, and prints wall seconds per simulated second (settling included) for each and
their ratio, plus the family of each new episode.

    python benchmarks/bench_generator_cost.py [--episodes 6] [--duration 10]
"""

from __future__ import annotations

import argparse
import time

from cablefx.config.errors import SimulationError
from cablefx.sim.config import SimConfig
from cablefx.sim.episode import run_episode


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=6)
    ap.add_argument("--duration", type=float, default=10.0)
    args = ap.parse_args()
    new = SimConfig(n_episodes=args.episodes, episode_duration=args.duration, seed=0)
    legacy = SimConfig.from_dict({**new.to_dict(), "trajectory": {"tilt": 0.35}})
    legacy = legacy.replace(sim=new.sim)  # same physics settings (from_dict defaults differ)
    wall = {"new": 0.0, "legacy": 0.0}
    sim = {"new": 0.0, "legacy": 0.0}
    run_episode(new, 0)  # compile the scene once outside the timing
    for i in range(args.episodes):
        for name, cfg in (("new", new), ("legacy", legacy)):
            t0 = time.perf_counter()
            try:
                res = run_episode(cfg, i)
            except SimulationError as exc:
                print(f"{name} episode {i} discarded: {exc}")
                continue
            wall[name] += time.perf_counter() - t0
            sim[name] += res.meta["duration"] + cfg.sim.settle_time
            if name == "new":
                fam, v = res.meta["motion"]["family"], res.meta["mean_speed"]
                print(f"new episode {i}: {fam}, mean speed {v:.2f} m/s")
    per = {k: wall[k] / sim[k] for k in wall}
    for k in per:
        print(f"{k:7s}: {per[k]:.3f} wall s per simulated s ({sim[k]:.0f} simulated s)")
    print(f"ratio new / legacy: {per['new'] / per['legacy']:.3f}")


if __name__ == "__main__":
    main()
