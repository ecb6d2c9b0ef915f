"""The whole positioning benchmark: every controller with and without cable, table and figures.

One call of :func:`run_benchmark` gives one table (Markdown, CSV, JSON) and the Fig. 11 style
plots; see ``docs/drsmc.md``, "Positioning benchmark".
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.config.jsonio import write_json
from cablefx.control import CONTROLLERS
from cablefx.experiments._figures import save_figure
from cablefx.experiments.positioning import Estimator, PositioningBench, PositioningTask, Run

#: Per-controller parameters of the benchmark. The true wrench arrives every tick without noise,
#: so the oracle does not need the low-pass meant for the noisy 10 Hz estimate (with it, the
#: filtered truth lags the swinging cable and the ESO has to make up the difference).
CONTROLLER_PARAMS: dict[str, dict[str, Any]] = {
    "drsmc-oracle": {"wrench_filter": 0.0, "wrench_filter_hold": 0.0},
}
PIN_WIDTH_MM = 1.13
HOLE_WIDTH_MM = 1.18
PIN_PITCH_MM = 4.0  # distance between the plug's two pins (drawing only)
COLUMNS = (
    "controller",
    "cable",
    "target",
    "steady_error_mm",
    "settling_time_s",
    "overshoot_mm",
    "rms_error_mm",
    "rms_move_mm",
    "final_dx_mm",
    "final_dy_mm",
)


@dataclass
class BenchmarkResult:
    """All runs, the table rows, and the cost of the whole benchmark."""

    runs: list[Run]
    rows: list[dict[str, Any]]
    wall_s: float
    cpu_s: float
    config: dict[str, Any] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)


def final_offset_mm(bench: PositioningBench, run: Run, window: float = 0.2) -> np.ndarray:
    """Mean xy offset (2,), mm, of the clamp from the last target over the last ``window`` s."""
    seg = bench.ref.segments[-1]
    tail = (run.t >= seg["t_end"] - window - 1e-12) & (run.t <= seg["t_end"] + 1e-12)
    return (run.pos[tail, :2].mean(axis=0) - seg["target"][:2]) * 1e3


def run_benchmark(
    controllers: Sequence[str] = CONTROLLERS,
    cable_modes: Sequence[bool] = (False, True),
    estimator: Estimator | None = None,
    seed: int = 0,
    task: PositioningTask | None = None,
    log: Callable[[str], None] = print,
    **bench_kw: Any,
) -> BenchmarkResult:
    """Run every controller in ``controllers`` on every scene in ``cable_modes``.

    ``drsmc`` needs ``estimator`` (anything with ``node_indices`` and ``step``, or a factory
    ``f(bench) -> estimator`` called once the cable scene is built); without one it is skipped
    with a note. Returns the runs and one row per (controller, cable, target).
    """
    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown:
        raise ConfigError(f"unknown controller(s) {unknown}; valid: {', '.join(CONTROLLERS)}")
    task = task or PositioningTask()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    runs, rows = [], []
    nodes = getattr(estimator, "node_indices", None) if hasattr(estimator, "step") else None
    for cable in cable_modes:
        bench = PositioningBench(task, cable=cable, feature_nodes=nodes, **bench_kw)
        if cable and estimator is not None and not hasattr(estimator, "step"):
            estimator = estimator(bench)  # a factory that needs the settled scene
        for name in controllers:
            if name == "drsmc" and estimator is None:
                log("note: skipping drsmc (no estimator: pass --run RUN or --estimator static)")
                continue
            params = dict(CONTROLLER_PARAMS.get(name, {}))
            if name == "drsmc":
                # The feedforward's low-pass while moving: one camera frame.
                params.setdefault("wrench_filter", 1.0 / bench.source.rate)
            run = bench.run(name, estimator=estimator, seed=seed, **params)
            run.final_xy_mm = final_offset_mm(bench, run)  # type: ignore[attr-defined]
            runs.append(run)
            for m in run.metrics:
                last = m["target"] == len(task.targets)
                rows.append(
                    {
                        "controller": name,
                        "cable": cable,
                        **{k: v for k, v in m.items() if k != "max_abs_tau_ratio"},
                        "final_dx_mm": float(run.final_xy_mm[0]) if last else float("nan"),
                        "final_dy_mm": float(run.final_xy_mm[1]) if last else float("nan"),
                    }
                )
            steady = ", ".join(f"{m['steady_error_mm']:.4f}" for m in run.metrics)
            log(
                f"{name:14s} cable={'yes' if cable else 'no ':3s} steady [mm] {steady}  "
                f"({run.wall_s:.1f} s wall, {run.cpu_s:.1f} s CPU)"
            )
        ref_bench = bench
    config = {
        "task": asdict(task),
        "seed": seed,
        "controllers": list(controllers),
        "controller_params": {
            **CONTROLLER_PARAMS,
            "drsmc": {"wrench_filter": 1.0 / ref_bench.source.rate},
        },
        "measurement": ref_bench.source.describe(),
        "estimator": getattr(estimator, "description", type(estimator).__name__)
        if estimator is not None
        else None,
        "segments": [
            {k: np.asarray(v).tolist() for k, v in s.items()} for s in ref_bench.ref.segments
        ],
    }
    return BenchmarkResult(
        runs, rows, time.perf_counter() - wall0, time.process_time() - cpu0, config
    )


NOTES = (
    "steady error = mean distance to the target over the last 0.2 s of each hold; "
    "rms_move = RMS distance to the reference from the move's start to 0.5 s after arrival; "
    "overshoot = largest excursion past the target along the move; settling = time after "
    "arrival until the error stays within 0.1 mm."
)


def headline_metrics(rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Means over the targets per controller and cable setting, and the ratios the claims use.

    Keys ``{controller}[_nocable]_{error,rms_move,overshoot,settling}_{mm,s}`` (``-`` becomes
    ``_``; settling averages the targets that settled), and with the cable
    ``feedforward_gain_rms_move`` / ``feedforward_gain_overshoot`` (drsmc-nomodel over drsmc:
    > 1 when the learned feedforward helps during the moves) and ``pid_over_drsmc`` (PID's
    steady error over DRSMC's).
    """
    cols = {
        "error_mm": "steady_error_mm",
        "rms_move_mm": "rms_move_mm",
        "overshoot_mm": "overshoot_mm",
        "settling_s": "settling_time_s",
    }
    out: dict[str, float] = {}
    groups: dict[tuple[str, bool], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["controller"], bool(r["cable"])), []).append(r)
    for (name, cable), rs in groups.items():
        stem = f"{name.replace('-', '_')}{'' if cable else '_nocable'}"
        for key, col in cols.items():
            v = np.array([float(r[col]) for r in rs])
            out[f"{stem}_{key}"] = float(np.nanmean(v)) if np.isfinite(v).any() else float("nan")
    for key in ("rms_move", "overshoot"):
        a, b = out.get(f"drsmc_nomodel_{key}_mm"), out.get(f"drsmc_{key}_mm")
        if a is not None and b is not None and b > 0:
            out[f"feedforward_gain_{key}"] = a / b
    if out.get("drsmc_error_mm", 0) > 0 and "pid_error_mm" in out:
        out["pid_over_drsmc"] = out["pid_error_mm"] / out["drsmc_error_mm"]
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "–" if not np.isfinite(v) else f"{v:.4g}" if abs(v) >= 1e-4 or v == 0 else f"{v:.1e}"
    return str(v)


