"""``cablefx evaluate``: the paper's error figures of a run on a data set, JSON + Markdown."""

from __future__ import annotations

import argparse

from cablefx.cli.numbers import add_number, parse_int
from cablefx.cli.options import add_corruption, corruption
from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError

HELP = "Evaluate a trained run: loss, force/torque errors, error ratios by speed, latency."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx evaluate``."""
    parser.add_argument("--run", metavar="RUN", help="run directory")
    parser.add_argument("--data", metavar="DIR", help="data set directory")
    add_corruption(parser)
    parser.add_argument("--split", default="val", help="val (default), train or all")
    add_number(parser, "--seed", R.SEED, "noise / missing seed", "S", default="0")
    add_number(parser, "--latency-calls", R.LATENCY_CALLS, "0 skips latency", "N", default="300")
    parser.add_argument("--out", metavar="DIR", help="report directory (default: the run)")


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx evaluate``; prints the Markdown report."""
    if not args.run or not args.data:
        raise ConfigError("--run RUN and --data DIR are required")
    noisy = corruption(args)  # before the import: a bad value fails fast
    from cablefx.estimator.evaluate import evaluate, markdown

    result = evaluate(
        args.run,
        args.data,
        **noisy,
        split=args.split,
        seed=parse_int("--seed", args.seed, R.SEED),
        out_dir=args.out,
        latency_calls=parse_int("--latency-calls", args.latency_calls, R.LATENCY_CALLS),
    )
    print(markdown(result))
    return 0
