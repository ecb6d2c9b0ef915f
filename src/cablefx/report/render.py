"""Render ``report.md`` and a self-contained ``report.html`` from a results tree.

Reading order: the paper's claims (the README's table), what did not reproduce and why, one
section per stage (ours with the paper's value and the ratio in the same row), the discussion,
and provenance and budgets last. The HTML is one column, embeds every image as a base64 data
URI and carries its stylesheet inline: no external request, one file to mail or archive.
"""

from __future__ import annotations

import base64
import html
import json
import re
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from cablefx.report.charts import result_chart
from cablefx.report.claims import MET, evaluate
from cablefx.report.collect import StageView, collect
from cablefx.report.discussion import generated_discussion
from cablefx.report.fmt import fmt_value
from cablefx.report.paper import PAPER
from cablefx.report.tables import JOINS, Shown, shown_table

TITLES = {
    "simulate": "Simulated data set",
    "configure": "Feature-point configuration (Algorithm 1)",
    "train": "Trained models",
    "train_noisy": "Models trained at Table 3's noise",
    "table1": "Table 1: cable representations",
    "table2": "Table 2: RCEN under measurement noise",
    "table3": "Table 3 / Fig. 6: modelling methods",
    "fig8": "Fig. 8: measured vs predicted wrench",
    "fig9": "Fig. 9: error against manipulation speed",
    "timing": "Computing time per estimate",
    "control": "Fig. 11: positioning benchmark (PID vs DRSMC)",
    "camera": "Camera measurement against manipulation speed (ArUco cubes, 30 Hz)",
}


@dataclass
class Doc:
    """The report being written, in both formats at once."""

    md: list[str] = field(default_factory=list)
    h: list[str] = field(default_factory=list)
    in_section: bool = False

    def heading(self, text: str, anchor: str = "", level: int = 2) -> None:
        """A section heading (a ``<section>`` starts at every level-2 heading)."""
        self.md += [f"{'#' * level} {text}", ""]
        if level == 2:
            if self.in_section:
                self.h.append("</section>")
            self.h.append(f"<section id='{html.escape(anchor or _slug(text))}'>")
            self.in_section = True
        self.h.append(f"<h{level}>{html.escape(text)}</h{level}>")

    def para(self, md: str, h: str | None = None) -> None:
        """A paragraph; ``h`` is its HTML when it differs from the escaped Markdown."""
        self.md += [md, ""]
        self.h.append(h if h is not None else f"<p>{_inline_md(md)}</p>")

    def table(self, t: Shown) -> None:
        """A table in both formats, with its caption and notes."""
        self.md += [md_table(t), ""]
        self.h.append(html_table(t))
        for n in t.notes:
            self.para(n, f"<p class='note'>{html.escape(n)}</p>")

    def html(self) -> str:
        """The body's HTML (sections closed)."""
        return "\n".join([*self.h, "</section>"] if self.in_section else self.h)


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def md_table(t: Shown) -> str:
    """A Markdown pipe table; the unit in each header in parentheses."""
    head = [lab if unit == "text" else f"{lab} ({unit})" for lab, unit in t.columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in t.rows]
    return "\n".join(([f"*{t.caption}*", ""] if t.caption else []) + lines)


def html_table(t: Shown, cls: str = "") -> str:
    """An HTML table in a box that scrolls on its own when the window is too narrow."""
    e = html.escape
    head = "".join(
        f"<th class='text'>{e(lab)}</th>"
        if unit == "text"
        else f"<th>{e(lab)}<span class='unit'>{e(unit)}</span></th>"
        for lab, unit in t.columns
    )
    kinds = ["text" if unit == "text" else "" for _, unit in t.columns]
    body = "".join(
        "<tr>"
        + "".join(
            f"<td class='{k}{_verdict_class(c)}'>{e(c)}</td>" for k, c in zip(kinds, r, strict=True)
        )
        + "</tr>"
        for r in t.rows
    )
    cap = f"<caption>{e(t.caption)}</caption>" if t.caption else ""
    return (
        f"<div class='tbl'><table class='{cls}'>{cap}<thead><tr>{head}</tr></thead>"
        f"<tbody>{body}</tbody></table></div>"
    )


def _verdict_class(cell: str) -> str:
    if cell in ("met", "not met", "not comparable", "not measured"):
        return " " + cell.replace(" ", "")
    return ""


def _inline_md(text: str) -> str:
    s = html.escape(text)
    s = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)
    s = re.sub(r"(?<![\w*])\*(?!\s)(.+?)(?<!\s)\*(?![\w*])", r"<em>\1</em>", s)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", s)


