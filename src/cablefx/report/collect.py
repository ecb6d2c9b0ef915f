"""Read a results tree generically: per stage its stage.json, result.json, tables and figures.

The contract (docs/design.md, "Results folder"): ``results/<stage>/stage.json`` always; a finished
experiment also leaves ``result.json`` (``title``, ``columns`` + ``rows`` and/or ``metrics``,
optional ``figures``, ``notes``, ``budget``), optionally ``table.md`` / ``table.csv`` and PNGs.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cablefx.experiments.pipeline import STAGE_ORDER


@dataclass
class Table:
    """A table to show: column names and rows of cells (numbers or text)."""

    columns: list[str]
    rows: list[list[Any]]
    caption: str = ""


@dataclass
class StageView:
    """Everything the report shows of one stage."""

    name: str
    record: dict[str, Any]
    result: dict[str, Any] | None = None
    tables: list[Table] = field(default_factory=list)
    images: list[Path] = field(default_factory=list)

    @property
    def status(self) -> str:
        """done, reused, unavailable, blocked, failed, interrupted or missing."""
        return str(self.record.get("status", "missing"))

    @property
    def ok(self) -> bool:
        """True when the stage produced valid outputs."""
        return self.status in ("done", "reused")


def _json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def parse_md_table(text: str) -> Table | None:
    """The first pipe table of a Markdown text, or None."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip().startswith("|")]
    if len(lines) < 2:
        return None

    def cells(ln: str) -> list[str]:
        return [c.strip() for c in ln.strip("|").split("|")]

    body = [cells(ln) for ln in lines[2:] if not set(ln) <= set("|-: ")]
    return Table(cells(lines[0]), body)


def _tables(folder: Path, result: dict[str, Any] | None) -> list[Table]:
    if result and result.get("columns") and result.get("rows") is not None:
        return [Table(list(result["columns"]), [list(r) for r in result["rows"]])]
    if (folder / "table.csv").is_file():
        with open(folder / "table.csv", newline="") as fh:
            rows = list(csv.reader(fh))
        if rows:
            return [Table(rows[0], rows[1:])]
    if (folder / "table.md").is_file():
        t = parse_md_table((folder / "table.md").read_text())
        if t:
            return [t]
    return []


def collect(
    results_dir: str | Path, records: dict[str, dict[str, Any]] | None = None
) -> list[StageView]:
    """One view per stage folder (pipeline order first, then any other), report excluded.

    Parameters
    ----------
    results_dir : path
    records : dict, optional
        This run's records (override the stage.json status, e.g. ``failed`` or ``blocked``,
        which leave no folder).
    """
    root = Path(results_dir)
    records = records or {}
    pipeline = _json(root / "pipeline.json") or {}
    names = [n for n in STAGE_ORDER if n != "report"]
    names += (
        sorted(
            p.name
            for p in root.iterdir()
            if p.is_dir()
            and not p.name.startswith(".")
            and p.name not in STAGE_ORDER
            and (p / "stage.json").is_file()
        )
        if root.is_dir()
        else []
    )
    views = []
    for name in names:
        folder = root / name
        rec = dict(_json(folder / "stage.json") or {})
        logged = (pipeline.get("stages") or {}).get(name) or {}
        live = records.get(name) or {}
        for src in (logged, live):  # later sources win: this run's record is the truth
            for k in ("status", "reason"):
                if src.get(k) is not None:
                    rec[k] = src[k]
        if not rec:
            rec = {"status": "missing", "reason": "not run"}
        view = StageView(name, rec)
        if view.ok:
            view.result = _json(folder / "result.json")
            view.tables = _tables(folder, view.result)
            figs = (view.result or {}).get("figures")
            pngs = [folder / f for f in figs] if figs else sorted(folder.rglob("*.png"))
            view.images = [p for p in pngs if p.is_file()]
        views.append(view)
    return views
