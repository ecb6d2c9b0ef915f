"""A 500 Hz loop on a robot: markers and F/T in, the cable's wrench out, the rest reported.

Run: ``python examples/robot_loop.py RUN_DIR`` (a run from ``cablefx train``, exported with
``cablefx export --run RUN_DIR --onnx``). By default it runs on the simulator: it first
calibrates the payload in six static poses without the cable, then loads the cable and loops.
On a UR arm: ``--backend ur_rtde --host 192.168.0.2 --payload payload.json --markers
mycell.markers:make`` (the payload from the same calibration on the robot,
``cablefx.robot.payload.calibrate_payload``; ``make(robot, estimator)`` returns your marker
source, a callable like :class:`SimMarkers`). See docs/robot_loop.md.

Each tick (``robot.period``):

1. ``robot.read()``: joints, TCP pose and twist, wrist F/T in the sensor frame;
2. when a camera frame arrived: ``estimator.step(t, markers, twist=..., frame_time=...,
   orientation=...)`` (the TCP rotation; a tool-axis run needs it)
   (between frames ``step(t)`` returns the cached estimate);
3. decoupling: the wrist minus the payload, at the clamp in world axes
   (``cable_wrench_from_wrist``), minus the estimated cable wrench = the wrench from
   everything other than the cable ("payload compensation");
4. optionally a command (``servo_j``); then ``robot.wait_period()``.

The time of 1–4 without the wait (the simulator's physics) is recorded per tick.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from dataclasses import dataclass

import numpy as np

from cablefx.config.cable import CableSpec
from cablefx.estimator import CableEffectEstimator
from cablefx.robot.interface import make_robot
from cablefx.robot.payload import (
    PayloadParams,
    cable_wrench_from_wrist,
    calibrate_payload,
    calibration_poses,
)
from cablefx.sim.trajectory import Q_HOME


@dataclass
class LoopLog:
    """What the loop saw, one row per tick: s, and N / N·m at the clamp in world axes."""

    t: np.ndarray  # (T,) robot clock, s
    estimate: np.ndarray  # (T, 6) estimated cable wrench
    at_clamp: np.ndarray  # (T, 6) wrist − payload, at the clamp
    other: np.ndarray  # (T, 6) at_clamp − estimate: everything but the cable
    tick_seconds: np.ndarray  # (T,) wall time of read + estimate + decoupling + command


class SimMarkers:
    """The simulator's cable nodes at the run's feature points, as a camera at ``rate_hz``.

    ``__call__(t)`` returns ``(positions (m, 3) m, frame_time s)`` when a frame is due, else
    None; ``noise_m`` adds Gaussian noise per coordinate, m.
    """

    def __init__(self, robot, nodes, rate_hz: float = 30.0, noise_m: float = 0.0, seed: int = 0):
        self.robot, self.nodes, self.every = robot, list(nodes), 1.0 / rate_hz
        self.noise, self._rng, self._next = noise_m, np.random.default_rng(seed), None

    def __call__(self, t: float):
        if self._next is not None and t + 1e-9 < self._next:
            return None
        self._next = t + self.every
        p = self.robot.feature_points(self.nodes)
        return (p + self._rng.normal(0, self.noise, p.shape) if self.noise else p), t


def run_loop(robot, estimator, payload: PayloadParams, markers, seconds: float,
             command: str | None = None) -> LoopLog:  # fmt: skip
    """Loop ``seconds`` s of robot time; ``command``: None, "hold" (servo to the start pose)
    or "sway" (a ±0.15 rad, 0.5 Hz swing of the last wrist joint)."""
    if command not in (None, "hold", "sway"):
        raise ValueError(f"command must be None, 'hold' or 'sway', got {command!r}")
    n = int(round(seconds / robot.period))
    log = {k: np.empty((n, 6)) for k in ("estimate", "at_clamp", "other")}
    ts, ticks = np.empty(n), np.empty(n)
    q0, t0 = robot.read().q, None
    swing = np.zeros(6)
    for i in range(n):
        c0 = time.perf_counter()
        s = robot.read()
        t0 = s.t if t0 is None else t0
        frame = markers(s.t)
        if frame is None:
            w_est = estimator.step(s.t)
        else:
            w_est = estimator.step(s.t, frame[0], twist=s.tcp_twist, frame_time=frame[1],
                                   orientation=s.tcp_pose[:3, :3])  # fmt: skip
        w_clamp = cable_wrench_from_wrist(s.wrist_wrench, s.sensor_pose, s.tcp_pose[:3, 3],
                                          payload)  # fmt: skip
        if command == "hold":
            robot.servo_j(q0)
        elif command == "sway":
            swing[5] = 0.15 * np.sin(np.pi * (s.t - t0))
            robot.servo_j(q0 + swing)
        ticks[i] = time.perf_counter() - c0
        ts[i] = s.t
        log["estimate"][i], log["at_clamp"][i], log["other"][i] = w_est, w_clamp, w_clamp - w_est
        robot.wait_period()
    return LoopLog(ts, log["estimate"], log["at_clamp"], log["other"], ticks)


def simulated_cell(estimator, hz: float = 500.0, force_noise: float = 0.2, seed: int = 0):
    """A calibrated simulated cell for ``estimator``'s cable: ``(robot, payload, fit)``.

    The payload is identified on the arm without the cable (six poses, 0.5 s each), then the
    cable (the run's length and node count) is put in and settled, as on a real cell.
    """
    sensor = dict(force_noise=force_noise, torque_noise=0.05 * force_noise,
                  force_bias=(0.5, -0.3, 0.8), torque_bias=(0.02, -0.01, 0.015))  # fmt: skip
    bare = make_robot("mujoco", with_cable=False, settle=0.2, frequency=hz, seed=seed, **sensor)
    fit = calibrate_payload(bare, calibration_poses(Q_HOME), move_time=0.5, settle=0.2, samples=200)
    cable = CableSpec(length=estimator.cable_length, n_segments=estimator.config["n_nodes"] - 1)
    robot = make_robot("mujoco", cable=cable, settle=6.0, frequency=hz, seed=seed + 1, **sensor)
    return robot, fit.params, fit


def _marker_source(spec: str, robot, estimator):
    """``MODULE:FACTORY`` → ``FACTORY(robot, estimator)``, a callable ``t -> frame | None``."""
    module, _, name = spec.partition(":")
    if not module or not name:
        raise SystemExit(f"--markers must be MODULE:FACTORY, got {spec!r}")
    return getattr(importlib.import_module(module), name)(robot, estimator)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--backend", default="mujoco", help="mujoco (default) or ur_rtde")
    ap.add_argument("--host", help="robot IP (ur_rtde)")
    ap.add_argument("--payload", help="payload.json from the calibration (ur_rtde)")
    ap.add_argument("--markers", help="MODULE:FACTORY of the marker source (ur_rtde)")
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--hz", type=float, default=500.0)
    ap.add_argument("--camera-hz", type=float, default=30.0)
    ap.add_argument("--command", choices=["hold", "sway"])
    a = ap.parse_args(argv)
    est = CableEffectEstimator.load(a.run_dir, onnx=True, on_insufficient="nan")
    if a.backend == "mujoco":
        robot, payload, fit = simulated_cell(est, a.hz)
        print(f"payload: {fit.params.mass:.4f} ± {fit.mass_std:.4f} kg, "
              f"com {np.round(fit.params.com, 4)} m")  # fmt: skip
        markers = SimMarkers(robot, est.node_indices, a.camera_hz)
    else:
        if not (a.payload and a.markers):
            ap.error("a real robot needs --payload (the calibration's file) and --markers")
        payload = PayloadParams.load(a.payload)
        robot = make_robot(a.backend, host=a.host, frequency=a.hz)
        markers = _marker_source(a.markers, robot, est)
    try:
        log = run_loop(robot, est, payload, markers, a.seconds, a.command)
    finally:
        robot.stop()
        robot.close()
    p50, p99 = np.percentile(log.tick_seconds, [50, 99]) * 1e3
    print(f"{len(log.t)} ticks at {a.hz:g} Hz; tick p50 {p50:.3f} ms, p99 {p99:.3f} ms")
    print(f"last: estimate F = {np.round(log.estimate[-1, :3], 3)} N, "
          f"other than the cable F = {np.round(log.other[-1, :3], 3)} N")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
