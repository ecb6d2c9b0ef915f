"""Batch-1 latency, FLOP counts and the single-core peak: the timing stage and the benchmark.

Everything runs on one thread (torch intra-op threads = 1, ONNX Runtime one intra-op thread),
the real-time setting. FLOPs count multiply-adds as 2 FLOPs, over Conv2d, Linear and LSTM
layers (batch norm, activations and the standardisation are left out: they are O(activations),
small beside the matmuls); for the affine models (rigid, PLSR) 2·D·6.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def percentiles(times_s: list[float]) -> dict[str, float]:
    """p50 / p99 / mean in µs of a list of call durations in seconds."""
    us = np.asarray(times_s) * 1e6
    return {
        "p50_us": float(np.percentile(us, 50)),
        "p99_us": float(np.percentile(us, 99)),
        "mean_us": float(us.mean()),
        "n_calls": int(len(us)),
    }


def time_calls(fn: Callable[[int], Any], calls: int, warmup: int = 20) -> dict[str, float]:
    """Time ``fn(i)`` ``calls`` times after ``warmup`` untimed calls."""
    times = []
    for i in range(calls + warmup):
        t0 = time.perf_counter()
        fn(i)
        if i >= warmup:
            times.append(time.perf_counter() - t0)
    return percentiles(times)


def peak_gflops(n: int = 1024, repeats: int = 10) -> float:
    """Single-thread float32 matmul throughput (GFLOP/s), best of ``repeats``: the CPU's
    practical one-core peak."""
    import torch

    prev = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        a, b = torch.randn(n, n), torch.randn(n, n)
        torch.mm(a, b)
        best = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            torch.mm(a, b)
            best = min(best, time.perf_counter() - t0)
    finally:
        torch.set_num_threads(prev)
    return 2 * n**3 / best / 1e9


def count_flops(model: Any, x: np.ndarray) -> int:
    """FLOPs of one batch-1 forward pass of a cablefx model on sample ``x`` (1, *shape)."""
    if hasattr(model, "affine"):
        W, _ = model.affine()
        return int(2 * np.asarray(W).size)
    if not hasattr(model, "export_module"):
        return 0
    import torch
    from torch import nn

    total = [0]

    def conv(m: nn.Conv2d, inp: Any, out: torch.Tensor) -> None:
        k = m.kernel_size[0] * m.kernel_size[1] * (m.in_channels // m.groups)
        total[0] += 2 * k * out.numel()

    def lin(m: nn.Linear, inp: Any, out: torch.Tensor) -> None:
        total[0] += 2 * m.in_features * out.numel()

    def lstm(m: nn.LSTM, inp: Any, out: Any) -> None:
        steps = inp[0].shape[1] if m.batch_first else inp[0].shape[0]
        dirs = 2 if m.bidirectional else 1
        for layer in range(m.num_layers):
            d_in = m.input_size if layer == 0 else m.hidden_size * dirs
            total[0] += dirs * steps * 2 * 4 * m.hidden_size * (d_in + m.hidden_size)

    net = model.export_module()
    hooks = []
    for mod in net.modules():
        if isinstance(mod, nn.Conv2d):
            hooks.append(mod.register_forward_hook(conv))
        elif isinstance(mod, nn.Linear):
            hooks.append(mod.register_forward_hook(lin))
        elif isinstance(mod, nn.LSTM):
            hooks.append(mod.register_forward_hook(lstm))
    try:
        with torch.no_grad():
            net.eval()
            net(torch.as_tensor(np.asarray(x[:1], dtype=np.float32)))
    finally:
        for h in hooks:
            h.remove()
    return int(total[0])


def bench_run(
    run_dir: Path,
    frames: np.ndarray | None,
    sample_X: np.ndarray,
    calls: int = 500,
    onnx: bool = True,
) -> dict[str, Any]:
    """Batch-1 latency of one run: the bare model, ``model.predict`` and, where the estimator
    serves the model, ``CableEffectEstimator.predict`` and ``step``; torch and ONNX Runtime.

    ``net`` is the inference alone as the estimator runs it (torch: the module on a fixed
    tensor under ``inference_mode``; ONNX Runtime: one ``run_with_iobinding`` on fixed
    buffers), so ``step − net`` is the estimator's own overhead (checks, Eq. 4 bookkeeping,
    velocity, encoding, output conversion).

    Parameters
    ----------
    run_dir : Path
        A finished run (left untouched: ONNX is exported into a temporary copy).
    frames : ndarray, shape (K, m, 3), or None
        Consecutive feature-point frames (m) for the estimator; None for ``rigid``.
    sample_X : ndarray, shape (1, *input_shape)
        One encoded sample for the model-level timing.
    calls : int
        Timed calls per figure.
    onnx : bool
        Also time ONNX Runtime.

    Returns
    -------
    dict
        ``{"torch": {"net", "model", "predict", "step", "overhead_us"}, "onnx": {...},
        "flops": int, "onnx_error": str (if export failed)}``; each timing is
        :func:`percentiles`' dict, ``overhead_us`` the p50 / p99 of ``step`` minus those of
        ``net``.
    """
    import torch

    import cablefx.models as models
    from cablefx.estimator.estimator import CableEffectEstimator

    prev = torch.get_num_threads()
    torch.set_num_threads(1)
    out: dict[str, Any] = {}
    tmp = Path(tempfile.mkdtemp(prefix="cablefx-bench-"))
    try:
        model = models.load(Path(run_dir) / "model")
        out["flops"] = count_flops(model, sample_X)
        X1 = np.asarray(sample_X[:1], dtype=np.float64)
        X32 = np.ascontiguousarray(X1, dtype=np.float32)
        out["torch"] = {"model": time_calls(lambda i: model.predict(X1), calls)}
        if hasattr(model, "export_module"):
            module, xt = model.export_module(), torch.from_numpy(X32)

            def bare(i: int) -> None:
                with torch.inference_mode():
                    module(xt)

            out["torch"]["net"] = time_calls(bare, calls)
        backends = {"torch": False}
        if onnx:
            run_copy = tmp / "run"
            shutil.copytree(run_dir, run_copy, ignore=shutil.ignore_patterns("model.onnx"))
            try:
                from cablefx.estimator.export import export_run_onnx
                from cablefx.models.onnx_export import BoundSession, onnx_session

                path, _ = export_run_onnx(run_copy)
                sess = onnx_session(path, threads=1)
                bound = BoundSession(sess, X32.copy())
                out["onnx"] = {
                    "model": time_calls(lambda i: sess.run(None, {"features": X32}), calls),
                    "net": time_calls(lambda i: bound.run(), calls),
                }
                backends["onnx"] = True
            except Exception as exc:  # reported, not fatal: the torch figures still stand
                out["onnx_error"] = f"{type(exc).__name__}: {exc}"
        if frames is not None:
            for name, use_onnx in backends.items():
                src = tmp / "run" if use_onnx else Path(run_dir)
                est = CableEffectEstimator.load(src, onnx=use_onnx, threads=1)
                vel = np.zeros_like(frames[0])
                k = len(frames)
                d = out[name]
                # A twist run's step needs the twist, a tool-axis run the orientation (and,
                # with velocities given, the twist); their values do not change the cost.
                ax = est.tool_axis
                tw = None if est.gripper_velocity == "difference" and not ax else np.zeros(6)
                o = np.array([1.0, 0.0, 0.0, 0.0]) if ax else None
                kw = {"twist": tw, "orientation": o}
                d["predict"] = time_calls(
                    lambda i, e=est, v=vel, n=k, kw=kw: e.predict(frames[i % n], v, **kw), calls
                )
                est.reset()
                d["step"] = time_calls(
                    lambda i, e=est, n=k, kw=kw: e.step(i * e.dt, frames[i % n], **kw), calls
                )
                if "net" in d:
                    d["overhead_us"] = {q: d["step"][q] - d["net"][q] for q in ("p50_us", "p99_us")}
    finally:
        torch.set_num_threads(prev)
        shutil.rmtree(tmp, ignore_errors=True)
    return out
