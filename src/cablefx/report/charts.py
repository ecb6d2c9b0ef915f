"""Result charts the report draws itself, for a stage that left a table but no figure.

Only results are charted (errors, losses), never configuration (``m``, ``max_epochs``,
``n_runs``): a column is charted when its unit says it is a measured quantity.
"""

from __future__ import annotations

from pathlib import Path

from cablefx.report.collect import StageView, Table
from cablefx.report.fmt import column_label, column_unit, to_number

#: Units of measured results; counts, indices and seconds of fitting are configuration/cost.
RESULT_UNITS = ("N", "N·m", "mm", "%", "–")
#: The paper's RCEN errors (Fig. 8, real robot, ≤ 0.25 m/s), drawn beside ours per model.
PAPER_RCEN = {"N": 0.503, "N·m": 0.087}
_CONFIG = {"m", "max_epochs", "n_runs", "epochs", "points", "seed", "n_samples", "target"}


def _columns(t: Table) -> list[int]:
    """Indices of result columns: numeric in every row, with a result unit, at most two."""
    picked = []
    for i in range(1, len(t.columns)):
        name = str(t.columns[i])
        if name in _CONFIG or (column_unit(name) or "–") not in RESULT_UNITS:
            continue
        if t.rows and all(to_number(r[i] if i < len(r) else None) is not None for r in t.rows):
            picked.append(i)
    # prefer errors (N, N·m) over losses, then keep the table's order
    picked.sort(key=lambda i: (column_unit(str(t.columns[i])) not in ("N", "N·m"), i))
    return picked[:2]


def result_chart(view: StageView, title: str, fig_dir: Path) -> Path | None:
    """One bar panel per result column (e.g. force and torque error per model).

    Returns
    -------
    Path or None
        The PNG, or None when the stage has its own figure or no result column.
    """
    if view.images or not view.tables or view.name in ("simulate", "configure"):
        return None
    t = view.tables[0]
    cols = _columns(t)
    if not cols or len(t.rows) > 40:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(cols), figsize=(4.2 * len(cols), 3.2), dpi=100, squeeze=False)
    labels = [str(r[0]) for r in t.rows]
    for ax, i in zip(axes[0], cols, strict=True):
        unit = column_unit(str(t.columns[i])) or "–"
        vals = [to_number(r[i]) or 0.0 for r in t.rows]
        if unit == "%":
            vals = [100 * v for v in vals]
        ax.bar(range(len(vals)), vals, color="#4a78a8", label="ours")
        paper = PAPER_RCEN.get(unit) if view.name == "train" else None
        if paper is not None:
            ax.axhline(paper, color="#c0504d", ls="--", label="paper RCEN (Fig. 8)")
            ax.legend(fontsize=7)
        ax.set_xticks(range(len(vals)), labels, rotation=30, fontsize=7, ha="right")
        ax.set_ylabel(f"{column_label(str(t.columns[i]))} ({unit})", fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
    fig.suptitle(f"{title}: ours", fontsize=9)
    fig.tight_layout()
    fig_dir.mkdir(parents=True, exist_ok=True)
    path = fig_dir / f"{view.name}.png"
    fig.savefig(path)
    plt.close(fig)
    return path
