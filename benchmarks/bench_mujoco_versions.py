"""Step time of the full scene under two MuJoCo installations, in lock-step interleaved rounds.

Two versions of MuJoCo cannot share a process, and this host's speed drifts by 2x within
minutes, so comparing two separate ``bench_sim.py`` runs says little. This script starts one
worker process per installation (each with its own ``PYTHONPATH`` prefix, e.g. a
``pip install --target`` directory), lets each build and settle the default scene once, and then
asks them in turn for short timed bursts of steps: round r times A, then B, then B, then A
(ABBA, so a linear drift cancels). It prints each worker's median us/step and the median of the
per-round ratios B / A.

    python benchmarks/bench_mujoco_versions.py --b-path /tmp/mj41site [--a-path ""]
        [--rounds 20] [--steps 500] [--cpu 1]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

WORKER = r"""
import json, os, sys
sys.path.insert(0, os.path.join(os.getcwd(), "benchmarks"))
import mujoco, numpy as np
from bench_sim import settled, time_steps
from cablefx.sim.config import SimSettings, get_preset
from cablefx.sim.trajectory import joint_trajectory
steps = int(sys.argv[1])
traj = joint_trajectory(get_preset("quick").trajectory, steps / 1000 + 1, 0.3,
                        np.random.default_rng(0))
m, d = settled(SimSettings(), traj)
print(json.dumps({"version": mujoco.__version__}), flush=True)
for line in sys.stdin:
    print(json.dumps({"us": time_steps(m, d, steps, traj)}), flush=True)
"""


def start(prefix: str, steps: int, cpu: str) -> subprocess.Popen:
    """A worker process whose ``PYTHONPATH`` starts with ``prefix``."""
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (prefix, env.get("PYTHONPATH", "")) if p)
    cmd = ["taskset", "-c", cpu] if cpu else []
    return subprocess.Popen(
        [*cmd, sys.executable, "-c", WORKER, str(steps)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )


def ask(p: subprocess.Popen) -> dict:
    """One JSON line from a worker (after sending it a request, or its greeting)."""
    line = p.stdout.readline()
    if not line:
        raise SystemExit("a worker died; run it alone to see its error")
    return json.loads(line)


def burst(p: subprocess.Popen) -> float:
    """Microseconds per step of one timed burst."""
    p.stdin.write("go\n")
    p.stdin.flush()
    return ask(p)["us"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a-path", default="", help="PYTHONPATH prefix of installation A")
    ap.add_argument("--b-path", required=True, help="PYTHONPATH prefix of installation B")
    ap.add_argument("--rounds", type=int, default=20)
    ap.add_argument("--steps", type=int, default=500, help="steps per burst (1 ms each)")
    ap.add_argument("--cpu", default="1", help="core to pin both workers to ('' = none)")
    args = ap.parse_args()
    a, b = start(args.a_path, args.steps, args.cpu), start(args.b_path, args.steps, args.cpu)
    try:
        va, vb = ask(a)["version"], ask(b)["version"]
        ta, tb = [], []
        for _ in range(args.rounds):
            x1, y1, y2, x2 = burst(a), burst(b), burst(b), burst(a)
            ta.append((x1 + x2) / 2)
            tb.append((y1 + y2) / 2)
    finally:
        for p in (a, b):
            p.stdin.close()
            p.wait()
    ratio = np.array(tb) / np.array(ta)
    print(
        f"full scene, default model, {args.rounds} ABBA rounds of {args.steps} steps, "
        f"core {args.cpu}"
    )
    print(f"A mujoco {va}: median {np.median(ta):7.1f} us/step (min {min(ta):6.1f})")
    print(f"B mujoco {vb}: median {np.median(tb):7.1f} us/step (min {min(tb):6.1f})")
    q1, q3 = np.percentile(ratio, [25, 75])
    print(f"B / A step time: median {np.median(ratio):.3f} (quartiles {q1:.3f}-{q3:.3f})")


if __name__ == "__main__":
    main()
