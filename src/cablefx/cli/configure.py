"""``cablefx configure``: Algorithm 1 (feature-point configuration) on the training episodes."""

from __future__ import annotations

import argparse
import time

from cablefx.cli.numbers import add_number, parse_int
from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError

HELP = "Choose m feature points on the cable by Algorithm 1 (PLSR + VIP) on the training episodes."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx configure``."""
    parser.add_argument("--data", metavar="DIR", help="data set directory")
    add_number(
        parser,
        "--m",
        R.FEATURE_POINTS,
        "feature points (default 10; at most the cable's nodes)",
        "M",
        default="10",
    )
    parser.add_argument("--out", metavar="FILE", help="write the configuration as JSON")
    add_number(parser, "--seed", R.SEED, "split seed (default 0)", "S", default="0")
    add_number(parser, "--segments", R.SEGMENTS, "PLSR segments (default 10)", "K", default="10")


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx configure``; prints the nodes, m0 / m1 and the time taken."""
    if not args.data:
        raise ConfigError("--data DIR is required")
    m = parse_int("--m", args.m, R.FEATURE_POINTS)
    seed = parse_int("--seed", args.seed, R.SEED)
    segments = parse_int("--segments", args.segments, R.SEGMENTS)
    from cablefx.data.load import load_dataset
    from cablefx.representation import configure_feature_points

    ds = load_dataset(args.data, seed=seed, features=["node_pos", "node_vel", "wrench"])
    if ds.recording is not None:
        raise ConfigError(
            f"{args.data} is a recording: Algorithm 1 ranks every node of a cable and a recording "
            "knows only its markers; cablefx train uses the markers as the feature points"
        )
    frames = ds.frames("train", ["node_pos", "node_vel", "wrench"])
    t0 = time.perf_counter()
    fc = configure_feature_points(
        frames["node_pos"],
        frames["node_vel"],
        frames["wrench"],
        m,
        length=float(ds.config.cable.length),
        segments=segments,
    )
    elapsed = time.perf_counter() - t0
    print(f"feature nodes ({fc.m} of {fc.n_nodes}): {list(fc.node_indices)}")
    print(f"m0 = {fc.m0:.3f} (gripper half), m1 = {fc.m1:.3f}; points per half {fc.n_per_half}")
    print(
        f"Algorithm 1 on {len(frames['wrench'])} samples of {len(ds.train_index)} training "
        f"episodes: {elapsed:.2f} s"
    )
    if args.out:
        print(f"written: {fc.save(args.out)}")
    return 0
