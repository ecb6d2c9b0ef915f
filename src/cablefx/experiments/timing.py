"""Computing time: batch-1 latency per method, one thread, PyTorch and ONNX Runtime.

Beside the paper's figures (PLSR < 200 µs, MLP 1 ms, CNN 5 ms, bi-LSTM 18 ms, RCEN 34 ms; on
its own hardware, presumably through Python/PyTorch on a GPU machine). ``step`` is the
streaming call of ``CableEffectEstimator`` (Eq. 4 filling, velocities, history, the model).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cablefx.experiments import _common as c
from cablefx.experiments._figures import save_figure
from cablefx.experiments.budget import METHOD_ORDER, in_method_order
from cablefx.experiments.latency import bench_run, peak_gflops

PAPER_US = {
    "rigid": None,
    "plsr0": 200.0,
    "plsr1": 200.0,
    "mlp": 1000.0,
    "cnn": 5000.0,
    "bilstm": 18000.0,
    "rcen": 34000.0,
}
ORDER = METHOD_ORDER  # the paper's order of the methods (budget.py)
#: Columns of the table: one row per timed run; times in µs per batch-1 call.
COLUMNS = [
    "method",
    "p50",
    "p99",
    "torch_model_p50_us",
    "torch_predict_p50_us",
    "onnx_model_p50_us",
    "onnx_predict_p50_us",
    "onnx_step_p50_us",
    "onnx_step_p99_us",
    "flops",
    "peak_fraction_onnx_model",
    "paper_us",
]


def run(ctx: Any) -> dict[str, Any]:
    """Time every trained run of the train stage.

    Parameters
    ----------
    ctx : StageContext
        ``ctx.config``: ``runs`` (run names), ``repeats`` (timed calls per figure).

    Returns
    -------
    dict
        The result.json dict (with table.md/csv and timing.png).
    """
    from cablefx.data.load import load_dataset
    from cablefx.estimator.estimator import read_run_config
    from cablefx.estimator.feature_path import EPISODE_FEATURES
    from cablefx.estimator.features import build_run_xy

    cfg = ctx.config
    calls = int(cfg.get("repeats", 200))
    names = in_method_order(cfg["runs"])
    ds = load_dataset(
        ctx.data_dir,
        seed=ctx.seed,
        features=EPISODE_FEATURES,
    )
    ep = ds.val[0]
    peak = peak_gflops()
    rows, metrics = [], {"single_core_peak_gflops": peak}
    for k, name in enumerate(names):
        ctx.progress(k / len(names), name)
        run_dir = ctx.run_dir(name)
        if not (run_dir / "config.json").is_file():
            continue
        rc = read_run_config(run_dir)
        X, _, _ = build_run_xy(rc, [ep])
        frames = None if rc["model"] == "rigid" else ep["node_pos"][:200][:, rc["node_indices"]]
        r = bench_run(run_dir, frames, X[:1], calls)
        rows.append(_row(name, r, peak))
        t, o = r.get("torch", {}), r.get("onnx", {})
        metrics[f"{name}_step_p99_us_onnx"] = _us(o, "step", "p99_us")
        metrics[f"{name}_step_p99_us_torch"] = _us(t, "step", "p99_us")
        if "onnx_error" in r:
            metrics[f"{name}_onnx_error"] = r["onnx_error"]
    _figure(ctx, rows)
    notes = (
        "µs per batch-1 call on one thread of this CPU. p50/p99 = torch CableEffectEstimator"
        ".step (rigid: model.predict); 'model' = the bare model, 'predict'/'step' = through "
        f"the estimator. peak = one-thread float32 matmul, {peak:.1f} GFLOP/s; "
        "peak_fraction = FLOPs / ONNX model time / peak."
    )
    budget = {"repeats": calls, "threads": 1, "warmup": 20}
    return c.result(
        ctx,
        "Computing time per method (batch 1, one thread)",
        COLUMNS,
        rows,
        metrics,
        budget,
        notes,
    )


def _us(d: dict, key: str, q: str = "p50_us") -> float | None:
    """Percentile ``q`` (µs) of call ``key`` in one path's ``bench_run`` timings, or None."""
    return d.get(key, {}).get(q)


def _row(name: str, r: dict[str, Any], peak: float) -> list[Any]:
    """The :data:`COLUMNS` row of run ``name`` from its ``bench_run`` result ``r``; ``peak``
    is the one-thread float32 matmul rate, GFLOP/s. p50/p99 are torch ``step`` (the bare
    model for a run the estimator does not serve)."""
    t, o = r.get("torch", {}), r.get("onnx", {})
    flops = r["flops"]
    return [
        name,
        _us(t, "step") or _us(t, "model"),
        _us(t, "step", "p99_us") or _us(t, "model", "p99_us"),
        _us(t, "model"),
        _us(t, "predict"),
        _us(o, "model"),
        _us(o, "predict"),
        _us(o, "step"),
        _us(o, "step", "p99_us"),
        flops,
        flops / (_us(o, "model") or _us(t, "model")) / 1e3 / peak if flops else None,
        PAPER_US.get(name),
    ]


def _figure(ctx: Any, rows: list[list[Any]]) -> None:
    plt = c.pyplot()
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.bar(x - 0.27, [r[1] or 0 for r in rows], 0.27, label="ours, torch step p50")
    ax.bar(x, [r[7] or r[5] or 0 for r in rows], 0.27, label="ours, ONNX step p50")
    ax.bar(x + 0.27, [r[11] or 0 for r in rows], 0.27, label="paper")
    ax.set_xticks(x, [r[0] for r in rows])
    ax.set_yscale("log")
    ax.set_ylabel("µs per call")
    ax.set_title("Batch-1 computing time")
    ax.legend(fontsize=8)
    save_figure(fig, ctx.out_dir / "timing.png", 110)
