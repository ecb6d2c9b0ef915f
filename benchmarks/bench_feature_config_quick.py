"""Algorithm 1 (feature-point configuration) on a simulated data set's training episodes.

One PLSR model per training episode (the episode ids are the segments), m = 10 points. Prints the
chosen nodes, the shares m0 / m1, the points per half and the wall time of
``configure_feature_points`` (loading the data is timed apart: it is not part of Algorithm 1).

``python benchmarks/bench_feature_config_quick.py --data /work/data_quick [--vip]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cablefx.data.load import load_dataset
from cablefx.representation import configure_feature_points

FEATURES = ("node_pos", "node_vel", "wrench")


def main(argv: list[str] | None = None) -> None:
    """Run Algorithm 1 once on the training split and print its result and timing.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="data set directory")
    parser.add_argument("--m", type=int, default=10, help="feature points (default 10)")
    parser.add_argument("--vip", action="store_true", help="also print the node VIP profile")
    args = parser.parse_args(argv)

    t0 = time.perf_counter()
    ds = load_dataset(args.data, features=FEATURES)
    frames = ds.frames("train", FEATURES)
    load_s = time.perf_counter() - t0
    length = ds.config.cable.length

    t1 = time.perf_counter()
    cfg = configure_feature_points(
        frames["node_pos"],
        frames["node_vel"],
        frames["wrench"],
        m=args.m,
        length=length,
        segments=frames["episode_index"],
    )
    wall = time.perf_counter() - t1

    n_samples, n_nodes, _ = frames["node_pos"].shape
    print(
        f"data: {args.data}, {len(ds.train_index)} training episodes, {n_samples} frames x "
        f"{n_nodes} nodes, L = {length} m (loaded in {load_s:.2f} s)"
    )
    print(f"nodes: {cfg.node_indices}")
    print(f"arc (m): {tuple(round(float(s), 3) for s in cfg.arc_positions)}")
    print(
        f"m0 = {cfg.m0:.3f}  m1 = {cfg.m1:.3f}  points per half (gripper, clamp) = {cfg.n_per_half}"
    )
    print(f"Algorithm 1 wall time: {wall:.2f} s (target < 60 s)")
    if args.vip:
        vip = np.asarray(cfg.node_vip)
        picked = np.zeros(n_nodes, dtype=int)
        for sel in cfg.segment_selections:
            picked[list(sel)] += 1
        print("node  VIP   episodes with VIP > 1")
        for j in range(n_nodes):
            print(f"{j:4d}  {vip[j]:.3f}  {picked[j]:3d}")


if __name__ == "__main__":
    main()
