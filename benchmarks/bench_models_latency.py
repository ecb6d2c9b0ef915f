"""Batch-1 CPU latency of every model, one thread: PyTorch and ONNX Runtime, p50 / p99.

    python benchmarks/bench_models_latency.py [--iters 2000] [--markdown]

Input shapes follow the paper's pairing for 10 configured feature points: RF (54 values,
or 9 points × 6 channels) for the MLP, bi-LSTM and PLSR, the 3×3 FM and the 9×9 EFM for
the CNN and RCEN, a 3×3 rotation for the rigid baseline. The weights are those of a
one-epoch fit on random data: latency does not depend on their values.

Columns: ``predict`` is ``model.predict`` (input checks included), ``net`` the bare
torch module under ``inference_mode``, ``ort`` an ONNX Runtime session of the exported
graph (one intra-op thread). This is the quick look; the full benchmark (``step``, FLOPs,
ratio to peak) comes with the estimator.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

import cablefx.models as M
from cablefx.models.onnx_export import INPUT_NAME, onnx_session

CASES: list[tuple[str, tuple[int, ...], dict]] = [
    ("rigid", (3, 3), {}),
    ("plsr", (54,), {}),
    ("mlp", (54,), {}),
    ("cnn", (6, 3, 3), {}),
    ("cnn", (6, 9, 9), {}),
    ("bilstm", (9, 6), {}),
    ("rcen", (6, 3, 3), {}),
    ("rcen", (6, 9, 9), {}),
    # The widths the real-time budget is traded against (the default is 64).
    ("rcen", (6, 9, 9), {"channels": 16}),
    ("rcen", (6, 9, 9), {"channels": 32}),
]


def _percentiles(fn, iters: int) -> tuple[float, float]:
    for _ in range(min(100, iters)):
        fn()
    t = np.empty(iters)
    for i in range(iters):
        t0 = time.perf_counter_ns()
        fn()
        t[i] = time.perf_counter_ns() - t0
    p50, p99 = np.percentile(t, [50, 99]) / 1e3
    return float(p50), float(p99)


def _fitted(name: str, shape: tuple[int, ...], extra: dict):
    rng = np.random.default_rng(0)
    n = 64
    if name == "rigid":
        from scipy.spatial.transform import Rotation

        X = Rotation.random(n, random_state=0).as_matrix()
    else:
        X = rng.normal(size=(n, *shape))
    y = rng.normal(size=(n, 6))
    params = {} if name in ("rigid", "plsr") else {"max_epochs": 1, "progress": False, **extra}
    if name in M.available()[2:]:
        params["device"] = "cpu"
    return M.make(name, **params).fit(X, y), X[:1]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iters", type=int, default=2000)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, shape, extra in CASES:
            model, x1 = _fitted(name, shape, extra)
            label = name + "".join(f" {k}={v}" for k, v in extra.items())
            onnx_path = M.export_onnx(model, Path(tmp) / f"{name}.onnx", x1)
            sess = onnx_session(onnx_path, threads=1)
            x32 = x1.astype(np.float32)
            pred = _percentiles(lambda m=model, x=x1: m.predict(x), args.iters)
            ort = _percentiles(lambda s=sess, x=x32: s.run(None, {INPUT_NAME: x}), args.iters)
            if hasattr(model, "export_module"):
                mod, xt = model.export_module(), torch.from_numpy(x32)

                def bare(mod=mod, xt=xt):
                    with torch.inference_mode():
                        mod(xt)

                net = _percentiles(bare, args.iters)
                n_par, n_lay = model.n_parameters_, model.n_parameter_layers_
            else:
                n_par = model.n_parameters_
                net, n_lay = (float("nan"),) * 2, 1
            rows.append((label, shape, n_par, n_lay, pred, net, ort))
    print(f"torch {torch.__version__}, 1 thread, batch 1, {args.iters} calls; times in µs")
    print(
        "| model | input | params | param layers | predict p50 / p99 | net p50 / p99"
        " | ORT p50 / p99 |"
    )
    print("|---|---|---:|---:|---:|---:|---:|")
    for name, shape, n_par, n_lay, pred, net, ort in rows:
        cells = [f"{a:.0f} / {b:.0f}" if a == a else "–" for a, b in (pred, net, ort)]
        print(
            f"| {name} | {'×'.join(map(str, shape))} | {n_par:,} | {n_lay} | "
            + " | ".join(cells)
            + " |"
        )


if __name__ == "__main__":
    main()
