"""A 1 kHz control loop fed by a 25 Hz camera: the streaming contract of ``step``.

Run: ``python examples/streaming_loop.py RUN_DIR DATA_DIR`` (a run from ``cablefx train`` and
its data set). Every tick calls ``step``; a new camera frame is passed only when one arrived,
with its capture time, and between frames ``step(t)`` returns the cached estimate, so the
velocities are differences between camera frames, never zero followed by a spike.
"""

from __future__ import annotations

import sys

import numpy as np

from cablefx.data.load import load_dataset
from cablefx.estimator import CableEffectEstimator


def run_loop(run_dir: str, data_dir: str, seconds: float = 1.0) -> np.ndarray:
    """The loop over the first validation episode; returns the (ticks, 6) estimates, N, N·m."""
    est = CableEffectEstimator.load(run_dir, on_insufficient="nan")
    ds = load_dataset(data_dir, features=["node_pos", "clamp_twist", "clamp_quat"])
    ep = ds.val[0]
    frames, stamps = ep["node_pos"][:, est.node_indices], ep["time"]
    tick, out, k = 1e-3, [], 0  # control period 1 ms; k: next camera frame to deliver
    for i in range(int(seconds / tick)):
        t = i * tick  # the loop's clock, s (time.monotonic() - t_start on a robot)
        if k < len(stamps) and stamps[k] <= t:
            # A new frame arrived: pass it with its capture time and the gripper twist at that
            # time (a "twist" run, the default, needs it; a "difference" run ignores it). On a
            # robot: its reported TCP speed, or cablefx.robot.jacobian(q) @ qd. And the clamp's
            # orientation (a tool-axis run needs it): on a robot its TCP pose's rotation.
            w = est.step(t, frames[k], twist=ep["clamp_twist"][k], frame_time=float(stamps[k]),
                         orientation=ep["clamp_quat"][k])  # fmt: skip
            k += 1
        else:
            w = est.step(t)  # no new frame: the cached estimate, no inference
        out.append(w)
    return np.array(out)


if __name__ == "__main__":
    wrenches = run_loop(sys.argv[1], sys.argv[2])
    print(f"{len(wrenches)} ticks, last estimate F = {np.round(wrenches[-1, :3], 3)} N")
