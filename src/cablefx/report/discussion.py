"""The generated part of the discussion: which of the paper's orderings our numbers reproduce.

Every sentence is computed from the measured tables; where a table or column is missing the
check says "not checked" and why, instead of guessing.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable, Sequence
from typing import Any

from cablefx.report.collect import StageView, Table
from cablefx.report.fmt import fmt_value as _f


def _norm(text: Any) -> str:
    return re.sub(r"[^a-z0-9]", "", str(text).lower())


def _num(x: Any) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _col(table: Table, *names: str) -> int | None:
    cols = [_norm(c) for c in table.columns]
    for name in names:
        for i, c in enumerate(cols):
            if c == _norm(name):
                return i
    for name in names:
        for i, c in enumerate(cols):
            if _norm(name) in c:
                return i
    return None


def _value(table: Table, label: str, col: int) -> float | None:
    """Value in ``col`` of the row whose first cell matches ``label`` (normalised prefix)."""
    want = _norm(label)
    for row in table.rows:
        if row and _norm(row[0]).startswith(want):
            return _num(row[col]) if col < len(row) else None
    return None


class _NotChecked(Exception):
    """Why a claim cannot be checked; :func:`_claim` turns it into the bullet."""


def _claim(check: Callable[..., str]) -> Callable[..., str]:
    """A claim check ``check(view, ..., what)`` whose :class:`_NotChecked` becomes the bullet
    "- what: not checked (why)."."""

    @functools.wraps(check)
    def checked(*args: Any) -> str:
        try:
            return check(*args)
        except _NotChecked as why:
            return f"- {args[-1]}: not checked ({why})."

    return checked


def _verdict(what: str, holds: bool, detail: str) -> str:
    """The bullet for a checked claim: holds / does not hold, with our figures."""
    return f"- {what}: **{'holds' if holds else 'does not hold'}** ({detail})."


def _first_table(view: StageView | None) -> Table:
    """The stage's first table; :class:`_NotChecked` (its status, 'missing') without one."""
    if view is None or not view.ok or not view.tables:
        raise _NotChecked(view.status if view else "missing")
    return view.tables[0]


@_claim
def _ordered(
    view: StageView | None, labels: Sequence[str], col_names: Sequence[str], what: str
) -> str:
    """'holds' / 'does not hold' for ``labels`` being non-decreasing in the named column."""
    t = _first_table(view)
    c = _col(t, *col_names)
    if c is None:
        raise _NotChecked(f"no column {col_names[0]!r} in our table")
    vals = [_value(t, lab, c) for lab in labels]
    if any(v is None for v in vals):
        miss = [lab for lab, v in zip(labels, vals, strict=True) if v is None]
        raise _NotChecked(f"rows {miss} not found")
    holds = all(a <= b for a, b in zip(vals, vals[1:], strict=False))
    shown = " ≤ ".join(f"{lab} {_f(v)}" for lab, v in zip(labels, vals, strict=True))
    return _verdict(what, holds, f"ours: {shown}")


@_claim
def _monotone(
    view: StageView | None, x_names: Sequence[str], y_names: Sequence[str], what: str
) -> str:
    t = _first_table(view)
    cx, cy = _col(t, *x_names), _col(t, *y_names)
    if cx is None or cy is None:
        raise _NotChecked(f"columns {x_names[0]!r}/{y_names[0]!r} not found")
    pts = sorted(
        (x, y)
        for x, y in ((_num(r[cx]), _num(r[cy])) for r in t.rows)
        if x is not None and y is not None
    )
    if len(pts) < 2:
        raise _NotChecked("fewer than two numeric rows")
    rises = sum(b[1] > a[1] for a, b in zip(pts, pts[1:], strict=False))
    holds = pts[-1][1] > pts[0][1]
    span = f"{_f(pts[0][1])} at {pts[0][0]:g} → {_f(pts[-1][1])} at {pts[-1][0]:g}"
    return _verdict(what, holds, f"{span}; {rises} of {len(pts) - 1} steps rise")


@_claim
def _best(view: StageView | None, label: str, col_names: Sequence[str], what: str) -> str:
    t = _first_table(view)
    c = _col(t, *col_names)
    if c is None:
        raise _NotChecked(f"no column {col_names[0]!r}")
    vals = [(str(r[0]), _num(r[c])) for r in t.rows if r and _num(r[c]) is not None]
    if not vals:
        raise _NotChecked("no numeric rows")
    name, v = min(vals, key=lambda kv: kv[1])
    holds = _norm(name).startswith(_norm(label))
    return _verdict(what, holds, f"lowest: {name} {_f(v)}")


