"""The report as the last stage of ``cablefx reproduce``, and :func:`reproduce` with it.

The dependency runs one way: the report reads the experiments' results, so it adds its own
stage to the experiments' graph (``experiments.pipeline.reproduce(..., finish=...)``);
``cablefx.experiments`` never imports ``cablefx.report``.
"""

from __future__ import annotations

import os
from typing import Any

from cablefx.experiments.pipeline import ReproduceBudget, Stage, StageContext
from cablefx.experiments.pipeline import reproduce as _reproduce_experiments

NAME = "report"


def run_report(ctx: StageContext) -> dict[str, Any]:
    """Build report.md and report.html; copy both to the results root (atomically)."""
    from cablefx.report.render import build_report

    paths = build_report(ctx.results_dir, ctx.out_dir, records=ctx.records, budget=ctx.budget)
    for p in paths:  # the root copies are what users open
        tmp = ctx.results_dir / f".{p.name}.tmp"
        tmp.write_bytes(p.read_bytes())
        tmp.replace(ctx.results_dir / p.name)
    return {"experiment": NAME, "files": [p.name for p in paths]}


def report_stage(stages: list[Stage], budget: ReproduceBudget) -> Stage:
    """The report stage after ``stages`` (it depends on all of them and shows what exists).

    Parameters
    ----------
    stages : list of Stage
        The graph so far.
    budget : ReproduceBudget
        Part of the stage's config (the report prints it).
    """
    return Stage(
        NAME,
        tuple(s.name for s in stages),
        {"budget": budget.to_dict()},
        run_report,
        ("cablefx.report",),
    )


def reproduce(results_dir: str | os.PathLike[str], **options: Any) -> dict[str, dict[str, Any]]:
    """The paper's whole pipeline with the report at the end.

    Parameters
    ----------
    results_dir : path
    **options
        As for :func:`cablefx.experiments.pipeline.reproduce` (``preset``, ``force``, ``only``,
        ``targets``, ``workers``, ``ray_address``, ``budget``, ``stream``); a wrong name is a
        ``TypeError`` there, never ignored.

    Returns
    -------
    dict
        Per-stage records of this run; the report is ``results_dir/report.html``.
    """
    finish = (*options.pop("finish", ()), report_stage)
    return _reproduce_experiments(results_dir, finish=finish, **options)