def write_table(result: BenchmarkResult, out: Path) -> list[Path]:
    """``positioning.md``, ``.csv`` and ``.json`` in ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / "positioning.md"
    lines = [
        "| " + " | ".join(COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
        *("| " + " | ".join(_fmt(r[c]) for c in COLUMNS) + " |" for r in result.rows),
        "",
        f"Whole benchmark: {result.wall_s:.1f} s wall, {result.cpu_s:.1f} s CPU. {NOTES} "
        "– : never settled.",
    ]
    md.write_text("\n".join(lines) + "\n")
    path_csv = out / "positioning.csv"
    with path_csv.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows({c: r[c] for c in COLUMNS} for r in result.rows)
    path_json = out / "positioning.json"
    # NaN (a controller that never settles) becomes null: the one JSON writer's rule.
    doc = {"rows": result.rows, "wall_s": result.wall_s, "cpu_s": result.cpu_s, **result.config}
    write_json(path_json, doc, sort_keys=False)
    return [md, path_csv, path_json]


def plot_errors(result: BenchmarkResult, path: Path) -> Path:
    """Clamp tracking error over time, one panel per controller, log scale (Fig. 11, top)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r.controller for r in result.runs))
    fig, axes = plt.subplots(
        len(names), 1, figsize=(9, 2.2 * len(names)), sharex=True, squeeze=False
    )
    for ax, name in zip(axes[:, 0], names, strict=True):
        for run in (r for r in result.runs if r.controller == name):
            ax.semilogy(
                run.t,
                np.maximum(run.error_mm, 1e-6),
                lw=0.8,
                label="with cable" if run.cable else "no cable",
            )
        for seg in result.config.get("segments", []):
            ax.axvline(seg["t_move"], color="0.7", lw=0.5)
            ax.axvline(seg["t_arrive"], color="0.7", lw=0.5, ls="--")
        ax.axhline(0.01, color="k", lw=0.5, ls=":")
        ax.set_ylim(1e-6, 1e2)
        ax.set_ylabel("error [mm]")
        ax.set_title(name, fontsize=9, loc="left")
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]  (solid grey: move starts, dashed: arrives; dotted: 0.01 mm)")
    save_figure(fig, path, 120)
    return path


