"""Time per call of the static solver ``cablefx.sim.static_wrench`` ("well under a second").

Three hand-reasoned poses (those of ``tests/sim/test_static.py``) and a handful of random
data-generation poses (gripper in the quick preset's workspace box, fixture in its box, the
gripper pointing down and the fixture up). Each pose is solved once to warm the cached scene,
then ``--repeat`` times; prints the median wall time, the relaxation steps and the time per
step, so a loaded machine (time per step up) can be told from a slow pose (steps up).

    python benchmarks/bench_static.py [--repeat 3] [--random 5]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from cablefx.config import CableSpec  # noqa: E402
from cablefx.sim import static_wrench  # noqa: E402
from cablefx.sim.config import get_preset  # noqa: E402
from cablefx.sim.static import clamp_frame as clamp_pose  # noqa: E402


def poses(n_random: int, seed: int = 0) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Name -> (fixture pose, gripper pose)."""
    down, up = (0, 0, -1), (0, 0, 1)
    out = {
        "hanging U": (clamp_pose([0.5, 0, 1.0], down), clamp_pose([0, 0, 1.0], down)),
        "above floor": (clamp_pose([0.3, 0.1, 0.3], up), clamp_pose([0, 0, 1.0], down)),
        "skew": (clamp_pose([0.6, -0.2, 0.5], (0, -1, 0)), clamp_pose([0, 0, 0.8], (1, 0, -1))),
    }
    cfg = get_preset("quick")
    rng = np.random.default_rng(seed)
    tc, fc = cfg.trajectory, cfg.fixture
    for i in range(n_random):
        g = np.asarray(tc.center) + np.asarray(tc.half_size) * rng.uniform(-1, 1, 3)
        f = np.asarray(fc.center) + np.asarray(fc.half_size) * rng.uniform(-1, 1, 3)
        out[f"random {i}"] = (clamp_pose(f, up), clamp_pose(g, down))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="timed solves per pose")
    ap.add_argument("--random", type=int, default=5, help="random workspace poses")
    args = ap.parse_args()
    spec = CableSpec()
    print(f"static_wrench, {spec.n_segments} segments, one core, median of {args.repeat}")
    print(f"{'pose':12s} {'time s':>8s} {'steps':>6s} {'µs/step':>8s}  gripper F (N)")
    worst = 0.0
    for name, (fix, grip) in poses(args.random).items():
        static_wrench(spec, fix, grip, strict=False)
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            sol = static_wrench(spec, fix, grip, strict=False)
            times.append(time.perf_counter() - t0)
        med = float(np.median(times))
        worst = max(worst, med)
        flag = "" if sol.converged else "  NOT CONVERGED"
        print(
            f"{name:12s} {med:8.3f} {sol.steps:6d} {med / sol.steps * 1e6:8.0f}  "
            f"{np.array2string(sol.gripper_wrench[:3], precision=3)}{flag}"
        )
    print(f"worst median: {worst:.3f} s (load average {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
