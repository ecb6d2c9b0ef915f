"""Whole positioning benchmark (all controllers, with and without cable) and its cost.

    python benchmarks/bench_control.py [--run RUN | --estimator static] [--source NAME]
        [--out DIR] [--profile]

Prints the table, the wall and CPU time of the whole benchmark (target: < 5 min on 2 cores) and,
with ``--profile``, the cost per 1 kHz tick split into controller update and MuJoCo step.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np

from cablefx.control import make
from cablefx.experiments.control_estimators import static_estimator_for
from cablefx.experiments.control_report import run_benchmark, write_all
from cablefx.experiments.positioning import PositioningBench


def profile_tick(n: int = 2000) -> None:
    """Median cost (µs) of controller update and of mj_step on the cable scene, per tick."""
    bench = PositioningBench(cable=True)
    m, d, ref = bench.scene.model, bench.scene.data, bench.ref
    qa, da = bench.scene.robot_qpos_index, bench.scene.robot_dof_index
    for name in ("pid", "drsmc-nomodel"):
        ctrl = make(name)
        t_ctrl, t_step = [], []
        for k in range(n):
            mujoco.mj_step1(m, d)
            t0 = time.perf_counter()
            tau = ctrl.update(
                ref.t[k],
                {"q": d.qpos[qa], "qd": d.qvel[da]},
                {"q": ref.q[k], "qd": ref.qd[k], "qdd": ref.qdd[k]},
            )
            t1 = time.perf_counter()
            d.ctrl[:6] = tau
            mujoco.mj_step2(m, d)
            t_step.append(time.perf_counter() - t1)
            t_ctrl.append(t1 - t0)
        print(
            f"{name:14s} update {np.median(t_ctrl) * 1e6:6.0f} µs   "
            f"mj_step (cable scene, nv={m.nv}) {np.median(t_step) * 1e6:6.0f} µs per tick"
        )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--run", help="trained run (CableEffectEstimator.load)")
    p.add_argument("--estimator", choices=["static"], help="stand-in when there is no run")
    p.add_argument("--source", default="model", help="feature source: model | rendered | white")
    p.add_argument("--out", default="control-bench", help="output directory")
    p.add_argument("--profile", action="store_true")
    args = p.parse_args()
    if args.profile:
        profile_tick()
    if args.run:
        from cablefx.estimator import CableEffectEstimator

        est = CableEffectEstimator.load(args.run)
    elif args.estimator == "static":
        est = static_estimator_for
    else:
        est = None
    result = run_benchmark(estimator=est, source=args.source)
    files = write_all(result, Path(args.out))
    print(files[0].read_text())
    print(f"whole benchmark: {result.wall_s:.1f} s wall, {result.cpu_s:.1f} s CPU (target < 300 s)")


if __name__ == "__main__":
    main()
