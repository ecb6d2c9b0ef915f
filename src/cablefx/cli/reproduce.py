"""``cablefx reproduce``: the whole paper, simulate → ... → report, cached stage by stage."""

from __future__ import annotations

import argparse
import sys

from cablefx.cli.numbers import parse_int, with_range
from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError
from cablefx.experiments.budget import STAGE_ORDER

HELP = "Reproduce the paper: simulate, configure, train, experiments, control, report (cached)."


def add_common(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``reproduce`` and ``experiment``."""
    parser.add_argument(
        "--preset", default="quick", metavar="NAME", help="quick (default) or paper"
    )
    parser.add_argument("--out", default="results", metavar="DIR", help="results folder (results/)")
    parser.add_argument(
        "--force",
        action="append",
        default=[],
        metavar="STEP",
        choices=STAGE_ORDER,
        help="redo STEP and the stages after it even if cached (repeatable)",
    )
    parser.add_argument(
        "--workers",
        metavar="W",
        help=with_range("parallel processes (default: all cores)", R.WORKERS),
    )
    parser.add_argument(
        "--ray",
        nargs="?",
        const="local",
        default=None,
        metavar="ADDRESS",
        help="simulate on Ray: no ADDRESS starts a local instance; 'auto' or HOST:PORT joins one",
    )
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


def workers_arg(text: str | None) -> int | None:
    """``--workers`` as an int in ``ranges.WORKERS`` (None when absent)."""
    return parse_int("--workers", text, R.WORKERS)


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

    if args.ray is not None and not args.ray.strip():
        raise ConfigError("--ray ADDRESS must not be empty (omit it to start a local instance)")
    records = reproduce(
        args.out,
        preset=args.preset,
        force=args.force,
        only=args.only,
        workers=workers_arg(args.workers),
        ray_address=args.ray,
        stream=None if args.quiet else sys.stderr,
    )
    return summarize(records, args.out)
