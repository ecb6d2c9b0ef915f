"""Is there a faster CPU convolution for the quick RCEN's training step, for free?

Issue 19's stages are ~90 % training, and a profile puts that in conv2d forward and backward.
This times one Adam step of the quick preset's RCEN (16 channels, the 6×9×9 EFM, batch 256,
one torch thread) three ways, in interleaved rounds: PyTorch's default (oneDNN, NCHW),
``channels_last`` memory format, and oneDNN disabled; it prints ms per step and each ratio to
the default of the same round.

    python benchmarks/bench_conv_layout.py [--rounds 3] [--steps 30]
"""

from __future__ import annotations

import argparse
import time

import torch

from cablefx.models.architectures import RCENNet

VARIANTS = {
    "default": {"channels_last": False, "mkldnn": True},
    "channels_last": {"channels_last": True, "mkldnn": True},
    "no_mkldnn": {"channels_last": False, "mkldnn": False},
}


def _setup(channels_last: bool) -> tuple:
    torch.manual_seed(0)
    net = RCENNet(6, 9, 9, channels=16)
    x, y = torch.randn(256, 6, 9, 9), torch.randn(256, 6)
    if channels_last:
        net = net.to(memory_format=torch.channels_last)
        x = x.contiguous(memory_format=torch.channels_last)
    return net, x, y, torch.optim.Adam(net.parameters(), 1e-3)


def _step(net, x, y, opt) -> None:
    opt.zero_grad()
    ((net(x) - y) ** 2).mean().backward()
    opt.step()


def time_variant(channels_last: bool, mkldnn: bool, steps: int) -> float:
    """Milliseconds per training step (after 3 warm-up steps)."""
    torch.backends.mkldnn.enabled = mkldnn
    try:
        net, x, y, opt = _setup(channels_last)
        for _ in range(3):
            _step(net, x, y, opt)
        t0 = time.perf_counter()
        for _ in range(steps):
            _step(net, x, y, opt)
        return (time.perf_counter() - t0) / steps * 1e3
    finally:
        torch.backends.mkldnn.enabled = True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=30)
    a = ap.parse_args()
    torch.set_num_threads(1)
    res: dict[str, list[float]] = {k: [] for k in VARIANTS}
    for _ in range(a.rounds):
        for name, v in VARIANTS.items():
            res[name].append(time_variant(v["channels_last"], v["mkldnn"], a.steps))
    for name, ms in res.items():
        ratios = [m / d for m, d in zip(ms, res["default"], strict=True)]
        print(f"{name:14s} ms/step {' '.join(f'{m:.1f}' for m in ms)}   "
              f"× default {' '.join(f'{r:.3f}' for r in ratios)}")  # fmt: skip


if __name__ == "__main__":
    main()