def plot_plug(result: BenchmarkResult, path: Path) -> Path:
    """Top view of the plug's pins over the socket holes at the final target (Fig. 11, bottom).

    True scale in mm: pins 1.13 mm wide over holes 1.18 mm wide, offset by the final xy
    positioning error of each controller with the cable.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    runs = [r for r in result.runs if r.cable] or result.runs
    fig, axes = plt.subplots(1, len(runs), figsize=(3.2 * len(runs), 3.4), squeeze=False)
    for ax, run in zip(axes[0], runs, strict=True):
        dx, dy = run.final_xy_mm  # type: ignore[attr-defined]
        ax.add_patch(Rectangle((-4.5, -2.5), 9, 5, color="#7fbf7f"))
        for cx in (-PIN_PITCH_MM / 2, PIN_PITCH_MM / 2):
            h, p = HOLE_WIDTH_MM / 2, PIN_WIDTH_MM / 2
            ax.add_patch(Rectangle((cx - h, -h), 2 * h, 2 * h, color="#d62728"))
            ax.add_patch(
                Rectangle((cx - p + dx, -p + dy), 2 * p, 2 * p, color="#1f77b4", alpha=0.85)
            )
        ax.set_xlim(-4.5, 4.5)
        ax.set_ylim(-2.5, 2.5)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm] (true scale)")
        ax.set_title(
            f"{run.controller}{'' if run.cable else ' (no cable)'}\noffset ({dx:.4f}, {dy:.4f}) mm",
            fontsize=8,
        )
    fig.suptitle(
        "pins 1.13 mm (blue) over socket holes 1.18 mm (red): 0.025 mm clearance per side",
        fontsize=8,
    )
    save_figure(fig, path, 120)
    return path


def write_all(result: BenchmarkResult, out: Path) -> list[Path]:
    """Table files and both figures in ``out``."""
    files = write_table(result, out)
    files.append(plot_errors(result, out / "positioning_error.png"))
    files.append(plot_plug(result, out / "positioning_plug.png"))
    result.files = files
    return files
