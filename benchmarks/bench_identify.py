"""Accuracy and wall time of ``cablefx identify`` on the eight designed poses (issue 14).

Each round draws a fresh noise seed (σ = 0.3 N / 0.03 N·m per component), simulates the poses
for a cable that differs from the default (1.2 kg, EI 0.6, GJ 0.3 N·m²), identifies it from the
default guess, and times one cold static solve of the default cable at the hanging-U pose
before and after, as the same-run baseline (the host's speed drifts): the identification's wall
time is also printed as a multiple of that solve. One process, one core.

    python benchmarks/bench_identify.py [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from cablefx.config import CableSpec  # noqa: E402
from cablefx.sim import static_wrench  # noqa: E402
from cablefx.sim.identify import identify  # noqa: E402
from cablefx.sim.identify_poses import simulate_poses  # noqa: E402
from cablefx.sim.static import clamp_frame  # noqa: E402

TRUTH = CableSpec(mass=1.2, bend_stiffness=0.6, twist_stiffness=0.3)
TARGET = (0.02, 0.10, 0.25)  # mass, EI, GJ relative error (issue 14)


def baseline_solve(repeat: int = 3) -> float:
    """Median wall time of one cold static solve, default cable, hanging U, s."""
    down = (0, 0, -1)
    fix, grip = clamp_frame([0.5, 0, 1.0], down), clamp_frame([0, 0, 1.0], down)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        static_wrench(CableSpec(), fix, grip)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="noise seeds (one identification each)")
    args = ap.parse_args()
    truth = np.array([TRUTH.mass, TRUTH.bend_stiffness, TRUTH.twist_stiffness])
    print("seed  err mass %  EI %   GJ %  | 1σ mass %  EI %   GJ %  |  s    solves  wall s  "
          "base s  wall/base")  # fmt: skip
    errs, walls = [], []
    baseline_solve(1)  # warm the cached scene
    for seed in range(args.rounds):
        before = baseline_solve()
        poses = simulate_poses(TRUTH, sigma_force=0.3, sigma_torque=0.03, seed=seed)
        res = identify(poses, CableSpec())
        after = baseline_solve()
        base = (before + after) / 2
        err = 100 * (res.values / truth - 1)
        rel = 100 * res.std / res.values
        errs.append(np.abs(err))
        walls.append(res.wall_s)
        print(f"{seed:4d}  {err[0]:+9.2f} {err[1]:+6.2f} {err[2]:+6.2f} | {rel[0]:9.2f} "
              f"{rel[1]:5.2f} {rel[2]:6.2f} | {res.noise_scale:4.2f} {res.n_solves:6d} "
              f"{res.wall_s:7.1f} {base:7.3f} {res.wall_s / base:9.0f}")  # fmt: skip
    worst = np.max(errs, axis=0)
    ok = all(w < 100 * t for w, t in zip(worst, TARGET, strict=True))
    print(f"worst |error|: mass {worst[0]:.2f} %, EI {worst[1]:.2f} %, GJ {worst[2]:.2f} % "
          f"(targets 2 / 10 / 25 %: {'met' if ok else 'NOT met'}); wall {min(walls):.1f}-"
          f"{max(walls):.1f} s (target 120 s); load average {os.getloadavg()[0]:.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
