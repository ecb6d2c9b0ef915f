"""Torch threads and side-by-side stages on 2 cores: what the reproduce pipeline should do.

One *job* is a small sweep-sized training: RCEN (16 channels, batch 256) on the EFM of the
configured points, ``FRAMES`` training frames drawn at random, ``EPOCHS`` epochs, 2000
validation frames, through the public calls (``load_dataset``, ``build_xy``, ``models.make``;
no augmentation). Each round runs, in turn:

- ``seq2``: two jobs one after the other, 2 intra-op threads each (the pipeline before issue 19);
- ``par1``: the same two jobs side by side in two processes, 1 thread each;
- ``one1`` / ``one2``: a single job with 1 / 2 threads (is the second thread worth it?).

With ``--load`` a CPU-bound process (``while True: pass``) runs during the whole benchmark,
as another user of the machine would. Wall seconds are per round; the ratios are taken round
by round against ``seq2`` / ``one2`` of the same round, and their median is printed.

    python benchmarks/bench_stage_parallel.py DATA_DIR FEATURE_CONFIG [--rounds 3]
        [--frames 4000] [--epochs 3] [--load]

DATA_DIR is a simulated data set (e.g. a quick reproduce's ``results/simulate``) and
FEATURE_CONFIG its ``results/configure/feature_config.json``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time


def job(data: str, fc: str, threads: int, frames: int, epochs: int) -> None:
    """One sweep-sized training; prints its fit seconds (child process)."""
    import numpy as np
    import torch

    import cablefx.models as models
    from cablefx.data import load_dataset
    from cablefx.estimator.feature_path import EPISODE_FEATURES
    from cablefx.estimator.features import build_xy
    from cablefx.representation import FeatureConfig

    torch.set_num_threads(threads)
    ds = load_dataset(data, seed=0, features=EPISODE_FEATURES)
    nodes = list(FeatureConfig.load(fc).node_indices)
    meta_of = dict(zip(ds.episode_index, ds.episode_meta, strict=True))

    def xy(eps: list, idx: list) -> tuple:
        X, y, _ = build_xy(eps, nodes, "efm", 1, 1.0 / ds.fps, [meta_of[i] for i in idx])
        return X, y

    X, y = xy(ds.train, ds.train_index)
    Xv, yv = xy(ds.val, ds.val_index)
    pick = np.sort(np.random.default_rng(0).choice(len(y), min(frames, len(y)), replace=False))
    est = models.make("rcen", channels=16, batch_size=256, lr=2e-3, patience=50,
                      max_epochs=epochs, n_runs=1, seed=0, progress=False)  # fmt: skip
    t0 = time.perf_counter()
    est.fit(X[pick], y[pick], Xv[:2000], yv[:2000])
    print(f"fit_s {time.perf_counter() - t0:.3f} val_loss {est.best_val_loss_:.6g}")


def _spawn(args: argparse.Namespace, threads: int) -> subprocess.Popen:
    """One job in a child process; ``threads`` < 0: |threads| threads at nice 19."""
    cmd = [sys.executable, __file__, "--job", str(abs(threads)), args.data, args.fc]
    cmd += ["--frames", str(args.frames), "--epochs", str(args.epochs)]
    nice = (lambda: os.nice(19)) if threads < 0 else None
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, preexec_fn=nice)


def run_plan(args: argparse.Namespace, plan: list[list[int]]) -> tuple[float, list[str]]:
    """Wall seconds of ``plan`` (groups in turn, the jobs of a group side by side; a job is its
    thread count, negative at nice 19) and each job's printed line, in plan order."""
    t0, outs = time.perf_counter(), []
    for group in plan:
        procs = [_spawn(args, t) for t in group]
        for p in procs:
            out, _ = p.communicate()
            if p.returncode:
                raise SystemExit(f"a job failed (exit {p.returncode})")
            outs.append(out.strip())
    return time.perf_counter() - t0, outs


def job_arguments(ap: argparse.ArgumentParser, rounds: int, frames: int, epochs: int) -> None:
    """The arguments every job benchmark takes (data set, Algorithm 1's result, sizes, load)."""
    ap.add_argument("data")
    ap.add_argument("fc")
    ap.add_argument("--rounds", type=int, default=rounds)
    ap.add_argument("--frames", type=int, default=frames)
    ap.add_argument("--epochs", type=int, default=epochs)
    ap.add_argument("--load", action="store_true", help="a CPU-bound process runs beside")


PLANS = {"seq2": [[2], [2]], "par1": [[1, 1]], "one2": [[2]], "one1": [[1]]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    job_arguments(ap, rounds=3, frames=4000, epochs=3)
    ap.add_argument("--job", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.job:
        job(args.data, args.fc, args.job, args.frames, args.epochs)
        return
    hog = None
    if args.load:
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    walls: dict[str, list[float]] = {k: [] for k in PLANS}
    try:
        for r in range(args.rounds):
            for name, plan in PLANS.items():
                w, outs = run_plan(args, plan)
                walls[name].append(w)
                print(f"round {r + 1} {name}: {w:.2f} s  [{'; '.join(outs)}]", flush=True)
    finally:
        if hog is not None:
            hog.kill()
    print(f"\n{args.frames} frames x {args.epochs} epochs per job, load={args.load}")
    for name, w in walls.items():
        print(f"{name}: median {statistics.median(w):.2f} s (min {min(w):.2f}, max {max(w):.2f})")
    pairs = [("par1", "seq2"), ("one1", "one2")]
    for a, b in pairs:
        ratios = [x / y for x, y in zip(walls[a], walls[b], strict=True)]
        print(f"{a}/{b}: median {statistics.median(ratios):.3f} per round {ratios}")


if __name__ == "__main__":
    main()
