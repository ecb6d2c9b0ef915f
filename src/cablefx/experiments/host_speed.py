"""How fast this host runs the reproduce's work, against the host its estimates came from.

The preset's stage estimates (:mod:`cablefx.experiments.budget`) are wall seconds measured on
one host on one day. The project's own 2-core host ran 2.6x slower in one session than in the
one before, and the first time-left figure then showed 47 % of the wall time (docs/
experiments.md, "Wall time"). :func:`probe_seconds` times a fixed piece of the reproduce's
dominant work (training steps of the quick headline RCEN: train and tables 1-3 are ~80 % of
the quick reproduce), and :class:`HostSpeed` turns it into the factor that scales an estimate
measured beside another probe figure.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

#: The probe's workload: ``PROBE_STEPS`` Adam steps of the quick preset's RCEN (16 channels,
#: a 6-channel 9x9 EFM) on a fixed random batch, timed ``repeats`` times after one warm-up.
PROBE_BATCH = 64
PROBE_STEPS = 3
PROBE_CHANNELS = 16

#: How far one probe may move an estimate. A probe is < 1 s of work, and a hiccup of the host
#: in it (the host drifts by up to 2x within a session) must not make the estimates absurd.
FACTOR_RANGE = (0.25, 4.0)


def probe_seconds(repeats: int = 3) -> float:
    """Median wall seconds of the probe's training steps, at 1 torch thread.

    One thread because the quick reproduce runs its stages side by side with 1 thread each.
    The seed, batch and net are fixed, so every host does the same arithmetic. Torch's
    thread count is restored afterwards.

    Parameters
    ----------
    repeats : int
        Timed repeats (>= 1); the median resists one slow repeat.

    Returns
    -------
    float
        Seconds (> 0) for ``PROBE_STEPS`` steps.
    """
    if int(repeats) < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats!r}")
    import torch

    from cablefx.models.architectures import RCENNet

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        gen = torch.Generator().manual_seed(0)
        x = torch.randn(PROBE_BATCH, 6, 9, 9, generator=gen)
        y = torch.randn(PROBE_BATCH, 6, generator=gen)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(0)
            net = RCENNet(6, 9, 9, channels=PROBE_CHANNELS)
        opt = torch.optim.Adam(net.parameters(), lr=1e-3)

        def step() -> None:
            opt.zero_grad()
            loss = ((net(x) - y) ** 2).mean()
            loss.backward()
            opt.step()

        step()  # warm-up: the first call allocates
        times = []
        for _ in range(int(repeats)):
            t0 = time.perf_counter()
            for _ in range(PROBE_STEPS):
                step()
            times.append(time.perf_counter() - t0)
    finally:
        torch.set_num_threads(threads)
    times.sort()
    return max(times[len(times) // 2], 1e-9)


@dataclass(frozen=True)
class HostSpeed:
    """This host's probe figure, corrected for the other processes' load.

    Attributes
    ----------
    probe_s : float
        :func:`probe_seconds` on a quiet core of this host now (s, > 0). Measured under load,
        the wall figure is divided by the share of a core the probe got: 1 thread beside
        ``busy`` busy cores of ``cores`` gets cores / (busy + 1) of one when busy + 1 > cores.
        The load's own effect on the stages is :meth:`HostLoad.slowdown`'s, not this one's.
    """

    probe_s: float

    def __post_init__(self) -> None:
        if not (isinstance(self.probe_s, (int, float)) and math.isfinite(self.probe_s)):
            raise ValueError(f"probe_s must be finite seconds, got {self.probe_s!r}")
        if self.probe_s <= 0:
            raise ValueError(f"probe_s must be > 0, got {self.probe_s!r}")

    @classmethod
    def measure(cls, cores: int = 1, busy: float = 0.0, repeats: int = 3) -> HostSpeed:
        """Run the probe now; ``cores`` and ``busy`` are :class:`HostLoad`'s figures."""
        wall = probe_seconds(repeats)
        share = min(1.0, max(int(cores), 1) / (max(float(busy), 0.0) + 1.0))
        return cls(round(wall * share, 6))

    def factor(self, reference_s: float | None) -> float:
        """Wall-time factor for an estimate measured where the probe took ``reference_s``.

        Returns 1.0 when ``reference_s`` is unknown (None, not a positive finite number: a
        record written before the probe existed), else probe_s / reference_s within
        :data:`FACTOR_RANGE`.
        """
        if not isinstance(reference_s, (int, float)) or isinstance(reference_s, bool):
            return 1.0
        if not math.isfinite(reference_s) or reference_s <= 0:
            return 1.0
        lo, hi = FACTOR_RANGE
        return min(max(self.probe_s / float(reference_s), lo), hi)
