"""Batch-1 latency of every model on one core: ``predict`` and ``step`` of
``CableEffectEstimator``, PyTorch and ONNX Runtime, p50 / p99, the split into model inference
and estimator overhead, FLOPs and the fraction of this CPU's single-core peak.

Usage::

    python benchmarks/bench_latency.py --runs DIR [--data DATA] [--calls 2000] [--json OUT]
    python benchmarks/bench_latency.py --rcen-channels 16 32 64 --data DATA [--repeat 3]

``--runs`` is a folder of run directories (e.g. ``results/train``) or a list of runs;
``--rcen-channels`` trains scratch RCEN / EFM / m = 10 runs of those widths for one epoch on
``--data`` into a temporary folder (latency does not depend on accuracy) and times them too.
Frames come from the first validation episode of each run's data set (``--data`` overrides the
path stored in the run). Pinned to one core (``os.sched_setaffinity``) and one thread; with
``--repeat R`` every figure is the median over R passes, which damps the bursts of a shared
machine. Columns, µs: ``net`` the inference alone as the estimator calls it, ``predict`` /
``step`` the whole batch-1 call, ``overhead`` = step − net (checks, Eq. 4 bookkeeping,
velocity, encoding).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

TARGET_STEP_P99_US = 500.0  # 1 kHz control tick: estimation must take at most half of it


def _frames(run: Path, data: Path | None) -> tuple[np.ndarray | None, np.ndarray]:
    from cablefx.data.load import load_dataset
    from cablefx.estimator.estimator import read_run_config
    from cablefx.estimator.feature_path import EPISODE_FEATURES
    from cablefx.estimator.features import build_run_xy

    cfg = read_run_config(run)
    ds = load_dataset(data or cfg["data"]["path"], features=EPISODE_FEATURES)
    ep = ds.episode(int(cfg["data"]["val_index"][0]))
    X, _, _ = build_run_xy(cfg, [ep])
    frames = None if cfg["model"] == "rigid" else ep["node_pos"][:200][:, cfg["node_indices"]]
    return frames, X[:1]


def _scratch_rcen(data: Path, channels: list[int], out: Path) -> list[Path]:
    from cablefx.estimator.training import train

    return [
        train(data, out / f"rcen{c}", model="rcen", representation="efm", m=10, channels=c,
              max_epochs=1, progress=False, threads=1, device="cpu")
        for c in channels
    ]  # fmt: skip


def _median(results: list[dict]) -> dict:
    """Element-wise median of nested dicts of numbers (the timing passes of one run)."""
    first = results[0]
    if isinstance(first, dict):
        return {k: _median([r[k] for r in results]) for k in first if all(k in r for r in results)}
    if isinstance(first, (int, float)) and not isinstance(first, bool):
        return float(np.median(results)) if isinstance(first, float) else first
    return first


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print a Markdown table (and JSON with ``--json``)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", nargs="*", default=[], type=Path)
    ap.add_argument("--rcen-channels", nargs="*", default=[], type=int)
    ap.add_argument("--data", type=Path, default=None)
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    if not args.runs and not args.rcen_channels:
        ap.error("give --runs and/or --rcen-channels")
    if args.rcen_channels and args.data is None:
        ap.error("--rcen-channels needs --data")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    import torch

    torch.set_num_threads(1)
    from cablefx.estimator.run_files import is_complete_run
    from cablefx.experiments.latency import bench_run, peak_gflops

    scratch = tempfile.TemporaryDirectory(prefix="cablefx-bench-runs-")
    runs = []
    for r in args.runs:
        runs += [r] if is_complete_run(r) else sorted(p for p in r.iterdir() if is_complete_run(p))
    if args.rcen_channels:
        runs += _scratch_rcen(args.data, args.rcen_channels, Path(scratch.name))
    peak = peak_gflops()
    print(f"single-core peak (1 thread, float32 1024² matmul): {peak:.1f} GFLOP/s")
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    out = {"peak_gflops": peak, "calls": args.calls, "repeat": args.repeat, "runs": {}}
    inputs = {run: _frames(run, args.data) for run in runs}
    passes: dict[Path, list[dict]] = {run: [] for run in runs}
    for _ in range(args.repeat):  # interleaved, so a burst of load hits every run alike
        for run in runs:
            frames, X1 = inputs[run]
            passes[run].append(bench_run(run, frames, X1, args.calls))
    head = (
        "| run | FLOPs | backend | net p50 | net p99 | predict p50 | predict p99 | step p50 | "
        "step p99 | overhead p50 | % peak |"
    )
    print(head + "\n|" + "---|" * 11)
    for run in runs:
        r = _median(passes[run])
        out["runs"][run.name] = r
        for backend in ("torch", "onnx"):
            d = r.get(backend)
            if not d:
                continue

            def g(key: str, q: str = "p50_us", d: dict = d) -> str:
                v = d.get(key, {}).get(q)
                return "–" if v is None else f"{v:.1f}"

            net = d.get("net", d["model"])["p50_us"]
            frac = r["flops"] / (net * 1e3) / peak if r["flops"] else 0.0
            print(
                f"| {run.name} | {r['flops']:,} | {backend} | {g('net')} | {g('net', 'p99_us')} | "
                f"{g('predict')} | {g('predict', 'p99_us')} | {g('step')} | "
                f"{g('step', 'p99_us')} | {g('overhead_us')} | {100 * frac:.2f} |"
                if "overhead_us" in d
                else f"| {run.name} | {r['flops']:,} | {backend} | {g('model')} | "
                f"{g('model', 'p99_us')} | {g('predict')} | {g('predict', 'p99_us')} | "
                f"{g('step')} | {g('step', 'p99_us')} | – | {100 * frac:.2f} |"
            )
        if "onnx_error" in r:
            print(f"  ({run.name}: ONNX export failed: {r['onnx_error']})")
    for run, r in out["runs"].items():
        if run.startswith("rcen"):
            best = min(r[b]["step"]["p99_us"] for b in ("torch", "onnx") if "step" in r.get(b, {}))
            ok = "meets" if best <= TARGET_STEP_P99_US else "misses"
            print(f"{run}: best step p99 {best:.0f} µs {ok} the {TARGET_STEP_P99_US:.0f} µs target")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    scratch.cleanup()
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
