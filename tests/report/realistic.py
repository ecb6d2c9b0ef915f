"""A realistic results tree (the quick preset's shape) laid out from docs/results_snapshot.json.

Every stage gets ``stage.json``, ``result.json`` (with the column names the experiments write:
see ``cablefx/experiments/*.py``), ``table.csv`` and a PNG where the real stage makes one. The
numbers are the snapshot's metrics; table cells the snapshot does not hold are derived from them
so that the rows stay consistent (used only to render and check the report, never as results).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from standins import tiny_png

from cablefx.experiments import camera, control_report, fig9, table1, table2, table3, timing

SNAPSHOT = Path(__file__).parents[2] / "docs" / "results_snapshot.json"
NAN = float("nan")


def _m(stage: str) -> dict[str, float]:
    return json.loads(SNAPSHOT.read_text())["stages"][stage].get("metrics", {})


def _tables() -> dict[str, dict[str, Any]]:
    t1, t2, t3 = _m("table1"), _m("table2"), _m("table3")
    ctrl = _m("control")
    reps = [
        ("OF all", 51, "of_all"),
        ("RF all", 51, "rf_all"),
        ("RF configured", 10, "rf_configured"),
        ("FM configured", 10, "fm_configured"),
        ("EFM configured", 10, "efm_configured"),
    ]
    table1_rows = [
        [
            lab,
            n,
            "6x1x51" if n == 51 else "6x3x3",
            0.8 * t1[f"{k}_val_loss"],
            t1[f"{k}_val_loss"],
            0.3,
            0.34,
            0.05,
            0.06,
            5,
            60.2,
        ]
        for lab, n, k in reps
    ]
    sig = [0.0, 0.1, 0.2, 0.333, 0.5, 1.0, 2.0, 5.0]
    table2_rows = [
        [
            s,
            None if s == 0 else 20 * __import__("math").log10(38.0 / s),
            0.8 * v,
            v,
            0.3 + v,
            0.06,
            0.045,
            0.04,
            5,
            21.0,
        ]
        for s in sig
        for v in [t2[f"val_loss_sigma_{s:g}mm"]]
    ]
    table3_rows = []
    for s in (0.0, 5.0):
        for n in table3.ORDER:
            f = t3.get(f"{n}_clean_mean_force_error", 1.0) * (1.0 if s == 0 else 1.3)
            table3_rows.append(
                [
                    table3.LABELS[n],
                    s,
                    "efm",
                    32 if n == "plsr0" else 10,
                    f / 6,
                    f / 5,
                    0.9 * f,
                    f,
                    f / 7,
                    f / 6.7,
                    f / 5.5,
                    "train" if s == 0 else "train_noisy",
                    12.0,
                ]
            )
    control = []
    for name, key in (
        ("pid", "pid"),
        ("drsmc", "drsmc"),
        ("drsmc-nomodel", "drsmc_nomodel"),
        ("drsmc-oracle", "drsmc_oracle"),
    ):
        for cable in (True, False):
            e = ctrl.get(f"{key}{'' if cable else '_nocable'}_error_mm", 1e-3)
            for target in (0, 1, 2):
                settle = NAN if name == "pid" and cable else 0.41
                rms_move = ctrl.get(f"{key}{'' if cable else '_nocable'}_rms_move_mm", 0.5)
                control.append([name, cable, target, e, settle, 0.2, 1.1, rms_move, e / 2, e / 2])
    return {
        "table1": {
            "columns": list(table1.COLUMNS),
            "rows": table1_rows,
        },
        "table2": {
            "columns": list(table2.COLUMNS),
            "rows": table2_rows,
        },
        "table3": {
            "columns": list(table3.COLUMNS),
            "rows": table3_rows,
        },
        "control": {
            "columns": list(control_report.COLUMNS),
            "rows": control,
        },
    }


def _more() -> dict[str, dict[str, Any]]:
    f8, f9, tm, cam, tr, sim = (
        _m(s) for s in ("fig8", "fig9", "timing", "camera", "train", "simulate")
    )
    paper8 = {
        "mean_force_error": 0.503,
        "max_force_error": 1.272,
        "mean_torque_error": 0.087,
        "max_torque_error": 0.284,
    }
    fig9_rows = [
        [
            v,
            f"{v - 0.05:.2f}-{v + 0.05:.2f}",
            400,
            0.2 + v / 3,
            0.1,
            0.04 + v / 30,
            0.02,
            0.03 + v / 20,
            0.03 + v / 30,
            0.97 - v / 20,
            0.97 - v / 30,
        ]
        for v in (0.05, 0.15, 0.25, 0.4, 0.6, f9["top_bin_mean_speed"])
    ]
    timing_rows = [
        [
            n,
            tm.get(f"{n}_step_p99_us_torch", 700.0) * 0.6,
            tm.get(f"{n}_step_p99_us_torch", 700.0),
            40.0,
            60.0,
            20.0,
            30.0,
            tm.get(f"{n}_step_p99_us_onnx", 500.0) * 0.6,
            tm.get(f"{n}_step_p99_us_onnx", 500.0),
            2.4e5,
            0.02,
            paper,
        ]
        for n, paper in (
            ("plsr0", 200.0),
            ("plsr1", 200.0),
            ("mlp", 1000.0),
            ("cnn", 5000.0),
            ("rigid", None),
        )
    ]
    camera_rows = [
        [
            s,
            s * 0.95,
            s * 1.1,
            30,
            cam["missing_rate_0p1"] * s * 10,
            cam["error_mean_mm_0p1"] * (1 + s),
            cam["error_p95_mm_0p1"] * (1 + s),
            0.5,
            cam["rcen_force_truth_0p1"],
            cam["rcen_force_camera_0p1"] * (1 + s),
            cam.get("rcen_force_tracked_0p1", cam["rcen_force_camera_0p1"]) * (1 + s / 2),
            0.02,
            0.05,
            0.03,
        ]
        for s in (0.1, 0.25, 0.5, 1.0)
    ]
    runs = ["rigid", "plsr0", "plsr1", "mlp", "cnn", "bilstm", "rcen"]
    train = [
        [
            r,
            r,
            "efm",
            10,
            30 if r == "rcen" else 5,
            1,
            30.0,
            0.1,
            0.45 + 0.1 * k,
            0.06 + 0.01 * k,
            0.05,
            0.04,
        ]
        for k, r in enumerate(runs)
    ]
    train[0][8] = tr["rigid_force_mae_N"]
    return {
        "fig8": {
            "columns": ["metric", "ours", "paper"],
            "rows": [[k, v, paper8.get(k)] for k, v in f8.items() if k != "episode"],
        },
        "fig9": {
            "columns": list(fig9.COLUMNS),
            "rows": fig9_rows,
        },
        "timing": {
            "columns": list(timing.COLUMNS),
            "rows": timing_rows,
        },
        "camera": {
            "columns": list(camera.COLUMNS),
            "rows": camera_rows,
        },
        "train": {
            "columns": [
                "run",
                "model",
                "representation",
                "m",
                "max_epochs",
                "n_runs",
                "train_wall_s",
                "loss",
                "force_mae_N",
                "torque_mae_Nm",
                "force_error_ratio",
                "torque_error_ratio",
            ],
            "rows": train,
        },
        "simulate": {"columns": ["quantity", "value"], "rows": [[k, v] for k, v in sim.items()]},
        "configure": {
            "columns": ["quantity", "value"],
            "rows": [[k, v] for k, v in _m("configure").items()],
        },
    }


PNG = {
    "table1": "table1.png",
    "table2": "table2.png",
    "table3": "fig6.png",
    "fig8": "fig8.png",
    "fig9": "fig9.png",
    "timing": "timing.png",
    "control": "positioning.png",
    "camera": "camera.png",
}


def _chart(path: Path, name: str, t: dict[str, Any]) -> None:
    """A matplotlib line of the table's first numeric result column (for screenshots)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    numeric = [
        i
        for i in range(1, len(t["columns"]))
        if all(isinstance(r[i], (int, float)) and not isinstance(r[i], bool) for r in t["rows"])
    ]
    prefer = [i for i in numeric if "test" in t["columns"][i] or "error" in t["columns"][i]]
    col = (prefer or numeric)[0]
    fig, ax = plt.subplots(figsize=(6.4, 3.0), dpi=100)
    ax.plot([r[col] for r in t["rows"]], "o-")
    ax.set_title(f"{name}: {t['columns'][col]} (stand-in figure)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def realistic_results(root: Path, charts: bool = False) -> Path:
    """Lay out the tree under ``root`` (returned); the report is not built.

    ``charts`` draws each stage's PNG with matplotlib (for screenshots) instead of a flat
    640 × 320 px image (fast, for tests).
    """
    snap = json.loads(SNAPSHOT.read_text())
    tables = {**_tables(), **_more()}
    root.mkdir(parents=True, exist_ok=True)
    (root / "budget.json").write_text(json.dumps({"preset": snap["preset"]}))
    for name, entry in snap["stages"].items():
        d = root / name
        d.mkdir()
        t = tables.get(name, {"columns": [], "rows": []})
        res = {
            "experiment": name,
            "title": name,
            "metrics": entry.get("metrics", {}),
            "notes": f"stand-in for {name}",
            "budget": {"threads": 1},
            **t,
        }
        if name in PNG:
            if charts:
                _chart(d / PNG[name], name, t)
            else:
                (d / PNG[name]).write_bytes(tiny_png(640, 320))
            res["figures"] = [PNG[name]]
        (d / "result.json").write_text(json.dumps(res, indent=1))
        with open(d / "table.csv", "w", newline="") as fh:
            csv.writer(fh).writerows([t["columns"], *t["rows"]])
        (d / "stage.json").write_text(
            json.dumps(
                {
                    "stage": name,
                    "status": entry["status"],
                    "wall_seconds": entry.get("wall_seconds"),
                    "seed": 0,
                    "finished_at": "2026-12-16T12:00:00+0000",
                    "config": {"preset": "quick"},
                    "hash": "0" * 40,
                    "versions": {"python": "3.12", "numpy": "2.3", "torch": "2.13.0"},
                }
            )
        )
    return root
