"""``cablefx export``: write a run's model as ONNX, checked against PyTorch."""

from __future__ import annotations

import argparse

from cablefx.cli.numbers import add_number, parse_float
from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError

HELP = "Export a run's model to RUN/model.onnx (checked against PyTorch, max |diff| <= 1e-5)."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx export``."""
    parser.add_argument("--run", metavar="RUN", help="run directory")
    parser.add_argument("--onnx", action="store_true", help="write RUN/model.onnx")
    add_number(parser, "--atol", R.ATOL, "largest allowed difference, N / N·m", default="1e-5")


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx export``."""
    if not args.run:
        raise ConfigError("--run RUN is required")
    if not args.onnx:
        raise ConfigError("name a format: --onnx (the only one so far)")
    from cablefx.estimator.export import export_run_onnx

    path, diff = export_run_onnx(args.run, atol=parse_float("--atol", args.atol, R.ATOL))
    print(f"written: {path} (max |ONNX − PyTorch| = {diff:.2e} on the check samples)")
    return 0