def md_to_html(text: str) -> str:
    """The small Markdown subset of the discussion: paragraphs, ``- `` bullets, bold, code."""
    out, items, para = [], [], []

    def flush() -> None:
        if items:
            out.append("<ul>" + "".join(f"<li>{_inline_md(i)}</li>" for i in items) + "</ul>")
            items.clear()
        if para:
            out.append(f"<p>{_inline_md(' '.join(para))}</p>")
            para.clear()

    for ln in text.splitlines():
        s = ln.strip()
        if s.startswith("#"):
            flush()
        elif s.startswith("- "):
            if para:
                flush()
            items.append(s[2:])
        elif not s:
            flush()
        else:
            para.append(s)
    flush()
    return "\n".join(out)


def _data_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _template(name: str, fallback: str) -> str:
    try:
        return resources.files("cablefx.report").joinpath(f"templates/{name}").read_text()
    except (FileNotFoundError, OSError):  # a wheel built without the package data
        return fallback


def _stages_metrics(views: list[StageView]) -> dict[str, dict[str, Any]]:
    """The claims' input, built from the results tree as the README's snapshot is."""
    return {
        v.name: {"status": v.status, "metrics": (v.result or {}).get("metrics") or {}}
        for v in views
    }


def _summary(doc: Doc, views: list[StageView]) -> None:
    rows = evaluate(_stages_metrics(views))
    doc.heading("Summary: the paper's claims", "summary")
    doc.para(
        "Verdicts are computed from the numbers below; *not comparable* where the paper reports "
        "no number of the same quantity, *not measured* where the stage or metric is missing."
    )
    cols = [("claim", "text"), ("paper", "as printed"), ("ours", "see unit"), ("unit", "text")]
    doc.table(
        Shown(
            [*cols, ("verdict", "text")],
            [[r.claim, r.paper, r.ours, r.unit, r.verdict] for r in rows],
        )
    )
    doc.heading("What did not reproduce, and why", "deviations")
    devs = [r for r in rows if r.verdict != MET or r.deviation]
    if not devs:
        doc.para("Every claim is met.")
    items = [
        f"**{r.claim}** ({r.verdict}): {r.deviation or 'see its section'}."
        + (f" Why: {r.why}." if r.why else "")
        for r in devs
    ]
    doc.md += [f"- {i}" for i in items] + [""]
    doc.h.append("<ul>" + "".join(f"<li>{_inline_md(i)}</li>" for i in items) + "</ul>")


def _hold_s(view: StageView) -> float | None:
    b = (view.result or {}).get("budget") or {}
    v = b.get("hold_s", b.get("hold"))
    if isinstance(v, (int, float)):
        return float(v)
    if view.name != "control":
        return None
    try:  # the benchmark's default task (what the control stage runs)
        from cablefx.experiments.positioning import PositioningTask

        return float(PositioningTask().hold)
    except Exception:  # noqa: BLE001 - MuJoCo missing: the text then says "not settled"
        return None


def _stage(doc: Doc, v: StageView, root: Path, out: Path, out_name: str) -> None:
    # a stage the report does not know (a new experiment) is titled by its own result.json
    title = TITLES.get(v.name) or str((v.result or {}).get("title") or v.name)
    doc.heading(title, v.name)
    reason = f" — {v.record.get('reason')}" if v.record.get("reason") else ""
    doc.para(
        f"Status: **{v.status}**{reason}",
        f"<p>Status: <span class='status {html.escape(v.status)}'>{html.escape(v.status)}</span>"
        f"{html.escape(reason)}</p>",
    )
    if not v.ok:
        doc.para(f"No result: the stage is {v.status}.")
        return
    for t in v.tables:
        doc.table(shown_table(v, t, _hold_s(v)))
    if not v.tables:
        doc.para("(the stage left no table)")
    paper = PAPER.get(v.name)
    if paper and v.name not in JOINS:  # no row-by-row match: the paper's own table follows
        doc.table(
            Shown(
                [(str(paper["columns"][0]), "text")]
                + [(str(c), "as printed") for c in paper["columns"][1:]],
                [[str(c) for c in r] for r in paper["rows"]],  # quoted as printed
                paper["caption"],
            )
        )
    extra = result_chart(v, title, out / "figures")
    for img in v.images + ([extra] if extra else []):
        rel = img.relative_to(out).as_posix() if img.is_relative_to(out) else None
        doc.md += [f"![{v.name}]({f'{out_name}/{rel}' if rel else img.relative_to(root)})", ""]
        doc.h.append(
            f"<figure><img alt='{html.escape(v.name)}: {html.escape(img.name)}' "
            f"src='{_data_uri(img)}'></figure>"
        )
    notes = (v.result or {}).get("notes")
    if notes:
        doc.para(str(notes), f"<p class='note'>{html.escape(str(notes))}</p>")


