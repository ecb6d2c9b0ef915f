"""Per-frame cost of the marker tracker against one filterpy KalmanFilter per marker.

    python benchmarks/bench_tracking.py [--markers 10] [--frames 300] [--rounds 5]

Both filter the same noisy frames with the same constant-velocity model (filterpy: predict +
update of a 6-state filter per marker, ``F``/``Q`` rebuilt for each frame's time step, no
gating; ours: the whole :class:`~cablefx.perception.tracking.MarkerTracker` step, gating and
the geometry test included). Rounds alternate the two so that the host's drifting speed
affects both alike; prints the median µs per frame of each and their ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from filterpy.common import Q_continuous_white_noise
from filterpy.kalman import KalmanFilter

from cablefx.perception.tracking import MarkerTracker, TrackerConfig


def frames(m: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(n,) times at 1 kHz and (n, m, 3) noisy points of a translating straight cable."""
    t = np.arange(n) * 1e-3
    z = np.zeros((n, m, 3))
    z[..., 0] = np.linspace(0, 1, m)
    z[..., 1] = 0.3 * t[:, None]
    return t, z + np.random.default_rng(0).normal(0, 1e-3, z.shape)


def ours(t: np.ndarray, z: np.ndarray, cfg: TrackerConfig) -> float:
    tr = MarkerTracker(np.linspace(0, 1, z.shape[1]), cfg)
    t0 = time.perf_counter()
    for k in range(len(t)):
        tr.update(z[k], t[k])
    return (time.perf_counter() - t0) / len(t)


def filterpy_bank(t: np.ndarray, z: np.ndarray, cfg: TrackerConfig) -> float:
    kfs = []
    for i in range(z.shape[1]):
        kf = KalmanFilter(dim_x=6, dim_z=3)
        kf.x = np.r_[z[0, i], np.zeros(3)]
        kf.H = np.hstack([np.eye(3), np.zeros((3, 3))])
        kf.R = np.eye(3) * cfg.sigma**2
        kfs.append(kf)
    t0 = time.perf_counter()
    for k in range(1, len(t)):
        dt = t[k] - t[k - 1]
        f = np.kron(np.array([[1.0, dt], [0.0, 1.0]]), np.eye(3))
        q = Q_continuous_white_noise(2, dt, cfg.q, block_size=3, order_by_dim=False)
        for i, kf in enumerate(kfs):
            kf.F, kf.Q = f, q
            kf.predict()
            kf.update(z[k, i])
    return (time.perf_counter() - t0) / (len(t) - 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markers", type=int, default=10)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    t, z = frames(args.markers, args.frames)
    cfg = TrackerConfig()
    a, b = [], []
    for _ in range(args.rounds):
        a.append(ours(t, z, cfg))
        b.append(filterpy_bank(t, z, cfg))
    ma, mb = 1e6 * np.median(a), 1e6 * np.median(b)
    print(f"{args.markers} markers, {args.frames} frames, {args.rounds} interleaved rounds")
    print(f"MarkerTracker (gating + geometry): {ma:8.1f} µs/frame")
    print(f"filterpy, one KalmanFilter each:   {mb:8.1f} µs/frame")
    print(f"filterpy / MarkerTracker:          {mb / ma:8.2f}")


if __name__ == "__main__":
    main()
