"""What the per-batch yaw augmentation costs a training: RCEN fits with and without it.

The quick preset's headline RCEN (EFM 6 x 9 x 9, 16 channels, batch 256, lr 2e-3 cosine)
fitted for a few epochs on the same encoded samples, with ``augment=YawAugment(180, 0)`` and
without, in interleaved rounds (plain, turned, plain, turned, ...) on one torch thread, so a
drift of the host's speed hits both alike. Prints each round's two wall times and their
ratio, then the median ratio.

    python benchmarks/bench_augment.py [--samples N] [--epochs E] [--rounds R] [--threads T]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

import cablefx.models as M
from cablefx.models.augment import YawAugment

QUICK_RCEN = dict(channels=16, batch_size=256, lr=2e-3, lr_schedule="cosine", patience=100)


def samples(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """n EFM-shaped samples (6, 9, 9) and wrenches: random, as only the time is measured."""
    rng = np.random.default_rng(seed)
    X = rng.normal(scale=0.05, size=(n, 6, 9, 9))
    y = np.concatenate([X[:, :3].sum(axis=(2, 3)), 0.1 * X[:, 3:].sum(axis=(2, 3))], axis=1)
    return X, y


def fit_seconds(X, y, Xv, yv, epochs: int, augment) -> float:
    est = M.make("rcen", max_epochs=epochs, progress=False, seed=0, **QUICK_RCEN)
    t0 = time.perf_counter()
    est.fit(X, y, Xv, yv, **({} if augment is None else {"augment": augment}))
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=8000)
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    X, y = samples(a.samples)
    Xv, yv = samples(max(a.samples // 8, 2), seed=1)
    aug = YawAugment(180.0, 0)
    ratios = []
    for r in range(a.rounds):
        plain = fit_seconds(X, y, Xv, yv, a.epochs, None)
        turned = fit_seconds(X, y, Xv, yv, a.epochs, aug)
        ratios.append(turned / plain)
        print(f"round {r + 1}: plain {plain:.2f} s, yaw ±180° {turned:.2f} s, "
              f"ratio {ratios[-1]:.3f}", flush=True)  # fmt: skip
    print(f"median ratio (yaw / plain) over {a.rounds} rounds: {statistics.median(ratios):.3f}; "
          f"{a.samples} samples x {a.epochs} epochs, {a.threads} thread(s)")  # fmt: skip


if __name__ == "__main__":
    main()
