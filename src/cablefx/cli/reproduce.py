"""``cablefx reproduce``: the whole paper, simulate → ... → report, cached stage by stage."""

from __future__ import annotations

import argparse
import sys

from cablefx.cli.options import (
    add_cable,
    add_preset,
    add_ray,
    add_workers,
    cable_arg,
    ray_arg,
    workers_arg,
)
from cablefx.experiments.budget import STAGE_ORDER

HELP = "Reproduce the paper: simulate, configure, train, experiments, control, report (cached)."


def add_common(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``reproduce`` and ``experiment``."""
    add_preset(parser)
    parser.add_argument("--out", default="results", metavar="DIR", help="results folder (results/)")
    parser.add_argument(
        "--force",
        action="append",
        default=[],
        metavar="STEP",
        choices=STAGE_ORDER,
        help="redo STEP and the stages after it even if cached (repeatable)",
    )
    add_workers(parser)
    add_ray(parser, "simulate")
    add_cable(parser, "simulate this cable (e.g. cablefx identify's cable.json); part of "
              "the stage cache key, so results of another cable are never reused")  # fmt: skip
    parser.add_argument("--quiet", action="store_true", help="no progress display")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx reproduce``."""
    add_common(parser)
    parser.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="STEP",
        choices=STAGE_ORDER,
        help="run only STEP (its upstream stages must be done); repeatable",
    )
    parser.epilog = "stages: " + " ".join(STAGE_ORDER)


def summarize(records: dict, out: str) -> int:
    """Print one line per stage; exit code 1 when a stage failed."""
    failed = False
    for name, rec in records.items():
        status = rec.get("status")
        failed |= status == "failed"
        why = f" ({rec.get('reason')})" if rec.get("reason") else ""
        print(f"  {name:<10} {status}{why}")
    print(f"report: {out}/report.html")
    return 1 if failed else 0


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx reproduce``."""
    from cablefx.report import reproduce  # the experiments' pipeline plus the report stage

    records = reproduce(
        args.out,
        preset=args.preset,
        force=args.force,
        only=args.only,
        workers=workers_arg(args.workers),
        ray_address=ray_arg(args.ray),
        stream=None if args.quiet else sys.stderr,
        cable=cable_arg(args.cable),
    )
    return summarize(records, args.out)
