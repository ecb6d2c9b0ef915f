"""Camera measurement against clamp speed: detection rate, marker error and cost per frame.

Renders one short camera episode per speed (quick preset, the camera experiment's legacy
chaotic motion, cubes on the default nodes) for each camera setting, keeps every rendered frame
with its exposure-averaged true cube centres, then measures the same frames with the detector
of this checkout (without and with the cable-tangent prior) and with the detector of a baseline
git revision (``--baseline-rev``, default: the commit before issue 13's perception work). All
timings are interleaved in rounds within this run, so the ratios are robust to the host's
drifting speed (the absolute milliseconds are not).

    MUJOCO_GL=egl python benchmarks/bench_camera_speed.py [--seconds 1] [--rounds 3]
        [--speeds 0.1 0.25 0.5 1.0] [--save-frames DIR | --load-frames DIR]

Figures per speed and setting: frames, missing (undetected points / all), error mean / p95
(mm, detected points against the truth of the frame's exposure), achieved mean point speed.
Costs: ms per rendered sub-frame and ms per detection (medians over rounds).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

import cablefx.sim.camera as sim_camera  # noqa: E402
from cablefx.perception import detect_markers  # noqa: E402
from cablefx.sim.camera import CameraConfig  # noqa: E402
from cablefx.sim.config import LEGACY_TRAJECTORY, get_preset  # noqa: E402
from cablefx.sim.episode import run_episode  # noqa: E402

BASELINE_REV = "a55b2cc"
#: Camera settings compared: the defaults before issue 13 (30 Hz, 10 ms, 4 sub-frames) and
#: today's (60 Hz, 3 ms, 3 sub-frames: about 1 px of image motion between sub-frames at 1 m/s).
SETTINGS = {
    "30Hz/10ms/4": CameraConfig(fps=30.0, exposure=0.01, subframes=4),
    "60Hz/3ms/3": CameraConfig(),
}
PERCEPTION_FILES = ("camera.py", "markers.py", "refine.py", "detect.py")


def baseline_detector(rev: str):
    """``detect_markers`` of revision ``rev`` (its perception files loaded from git under a
    private package name, so both versions run in this process)."""
    root = Path(__file__).resolve().parents[1]
    tmp = Path(tempfile.mkdtemp(prefix="perc_base_"))
    pkg = tmp / "perc_base"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name in PERCEPTION_FILES:
        src = subprocess.run(
            ["git", "-C", str(root), "show", f"{rev}:src/cablefx/perception/{name}"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        (pkg / name).write_text(src.replace("cablefx.perception.", "perc_base."))
    sys.path.insert(0, str(tmp))
    return importlib.import_module("perc_base.detect").detect_markers


def record_frames(setting: CameraConfig, speed: float, seconds: float, seed: int):
    """Rendered frames of one episode: list of (image, truth (M, 3) m), ms per sub-frame and
    the mean speed of the cube nodes (m/s)."""
    cfg = get_preset("quick")
    traj = dataclasses.replace(cfg.trajectory, **LEGACY_TRAJECTORY, speed_range=(speed, speed))
    cfg = cfg.replace(n_episodes=1, episode_duration=seconds, trajectory=traj, seed=seed)
    frames = []
    real = sim_camera.detect_markers

    def keep(image, *args, **kwargs):
        frames.append([image.copy(), kwargs["timestamp"]])
        return real(image, *args, **kwargs)

    sim_camera.detect_markers = keep
    try:
        res = run_episode(cfg, 0, camera=setting)
    finally:
        sim_camera.detect_markers = real
    a = res.arrays
    out = []
    for image, t in frames:
        k = np.flatnonzero(a["camera_time"] == t)
        if k.size:
            out.append((image, a["camera_true_pos"][k[0]]))
    speed = float(np.linalg.norm(a["node_vel"][:, list(setting.nodes)], axis=-1).mean())
    return out, res.meta["camera_render_ms"], speed


def measure(detect, frames, setting: CameraConfig, prior: bool):
    """Per-point errors (mm, NaN = missing) of all frames and ms per detection."""
    cubes = setting.cubes()
    spec = setting.spec()
    kw = {"prior": cubes.cable_prior()} if prior else {}
    errs, t0 = [], time.perf_counter()
    for image, truth in frames:
        f = detect(
            image,
            spec,
            cubes.marker_size,
            cubes.cube_size,
            cubes.ids_to_points(),
            n_points=len(cubes.nodes),
            **kw,
        )
        errs.append(1e3 * np.linalg.norm(f.positions - truth, axis=1))
    ms = 1e3 * (time.perf_counter() - t0) / max(len(frames), 1)
    return np.concatenate(errs) if errs else np.zeros(0), ms


def summary(err: np.ndarray) -> str:
    seen = np.isfinite(err)
    if not seen.any():
        return f"missing {100:5.1f} %  error      -"
    e = err[seen]
    return (
        f"missing {100 * (1 - seen.mean()):5.1f} %  error {e.mean():5.2f} / "
        f"{np.percentile(e, 95):5.2f} mm"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=float, nargs="+", default=[0.1, 0.25, 0.5, 1.0])
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--baseline-rev", default=BASELINE_REV)
    ap.add_argument("--save-frames", type=Path)
    ap.add_argument("--load-frames", type=Path)
    args = ap.parse_args()

    frames, render_ms, speeds = {}, {}, {}
    for v in args.speeds:  # the settings interleaved, speed by speed
        for name, setting in SETTINGS.items():
            key = (name, v)
            path = args.load_frames and args.load_frames / f"{name.replace('/', '_')}_{v:g}.npz"
            if path and path.exists():
                z = np.load(path)
                frames[key] = list(zip(z["images"], z["truth"], strict=True))
                render_ms[key], speeds[key] = [float(z["render_ms"])], float(z["speed"])
                continue
            fr, ms, sp = record_frames(setting, v, args.seconds, args.seed)
            frames[key], render_ms[key], speeds[key] = fr, [ms], sp
            if args.save_frames:
                args.save_frames.mkdir(parents=True, exist_ok=True)
                np.savez_compressed(
                    args.save_frames / f"{name.replace('/', '_')}_{v:g}.npz",
                    images=np.array([f[0] for f in fr]),
                    truth=np.array([f[1] for f in fr]),
                    render_ms=ms,
                    speed=sp,
                )
    detectors = {
        "baseline": (baseline_detector(args.baseline_rev), False),
        "new": (detect_markers, False),
        "new+prior": (detect_markers, True),
    }
    errs, det_ms = {}, {}
    for _ in range(args.rounds):  # interleaved: every detector once per round and frame set
        for key, fr in frames.items():
            for dname, (det, prior) in detectors.items():
                e, ms = measure(det, fr, SETTINGS[key[0]], prior)
                errs[(key, dname)] = e
                det_ms.setdefault((key, dname), []).append(ms)
    print(f"episodes: quick preset, legacy chaotic motion, {args.seconds:g} s per speed")
    for key, fr in frames.items():
        name, v = key
        print(
            f"\n{name}  requested {v:g} m/s  (cube nodes {speeds[key]:.3f} m/s mean, "
            f"{len(fr)} frames, render {np.median(render_ms[key]):.0f} ms/sub-frame, "
            f"{SETTINGS[name].subframes * np.median(render_ms[key]):.0f} ms/frame)"
        )
        base = np.median(det_ms[(key, "baseline")])
        for dname in detectors:
            ms = np.median(det_ms[(key, dname)])
            print(
                f"  {dname:10s} {summary(errs[(key, dname)])}   detect {ms:5.0f} ms "
                f"({ms / base:.2f}x baseline)"
            )


if __name__ == "__main__":
    main()
