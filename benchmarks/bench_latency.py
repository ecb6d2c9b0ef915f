"""Batch-1 latency of every model on one core: ``predict`` and ``step`` of
``CableEffectEstimator``, PyTorch and ONNX Runtime, p50 / p99, FLOPs and the fraction of this
CPU's single-core peak.

Usage::

    python benchmarks/bench_latency.py --runs DIR [--data DATA] [--calls 1000] [--json OUT]

``--runs`` is a folder of run directories (e.g. ``results/train``) or a list of runs. Frames
come from the first validation episode of each run's data set (``--data`` overrides the path
stored in the run). Pinned to one core (``os.sched_setaffinity``) and one thread.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

TARGET_STEP_P99_US = 500.0  # 1 kHz control tick: estimation must take at most half of it


def _frames(run: Path, data: Path | None) -> tuple[np.ndarray | None, np.ndarray]:
    from cablefx.data.load import load_dataset
    from cablefx.estimator.estimator import read_run_config
    from cablefx.estimator.features import build_xy
    from cablefx.estimator.training import _LOAD_FEATURES

    cfg = read_run_config(run)
    ds = load_dataset(data or cfg["data"]["path"], features=_LOAD_FEATURES)
    ep = ds.episode(int(cfg["data"]["val_index"][0]))
    X, _, _ = build_xy([ep], cfg["node_indices"], cfg["representation"], cfg["history"], cfg["dt"])
    frames = None if cfg["model"] == "rigid" else ep["node_pos"][:200][:, cfg["node_indices"]]
    return frames, X[:1]


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print a Markdown table (and JSON with ``--json``)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", nargs="+", required=True, type=Path)
    ap.add_argument("--data", type=Path, default=None)
    ap.add_argument("--calls", type=int, default=1000)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    import torch

    torch.set_num_threads(1)
    from cablefx.estimator.training import is_complete_run
    from cablefx.experiments._latency import bench_run, peak_gflops

    runs = []
    for r in args.runs:
        runs += [r] if is_complete_run(r) else sorted(p for p in r.iterdir() if is_complete_run(p))
    peak = peak_gflops()
    print(f"single-core peak (1 thread, float32 1024² matmul): {peak:.1f} GFLOP/s")
    out = {"peak_gflops": peak, "calls": args.calls, "runs": {}}
    head = (
        "| run | FLOPs | backend | model p50 | predict p50 | predict p99 | step p50 | "
        "step p99 | % peak |"
    )
    print(head + "\n|" + "---|" * 9)
    for run in runs:
        frames, X1 = _frames(run, args.data)
        r = bench_run(run, frames, X1, args.calls)
        out["runs"][run.name] = r
        for backend in ("torch", "onnx"):
            d = r.get(backend)
            if not d:
                continue

            def g(key: str, q: str = "p50_us", d: dict = d) -> str:
                v = d.get(key, {}).get(q)
                return "–" if v is None else f"{v:.1f}"

            frac = r["flops"] / (d["model"]["p50_us"] * 1e3) / peak if r["flops"] else 0.0
            print(
                f"| {run.name} | {r['flops']:,} | {backend} | {g('model')} | {g('predict')} | "
                f"{g('predict', 'p99_us')} | {g('step')} | {g('step', 'p99_us')} | "
                f"{100 * frac:.2f} |"
            )
        if "onnx_error" in r:
            print(f"  ({run.name}: ONNX export failed: {r['onnx_error']})")
    for run, r in out["runs"].items():
        if run.startswith("rcen"):
            best = min(r[b]["step"]["p99_us"] for b in ("torch", "onnx") if "step" in r.get(b, {}))
            ok = "meets" if best <= TARGET_STEP_P99_US else "misses"
            print(f"{run}: best step p99 {best:.0f} µs {ok} the {TARGET_STEP_P99_US:.0f} µs target")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
