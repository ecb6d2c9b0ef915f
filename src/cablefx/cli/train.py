"""``cablefx train``: train a cable effect model on a data set into a run directory."""

from __future__ import annotations

import argparse
import json
import math

from cablefx.cli.numbers import add_number, parse_float, parse_int, parse_int_list
from cablefx.cli.options import add_corruption, corruption
from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError

HELP = "Train a cable effect model (rcen, plsr, ...) on a data set; writes a run directory."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx train``."""
    parser.add_argument("--data", metavar="DIR", help="data set directory")
    parser.add_argument("--out", metavar="RUN", help="run directory to create")
    parser.add_argument("--model", default="rcen", help="rigid, plsr, mlp, cnn, bilstm, rcen")
    parser.add_argument("--repr", default="efm", help="of, rf, rf_seq, fm, efm, efm_seq, efm_stack")
    add_number(
        parser, "--m", R.FEATURE_POINTS, "feature points by Algorithm 1, or 'all'", default="10"
    )
    parser.add_argument("--nodes", metavar="LIST", help="explicit feature nodes, e.g. 0,5,10,50")
    parser.add_argument("--feature-config", metavar="FILE", help="use this configuration")
    add_number(parser, "--history", R.HISTORY, "frames per efm_seq / efm_stack sample", default="1")
    add_corruption(parser)
    add_number(parser, "--augment", R.AUGMENT, "extra noisy samples per sample", default="0.1")
    add_number(parser, "--runs", R.RUNS, "restarts, best kept", "N", default="1")
    add_number(parser, "--epochs", R.EPOCHS, "maximum epochs", "E")
    add_number(parser, "--threads", R.WORKERS, "torch threads (default: all cores)", "T")
    add_number(parser, "--seed", R.SEED, "seed", "S", default="0")
    parser.add_argument(
        "--param", action="append", default=[], metavar="KEY=JSON",
        help="model hyperparameter, e.g. --param channels=32 (repeatable; the model checks "
        "its range)",
    )  # fmt: skip
    parser.add_argument(
        "--gripper-velocity", default=None, metavar="{twist,difference}",
        help="node 0's velocity: the gripper twist (default; predict/step then need twist=) "
        "or the backward difference of its positions (serving needs no twist)",
    )  # fmt: skip
    parser.add_argument(
        "--tool-axis", action=argparse.BooleanOptionalAction, default=None,
        help="give the model the clamp axis as one more point (predict/step then need "
        "orientation=); default: cablefx.estimator.feature_path.DEFAULT_TOOL_AXIS "
        "(docs/estimator.md, 'The tool axis')",
    )  # fmt: skip
    parser.add_argument(
        "--mirror", action="store_true",
        help="also train on the training episodes' mirror images through the base frame's "
        "y = 0 plane: twice the samples from the same data, exact for an achiral cable under "
        "gravity along -z (docs/trajectories.md, 'Mirror images as training data')",
    )  # fmt: skip
    parser.add_argument(
        "--yaw-augment", default=None, metavar="DEG",
        help="turn each training sample about the vertical by a random angle in +-DEG "
        "degrees, drawn afresh per mini-batch (networks only; 180 = any heading; default 0 = "
        "off): docs/trajectories.md, 'Rotations about the vertical as training data'",
    )  # fmt: skip
    parser.add_argument("--force", action="store_true", help="retrain a finished run")
    parser.add_argument("--no-progress", action="store_true")


def _reject_constant(name: str) -> None:
    raise ConfigError(f"--param values must be finite, got {name}")


def _params(items: list[str]) -> dict:
    """``--param KEY=JSON`` items as a dict; text that is not JSON stays a string."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--param must be KEY=VALUE, got {item!r}")
        try:
            parsed = json.loads(value, parse_constant=_reject_constant)
        except ValueError:
            parsed = value
        if isinstance(parsed, str) and parsed.strip().lower() in {"nan", "inf", "-inf", "+inf"}:
            raise ConfigError(f"--param {key.strip()} must be finite, got {value!r}")
        if isinstance(parsed, float) and not math.isfinite(parsed):  # 1e999 parses as inf
            raise ConfigError(f"--param {key.strip()} must be finite, got {value!r}")
        out[key.strip()] = parsed
    return out


def _yaw_text(cfg: dict) -> str:
    deg = cfg.get("yaw_augment_deg") or 0
    return f", turned about the vertical by up to ±{deg:g}°" if deg else ""


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx train``; prints the run directory and its validation figures."""
    if not args.data or not args.out:
        raise ConfigError("--data DIR and --out RUN are required")
    m = args.m if str(args.m) == "all" else parse_int("--m", args.m, R.FEATURE_POINTS)
    nodes = parse_int_list("--nodes", args.nodes, R.Range(0, 10**6, integer=True))
    epochs = parse_int("--epochs", args.epochs, R.EPOCHS)
    threads = parse_int("--threads", args.threads, R.WORKERS)
    params = _params(args.param)
    from cablefx.estimator.feature_path import (
        DEFAULT_GRIPPER_VELOCITY,
        DEFAULT_TOOL_AXIS,
        GRIPPER_VELOCITIES,
    )

    gripper = args.gripper_velocity or DEFAULT_GRIPPER_VELOCITY
    if gripper not in GRIPPER_VELOCITIES:
        raise ConfigError(
            f"--gripper-velocity must be one of {GRIPPER_VELOCITIES}, got {gripper!r}"
        )
    from cablefx.estimator.run_files import METRICS_FILE, is_complete_run
    from cablefx.estimator.training import train

    existed = is_complete_run(args.out)
    out = train(
        args.data,
        args.out,
        model=args.model,
        representation=args.repr,
        m=m,
        feature_config=args.feature_config,
        **corruption(args),
        augment=parse_float("--augment", args.augment, R.AUGMENT),
        n_runs=parse_int("--runs", args.runs, R.RUNS),
        seed=parse_int("--seed", args.seed, R.SEED),
        max_epochs=epochs,
        threads=threads,
        progress=not args.no_progress,
        force=args.force,
        nodes=nodes,
        history=parse_int("--history", args.history, R.HISTORY),
        gripper_velocity=gripper,
        tool_axis=DEFAULT_TOOL_AXIS if args.tool_axis is None else args.tool_axis,
        mirror=args.mirror,
        yaw_augment_deg=(
            0.0
            if args.yaw_augment is None
            else parse_float("--yaw-augment", args.yaw_augment, R.YAW_AUGMENT_DEG)
        ),
        **params,
    )
    if existed and not args.force:
        print(f"{out}: finished run kept (use --force to retrain)")
    val = json.loads((out / METRICS_FILE).read_text())["val"]
    cfg = json.loads((out / "config.json").read_text())
    print(
        f"{out}: {cfg['model']} / {cfg['representation']}, nodes {cfg['node_indices']}, "
        f"gripper velocity {cfg.get('gripper_velocity', 'legacy')}, tool axis "
        f"{'on' if cfg.get('tool_axis') else 'off'}"
        f"{', mirror images' if cfg.get('mirror') else ''}"
        f"{_yaw_text(cfg)}; "
        f"val mean |F err| {val['force_mae_N']:.3f} N, |T err| {val['torque_mae_Nm']:.4f} N·m, "
        f"error ratio F {100 * val['force_error_ratio']:.1f} % T "
        f"{100 * val['torque_error_ratio']:.1f} %; {cfg['timing']['wall_s']:.1f} s wall"
    )
    if "feature_points" in cfg:  # a recording: say what the points are and why
        print(f"feature points {cfg['feature_points']}: {cfg['feature_point_source']}")
    return 0
