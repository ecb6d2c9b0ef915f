"""Time per tick of examples/robot_loop.py on one core: estimate + decoupling + command.

Usage::

    python benchmarks/bench_robot_loop.py [--run RUN | --channels 16] [--ticks 2000] [--rounds 5]

Without ``--run`` an RCEN of ``--channels`` width (default 16, the quick reproduce's headline
model; the paper preset's is 64; 4 blocks, EFM, m = 10) is trained for one epoch on a tiny fake
data set in a temporary folder and exported to ONNX (latency does not depend on accuracy).
The loop runs on the simulator backend with a new camera frame on *every* tick (the worst
case: one ONNX inference per tick) and the hold command (``servo_j``).

Timed per tick: ``robot.read()`` + ``estimator.step`` (ONNX Runtime, one thread) +
``cable_wrench_from_wrist`` + the payload compensation + ``servo_j``; *not* timed: the
simulator's physics step (``robot.wait_period()``), which a real robot does on its own.
Pinned to core 0 (``os.sched_setaffinity``), torch and ONNX Runtime at one thread.

Three variants in interleaved rounds (the host's speed drifts): the loop with the physics
between ticks; the loop with the physics frozen (``wait_period`` only advances the clock: no
MuJoCo step evicts the estimator from the caches, as on a robot where the physics is real);
and the baseline ``estimator.step`` alone on the same frames. The ratios to the baseline are
the robot side's cost (read, decoupling, command, cold caches). Every figure is the median
over the rounds of each round's p50 / p99.
"""

from __future__ import annotations

import argparse
import os
import runpy
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

TARGET_P99_MS = 1.0  # issue 14: p99 per tick <= 1 ms on one core with ONNX Runtime
EXAMPLE = Path(__file__).parents[1] / "examples" / "robot_loop.py"


def _example() -> SimpleNamespace:
    """examples/robot_loop.py's names, run as a module (not __main__), by attribute."""
    return SimpleNamespace(**runpy.run_path(str(EXAMPLE), run_name="robot_loop_example"))


def _scratch_run(out: Path, channels: int) -> Path:
    """An RCEN of ``channels`` width, one epoch, on a fake data set (11 nodes), exported to ONNX."""
    from cablefx.config.cable import CableSpec
    from cablefx.data.fake import FakeEpisode
    from cablefx.data.generate import generate
    from cablefx.estimator.export import export_run_onnx
    from cablefx.estimator.training import train
    from cablefx.sim.config import SimConfig

    cfg = SimConfig(cable=CableSpec(n_segments=10), n_episodes=6, episode_duration=2.0, seed=3)
    generate(cfg, out / "ds", workers=1, progress=False, episode_fn=FakeEpisode())
    run = train(out / "ds", out / "rcen", model="rcen", representation="efm", m=10,
                channels=channels, max_epochs=1, progress=False, threads=1,
                device="cpu")  # fmt: skip
    export_run_onnx(run)
    return run


#: A clamp orientation for a tool-axis run (its value does not change the cost).
_UPRIGHT = np.eye(3)


def _step_only(est, frames: np.ndarray, twists: np.ndarray, period: float) -> np.ndarray:
    """Seconds per ``estimator.step`` with a new frame each call (the baseline)."""
    est.reset()
    out = np.empty(len(frames))
    for i, (p, tw) in enumerate(zip(frames, twists, strict=True)):
        t = (i + 1) * period
        c0 = time.perf_counter()
        est.step(t, p, twist=tw, frame_time=t, orientation=_UPRIGHT)
        out[i] = time.perf_counter() - c0
    return out


def _frozen(robot):
    """The same robot with its physics frozen: ``wait_period`` only advances the clock, so no
    MuJoCo step runs between ticks (and evicts the estimator from the caches)."""

    def advance() -> None:
        robot.scene.data.time += robot.period

    return advance


def _rounds(ex, est, robot, payload, a) -> dict[str, list]:
    """Interleaved rounds of the three variants; per round (p50, p99) in ms."""
    markers = ex.SimMarkers(robot, est.node_indices, rate_hz=a.hz)  # a frame every tick
    seconds = a.ticks * robot.period
    ex.run_loop(robot, est, payload, markers, 0.2, "hold")  # warm-up
    frames = np.stack([robot.feature_points(est.node_indices)] * a.ticks)
    twists = np.zeros((a.ticks, 6))
    physics, frozen = robot.wait_period, _frozen(robot)
    out: dict[str, list] = {"tick": [], "frozen": [], "step": []}
    for _ in range(a.rounds):
        for name, wait in (("tick", physics), ("frozen", frozen)):
            robot.wait_period = wait
            est.reset()
            log = ex.run_loop(robot, est, payload, markers, seconds, "hold")
            assert np.isfinite(log.estimate).all(), "the estimator refused the simulated frames"
            out[name].append(np.percentile(log.tick_seconds, [50, 99]) * 1e3)
        robot.wait_period = physics
        t = _step_only(est, frames, twists, robot.period)
        out["step"].append(np.percentile(t, [50, 99]) * 1e3)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", type=Path, help="a run directory with model.onnx")
    ap.add_argument("--channels", type=int, default=16, help="RCEN width without --run")
    ap.add_argument("--ticks", type=int, default=2000, help="ticks per round")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--hz", type=float, default=500.0)
    a = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {0})
    import torch

    torch.set_num_threads(1)
    from cablefx.estimator import CableEffectEstimator

    ex = _example()
    with tempfile.TemporaryDirectory() as tmp:
        run = a.run or _scratch_run(Path(tmp), a.channels)
        est = CableEffectEstimator.load(run, onnx=True, on_insufficient="nan")
        robot, payload, _ = ex.simulated_cell(est, a.hz)
        res = _rounds(ex, est, robot, payload, a)
        robot.close()
    med = {k: np.median(v, axis=0) for k, v in res.items()}
    model = f"run {a.run}" if a.run else f"scratch RCEN {a.channels} channels"
    print(f"robot loop, {a.rounds} interleaved rounds x {a.ticks} ticks at {a.hz:g} Hz, one "
          f"core, ONNX Runtime, {model}, m = {est.n_points}, {est.representation}, a new "
          "frame every tick; the physics step is never timed")  # fmt: skip
    labels = {
        "tick": "tick, physics between ticks (read + estimate + decoupling + command)",
        "frozen": "tick, physics frozen (clock only; as on a robot)",
        "step": "baseline: estimator.step alone, same frames",
    }
    for k, label in labels.items():
        print(f"  {label}: p50 {med[k][0]:.3f} ms, p99 {med[k][1]:.3f} ms")
    for k in ("tick", "frozen"):
        r = med[k] / med["step"]
        print(f"  ratio {k} / step: p50 {r[0]:.2f}, p99 {r[1]:.2f}")
    print(f"  per round tick p99, ms: {np.round([t[1] for t in res['tick']], 3).tolist()}")
    print(f"  target: tick p99 <= {TARGET_P99_MS:g} ms")
    return 0 if med["tick"][1] <= TARGET_P99_MS else 1


if __name__ == "__main__":
    sys.exit(main())
