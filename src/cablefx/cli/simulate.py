"""``cablefx simulate``: generate a data set of simulated episodes.

Numbers are parsed here rather than by argparse so that every bad argument gets the dispatcher's
one-line error instead of argparse's usage block.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from typing import Any

from cablefx.cli import options
from cablefx.cli.numbers import add_number, parse_float, parse_int
from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError

HELP = "Simulate the UR5e handling the cable and write a data set (resumable)."

# Wall seconds per simulated second per core, used for the up-front cost estimate: measured on
# the quick preset on a 2-core machine with both cores busy (0.34 s with the lumped twist, about
# 3x real time per core, trajectories, settling and recording included; 0.38 s before). The
# run's summary prints the measured value.
ASSUMED_SECONDS_PER_SIM_SECOND = 0.34


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx simulate``."""
    options.add_preset(parser)
    parser.add_argument("--out", metavar="DIR", help="data set directory (created; resumed)")
    options.add_cable(parser, "simulate this cable instead of the default (e.g. cablefx identify's "
              "cable.json); it is saved in the data set's meta/info.json")  # fmt: skip
    add_number(parser, "--episodes", R.N_EPISODES, "number of episodes (preset's default)", "N")
    add_number(
        parser,
        "--duration",
        R.EPISODE_DURATION,
        f"seconds recorded per episode (at least {R.MIN_FRAMES} recorded frames)",
        "S",
    )
    add_number(
        parser,
        "--speed",
        R.SPEED,
        "manipulation speed, m/s: one value, or LOW HIGH to draw each episode's speed "
        "log-uniformly (preset's default: 0.1 1.0)",
        "V",
        nargs="+",
    )
    options.add_workers(parser)
    add_number(parser, "--seed", R.SEED, "base seed; episode i depends on (seed, i)", "S")
    options.add_ray(parser, "run")
    parser.add_argument(
        "--camera",
        action="store_true",
        help="also record the camera-measured feature points (rendered ArUco marker cubes, "
        "60 Hz, 3 ms exposure, motion blur); needs OpenCV (pip install 'cablefx[camera]') and "
        "MUJOCO_GL=egl without a display",
    )
    parser.add_argument(
        "--feature-config",
        metavar="FILE",
        help="with --camera: put the cubes on this feature_config.json's interior points "
        "(default: the quick configuration's 4 8 12 15 19 23 30 40)",
    )
    add_number(
        parser, "--exposure", R.EXPOSURE, "with --camera: exposure time, s (default 0.003)", "S"
    )
    add_number(
        parser,
        "--subframes",
        R.SUBFRAMES,
        "with --camera: renders averaged per frame for motion blur (default 3)",
        "N",
    )
    parser.add_argument(
        "--wait",
        action="store_true",
        help="if another simulate is writing into --out, wait for it to finish instead of "
        "refusing (then resume its data set)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_config(args: argparse.Namespace) -> Any:
    """The SimConfig that ``args`` ask for (preset plus overrides); ConfigError if invalid."""
    from cablefx.sim.config import get_preset

    config = get_preset(args.preset)
    changes: dict[str, Any] = {}
    episodes = parse_int("--episodes", args.episodes, R.N_EPISODES)
    duration = parse_float("--duration", args.duration, R.EPISODE_DURATION)
    seed = parse_int("--seed", args.seed, R.SEED)
    if episodes is not None:
        changes["n_episodes"] = episodes
    if duration is not None:
        changes["episode_duration"] = duration
    if seed is not None:
        changes["seed"] = seed
    cable = options.cable_arg(getattr(args, "cable", None))
    if cable is not None:
        changes["cable"] = cable
    speed = getattr(args, "speed", None)
    if speed is not None:
        if len(speed) not in (1, 2):
            raise ConfigError(f"--speed takes one value or LOW HIGH (m/s), got {len(speed)} values")
        lo, hi = (parse_float("--speed", v, R.SPEED) for v in (speed[0], speed[-1]))
        # TrajectoryConfig validates the order and names the problem if LOW > HIGH.
        changes["trajectory"] = dataclasses.replace(config.trajectory, speed_range=(lo, hi))
    return config.replace(**changes) if changes else config


def build_camera(args: argparse.Namespace) -> Any:
    """The CameraConfig that ``args`` ask for (None without ``--camera``); ConfigError if bad."""
    given = [f"--{n}" for n in ("feature-config", "exposure", "subframes")]
    used = [g for g in given if getattr(args, g[2:].replace("-", "_"), None) is not None]
    if not getattr(args, "camera", False):
        if used:
            raise ConfigError(f"{', '.join(used)} need --camera")
        return None
    try:
        from cablefx.sim.camera import CameraConfig
    except ImportError as exc:
        raise ConfigError(f"--camera needs OpenCV: pip install 'cablefx[camera]' ({exc})") from None
    changes: dict[str, Any] = {}
    if args.feature_config is not None:
        from cablefx.representation import FeatureConfig

        # FeatureConfig.load names the file and the problem (missing, not JSON, malformed).
        fc = FeatureConfig.load(args.feature_config)
        changes["nodes"] = tuple(i for i in fc.node_indices if 0 < i < fc.n_nodes - 1)
    exposure = parse_float("--exposure", args.exposure, R.EXPOSURE)
    if exposure is not None:
        changes["exposure"] = exposure
    subframes = parse_int("--subframes", args.subframes, R.SUBFRAMES)
    if subframes is not None:
        changes["subframes"] = subframes
    return CameraConfig(**changes)


def estimate_cost(config: Any, workers: int) -> str:
    """One line: the estimated wall time of generating ``config`` on ``workers`` cores."""
    sim_s = config.n_episodes * (config.episode_duration + config.sim.settle_time)
    core_s = sim_s * ASSUMED_SECONDS_PER_SIM_SECOND
    wall = core_s / max(workers, 1)
    return (
        f"estimated cost: {config.n_episodes} episodes x ({config.episode_duration:g} s + "
        f"{config.sim.settle_time:g} s settling) x {ASSUMED_SECONDS_PER_SIM_SECOND:g} s per "
        f"simulated s per core / {workers} workers = {_duration(wall)} wall "
        f"({core_s / 3600:.2f} core-hours, {config.n_episodes * config.frames_per_episode} samples)"
    )


# Wall seconds per rendered 1280x960 sub-frame and per detection on this 2-core machine
# (software OpenGL, no shadows or MSAA), measured with both cores busy: ~70 ms each.
ASSUMED_RENDER_S = 0.07
ASSUMED_DETECT_S = 0.07


def camera_cost(config: Any, camera: Any, workers: int) -> str:
    """One line: the camera's extra cost (frames reported at the record rate are rendered)."""
    frames = config.n_episodes * config.frames_per_episode
    core_s = frames * (camera.subframes * ASSUMED_RENDER_S + ASSUMED_DETECT_S)
    return (
        f"camera: {frames} frames x ({camera.subframes} renders x {ASSUMED_RENDER_S * 1e3:.0f} "
        f"ms + {ASSUMED_DETECT_S * 1e3:.0f} ms detection) / {workers} workers = "
        f"+{_duration(core_s / max(workers, 1))} wall"
    )


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx simulate``; returns the exit code (1 when no episode could be finished)."""
    if not args.out:
        raise ConfigError("--out DIR is required (the data set directory)")
    config = build_config(args)
    camera = build_camera(args)
    workers = options.workers_arg(args.workers)
    options.ray_arg(args.ray)

    from cablefx.data import generate as gen  # the module: tests replace gen.generate

    shown_workers = workers or (None if args.ray else os.cpu_count() or 1)
    if shown_workers is not None:
        print(estimate_cost(config, shown_workers), flush=True)
    else:
        print(estimate_cost(config, 1).replace("/ 1 workers", "/ (Ray cluster CPUs)"), flush=True)
    if camera is not None:
        print(camera_cost(config, camera, shown_workers or 1), flush=True)
    summary = gen.generate(
        config,
        args.out,
        workers=workers,
        ray_address=args.ray,
        progress=not args.no_progress,
        **({"wait": True} if getattr(args, "wait", False) else {}),
        **({"camera": camera} if camera is not None else {}),
    )
    if args.no_progress:
        print(summary.text(), flush=True)
    return 0 if summary.n_finished > 0 else 1
