"""Trajectory generation: time per 25 s episode reference and the mean speed it achieves.

Compares, in the same run and interleaved, this checkout's ``joint_trajectory`` with the one of
an older commit (default: the stop-and-go version before the speed profile, 13c5175) run on the
workspace box it was designed for. Timings on a shared machine are noisy: read the minimum and
report the load (``uptime``).

    python benchmarks/bench_trajectory.py [--repeats 3] [--speeds 0.1 0.3 1.0] [--ref 13c5175]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cablefx.sim.config import TrajectoryConfig
from cablefx.sim.trajectory import joint_trajectory

OLD_BOX = {  # the workspace and limits of the stop-and-go version
    "center": (0.4, 0.0, 0.35),
    "half_size": (0.15, 0.25, 0.12),
    "waypoint_spacing": 0.25,
    "max_joint_velocity": 2.5,
    "max_joint_acceleration": 30.0,
}


def _load_reference(commit: str):
    """The ``joint_trajectory`` of ``commit`` (its sim/trajectory.py on today's package)."""
    src = subprocess.run(
        ["git", "show", f"{commit}:src/cablefx/sim/trajectory.py"],
        check=True,
        capture_output=True,
        text=True,
        cwd=Path(__file__).resolve().parents[1],
    ).stdout
    path = Path(tempfile.mkdtemp()) / "old_trajectory.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("old_trajectory", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module.joint_trajectory


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--speeds", type=float, nargs="+", default=[0.1, 0.3, 1.0])
    ap.add_argument("--ref", default="13c5175", help="commit to compare with ('' to skip)")
    ap.add_argument("--duration", type=float, default=25.0, help="episode length, s")
    args = ap.parse_args()
    if args.repeats < 1 or args.duration <= 0:
        sys.exit("--repeats must be >= 1 and --duration > 0")
    print("load:", os.getloadavg())
    variants = {"new": (joint_trajectory, TrajectoryConfig())}
    if args.ref:
        variants["ref"] = (_load_reference(args.ref), TrajectoryConfig(**OLD_BOX))
    for speed in args.speeds:
        times = {k: [] for k in variants}
        achieved = {k: [] for k in variants}
        for rep in range(args.repeats):
            for name, (fn, cfg) in variants.items():  # interleaved: load drifts hit both
                t0 = time.perf_counter()
                tr = fn(cfg, args.duration, speed, np.random.default_rng([0, rep]))
                times[name].append(time.perf_counter() - t0)
                achieved[name].append(tr.clamp_speed)
        for name in variants:
            t = np.array(times[name])
            print(
                f"{name:3s} requested {speed:.2f} m/s: achieved {np.mean(achieved[name]):.3f} "
                f"(min {np.min(achieved[name]):.3f}) m/s, time min {t.min():.3f} s, "
                f"median {np.median(t):.3f} s"
            )


if __name__ == "__main__":
    main()
