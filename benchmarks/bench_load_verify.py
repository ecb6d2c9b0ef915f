"""Cost of ``load_dataset``'s integrity checks: SHA-256 verification and value checks.

Usage::

    python benchmarks/bench_load_verify.py [--episodes 20] [--duration 25] [--rounds 7]

Writes a fake-physics data set (41 nodes, 20 Hz: the quick preset's shape, ``--episodes`` x
``--duration`` s) into a temporary folder, then times three loads in interleaved rounds (the
host's speed drifts, so every round measures all three back to back):

* ``unchecked``: the value checks patched out and ``verify=False`` (the loader before the
  checks existed, up to the size comparison, a ``stat``);
* ``verify=False``: size, finiteness, recorded-range and physical checks, no hash;
* ``verify=True``: the default, all of the above plus each file's SHA-256.

Prints the median wall time of each and the ratios against ``unchecked``.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--duration", type=float, default=25.0)
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()

    import cablefx.data.load as load_mod
    from cablefx.data.fake import FakeEpisode
    from cablefx.data.generate import generate
    from cablefx.sim.config import SimConfig

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "ds"
        config = SimConfig(n_episodes=args.episodes, episode_duration=args.duration)
        generate(config, out, workers=1, progress=False, episode_fn=FakeEpisode())
        size = sum(f.stat().st_size for f in (out / "data").glob("*.parquet"))
        checks = load_mod.check_episode_values

        def unchecked() -> None:
            load_mod.check_episode_values = lambda *a, **k: None
            try:
                load_mod.load_dataset(out, verify=False)
            finally:
                load_mod.check_episode_values = checks

        variants = {
            "unchecked": unchecked,
            "verify=False": lambda: load_mod.load_dataset(out, verify=False),
            "verify=True": lambda: load_mod.load_dataset(out, verify=True),
        }
        times: dict[str, list[float]] = {k: [] for k in variants}
        for fn in variants.values():
            fn()  # warm the page cache and the imports
        for _ in range(args.rounds):
            for name, fn in variants.items():
                t0 = time.perf_counter()
                fn()
                times[name].append(time.perf_counter() - t0)
    frames = args.episodes * config.frames_per_episode
    print(f"data set: {args.episodes} episodes x {config.frames_per_episode} frames "
          f"({frames} frames, {config.cable.n_nodes} nodes), {size / 2**20:.1f} MiB of Parquet; "
          f"{args.rounds} interleaved rounds, median")  # fmt: skip
    base = statistics.median(times["unchecked"])
    for name, ts in times.items():
        med = statistics.median(ts)
        print(f"  {name:<13} {med * 1e3:8.1f} ms   x{med / base:.3f} of unchecked")


if __name__ == "__main__":
    main()
