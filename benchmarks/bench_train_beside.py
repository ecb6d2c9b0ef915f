"""A 2-thread training beside a 1-thread one on 2 cores: may ``train`` keep its 2 threads?

Issue 19: the ``train`` stage runs alone with 2 torch threads (its numbers depend on the
thread count); letting it share the cores with ``table2`` either gives it 1 thread (its last
digits move) or keeps 2 threads beside table2's 1 (3 threads on 2 cores). Each round runs, in
turn, two jobs of ``bench_stage_parallel.py`` (its ``--job`` child: RCEN, 16 channels, on the
EFM of ``--frames`` training frames, ``--epochs`` epochs):

- ``seq2``: one after the other, 2 threads each (today: train alone, then table2 alone);
- ``mix21``: side by side, 2 threads + 1 thread (train keeps 2 threads beside table2);
- ``par11``: side by side, 1 thread each (train gets its share);
- ``mix21n``: as ``mix21`` with the 1-thread job at ``nice 19``: it gets the cores only when
  the 2-thread job leaves one idle.

Printed: wall seconds per round and, round by round, ``mix21/seq2`` and ``par11/seq2`` and the
2-thread job's own fit seconds in ``mix21`` against ``seq2`` (its slow-down beside the other).

    python benchmarks/bench_train_beside.py DATA_DIR FEATURE_CONFIG [--rounds 2]
        [--frames 3000] [--epochs 2] [--load]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

JOB = str(Path(__file__).with_name("bench_stage_parallel.py"))
PLANS = {"seq2": [[2], [2]], "mix21": [[2, 1]], "par11": [[1, 1]], "mix21n": [[2, -1]]}


def _run(args: argparse.Namespace, plan: list[list[int]]) -> tuple[float, list[float]]:
    """Wall seconds of ``plan`` and each job's fit seconds (in plan order)."""
    t0, fits = time.perf_counter(), []
    for group in plan:
        procs = []
        for t in group:  # t < 0: |t| threads at nice 19
            cmd = [sys.executable, JOB, "--job", str(abs(t)), args.data, args.fc]
            cmd += ["--frames", str(args.frames), "--epochs", str(args.epochs)]
            nice = (lambda: os.nice(19)) if t < 0 else None
            procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True,
                                          preexec_fn=nice))  # fmt: skip
        for p in procs:
            out, _ = p.communicate()
            if p.returncode:
                raise SystemExit(f"a job failed (exit {p.returncode})")
            fits.append(float(out.split()[1]))
    return time.perf_counter() - t0, fits


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data")
    ap.add_argument("fc")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--frames", type=int, default=3000)
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--load", action="store_true", help="a CPU-bound process runs beside")
    args = ap.parse_args()
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.load else None
    walls: dict[str, list[float]] = {k: [] for k in PLANS}
    fit2: dict[str, list[float]] = {k: [] for k in PLANS}
    try:
        for r in range(args.rounds):
            for name, plan in PLANS.items():
                w, fits = _run(args, plan)
                walls[name].append(w)
                fit2[name].append(fits[0])
                print(f"round {r + 1} {name}: wall {w:.2f} s, fits {fits}", flush=True)
    finally:
        if hog is not None:
            hog.kill()
    print(f"\n{args.frames} frames x {args.epochs} epochs per job, load={args.load}")
    for a in ("mix21", "par11", "mix21n"):
        ratios = [x / y for x, y in zip(walls[a], walls["seq2"], strict=True)]
        print(f"{a}/seq2 (wall): median {statistics.median(ratios):.3f} per round {ratios}")
    for a in ("mix21", "mix21n"):
        r2 = [x / y for x, y in zip(fit2[a], fit2["seq2"], strict=True)]
        print(f"{a}: 2-thread job's fit / alone: median {statistics.median(r2):.3f} {r2}")


if __name__ == "__main__":
    main()
