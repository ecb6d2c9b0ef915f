"""Real-time factor per core of the full scene (UR5e + 50-segment cable, 1 kHz).

Compares, in the same run, the split cable (``n_subchains`` kinematic trees joined by welds, the
default) with the naive model: one serial chain closed at both ends (``n_subchains=1``).

    python benchmarks/bench_sim.py [--seconds 5] [--subchains 1 5 10]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from cablefx.config import UR5E, CableSpec  # noqa: E402
from cablefx.sim.config import SimSettings, get_preset  # noqa: E402
from cablefx.sim.episode import _fixture_pose  # noqa: E402
from cablefx.sim.scene import Scene  # noqa: E402
from cablefx.sim.trajectory import joint_trajectory  # noqa: E402


def measure(n_subchains: int, seconds: float, traj) -> tuple[float, float]:
    """(real-time factor, microseconds per step) following the reference ``traj``."""
    settings = SimSettings(n_subchains=n_subchains)
    scene = Scene(CableSpec(), settings, UR5E)
    m, d = scene.model, scene.data
    scene.set_robot_state(traj.q[0])
    mujoco.mj_kinematics(m, d)
    scene.set_fixture_pose(_fixture_pose(scene, np.array([0.4, 0.05, -0.3]), 0.0))
    scene.shape_cable()
    d.ctrl[:6] = traj.q[0]
    scene.step(500)
    n = int(seconds / settings.timestep)
    t0 = time.perf_counter()
    for k in range(n):
        d.ctrl[:6] = traj.q[k]
        d.ctrl[6:] = traj.qd[k]
        mujoco.mj_step(m, d)
    wall = time.perf_counter() - t0
    scene.check_stable()
    return n * settings.timestep / wall, wall / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per variant")
    ap.add_argument("--subchains", type=int, nargs="+", default=[1, 5, 10])
    args = ap.parse_args()
    cfg = get_preset("quick")
    traj = joint_trajectory(cfg.trajectory, args.seconds + 1, 0.3, np.random.default_rng(0))
    print(f"mujoco {mujoco.__version__}, 1 kHz, 50 segments, one core, {args.seconds:g} s each")
    results = {}
    for k in args.subchains:
        rtf, us = measure(k, args.seconds, traj)
        results[k] = rtf
        label = "naive single chain" if k == 1 else f"{k} sub-chains"
        print(f"{label:>20}: {us:7.1f} us/step  real-time factor {rtf:5.2f}x")
    if 1 in results:
        best = max(results, key=results.get)
        print(
            f"speed-up of {best} sub-chains over the naive chain: {results[best] / results[1]:.2f}x"
        )
    t0 = time.perf_counter()
    joint_trajectory(cfg.trajectory, 25.0, 0.3, np.random.default_rng(1))
    print(f"trajectory generation for a 25 s episode: {time.perf_counter() - t0:.2f} s")


if __name__ == "__main__":
    main()
