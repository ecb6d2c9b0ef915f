"""Render ``report.md`` and a self-contained ``report.html`` from a results tree.

The HTML embeds every image as a base64 data URI and carries a small inline stylesheet: it makes
no external request, so it can be mailed or archived as one file.
"""

from __future__ import annotations

import base64
import html
import json
import re
import time
from importlib import resources
from pathlib import Path
from typing import Any

from cablefx.report.collect import StageView, Table, collect
from cablefx.report.discussion import generated_discussion
from cablefx.report.paper import PAPER

TITLES = {
    "simulate": "Simulated data set",
    "configure": "Feature-point configuration (Algorithm 1)",
    "train": "Trained models",
    "table1": "Table 1: cable representations",
    "table2": "Table 2: RCEN under measurement noise",
    "table3": "Table 3 / Fig. 6: modelling methods",
    "fig8": "Fig. 8: measured vs predicted wrench",
    "fig9": "Fig. 9: error against manipulation speed",
    "timing": "Computing time per estimate",
    "control": "Fig. 11: positioning benchmark (PID vs DRSMC)",
    "camera": "Camera measurement against manipulation speed (ArUco cubes, 30 Hz)",
}

CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
h1{border-bottom:2px solid #345}h2{border-bottom:1px solid #ccc;margin-top:2em}
table{border-collapse:collapse;margin:.5em 0;font-size:.9em}
td,th{border:1px solid #bbb;padding:.25em .6em;text-align:right}
th{background:#eef2f6}td:first-child,th:first-child{text-align:left}
.pair{display:flex;gap:2em;flex-wrap:wrap}.pair>div{flex:1;min-width:300px}
.paper{background:#fafaf2;border-left:3px solid #cc9;padding:0 .8em}
.status{font-weight:bold;padding:.1em .4em;border-radius:3px}
.done,.reused{background:#dfd}.unavailable,.blocked,.missing{background:#eee;color:#555}
.failed,.interrupted{background:#fdd}
img{max-width:100%;border:1px solid #ddd;margin:.3em 0}
pre{background:#f6f6f6;padding:.5em;overflow-x:auto;font-size:.8em}
"""


def _cell(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return "" if x is None else str(x)


def md_table(t: Table) -> str:
    """A Markdown pipe table."""
    head = "| " + " | ".join(map(str, t.columns)) + " |"
    sep = "|" + "|".join("---" for _ in t.columns) + "|"
    body = ["| " + " | ".join(_cell(c).replace("|", "\\|") for c in r) + " |" for r in t.rows]
    return "\n".join([head, sep, *body])


def html_table(t: Table, cls: str = "") -> str:
    """An HTML table with a header row."""
    e = html.escape
    head = "".join(f"<th>{e(str(c))}</th>" for c in t.columns)
    body = "".join("<tr>" + "".join(f"<td>{e(_cell(c))}</td>" for c in r) + "</tr>" for r in t.rows)
    cap = f"<caption>{e(t.caption)}</caption>" if t.caption else ""
    return f'<table class="{cls}">{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _inline_md(text: str) -> str:
    s = html.escape(text)
    s = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)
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
            continue
        if s.startswith("- "):
            if para:
                flush()
            items.append(s[2:])
        elif not s:
            flush()
        else:
            para.append(s)
    flush()
    return "\n".join(out)


def _paper_table(name: str) -> Table | None:
    p = PAPER.get(name)
    # Cells as text: the paper's numbers are quoted exactly as printed, never re-rounded.
    return (
        Table(p["columns"], [[str(c) for c in r] for r in p["rows"]], p["caption"]) if p else None
    )


def _auto_figure(view: StageView, fig_dir: Path) -> Path | None:
    """A bar chart of a table's numeric columns, for a stage that made no figure itself."""
    if view.images or not view.tables or view.name in ("simulate", "configure"):
        return None
    t = view.tables[0]
    num_cols = [
        i
        for i in range(1, len(t.columns))
        if t.rows and all(isinstance(_f(r[i] if i < len(r) else None), float) for r in t.rows)
    ][:3]
    if not num_cols or len(t.rows) > 40:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(6.4, 3.2), dpi=100)
    x = np.arange(len(t.rows))
    w = 0.8 / len(num_cols)
    for k, i in enumerate(num_cols):
        ax.bar(x + k * w, [_f(r[i]) for r in t.rows], w, label=str(t.columns[i]))
    ax.set_xticks(x + 0.4 - w / 2, [str(r[0]) for r in t.rows], rotation=20, fontsize=8)
    ax.set_title(TITLES.get(view.name, view.name) + " (ours)", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig_dir.mkdir(parents=True, exist_ok=True)
    path = fig_dir / f"{view.name}.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def _f(x: Any) -> float | None:
    try:
        return float(x) if x is not None and not isinstance(x, bool) else None
    except (TypeError, ValueError):
        return None


def _data_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _template() -> str:
    try:
        return resources.files("cablefx.report").joinpath("templates/discussion.md").read_text()
    except (FileNotFoundError, OSError):  # a wheel built without the package data
        return "(The hand-written discussion, templates/discussion.md, is not installed.)"


def _status_rows(views: list[StageView]) -> Table:
    rows = []
    for v in views:
        r = v.record
        wall = r.get("wall_seconds")
        rows.append(
            [
                v.name,
                v.status,
                f"{wall:.1f}" if isinstance(wall, (int, float)) else "",
                r.get("seed", ""),
                r.get("finished_at", ""),
                r.get("reason", "") or "",
            ]
        )
    return Table(["stage", "status", "wall time (s)", "seed", "finished", "note"], rows)


def _versions(views: list[StageView]) -> Table:
    seen: dict[str, set[str]] = {}
    for v in views:
        for k, ver in (v.record.get("versions") or {}).items():
            seen.setdefault(k, set()).add(str(ver))
    return Table(["package", "version(s)"], [[k, ", ".join(sorted(s))] for k, s in seen.items()])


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
    if budget is None and (root / "budget.json").is_file():
        from cablefx.experiments.budget import ReproduceBudget

        budget = ReproduceBudget.from_dict(json.loads((root / "budget.json").read_text()))
    preset = getattr(budget, "preset", "?")
    budget_t = Table(["budget", "value"], [list(r) for r in budget.rows()]) if budget else None
    stamp = time.strftime("%Y-%m-%d %H:%M")
    md = [
        f"# cablefx reproduction report (preset `{preset}`)",
        "",
        f"Generated {stamp}. Paper values are quoted as the paper's, beside ours; a stage "
        "marked *unavailable* or *blocked* has **no result** (nothing is filled in).",
        "",
        "## Stages",
        "",
        md_table(_status_rows(views)),
        "",
    ]
    h = [
        f"<h1>cablefx reproduction report (preset <code>{html.escape(str(preset))}</code>)"
        f"</h1><p>Generated {stamp}. Paper values are quoted as the paper's, beside ours; a "
        "stage marked <em>unavailable</em> or <em>blocked</em> has <strong>no result</strong>."
        "</p><h2>Stages</h2>",
        html_table(_status_rows(views), "stages"),
    ]
    if budget_t:
        md += ["## Budgets", "", md_table(budget_t), ""]
        h += ["<h2>Budgets</h2>", html_table(budget_t, "budget")]
    for v in views:
        title = TITLES.get(v.name, v.name)
        md += [
            f"## {title}",
            "",
            f"Status: **{v.status}**"
            + (f" — {v.record.get('reason')}" if v.record.get("reason") else ""),
            "",
        ]
        h += [
            f"<h2 id='{v.name}'>{html.escape(title)}</h2>",
            f"<p>Status: <span class='status {html.escape(v.status)}'>"
            f"{html.escape(v.status)}</span> {html.escape(str(v.record.get('reason') or ''))}"
            "</p>",
        ]
        ours_md, ours_h = [], []
        if v.ok:
            extra = _auto_figure(v, out / "figures")
            images = v.images + ([extra] if extra else [])
            for t in v.tables:
                ours_md += [md_table(t), ""]
                ours_h.append(html_table(t, "ours"))
            if not v.tables:
                ours_md.append("(the stage left no table)")
                ours_h.append("<p>(the stage left no table)</p>")
            for img in images:
                rel = img.relative_to(out).as_posix() if img.is_relative_to(out) else None
                link = f"{out_name}/{rel}" if rel else img.relative_to(root).as_posix()
                ours_md += [f"![{v.name}]({link})", ""]
                ours_h.append(f"<img alt='{html.escape(img.name)}' src='{_data_uri(img)}'>")
            notes = (v.result or {}).get("notes")
            if notes:
                ours_md += [str(notes), ""]
                ours_h.append(f"<p>{html.escape(str(notes))}</p>")
        else:
            ours_md.append(f"No result: the stage is {v.status}.")
            ours_h.append(f"<p><em>No result: the stage is {html.escape(v.status)}.</em></p>")
        paper = _paper_table(v.name)
        md += ["**Ours**", "", *ours_md, ""]
        if paper:
            md += [f"**{paper.caption}**", "", md_table(paper), ""]
        h.append(
            "<div class='pair'><div><h3>Ours</h3>"
            + "".join(ours_h)
            + "</div>"
            + (
                f"<div class='paper'><h3>Paper</h3><p>{html.escape(paper.caption)}</p>"
                + html_table(Table(paper.columns, paper.rows), "paper")
                + "</div>"
                if paper
                else ""
            )
            + "</div>"
        )
    gen = generated_discussion(views)
    hand = re.sub(r"<!--.*?-->", "", _template(), flags=re.S)  # the slot's instructions
    md += [
        "## Discussion",
        "",
        "### What the numbers say (generated)",
        "",
        gen,
        "",
        "### Notes",
        "",
        hand.strip(),
        "",
    ]
    h += [
        "<h2>Discussion</h2><h3>What the numbers say (generated)</h3>",
        md_to_html(gen),
        "<h3>Notes</h3>",
        md_to_html(hand),
    ]
    md += ["## Provenance", "", md_table(_versions(views)), ""]
    h += ["<h2>Provenance</h2>", html_table(_versions(views), "versions")]
    for v in views:
        if v.record.get("config") is not None:
            cfg = json.dumps(v.record["config"], indent=1, sort_keys=True, default=str)
            md += [
                f"<details><summary>{v.name} config (hash "
                f"{str(v.record.get('hash', ''))[:12]})</summary>",
                "",
                "```json",
                cfg,
                "```",
                "</details>",
                "",
            ]
            h.append(
                f"<details><summary>{html.escape(v.name)} config</summary><pre>"
                f"{html.escape(cfg)}</pre></details>"
            )
    md_path, html_path = out / "report.md", out / "report.html"
    md_path.write_text("\n".join(md) + "\n")
    html_path.write_text(
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>cablefx report ({html.escape(str(preset))})</title><style>{CSS}</style></head>"
        "<body>" + "\n".join(h) + "</body></html>\n"
    )
    return [md_path, html_path]
