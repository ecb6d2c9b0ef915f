"""``cablefx train``: train a cable effect model on a data set into a run directory."""

from __future__ import annotations

import argparse
import json

from cablefx.cli.configure import parse_float, parse_int
from cablefx.config.errors import ConfigError

HELP = "Train a cable effect model (rcen, plsr, ...) on a data set; writes a run directory."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx train``."""
    parser.add_argument("--data", metavar="DIR", help="data set directory")
    parser.add_argument("--out", metavar="RUN", help="run directory to create")
    parser.add_argument("--model", default="rcen", help="rigid, plsr, mlp, cnn, bilstm, rcen")
    parser.add_argument("--repr", default="efm", help="of, rf, rf_seq, fm, efm, efm_seq")
    parser.add_argument("--m", default="10", help="feature points by Algorithm 1, or 'all'")
    parser.add_argument("--nodes", metavar="LIST", help="explicit feature nodes, e.g. 0,5,10,50")
    parser.add_argument("--feature-config", metavar="FILE", help="use this configuration")
    parser.add_argument("--history", default="1", help="frames per efm_seq sample (default 1)")
    parser.add_argument("--noise-mm", default="0", metavar="σ", help="measurement noise, mm")
    parser.add_argument("--missing", default="0", metavar="P", help="missing-point probability")
    parser.add_argument("--augment", default="0.1", help="extra noisy samples (default 0.1)")
    parser.add_argument("--runs", default="1", metavar="N", help="restarts, best kept")
    parser.add_argument("--epochs", metavar="E", help="maximum epochs")
    parser.add_argument("--threads", metavar="T", help="torch threads (default: all cores)")
    parser.add_argument("--seed", default="0", metavar="S")
    parser.add_argument(
        "--param", action="append", default=[], metavar="KEY=JSON",
        help="model hyperparameter, e.g. --param channels=32 (repeatable)",
    )  # fmt: skip
    parser.add_argument(
        "--gripper-velocity", default=None, metavar="{twist,difference}",
        help="node 0's velocity: the gripper twist (default; predict/step then need twist=) "
        "or the backward difference of its positions (serving needs no twist)",
    )  # fmt: skip
    parser.add_argument("--force", action="store_true", help="retrain a finished run")
    parser.add_argument("--no-progress", action="store_true")


def _params(items: list[str]) -> dict:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--param must be KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = json.loads(value)
        except ValueError:
            out[key.strip()] = value
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx train``; prints the run directory and its validation figures."""
    if not args.data or not args.out:
        raise ConfigError("--data DIR and --out RUN are required")
    m = args.m if str(args.m) == "all" else parse_int("--m", args.m, 2)
    nodes = None
    if args.nodes:
        try:
            nodes = [int(x) for x in args.nodes.split(",")]
        except ValueError:
            raise ConfigError(
                f"--nodes must be comma-separated integers, got {args.nodes!r}"
            ) from None
    epochs = parse_int("--epochs", args.epochs, 1)
    threads = parse_int("--threads", args.threads, 1)
    from cablefx.estimator.feature_path import DEFAULT_GRIPPER_VELOCITY, GRIPPER_VELOCITIES

    gripper = args.gripper_velocity or DEFAULT_GRIPPER_VELOCITY
    if gripper not in GRIPPER_VELOCITIES:
        raise ConfigError(
            f"--gripper-velocity must be one of {GRIPPER_VELOCITIES}, got {gripper!r}"
        )
    from cablefx.estimator.training import METRICS_FILE, is_complete_run, train

    existed = is_complete_run(args.out)
    out = train(
        args.data,
        args.out,
        model=args.model,
        representation=args.repr,
        m=m,
        feature_config=args.feature_config,
        noise_mm=parse_float("--noise-mm", args.noise_mm),
        missing=parse_float("--missing", args.missing),
        augment=parse_float("--augment", args.augment),
        n_runs=parse_int("--runs", args.runs, 1),
        seed=parse_int("--seed", args.seed, 0),
        max_epochs=epochs,
        threads=threads,
        progress=not args.no_progress,
        force=args.force,
        nodes=nodes,
        history=parse_int("--history", args.history, 1),
        gripper_velocity=gripper,
        **_params(args.param),
    )
    if existed and not args.force:
        print(f"{out}: finished run kept (use --force to retrain)")
    val = json.loads((out / METRICS_FILE).read_text())["val"]
    cfg = json.loads((out / "config.json").read_text())
    print(
        f"{out}: {cfg['model']} / {cfg['representation']}, nodes {cfg['node_indices']}, "
        f"gripper velocity {cfg.get('gripper_velocity', 'legacy')}; "
        f"val mean |F err| {val['force_mae_N']:.3f} N, |T err| {val['torque_mae_Nm']:.4f} N·m, "
        f"error ratio F {100 * val['force_error_ratio']:.1f} % T "
        f"{100 * val['torque_error_ratio']:.1f} %; {cfg['timing']['wall_s']:.1f} s wall"
    )
    return 0
