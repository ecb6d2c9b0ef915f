"""``cablefx configure``: Algorithm 1 (feature-point configuration) on the training episodes."""

from __future__ import annotations

import argparse
import time

from cablefx.config.errors import ConfigError

HELP = "Choose m feature points on the cable by Algorithm 1 (PLSR + VIP) on the training episodes."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx configure``."""
    parser.add_argument("--data", metavar="DIR", help="data set directory")
    parser.add_argument("--m", default="10", metavar="M", help="feature points (default 10)")
    parser.add_argument("--out", metavar="FILE", help="write the configuration as JSON")
    parser.add_argument("--seed", default="0", metavar="S", help="split seed (default 0)")
    parser.add_argument("--segments", default="10", metavar="K", help="PLSR segments (default 10)")


def parse_int(name: str, text: str | int | None, minimum: int) -> int | None:
    """``text`` as an int >= ``minimum`` (None stays None); ConfigError naming ``name`` else."""
    if text is None:
        return None
    try:
        value = int(text)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be an integer, got {text!r}") from None
    if value < minimum:
        raise ConfigError(f"{name} must be >= {minimum}, got {value}")
    return value


def parse_float(name: str, text: str | float | None, minimum: float = 0.0) -> float | None:
    """``text`` as a finite float >= ``minimum`` (None stays None); ConfigError else."""
    if text is None:
        return None
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, got {text!r}") from None
    if not value >= minimum or value == float("inf"):
        raise ConfigError(f"{name} must be a finite number >= {minimum:g}, got {text}")
    return value


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx configure``; prints the nodes, m0 / m1 and the time taken."""
    if not args.data:
        raise ConfigError("--data DIR is required")
    m = parse_int("--m", args.m, 2)
    seed = parse_int("--seed", args.seed, 0)
    segments = parse_int("--segments", args.segments, 1)
    from cablefx.data.load import load_dataset
    from cablefx.representation import configure_feature_points

    ds = load_dataset(args.data, seed=seed, features=["node_pos", "node_vel", "wrench"])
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