@_claim
def _beats(
    view: StageView | None, worse: str, better: Sequence[str], col_names: Sequence[str], what: str
) -> str:
    t = _first_table(view)
    c = _col(t, *col_names)
    ref = _value(t, worse, c) if c is not None else None
    if ref is None:
        raise _NotChecked(f"no {worse!r} row or column {col_names[0]!r}")
    found = [(b, _value(t, b, c)) for b in better]
    found = [(b, v) for b, v in found if v is not None]
    if not found:
        raise _NotChecked("no learned-model rows")
    ok = [b for b, v in found if v < ref]
    detail = f"{len(ok)} of {len(found)} learned models below {worse} {_f(ref)}"
    return _verdict(what, len(ok) == len(found), detail)


def generated_discussion(views: list[StageView]) -> str:
    """Markdown bullet list: the paper's claims checked against our tables."""
    by = {v.name: v for v in views}
    test = ("test", "test loss", "val", "validation")
    lines = [
        _ordered(
            by.get("table1"),
            ["EFM", "FM", "RF configured"],
            test,
            "Table 1: EFM ≤ FM ≤ RF (configured points)",
        ),
        _ordered(by.get("table1"), ["RF all", "OF all"], test, "Table 1: RF ≤ OF (all nodes)"),
        _monotone(
            by.get("table2"),
            ["noise", "sigma", "σ"],
            test,
            "Table 2: the test loss grows with the measurement noise",
        ),
        _best(by.get("table3"), "RCEN", test, "Table 3: RCEN has the lowest test loss"),
        _beats(
            by.get("table3"),
            "PLSR1",
            ["MLP", "CNN", "bi-LSTM", "bilstm", "RCEN"],
            test,
            "Table 3: every learned model beats PLSR1",
        ),
        _monotone(
            by.get("fig9"),
            ["speed"],
            ["error", "mae", "force"],
            "Fig. 9: the error grows with manipulation speed",
        ),
        _ordered(
            by.get("timing"),
            ["PLSR", "MLP", "CNN"],
            ["p50", "median", "time", "latency"],
            "Timing: PLSR ≤ MLP ≤ CNN per estimate",
        ),
    ]
    ctrl = by.get("control")
    m = (ctrl.result or {}).get("metrics", {}) if ctrl and ctrl.ok else {}
    pid, drsmc = _num(m.get("pid_error_mm")), _num(m.get("drsmc_error_mm"))
    if pid is not None and drsmc is not None:
        lines.append(
            f"- Fig. 11: DRSMC with the cable model below PID: "
            f"**{'holds' if drsmc < pid else 'does not hold'}** "
            f"(PID {_f(pid)} mm, DRSMC {_f(drsmc)} mm; paper 0.3 mm vs < 0.01 mm)."
        )
    else:
        why = ctrl.status if ctrl and not ctrl.ok else "no pid_error_mm/drsmc_error_mm metrics"
        lines.append(f"- Fig. 11: DRSMC below PID: not checked ({why}).")
    lines += _camera_lines(by.get("camera"))
    return "\n".join(lines)


def _camera_lines(cam: StageView | None) -> list[str]:
    """The paper's camera limit (Fig. 9 discussion): blur at speed loses points and accuracy."""
    out = [
        _monotone(
            cam,
            ["requested speed"],
            ["missing rate"],
            "Camera: more feature points are missed at higher speed (motion blur)",
        ),
        _monotone(
            cam, ["requested speed"], ["error mean"], "Camera: the position error grows with speed"
        ),
    ]
    t = cam.tables[0] if cam and cam.ok and cam.tables else None
    ct = _col(t, "RCEN force error, true points") if t else None
    cc = _col(t, "RCEN force error, camera") if t else None
    if t is None or ct is None or cc is None:
        out.append("- Camera: RCEN on camera measurements vs true points: not checked.")
        return out
    pairs = [(_num(r[0]), _num(r[ct]), _num(r[cc])) for r in t.rows]
    pairs = [p for p in pairs if None not in p]
    worse = sum(c > tr for _, tr, c in pairs)
    shown = ", ".join(f"{v:g} m/s {_f(tr)} → {_f(c)} N" for v, tr, c in pairs)
    out.append(
        f"- Camera: RCEN's force error is larger on camera measurements than on the true "
        f"points at {worse} of {len(pairs)} speeds ({shown})."
    )
    return out
