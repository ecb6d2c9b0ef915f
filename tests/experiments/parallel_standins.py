"""Module-level stand-in stages (picklable, unlike closures) for the side-by-side pipeline."""

from __future__ import annotations

import json
import os
import time
from typing import Any

from cablefx.experiments.pipeline import Stage, StageContext


def record(ctx: StageContext) -> dict[str, Any]:
    """Sleep a little and write where and when it ran (pid, start, end, workers)."""
    t0 = time.time()
    ctx.progress(0.5, "half")
    time.sleep(float(ctx.config.get("sleep", 0.0)))
    for d, p in ctx.inputs.items():
        assert (p / "stage.json").is_file(), f"{ctx.name}: input {d} missing"
    info = {"pid": os.getpid(), "t0": t0, "t1": time.time(), "workers": ctx.workers}
    (ctx.out_dir / "ran.json").write_text(json.dumps(info))
    return {"experiment": ctx.name, "columns": ["a"], "rows": [[1]], "metrics": {"a": 1.0}}


def broken(ctx: StageContext) -> None:
    (ctx.out_dir / "partial.txt").write_text("half")
    raise RuntimeError(f"{ctx.name} broke")


def dies(ctx: StageContext) -> None:
    (ctx.out_dir / "partial.txt").write_text("half")
    os._exit(3)


def interrupted(ctx: StageContext) -> None:
    (ctx.out_dir / "partial.txt").write_text("half")
    raise KeyboardInterrupt  # as Ctrl-C, which reaches every process of the terminal


FUNCS = {"record": record, "broken": broken, "dies": dies, "interrupted": interrupted}


def stages(kinds: dict[str, str] | None = None, sleep: float = 0.6) -> list[Stage]:
    """simulate (alone) → configure → a, b (side by side) → c (after both) → timing (alone)."""
    kinds = kinds or {}

    def st(name: str, deps: tuple[str, ...], alone: bool = False) -> Stage:
        fn = FUNCS[kinds.get(name, "record")]
        return Stage(name, deps, {"sleep": sleep if name in "ab" else 0.0}, fn, alone=alone)

    return [
        st("simulate", (), alone=True),
        st("configure", ("simulate",)),
        st("a", ("configure",)),
        st("b", ("configure",)),
        st("c", ("a", "b")),
        st("timing", ("configure",), alone=True),
    ]
