"""Algorithm 1 timing on synthetic data of realistic size (20,000 samples x 51 nodes).

Run pinned to two cores:
``taskset -c 0,1 python benchmarks/bench_representation_feature_config.py``.
"""

from __future__ import annotations

import time

from cablefx.representation import configure_feature_points
from cablefx.representation.synthetic import manipulation_data


def main() -> None:
    t0 = time.perf_counter()
    p, v, w = manipulation_data(n_samples=20_000, n_nodes=51)
    t1 = time.perf_counter()
    times = []
    for _ in range(3):
        start = time.perf_counter()
        cfg = configure_feature_points(p, v, w, m=10, length=1.1, segments=10)
        times.append(time.perf_counter() - start)
    print(f"data: {p.shape[0]} samples x {p.shape[1]} nodes, generated in {t1 - t0:.2f} s")
    print(
        f"Algorithm 1 (10 segments, 5 PLS components): best {min(times):.2f} s, "
        f"worst {max(times):.2f} s of 3"
    )
    print(
        f"nodes: {cfg.node_indices}  m0 = {cfg.m0:.3f}  m1 = {cfg.m1:.3f}  "
        f"per half = {cfg.n_per_half}"
    )


if __name__ == "__main__":
    main()
