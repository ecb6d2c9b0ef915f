"""``cablefx control``: the positioning benchmark (paper Fig. 11) for one or all controllers.

Numbers are parsed here rather than by argparse so that every bad argument gets the dispatcher's
one-line error instead of argparse's usage block.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from cablefx.cli.numbers import add_number, parse_int
from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError

HELP = "Positioning benchmark: PID vs DRSMC with the learned cable model, in MuJoCo."
CHOICES = ("pid", "drsmc", "drsmc-nomodel", "drsmc-oracle", "all")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx control``."""
    parser.add_argument("--run", metavar="RUN", help="trained run directory (estimator for drsmc)")
    parser.add_argument(
        "--controller", default="all", metavar="NAME", help=" | ".join(CHOICES) + " (default all)"
    )
    parser.add_argument(
        "--no-cable", action="store_true", help="only the scene without cable (default: both)"
    )
    parser.add_argument("--out", metavar="DIR", help="output directory (default RUN/control)")
    add_number(parser, "--seed", R.SEED, "measurement noise seed", "S", default="0")
    parser.add_argument(
        "--source",
        default="model",
        metavar="NAME",
        help="where drsmc's feature points come from: model (modelled 30 Hz camera, default) | "
        "rendered (the rendered camera chain, slow) | white (σ = 5 mm, 10 Hz)",
    )
    parser.add_argument(
        "--estimator",
        default=None,
        metavar="KIND",
        help="'static': physics stand-in for drsmc when there is no trained run (see docs)",
    )


def _load_estimator(run_dir: str) -> Any:
    path = Path(run_dir)
    if not path.is_dir():
        raise ConfigError(f"--run {run_dir}: no such run directory")
    try:
        from cablefx.estimator import CableEffectEstimator
    except ImportError:
        raise ConfigError(
            "cablefx.estimator.CableEffectEstimator is not available in this installation"
        ) from None
    return CableEffectEstimator.load(path)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark; prints the table and where the files went."""
    if args.controller not in CHOICES:
        raise ConfigError(f"unknown controller {args.controller!r}; valid: {', '.join(CHOICES)}")
    seed = parse_int("--seed", args.seed, R.SEED)
    if args.estimator not in (None, "static"):
        raise ConfigError(f"unknown --estimator {args.estimator!r}; valid: static")
    if args.run and args.estimator:
        raise ConfigError("give either --run or --estimator, not both")
    if args.controller == "drsmc" and not (args.run or args.estimator) and not args.no_cable:
        raise ConfigError(
            "controller drsmc needs a trained estimator: pass --run RUN "
            "(or --estimator static for the physics stand-in)"
        )
    controllers = (
        ("pid", "drsmc", "drsmc-nomodel", "drsmc-oracle")
        if args.controller == "all"
        else (args.controller,)
    )
    from cablefx.experiments.control_estimators import static_estimator_for
    from cablefx.experiments.control_report import run_benchmark, write_all
    from cablefx.experiments.feature_sources import make_feature_source

    make_feature_source(args.source)  # an unknown name fails before any simulation

    estimator: Any = None
    if args.run:
        estimator = _load_estimator(args.run)
    elif args.estimator == "static":
        estimator = static_estimator_for
    elif args.no_cable:
        # Without the cable there is nothing to estimate: drsmc runs with a zero estimate.
        from cablefx.experiments.control_estimators import ConstantEstimator

        estimator = ConstantEstimator()
    out = Path(args.out) if args.out else (Path(args.run) / "control" if args.run else None)
    if out is None:
        out = Path("control-results")
    result = run_benchmark(
        controllers,
        (False,) if args.no_cable else (False, True),
        estimator,
        seed,
        source=args.source,
    )
    files = write_all(result, out)
    print(files[0].read_text(), end="")
    print(f"wrote {', '.join(str(f) for f in files)}")
    return 0
