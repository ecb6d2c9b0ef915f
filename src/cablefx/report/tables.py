"""A stage's table as the reader sees it: labelled columns with units, rounded text cells and,
where the paper has the same quantity, the paper's value and the ratio in the same row.

Generic: a stage the report does not know (a new experiment) is shown with its own columns,
units guessed from their names (:func:`cablefx.report.fmt.column_unit`), and no paper columns.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from cablefx.report.collect import StageView, Table
from cablefx.report.fmt import MISSING, column_label, column_unit, fmt_value, to_number
from cablefx.report.paper import PAPER, PAPER_SCALARS

NO_PAPER = "not reported"
NO_RATIO = "n/a"


@dataclass
class Shown:
    """A table ready to print: ``columns`` are (label, unit); every cell is non-empty text."""

    columns: list[tuple[str, str]]
    rows: list[list[str]]
    caption: str = ""
    notes: list[str] = field(default_factory=list)


def _norm(x: Any) -> str:
    return re.sub(r"[^a-z0-9.]", "", str(x).lower())


@dataclass(frozen=True)
class PaperJoin:
    """How a stage's rows meet the paper's table: a key per row on each side, and which column
    of ours compares with which of the paper's."""

    ours_col: str
    paper_col: str
    ours_key: Callable[[list[Any], list[str]], Any]
    paper_key: Callable[[list[Any]], Any]


def _rep_key(label: Any) -> str:
    s = str(label).lower()
    return s.split()[0] + ("all" if " all" in s else "configured")


def _method_key(label: Any) -> str:
    s = _norm(label).replace("-", "")
    return "plsr1" if s == "plsr" else s


def _float_key(x: Any) -> float | None:
    v = to_number(x)
    return None if v is None else round(v, 6)


def _clean_only(row: list[Any], cols: list[str]) -> Any:
    if "noise" in cols and (to_number(row[cols.index("noise")]) or 0.0) != 0.0:
        return None  # the paper's Table 3 is one table: set beside our clean rows
    return _method_key(row[0])


JOINS: dict[str, PaperJoin] = {
    "table1": PaperJoin("test", "Test", lambda r, c: _rep_key(r[0]), lambda r: _rep_key(r[0])),
    "table2": PaperJoin("test", "Test", lambda r, c: _float_key(r[0]), lambda r: _float_key(r[0])),
    "table3": PaperJoin("test", "Test", _clean_only, lambda r: _method_key(r[0])),
}


def _col_units(t: Table) -> list[str]:
    units = []
    for i, name in enumerate(t.columns):
        cells = [r[i] for r in t.rows if i < len(r)]
        numeric = any(to_number(c) is not None for c in cells if c not in (None, ""))
        units.append((column_unit(name) or "–") if numeric else "text")
    return units


def _key_value(t: Table) -> bool:
    """A metric-per-row table (simulate's quantity/value, fig8's metric/ours/paper)."""
    return len(t.columns) <= 3 and str(t.columns[1]).lower() in ("value", "ours")


def shown_table(view: StageView, t: Table, hold_s: float | None = None) -> Shown:
    """``t`` of ``view`` formatted for a reader, with the paper beside it where it has one.

    Parameters
    ----------
    view : StageView
    t : Table
    hold_s : float, optional
        The positioning hold, s: a settling time that is nan reads "not settled within T s".
    """
    if not t.rows:
        return Shown([("", "text")], [["(no rows)"]], t.caption)
    if _key_value(t):
        return _shown_key_value(view.name, t)
    units = _col_units(t)
    cols = [str(c) for c in t.columns]
    rows = []
    for r in t.rows:
        out = []
        for i, u in enumerate(units):
            x = r[i] if i < len(r) else None
            missing = MISSING
            if cols[i] == "settling_time_s":
                missing = f"not settled within {hold_s:g} s" if hold_s else "not settled"
            if cols[i] == "paper_us":
                missing = NO_PAPER
            out.append(fmt_value(x, None if u == "text" else u, missing))
        rows.append(out)
    shown = Shown([(column_label(c), u) for c, u in zip(cols, units, strict=True)], rows)
    _fold_constant_text(shown)
    if view.name in JOINS and view.name in PAPER:
        _join_paper(shown, t, JOINS[view.name], PAPER[view.name])
    if "paper_us" in cols and "p50" in cols:
        _ratio_column(shown, t, cols.index("p50"), cols.index("paper_us"))
    return shown