def _provenance(doc: Doc, views: list[StageView], budget: Any) -> None:
    doc.heading("Provenance and budgets", "provenance")
    rows = []
    for v in views:
        r = v.record
        rows.append(
            [
                v.name,
                v.status,
                fmt_value(r.get("wall_seconds")),
                fmt_value(r.get("seed"), "count", "not recorded"),
                str(r.get("finished_at") or "not finished"),
                str(r.get("reason") or "–"),
            ]
        )
    cols = [("stage", "text"), ("status", "text"), ("wall time", "s"), ("seed", "count")]
    doc.table(Shown([*cols, ("finished", "text"), ("note", "text")], rows))
    if budget is not None:
        doc.table(
            Shown([("budget", "text"), ("value", "as stated")], [list(r) for r in budget.rows()])
        )
    seen: dict[str, set[str]] = {}
    for v in views:
        for k, ver in (v.record.get("versions") or {}).items():
            seen.setdefault(k, set()).add(str(ver))
    vers = [[k, ", ".join(sorted(s))] for k, s in seen.items()] or [["none", "not recorded"]]
    doc.table(Shown([("package", "text"), ("version(s)", "release")], vers))
    for v in views:
        if v.record.get("config") is not None:
            cfg = json.dumps(v.record["config"], indent=1, sort_keys=True, default=str)
            summary = f"{v.name} config (hash {str(v.record.get('hash', ''))[:12]})"
            doc.md += [
                f"<details><summary>{summary}</summary>",
                "",
                "```json",
                cfg,
                "```",
                "</details>",
                "",
            ]
            doc.h.append(
                f"<details><summary>{html.escape(summary)}</summary><pre>{html.escape(cfg)}"
                "</pre></details>"
            )


def _load_budget(root: Path, budget: Any) -> Any:
    if budget is None and (root / "budget.json").is_file():
        from cablefx.experiments.pipeline import ReproduceBudget

        budget = ReproduceBudget.from_dict(json.loads((root / "budget.json").read_text()))
    return budget


def build_report(
    results_dir: str | Path,
    out_dir: str | Path,
    records: dict[str, dict[str, Any]] | None = None,
    budget: Any = None,
    out_name: str = "report",
) -> list[Path]:
    """Write ``report.md`` and ``report.html`` into ``out_dir``.

    Parameters
    ----------
    results_dir : path
        The results tree (``<stage>/stage.json`` ...).
    out_dir : path
        Where to write (the report stage's folder; extra figures go to ``figures/``).
    records : dict, optional
        This run's per-stage records (statuses of stages that left no folder).
    budget : ReproduceBudget, optional
        Default: ``results_dir/budget.json`` when present.
    out_name : str
        Name ``out_dir`` will have under ``results_dir`` (for the Markdown image links).

    Returns
    -------
    list of Path
        [report.md, report.html]
    """
    root, out = Path(results_dir), Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    views = collect(root, records)
    budget = _load_budget(root, budget)
    preset = str(getattr(budget, "preset", "?"))
    doc = Doc()
    doc.md += [f"# cablefx reproduction report (preset `{preset}`)", ""]
    doc.h.append(
        f"<h1>cablefx reproduction report (preset <code>{html.escape(preset)}</code>)</h1>"
    )
    doc.para(
        f"Generated {time.strftime('%Y-%m-%d %H:%M')}. A stage marked *unavailable* or "
        "*blocked* has **no result** (nothing is filled in)."
    )
    _summary(doc, views)
    for v in views:
        _stage(doc, v, root, out, out_name)
    doc.heading("Discussion", "discussion")
    gen = generated_discussion(views)
    hand = re.sub(r"<!--.*?-->", "", _template("discussion.md", ""), flags=re.S).strip()
    doc.heading("What the numbers say (generated)", level=3)
    doc.md += [gen, ""]
    doc.h.append(md_to_html(gen))
    doc.heading("Notes", level=3)
    doc.md += [hand or "(templates/discussion.md is not installed)", ""]
    doc.h.append(md_to_html(hand or "(templates/discussion.md is not installed)"))
    _provenance(doc, views, budget)
    css = _template("report.css", "body{font-family:sans-serif;max-width:1000px;margin:auto}")
    md_path, html_path = out / "report.md", out / "report.html"
    _write_atomic(md_path, "\n".join(doc.md) + "\n")
    _write_atomic(
        html_path,
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>cablefx report ({html.escape(preset)})</title><style>{css}</style></head>"
        "<body><main>" + doc.html() + "</main></body></html>\n",
    )
    return [md_path, html_path]


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    tmp.replace(path)
