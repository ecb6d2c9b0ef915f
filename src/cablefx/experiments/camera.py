"""Camera measurement against manipulation speed (issue 7): perception error, missing points,
and the headline RCEN fed camera measurements instead of the true feature points.

One short episode per requested speed is simulated with the marker cubes on the configured
feature points and the 30 Hz camera (``cablefx simulate --camera``'s recorder, motion blur by
averaged sub-frames). Per speed:

* position error = ``|camera_pos - camera_true_pos|`` over detected points, where the truth is
  the cube centre averaged over the frame's exposure (what the blurred image shows); also the
  error against the state at the record time, which adds the frame's age (0–33 ms);
* missing rate = fraction of (record, point) pairs with no measurement;
* RCEN (the ``train`` stage's run) on the same records, inputs from the true positions (the
  loader's default: backward-difference velocities) versus from the camera
  (``load_dataset(measurement="camera")``: missing points filled by Eq. 4), raw (the run's
  own point filter, backward differences) and tracked (``point_filter="kalman"``: the marker
  tracker of ``cablefx.perception.tracking``); optionally a run trained for the camera
  (``camera_run``: e.g. ``train(..., camera_model=, point_filter="kalman")``).

The camera measurement model (``cablefx.perception.camera_model``) is fitted on the first half
of every speed's records and compared with the rendered second half, per speed bin
(``camera_model.json``, ``camera_model.md``).
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.experiments import _common as c
from cablefx.experiments._figures import save_figure


def _speed_dir(root: Path, speed: float) -> Path:
    return root / "data" / f"speed_{speed:g}"


def _generate_one(config: Any, out: str, camera: Any) -> str:
    """Worker: one camera data set (runs in a fresh process; module level to be picklable)."""
    from cablefx.data.generate import generate

    generate(config, out, workers=1, progress=False, camera=camera)
    return out


def simulate_speeds(
    ctx: Any, speeds: list[float], seconds: float, camera: Any, trajectory: dict | None = None
) -> list[Path]:
    """One ``seconds``-long camera episode per requested speed, over the stage's cores.

    ``trajectory``: ``TrajectoryConfig`` field overrides (e.g. the motion family and the
    orientation rule), applied before the speed.

    Returns
    -------
    list of Path
        The data set of each speed (``data/speed_<v>`` in the stage folder).
    """
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from cablefx.data.executors import mp_context
    from cablefx.experiments._stages import sim_config

    base = sim_config(ctx.budget)
    dirs = [_speed_dir(Path(ctx.out_dir), s) for s in speeds]
    jobs = []
    for s, d in zip(speeds, dirs, strict=True):
        traj = dataclasses.replace(
            base.trajectory, **(trajectory or {}), speed_range=(float(s), float(s))
        )
        cfg = base.replace(n_episodes=1, episode_duration=float(seconds), trajectory=traj)
        jobs.append((cfg, str(d), camera))
    workers = max(1, min(len(jobs), int(ctx.workers or 0) or _cpu_count()))
    if workers == 1:
        for k, job in enumerate(jobs):
            ctx.progress(k / len(jobs), f"{speeds[k]:g} m/s")
            _generate_one(*job)
        return dirs
    # Never fork (MuJoCo's GL context, torch threads): the executors' start method.
    with ProcessPoolExecutor(workers, mp_context=mp_context()) as pool:
        futures = [pool.submit(_generate_one, *job) for job in jobs]
        for k, fut in enumerate(as_completed(futures)):
            fut.result()
            ctx.progress((k + 1) / len(jobs), f"{k + 1}/{len(jobs)} speeds")
    return dirs


def _cpu_count() -> int:
    import os

    return os.cpu_count() or 1


def perception_metrics(ep: dict[str, np.ndarray], nodes: list[int]) -> dict[str, float]:
    """Position error (mm) and missing rate of one camera episode (true-state load).

    Parameters
    ----------
    ep : dict
        ``camera_pos``, ``camera_true_pos`` (T, M, 3) m; ``camera_time`` (T,) s; ``node_pos``
        (T, N, 3) m; ``node_vel`` (T, N, 3) m/s (the simulator's).
    nodes : list of int
        The M cube nodes.
    """
    has_frame = np.isfinite(ep["camera_time"])
    meas, truth = ep["camera_pos"][has_frame], ep["camera_true_pos"][has_frame]
    err = 1e3 * np.linalg.norm(meas - truth, axis=-1)
    seen = np.isfinite(err)
    lag = 1e3 * np.linalg.norm(meas - ep["node_pos"][has_frame][:, nodes], axis=-1)
    speed = np.linalg.norm(ep["node_vel"][:, nodes], axis=-1)
    age = ep["time"][has_frame] - ep["camera_time"][has_frame]
    return {
        "frames": int(has_frame.sum()),
        "point_speed": float(speed.mean()),
        "missing_rate": float(1.0 - seen.mean()) if err.size else float("nan"),
        "error_mean_mm": float(err[seen].mean()) if seen.any() else float("nan"),
        "error_p95_mm": float(np.percentile(err[seen], 95)) if seen.any() else float("nan"),
        "error_vs_record_mm": float(lag[seen].mean()) if seen.any() else float("nan"),
        "frame_age_ms": float(1e3 * age.mean()) if age.size else float("nan"),
        "_errors": err[seen],
    }


def rcen_metrics(
    run_dir: Path,
    data_dir: Path,
    tracker: dict[str, Any] | None = None,
    camera_run: Path | None = None,
) -> dict[str, dict[str, float]]:
    """The run's wrench errors on a camera data set: true inputs versus camera inputs.

    Parameters
    ----------
    run_dir : Path
        The run (trained on true points).
    data_dir : Path
        A ``simulate --camera`` data set.
    tracker : dict, optional
        ``TrackerConfig`` fields of the tracked evaluation (default the defaults).
    camera_run : Path, optional
        A run trained for the camera, evaluated on the camera inputs with its own settings.

    Returns
    -------
    dict
        ``truth``, ``camera`` (raw camera points) and ``tracked`` (camera points through the
        marker tracker), plus ``camera_run`` when given: ``cablefx.models.metrics.summary``
        dicts.
    """
    import cablefx.models as models
    from cablefx.data.load import load_dataset
    from cablefx.estimator.estimator import read_run_config
    from cablefx.estimator.feature_path import EPISODE_FEATURES
    from cablefx.estimator.features import build_run_xy
    from cablefx.models.metrics import summary

    cfg = read_run_config(run_dir)
    model = models.load(Path(run_dir) / "model")
    a = getattr(model, "a_", None)
    out = {}
    for kind in ("truth", "camera"):
        ds = load_dataset(data_dir, features=EPISODE_FEATURES, measurement=kind, val_fraction=0.0)
        X, y, _ = build_run_xy(cfg, ds.episodes, ds.episode_meta)
        out[kind] = summary(y, np.asarray(model.predict(X)), a=a)
    tracked = {**cfg, "point_filter": "kalman", "tracker": tracker}
    X, y, _ = build_run_xy(tracked, ds.episodes, ds.episode_meta)
    out["tracked"] = summary(y, np.asarray(model.predict(X)), a=a)
    if camera_run is not None:
        cam_cfg = read_run_config(camera_run)
        cam_model = models.load(Path(camera_run) / "model")
        X, y, _ = build_run_xy(cam_cfg, ds.episodes, ds.episode_meta)
        out["camera_run"] = summary(y, np.asarray(cam_model.predict(X)), a=a)
    return out


COLUMNS = [
    "requested speed (m/s)",
    "clamp speed (m/s)",
    "point speed (m/s)",
    "frames",
    "missing rate",
    "error mean (mm)",
    "error p95 (mm)",
    "error vs record-time state (mm)",
    "RCEN force error, true points (N)",
    "RCEN force error, camera (N)",
    "RCEN force error, camera tracked (N)",
    "RCEN torque error, true points (N·m)",
    "RCEN torque error, camera (N·m)",
    "RCEN torque error, camera tracked (N·m)",
]
#: The extra column when a run trained for the camera is evaluated (``camera_run``).
CAMERA_RUN_COLUMN = "camera-trained run force error, camera tracked (N)"


def run(ctx: Any) -> dict[str, Any]:
    """Simulate, measure and evaluate; write table.md/csv, camera.png and result.json.

    Parameters
    ----------
    ctx : StageContext
        ``ctx.config``: ``trajectory`` (optional ``TrajectoryConfig`` overrides: the reproduce
        uses the legacy chaotic motion, so that speed is the only axis), ``speeds`` (requested
        mean clamp speeds, m/s), ``seconds`` (recorded
        per speed, s), ``camera`` (``CameraConfig`` fields but ``nodes``: the cubes go on the
        configure stage's interior points), ``run`` (the train stage's run, default rcen).

    Returns
    -------
    dict
        The result.json dict; metrics per speed and the rendering cost.
    """
    from cablefx.representation import FeatureConfig
    from cablefx.sim.camera import CameraConfig

    cfg = ctx.config
    speeds = [float(s) for s in cfg["speeds"]]
    fc = FeatureConfig.load(ctx.feature_config)
    nodes = [i for i in fc.node_indices if 0 < i < fc.n_nodes - 1]
    camera = CameraConfig.from_dict({**cfg.get("camera", {}), "nodes": nodes})
    c.set_threads(ctx)
    dirs = simulate_speeds(ctx, speeds, float(cfg["seconds"]), camera, cfg.get("trajectory"))
    run_dir = ctx.run_dir(cfg.get("run", "rcen"))

    rows, per, all_err, cost, dropped = [], [], [], [], []
    for s, d in zip(speeds, dirs, strict=True):
        why = _refused(d)
        if why is not None:
            # The physics or the trajectory refused this speed: say so, never fill in a number.
            dropped.append(f"{s:g} m/s: {why}")
            continue
        p, err, meta = _measure(d, s, nodes, run_dir, cfg)
        all_err.append(err)
        per.append(p)
        cost.append(meta)
        extra = [p["camera_run_force"]] if "camera_run_force" in p else []
        rows.append([s, *(p[k] for k in _ROW_KEYS), *extra])
    if not per:
        raise RuntimeError(f"no camera episode could be simulated: {'; '.join(dropped)}")
    metrics = _metrics(per, all_err, cost, float(cfg["seconds"]))
    metrics.update(camera_model_check(ctx, [d for d in dirs if _refused(d) is None], nodes))
    _figure(ctx, per)
    notes = _notes(cfg, speeds, nodes, camera, metrics) + (
        f" Discarded: {'; '.join(dropped)}." if dropped else ""
    )
    budget = {
        "speeds": speeds,
        "seconds": cfg["seconds"],
        "camera": camera.to_dict(),
        "trajectory": cfg.get("trajectory", {}),
    }
    return c.result(
        ctx,
        "Camera measurement against manipulation speed",
        COLUMNS + ([CAMERA_RUN_COLUMN] if cfg.get("camera_run") else []),
        rows,
        metrics,
        budget,
        notes + _capped(per),
    )


#: The perception figures per speed kept in the metrics (mm, mm, share).
_PERCEPTION_KEYS = ("error_mean_mm", "error_p95_mm", "missing_rate")
#: RCEN's errors per speed, true / raw camera / tracked points (force N, then torque N·m).
_RCEN_KEYS = (
    "rcen_force_truth",
    "rcen_force_camera",
    "rcen_force_tracked",
    "rcen_torque_truth",
    "rcen_torque_camera",
    "rcen_torque_tracked",
)

#: Keys of a speed's measurements in the order of :data:`COLUMNS` after the requested speed.
_ROW_KEYS = (
    "clamp_speed",
    "point_speed",
    "frames",
    "missing_rate",
    "error_mean_mm",
    "error_p95_mm",
    "error_vs_record_mm",
    *_RCEN_KEYS,
)


def camera_model_check(ctx: Any, dirs: list[Path], nodes: list[int]) -> dict[str, float]:
    """Fit the camera measurement model on the first half of every speed's records and
    compare it with the rendered second half per speed bin; writes ``camera_model.json`` and
    ``camera_model.md`` (the table) in the stage folder.

    Returns
    -------
    dict
        Per speed bin with held-out samples, ``camera_model_<rendered|model>_<mean|p95>_mm_<lo>``
        and ``..._missing_<lo>`` (lo: the bin's lower edge, m/s, '.' as 'p').
    """
    from cablefx.data.load import load_dataset
    from cablefx.perception.camera_model import compare, fit

    if not dirs:
        return {}
    eps, eye = [], None
    for d in dirs:
        ds = load_dataset(d, velocity_filter="simulator", val_fraction=0.0)
        eps.extend(ds.episodes)
        eye = ds.info["camera"]["eye"]
    first = [np.arange(len(ep["time"])) < len(ep["time"]) // 2 for ep in eps]
    model = fit(eps, nodes, eye, rows=[np.flatnonzero(h) for h in first])
    model.save(Path(ctx.out_dir) / "camera_model.json")
    table = compare(model, eps, [np.flatnonzero(~h) for h in first], seed=0)
    lines = [
        "| point speed ≥ (m/s) | records×points | missing rendered / model | error mean rendered / "
        "model (mm) | p95 rendered / model (mm) |",
        "|---|---|---|---|---|",
    ]
    out: dict[str, float] = {}
    for r in table:
        lines.append(
            f"| {r['speed_lo']:g} | {r['n_rendered']} | {r['rendered_missing']:.1%} / "
            f"{r['model_missing']:.1%} | {r['rendered_mean_mm']:.2f} / {r['model_mean_mm']:.2f} | "
            f"{r['rendered_p95_mm']:.1f} / {r['model_p95_mm']:.1f} |"
        )
        tag = f"{r['speed_lo']:g}".replace(".", "p")
        for who in ("rendered", "model"):
            for key in ("mean_mm", "p95_mm", "missing"):
                out[f"camera_model_{who}_{key}_{tag}"] = r[f"{who}_{key}"]
    from cablefx.config.jsonio import atomic_write_text

    atomic_write_text(Path(ctx.out_dir) / "camera_model.md", "\n".join(lines) + "\n")
    logging.getLogger("cablefx.experiments").info("camera model check:\n%s", "\n".join(lines))
    return out


def _refused(d: Path) -> str | None:
    """Why the speed's data set ``d`` holds no episode (its discard record), or None."""
    episodes = d / "meta" / "episodes.jsonl"
    if episodes.is_file() and episodes.read_text().strip():
        return None
    discarded = d / "meta" / "discarded.jsonl"
    return discarded.read_text().strip() if discarded.is_file() else "no episode"


def _measure(
    d: Path, speed: float, nodes: list[int], run_dir: Path, cfg: dict[str, Any]
) -> tuple[dict[str, Any], np.ndarray, dict[str, Any]]:
    """One speed's measurements: perception (mm, m/s) and RCEN errors (N, N·m) as a dict,
    the detected points' position errors (mm) and the episode's metadata (rendering cost)."""
    from cablefx.data.load import load_dataset

    ds = load_dataset(d, velocity_filter="simulator", val_fraction=0.0)
    ep, meta = ds.episodes[0], ds.episode_meta[0]
    p = perception_metrics(ep, nodes)
    err = p.pop("_errors")
    camera_run = cfg.get("camera_run")
    r = rcen_metrics(
        run_dir, d, cfg.get("tracker"), None if camera_run is None else Path(camera_run)
    )
    if camera_run is not None:
        p["camera_run_force"] = r["camera_run"]["force_mae_N"]
    p.update(
        requested_speed=speed,
        clamp_speed=float(meta["mean_speed"]),
        rcen_force_truth=r["truth"]["force_mae_N"],
        rcen_force_camera=r["camera"]["force_mae_N"],
        rcen_torque_truth=r["truth"]["torque_mae_Nm"],
        rcen_torque_camera=r["camera"]["torque_mae_Nm"],
        rcen_force_tracked=r["tracked"]["force_mae_N"],
        rcen_torque_tracked=r["tracked"]["torque_mae_Nm"],
        rcen_ratio_force_truth=r["truth"]["force_error_ratio"],
        rcen_ratio_force_camera=r["camera"]["force_error_ratio"],
    )
    return p, err, meta


def _notes(cfg: dict, speeds: list[float], nodes: list[int], camera: Any, metrics: dict) -> str:
    """The result's notes: what was simulated, measured and compared, and what it cost."""
    return (
        f"{len(speeds)} episodes of {float(cfg['seconds']):g} s (after 1 s settling), one per "
        f"requested mean clamp speed; {len(nodes)} marker cubes ({camera.cube_size * 1e3:g} mm, "
        f"{camera.cube_mass * 1e3:g} g each, on the cable) at the configured points "
        f"{' '.join(map(str, nodes))}; camera {camera.width}×{camera.height}, "
        f"{camera.fovy:g}° fovy, {camera.fps:g} Hz, exposure {camera.exposure * 1e3:g} ms "
        f"averaged over {camera.subframes} rendered sub-frames; each 20 Hz record takes the "
        "latest finished frame. Error = measured minus true cube centre (averaged over the "
        "exposure), detected points only; RCEN = train/"
        f"{cfg.get('run', 'rcen')} (trained on true points without cubes) on these records, "
        "true feature points versus camera ones (missing points filled by Eq. 4). Rendering: "
        f"{metrics['render_ms']:.0f} ms per sub-frame, {metrics['detect_ms']:.0f} ms detection "
        "per frame (software OpenGL, shared cores)."
    )


def _capped(per: list[dict]) -> str:
    """A note when the trajectory generator could not reach a requested speed."""
    slow = [p for p in per if p["clamp_speed"] < 0.8 * p["requested_speed"]]
    if not slow:
        return ""
    shown = ", ".join(f"{p['requested_speed']:g} → {p['clamp_speed']:.2f}" for p in slow)
    return (
        f" The trajectory generator's limits held the clamp below the requested mean speed "
        f"(requested → achieved, m/s: {shown}); rows with the same achieved speed and seed "
        "are the same episode."
    )


def _metrics(per: list[dict], errs: list[np.ndarray], cost: list[dict], seconds: float) -> dict:
    e = np.concatenate(errs) if errs else np.empty(0)
    out: dict[str, Any] = {}
    for p in per:
        tag = f"{p['requested_speed']:g}".replace(".", "p")
        for key in (
            "error_mean_mm",
            "error_p95_mm",
            "missing_rate",
            *_RCEN_KEYS,
            "camera_run_force",
        ):
            if key in p:
                out[f"{key}_{tag}"] = p[key]
        out[f"rcen_force_ratio_tracked_{tag}"] = p["rcen_force_tracked"] / p["rcen_force_truth"]
    out["error_mean_mm"] = float(e.mean()) if e.size else float("nan")
    out["error_p95_mm"] = float(np.percentile(e, 95)) if e.size else float("nan")
    out["missing_rate"] = float(np.mean([p["missing_rate"] for p in per]))
    renders = sum(m.get("camera_renders", 0) for m in cost)
    frames = sum(m.get("camera_frames", 0) for m in cost)
    out["render_ms"] = sum(m["camera_render_ms"] * m["camera_renders"] for m in cost) / max(
        renders, 1
    )
    out["detect_ms"] = sum(m["camera_detect_ms"] * m["camera_frames"] for m in cost) / max(
        frames, 1
    )
    out["episode_wall_s_per_sim_s"] = float(
        np.mean([m["wall_time"] / (seconds + 1.0) for m in cost])
    )
    return out


def _figure(ctx: Any, per: list[dict]) -> None:
    plt = c.pyplot()
    v = [p["requested_speed"] for p in per]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    ax = axes[0]
    ax.plot(v, [p["error_mean_mm"] for p in per], "o-", label="mean")
    ax.plot(v, [p["error_p95_mm"] for p in per], "s--", label="p95")
    ax.plot(v, [p["error_vs_record_mm"] for p in per], "^:", label="mean vs record-time state")
    ax.set_ylabel("position error (mm)")
    ax.legend(fontsize=8)
    axes[1].plot(v, [100 * p["missing_rate"] for p in per], "o-", color="tab:red")
    axes[1].set_ylabel("missing points (%)")
    ax = axes[2]
    ax.plot(v, [p["rcen_force_truth"] for p in per], "o-", label="|F| err, true points")
    ax.plot(v, [p["rcen_force_camera"] for p in per], "o--", label="|F| err, camera")
    ax.set_ylabel("RCEN mean |F| error (N)")
    ax2 = ax.twinx()
    ax2.plot(v, [p["rcen_torque_truth"] for p in per], "s-", color="tab:green", label="|T| true")
    ax2.plot(v, [p["rcen_torque_camera"] for p in per], "s--", color="tab:olive", label="|T| cam")
    ax2.set_ylabel("RCEN mean |T| error (N·m)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper left")
    for a in axes:
        a.set_xscale("log")
        a.set_xticks(v, [f"{s:g}" for s in v])
        a.set_xlabel("requested clamp speed (m/s)")
    fig.suptitle("Camera measurement (ArUco cubes, 30 Hz, motion blur) against speed")
    save_figure(fig, Path(ctx.out_dir) / "camera.png", 100)
