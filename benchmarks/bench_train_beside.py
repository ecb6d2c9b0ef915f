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
import statistics
import subprocess
import sys

from bench_stage_parallel import job_arguments, run_plan  # the job and its runner

PLANS = {"seq2": [[2], [2]], "mix21": [[2, 1]], "par11": [[1, 1]], "mix21n": [[2, -1]]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    job_arguments(ap, rounds=2, frames=3000, epochs=2)
    args = ap.parse_args()
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.load else None
    walls: dict[str, list[float]] = {k: [] for k in PLANS}
    fit2: dict[str, list[float]] = {k: [] for k in PLANS}
    try:
        for r in range(args.rounds):
            for name, plan in PLANS.items():
                w, outs = run_plan(args, plan)
                fits = [float(o.split()[1]) for o in outs]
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
