"""Issue 12: more, shorter episodes for the same frames. Train the headline RCEN and PLSR1 on a
data set at the quick budget, then score both, through the real-time path, on test data
sets they never saw.

The learning curve (``learning_curve.py``) found that more episodes are the lever, but twice
the episodes cost twice the simulation. Twice as many episodes of half the length record the
same frames for about the same simulation time and the same training steps per epoch, and
draw twice as many fixture positions, tool tilts, speeds and motion families. The question is
whether that alone buys what the extra episodes bought.

A data set's own validation split depends on its episode length (a short episode spends a
larger share of its time easing in from rest), so arms are compared on *test* data sets:
``cablefx simulate`` with a seed no arm trained on, evaluated whole (``split="all"``). Every
figure is ``cablefx.estimator.evaluate``'s, the deployed path's offline mode.

    python benchmarks/episode_length.py TRAIN_DATA OUT --test NAME=DATA [--test ...]
        [--feature-config FILE] [--epochs E] [--channels C] [--seed S] [--generalization]
        [--mirror] [--yaw DEG] [--tool-axis]

Per test set it prints RCEN's whole-set force / torque error ratios, the ratios over the
frames whose ±0.5 s window speed is <= 0.25 m/s, and RCEN's mean force error below PLSR1's.
An OUT that already holds trained runs reuses them (give every arm its own OUT).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import cover_quick as cq  # noqa: E402
import learning_curve as lc  # noqa: E402
from cablefx.estimator.evaluate import evaluate  # noqa: E402


def slow_windows(result: dict, top: float = 0.25) -> tuple[float, float]:
    """Force / torque error ratios over the frames whose window speed is <= ``top`` m/s:
    ``evaluate``'s window-speed bins up to ``top`` pooled."""
    rows = [r for r in result["by_window_speed"] if r["hi"] <= top and r["n_samples"]]
    return cq.pooled([(r["n_samples"], r["force_error_ratio"], r["torque_error_ratio"])
                      for r in rows])  # fmt: skip


def score(root: Path, name: str, data: Path) -> str:
    """One line: RCEN and PLSR1 of ``root`` evaluated on the whole of ``data``."""
    res = {}
    for run in ("plsr1", "rcen"):
        out = root / f"test_{name}" / run
        res[run] = evaluate(root / "train" / run, data, split="all", out_dir=out, latency_calls=0)
    r, p = res["rcen"]["overall"], res["plsr1"]["overall"]
    slow = slow_windows(res["rcen"])
    below = 1 - r["force_mae_N"] / p["force_mae_N"]
    return (
        f"test {name} ({len(res['rcen']['episodes'])} episodes): RCEN force "
        f"{r['force_error_ratio']:.4f}, torque {r['torque_error_ratio']:.4f}; windows <= 0.25 "
        f"m/s: force {slow[0]:.4f}, torque {slow[1]:.4f}; below PLSR1 {below:.4f} "
        f"({r['force_mae_N']:.3f} vs {p['force_mae_N']:.3f} N; PLSR1 force "
        f"{p['force_error_ratio']:.4f})"
    )


def _args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", type=Path, help="the training data set (its own split is used)")
    ap.add_argument("out", type=Path)
    ap.add_argument("--test", action="append", default=[], metavar="NAME=DATA", required=True)
    ap.add_argument("--feature-config", type=Path, help="default: Algorithm 1 on DATA's split")
    ap.add_argument("--epochs", type=int, default=None, help="RCEN epochs (quick budget: 30)")
    ap.add_argument("--channels", type=int, default=None, help="RCEN channels (quick: 16)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--generalization", action="store_true", help="also the stage's rows")
    ap.add_argument("--mirror", action="store_true", help="train with the mirror images")
    ap.add_argument(
        "--yaw", type=float, default=0.0, metavar="DEG",
        help="RCEN's per-batch rotations about the vertical, up to +-DEG degrees",
    )  # fmt: skip
    ap.add_argument("--tool-axis", action="store_true", help="train both with the tool axis")
    a = ap.parse_args()
    tests = [t.split("=", 1) for t in a.test]
    if any(len(t) != 2 or not Path(t[1]).is_dir() for t in tests):
        ap.error(f"--test takes NAME=DATA with DATA a data set directory, got {a.test}")
    a.test = [(n, Path(d)) for n, d in tests]
    return a


def main() -> None:
    a = _args()
    root = a.out
    sim, fc = lc.arm_root(root, a.data, a.feature_config)
    wall: dict[str, float] = {}
    if fc is None:
        t0 = time.time()
        fc = cq.configure(root)
        wall["configure"] = time.time() - t0
    extra = {"mirror": True} if a.mirror else {}
    if a.yaw:
        extra["yaw_augment_deg"] = a.yaw
    if a.tool_axis:
        extra["tool_axis"] = True
    wall.update(lc.train_pair(root, sim, fc, a.epochs, a.channels, a.seed, a.threads, **extra))
    cq._report_pair(root, "plsr1", "rcen", 1)  # the data set's own validation split
    for name, data in a.test:
        print(score(root, name, data), flush=True)
    if a.generalization:
        t0 = time.time()
        lc.generalization(root)
        wall["generalization"] = time.time() - t0
    print("wall s:", {k: round(v, 1) for k, v in wall.items()})


if __name__ == "__main__":
    main()
