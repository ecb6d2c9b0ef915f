"""Stand-in stages and a tiny fake results tree for the pipeline and report tests."""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path
from typing import Any

from cablefx.experiments.pipeline import ReproduceBudget, Stage, StageContext
from cablefx.report.stage import run_report


def tiny_png(width: int = 4, height: int = 3) -> bytes:
    """A valid RGB PNG without matplotlib (fast)."""
    raw = b"".join(b"\0" + bytes([200, 80, 40]) * width for _ in range(height))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + tag
            + data
            + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        )

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(raw))
        + (chunk(b"IEND", b""))
    )


class Calls:
    """Records which stand-in stages ran."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.fail: set[str] = set()


def _writer(name: str, calls: Calls, table: dict[str, Any] | None, png: bool):
    def run(ctx: StageContext) -> dict[str, Any] | None:
        calls.names.append(name)
        (ctx.out_dir / "partial.txt").write_text("half")
        if name in calls.fail:
            raise RuntimeError(f"{name} broke")
        for d, p in ctx.inputs.items():
            assert (p / "stage.json").is_file(), f"{name}: input {d} missing"
        (ctx.out_dir / "out.txt").write_text(json.dumps(ctx.config, sort_keys=True))
        if png:
            (ctx.out_dir / "figure.png").write_bytes(tiny_png())
        return table

    return run


TABLE1 = {
    "experiment": "table1",
    "title": "Table 1 (stand-in)",
    "columns": ["representation", "train", "test"],
    "rows": [
        ["OF all", 12.0, 19.0],
        ["RF all", 12.1, 17.0],
        ["RF configured", 13.0, 17.5],
        ["FM configured", 12.0, 17.1],
        ["EFM configured", 11.0, 16.0],
    ],
    "metrics": {"efm_test": 16.0},
}
TABLE3 = {
    "experiment": "table3",
    "columns": ["model", "train", "test"],
    "rows": [["PLSR1", 35.0, 46.0], ["MLP", 15.0, 21.0], ["RCEN", 13.0, 16.0]],
    "metrics": {"rcen_test": 16.0, "plsr1_test": 46.0},
}


def standin_stages(calls: Calls, config: dict[str, dict] | None = None) -> list[Stage]:
    """simulate → configure → train → table1, table3 (+PNG), control (unavailable) → report."""
    cfg = {n: {"v": 1} for n in ("simulate", "configure", "train", "table1", "table3")}
    cfg.update(config or {})
    return [
        Stage("simulate", (), cfg["simulate"], _writer("simulate", calls, None, False)),
        Stage(
            "configure",
            ("simulate",),
            cfg["configure"],
            _writer("configure", calls, {"metrics": {"m": 10}}, False),
        ),
        Stage(
            "train", ("simulate", "configure"), cfg["train"], _writer("train", calls, None, False)
        ),
        Stage(
            "table1",
            ("simulate", "configure"),
            cfg["table1"],
            _writer("table1", calls, TABLE1, True),
        ),
        Stage("table3", ("train",), cfg["table3"], _writer("table3", calls, TABLE3, False)),
        Stage(
            "control",
            ("train",),
            {},
            _writer("control", calls, None, False),
            requires=("cablefx.experiments.not_delivered_yet",),
        ),
        Stage(
            "report",
            ("simulate", "configure", "train", "table1", "table3", "control"),
            {},
            run_report,
            ("cablefx.report",),
        ),
    ]


def budget() -> ReproduceBudget:
    """A small budget for the stand-in runs."""
    return ReproduceBudget(preset="test", n_episodes=2, episode_duration=1.0)


def fake_results(root: Path) -> Path:
    """A tiny finished results tree (with the report), built through the real pipeline."""
    from cablefx.experiments.pipeline import Pipeline

    Pipeline(standin_stages(Calls()), root, budget(), stream=None).run()
    return root
