"""``cablefx experiment NAME``: one experiment stage, through the reproduce pipeline.

The stages it needs (simulate, configure, train) are reused from ``--out`` when cached and run
otherwise; the report is not rebuilt (run ``cablefx reproduce --only report`` for that).
"""

from __future__ import annotations

import argparse
import sys

from cablefx.cli.options import cable_arg, ray_arg, workers_arg
from cablefx.cli.reproduce import add_common, summarize
from cablefx.config.errors import ConfigError
from cablefx.experiments.budget import EXPERIMENT_STAGES

NAMES = EXPERIMENT_STAGES
HELP = "Run one experiment (" + " ".join(NAMES) + ") and the stages it needs."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx experiment``."""
    parser.add_argument("name", metavar="NAME", help=" | ".join(NAMES))
    add_common(parser)


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx experiment``."""
    from cablefx.experiments.pipeline import reproduce

    if args.name not in NAMES:
        raise ConfigError(f"unknown experiment {args.name!r}; valid: {', '.join(NAMES)}")
    records = reproduce(
        args.out,
        preset=args.preset,
        force=args.force,
        targets=[args.name],
        workers=workers_arg(args.workers),
        ray_address=ray_arg(args.ray),
        stream=None if args.quiet else sys.stderr,
        cable=cable_arg(args.cable),
    )
    rc = summarize(records, args.out)
    status = records[args.name]["status"]
    return rc or (0 if status in ("done", "reused") else 1)
