"""Real-time factor per core of the full scene (UR5e + 50-segment cable, 1 kHz).

Compares, in the same run, the default model (``n_subchains`` kinematic trees joined by welds,
a twist hinge at every ``twist_stride``-th node), the same split with a twist hinge at every
node (``--stride 1``), the default split with the alternating bending-hinge order
(``SimSettings.hinge_order``), and the naive model: one serial chain closed at both ends, twist
at every node. All variants evaluate the wrench sensors at the 20 Hz record rate and run without
island discovery, as data generation does. This host's speed drifts by tens of per cent within
minutes, so the variants are timed in interleaved rounds and the medians are compared (the
ratios are the robust figures).

    python benchmarks/bench_sim.py [--seconds 2] [--rounds 5]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from cablefx.config import UR5E, CableSpec  # noqa: E402
from cablefx.sim.config import SimSettings, get_preset  # noqa: E402
from cablefx.sim.episode import fixture_pose  # noqa: E402
from cablefx.sim.scene import Scene  # noqa: E402
from cablefx.sim.trajectory import joint_trajectory  # noqa: E402


def settled(
    settings: SimSettings, traj, cable: CableSpec | None = None, with_cable: bool = True
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The scene at the first reference pose after 0.5 s of settling (default cable if None)."""
    scene = Scene(cable or CableSpec(), settings, UR5E, with_cable=with_cable)
    m, d = scene.model, scene.data
    scene.set_robot_state(traj.q[0])
    mujoco.mj_kinematics(m, d)
    if with_cable:
        pose = fixture_pose(scene, np.array([0.4, 0.05, -0.3]), 0.0)
        scene.set_fixture_pose(pose)
        scene.shape_cable()
    d.ctrl[:6] = traj.q[0]
    scene.step(500)
    return m, d


def time_steps(m: mujoco.MjModel, d0: mujoco.MjData, n: int, traj, every: int = 50) -> float:
    """Microseconds per step following ``traj`` for ``n`` steps from a copy of ``d0``.

    As in data generation, the force/torque sensors are evaluated only on the step before each
    20 Hz record (``every`` steps); ``every=1`` evaluates them on every step.
    """
    d = mujoco.MjData(m)
    mujoco.mj_copyData(d, m, d0)
    on = int(m.opt.disableflags)
    off = on | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    t0 = time.perf_counter()
    for k in range(n):
        m.opt.disableflags = on if (k + 1) % every == 0 else off
        d.ctrl[:6] = traj.q[k]
        d.ctrl[6:] = traj.qd[k]
        mujoco.mj_step(m, d)
    wall = time.perf_counter() - t0
    m.opt.disableflags = on
    if not np.all(np.isfinite(d.qpos)):
        raise SystemExit("physics went unstable in the benchmark")
    return wall / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per round")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved timing rounds")
    ap.add_argument("--subchains", type=int, default=SimSettings.n_subchains)
    ap.add_argument("--stride", type=int, default=SimSettings.twist_stride, help="twist stride")
    args = ap.parse_args()
    cfg = get_preset("quick")
    traj = joint_trajectory(cfg.trajectory, args.seconds + 1, 0.3, np.random.default_rng(0))
    # name -> (settings, cable (None: the default 50 segments), with the cable)
    variants = {
        f"{args.subchains} sub-chains, twist every {args.stride}": (
            SimSettings(n_subchains=args.subchains, twist_stride=args.stride, hinge_order="yz"),
            None,
            True,
        ),
        f"{args.subchains} sub-chains, twist every 1": (
            SimSettings(n_subchains=args.subchains, twist_stride=1, hinge_order="yz"),
            None,
            True,
        ),
        "alternating hinge order": (
            SimSettings(
                n_subchains=args.subchains, twist_stride=args.stride, hinge_order="alternating"
            ),
            None,
            True,
        ),
        # Second order in 3-D makes 25 segments as accurate as 50 of the old order there
        # (docs/cable_model.md); sub-chains of 5 segments, as at 50.
        "25 segments, alternating": (
            SimSettings(n_subchains=5, twist_stride=args.stride, hinge_order="alternating"),
            CableSpec(n_segments=25),
            True,
        ),
        "naive single chain": (SimSettings(n_subchains=1, twist_stride=1), None, True),
        # What MuJoCo would still do if the cable were solved elsewhere (the O(n) option).
        "robot only, no cable": (SimSettings(), None, False),
    }
    scenes = {k: settled(v[0], traj, v[1], v[2]) for k, v in variants.items()}
    n = int(args.seconds / SimSettings().timestep)
    print(
        f"mujoco {mujoco.__version__}, 1 kHz, 50 segments unless named, one core, "
        f"{args.rounds} interleaved rounds of {args.seconds:g} s"
    )
    times: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(args.rounds):
        for k, (m, d) in scenes.items():
            times[k].append(time_steps(m, d, n, traj))
    first = next(iter(variants))
    for k, (m, _) in scenes.items():
        us = float(np.median(times[k]))
        rtf = 1e3 / us
        print(
            f"{k:>32s}: nv {m.nv:3d}  median {us:7.1f} us/step (min {min(times[k]):6.1f})  "
            f"real-time factor {rtf:5.2f}x"
        )
    base = np.array(times[first])
    for k in list(variants)[1:]:
        ratio = np.median(np.array(times[k]) / base)
        print(f"step time of {k!r} / the default's: {ratio:.3f} (median of per-round ratios)")
    t0 = time.perf_counter()
    joint_trajectory(cfg.trajectory, 25.0, 0.3, np.random.default_rng(1))
    print(f"trajectory generation for a 25 s episode: {time.perf_counter() - t0:.2f} s")


if __name__ == "__main__":
    main()
