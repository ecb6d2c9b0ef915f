"""``cablefx evaluate``: the paper's error figures of a run on a data set, JSON + Markdown."""

from __future__ import annotations

import argparse

from cablefx.cli.configure import parse_float, parse_int
from cablefx.config.errors import ConfigError

HELP = "Evaluate a trained run: loss, force/torque errors, error ratios by speed, latency."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx evaluate``."""
    parser.add_argument("--run", metavar="RUN", help="run directory")
    parser.add_argument("--data", metavar="DIR", help="data set directory")
    parser.add_argument("--noise-mm", default="0", metavar="σ", help="measurement noise, mm")
    parser.add_argument("--missing", default="0", metavar="P", help="missing-point probability")
    parser.add_argument("--split", default="val", help="val (default), train or all")
    parser.add_argument("--seed", default="0", metavar="S", help="noise / missing seed")
    parser.add_argument("--latency-calls", default="300", metavar="N", help="0 skips latency")
    parser.add_argument("--out", metavar="DIR", help="report directory (default: the run)")


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx evaluate``; prints the Markdown report."""
    if not args.run or not args.data:
        raise ConfigError("--run RUN and --data DIR are required")
    missing = parse_float("--missing", args.missing)
    if missing is not None and missing > 1:
        raise ConfigError(f"--missing must be a probability in [0, 1], got {missing}")
    from cablefx.estimator.evaluate import evaluate, markdown

    result = evaluate(
        args.run,
        args.data,
        noise_mm=parse_float("--noise-mm", args.noise_mm),
        missing=missing,
        split=args.split,
        seed=parse_int("--seed", args.seed, 0),
        out_dir=args.out,
        latency_calls=parse_int("--latency-calls", args.latency_calls, 0),
    )
    print(markdown(result))
    return 0