def _fold_constant_text(shown: Shown) -> None:
    """A text column with one value in every row becomes a note (narrower tables fit 800 px).

    Columns are removed from the display only; the row label (column 0) always stays.
    """
    if len(shown.rows) < 2:
        return
    drop = [
        i
        for i in range(1, len(shown.columns))
        if shown.columns[i][1] == "text" and len({r[i] for r in shown.rows}) == 1
    ]
    for i in drop:
        shown.notes.append(f"{shown.columns[i][0]}: {shown.rows[0][i]} in every row.")
    keep = [i for i in range(len(shown.columns)) if i not in drop]
    shown.columns = [shown.columns[i] for i in keep]
    shown.rows = [[r[i] for i in keep] for r in shown.rows]


def _shown_key_value(stage: str, t: Table) -> Shown:
    """One unit per row (the quantity's), ours and the paper's side by side, with the ratio."""
    has_paper = len(t.columns) == 3 or any((stage, str(r[0])) in PAPER_SCALARS for r in t.rows)
    columns = [(column_label(t.columns[0]), "text"), ("unit", "text"), ("ours", "see unit")]
    if has_paper:
        columns += [("paper", "see unit"), ("ours / paper", "×")]
    rows = []
    for r in t.rows:
        name = str(r[0])
        unit = column_unit(name) or "–"
        fu = unit if unit in ("%", "count", "points") else None
        row = [column_label(name), unit, fmt_value(r[1] if len(r) > 1 else None, fu)]
        if has_paper:
            p = to_number(r[2]) if len(r) > 2 else None
            p = PAPER_SCALARS.get((stage, name)) if p is None else p
            o = to_number(r[1])
            row.append(_paper_text(p, unit))
            row.append(_ratio(o, p))
        rows.append(row)
    return Shown(columns, rows)


def _paper_text(p: float | None, unit: str) -> str:
    """The paper's number as printed (never re-rounded); a fraction as its percentage."""
    if p is None or not math.isfinite(p):
        return NO_PAPER
    return f"{100 * p:.4g}" if unit == "%" else f"{p:g}"


def _ratio(ours: float | None, paper: float | None) -> str:
    if ours is None or paper is None or not math.isfinite(ours) or not paper:
        return NO_RATIO
    return fmt_value(ours / paper)


def _join_paper(shown: Shown, t: Table, join: PaperJoin, paper: dict[str, Any]) -> None:
    """Append "paper <col>" and "ours / paper" columns, matched row by row."""
    cols = [str(c) for c in t.columns]
    if join.ours_col not in cols or join.paper_col not in paper["columns"]:
        return
    oi, pi = cols.index(join.ours_col), paper["columns"].index(join.paper_col)
    by_key = {join.paper_key(r): to_number(r[pi]) for r in paper["rows"]}
    label, unit = column_label(cols[oi]), column_unit(cols[oi]) or "–"  # shown may be folded
    shown.columns += [(f"paper {label}", unit), ("ours / paper", "×")]
    for r, out in zip(t.rows, shown.rows, strict=True):
        p = by_key.get(join.ours_key(r, cols))
        out += [_paper_text(p, unit), _ratio(to_number(r[oi]), p)]
    shown.notes.append(
        "Paper values are the paper's own (Simscape or real-robot data): absolute losses are not "
        "comparable, the ordering is."
    )


def _ratio_column(shown: Shown, t: Table, oi: int, pi: int) -> None:
    shown.columns.append(("ours / paper", "×"))
    for r, out in zip(t.rows, shown.rows, strict=True):
        out.append(_ratio(to_number(r[oi]), to_number(r[pi])))
