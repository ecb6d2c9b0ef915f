"""Generate a data set: run every episode of a SimConfig, in parallel, resumably.

The driver is the only writer. Each finished episode is first written atomically as its Parquet
file, then recorded by one fsync'ed line in ``meta/episodes.jsonl``; an episode counts as finished
only when both exist and agree (size and SHA-256). A run killed at any instant therefore loses at
most the episodes in flight, and re-running the same command skips everything finished.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cablefx.config.errors import ConfigError, DataError
from cablefx.config.lock import output_lock
from cablefx.data import executors
from cablefx.data.coverage import CoverageStats
from cablefx.data.format import (
    DISCARDED_PATH,
    EPISODES_PATH,
    INFO_PATH,
    INFO_VOLATILE_KEYS,
    STATS_PATH,
    append_line,
    atomic_write_bytes,
    atomic_write_text,
    build_info,
    decode_episode,
    dumps,
    episode_file,
    read_json,
    read_jsonl,
    remove_stale_temporaries,
    sha256_file,
    validate_info,
)
from cablefx.data.stats import compute_stats
from cablefx.sim.schema import FEATURES, frame_shape

logger = logging.getLogger("cablefx.data")


@dataclass
class GenerateSummary:
    """What a :func:`generate` run did and what the data set now holds.

    Attributes
    ----------
    out_dir : Path
    n_requested : int
        Episodes in the configuration.
    n_finished : int
        Finished episodes on disk (this run and earlier ones).
    n_new : int
        Episodes computed by this run.
    n_skipped : int
        Episodes found finished (or discarded) and skipped.
    n_discarded : int
        Episodes discarded as unstable, in total.
    n_frames : int
        Samples (frames) in the data set.
    sim_seconds : float
        Simulated (recorded) seconds in the data set, s.
    wall_seconds : float
        Wall time of this run, s.
    mean_force : float
        Mean |F| of the ``wrench`` feature over all samples, N (NaN when empty).
    mean_torque : float
        Mean |T| of the ``wrench`` feature, N·m (NaN when empty).
    seconds_per_sim_second : float or None
        Measured wall seconds per simulated second per core in this run, when episodes ran.
    backend : str
        'inline', 'processes' or 'ray'.
    workers : int
    """

    out_dir: Path
    n_requested: int
    n_finished: int
    n_new: int
    n_skipped: int
    n_discarded: int
    n_frames: int
    sim_seconds: float
    wall_seconds: float
    mean_force: float
    mean_torque: float
    seconds_per_sim_second: float | None
    backend: str
    workers: int

    def text(self) -> str:
        """Human-readable multi-line summary."""

        def num(x: float, fmt: str) -> str:
            return "n/a" if x is None or not math.isfinite(x) else format(x, fmt)

        lines = [
            f"data set: {self.out_dir}",
            f"episodes: {self.n_finished}/{self.n_requested} finished "
            f"({self.n_new} new, {self.n_skipped} skipped, {self.n_discarded} discarded)",
            f"samples: {self.n_frames} ({self.sim_seconds:.1f} simulated s)",
            f"mean |F| = {num(self.mean_force, '.2f')} N, "
            f"mean |T| = {num(self.mean_torque, '.3f')} N·m (wrench on the gripper clamp)",
            f"wall time: {self.wall_seconds:.1f} s ({self.backend}, "
            + (f"{self.workers} workers)" if self.workers else "cluster CPUs)"),
        ]
        if self.seconds_per_sim_second is not None:
            lines.append(
                f"speed: {self.seconds_per_sim_second:.3f} wall s per simulated s per core, "
                f"settling included ({1 / self.seconds_per_sim_second:.1f}x real time)"
            )
        return "\n".join(lines)


def _default_episode_fn(camera: Any = None, trajectory: Any = None) -> Callable[[Any, int], Any]:
    try:
        from cablefx.sim.episode import CameraEpisode, run_episode
    except ImportError as exc:
        raise ConfigError(f"the physics (cablefx.sim.episode) is not available: {exc}") from exc
    if camera is None and trajectory is None:
        return run_episode
    return CameraEpisode(camera, trajectory)


def prepare_out_dir(out: Path) -> None:
    """Create ``out``, ``out/meta`` and ``out/data``; ConfigError naming why if not writable."""
    try:
        for sub in ("", "meta", "data"):
            (out / sub).mkdir(parents=True, exist_ok=True)
        # mkdir succeeds on existing read-only directories: probe an actual write.
        atomic_write_bytes(out / "meta" / ".write-probe", b"")
        (out / "meta" / ".write-probe").unlink()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ConfigError(f"cannot write to output directory {out}: {reason}") from exc


def _diff(old: Any, new: Any, prefix: str = "") -> list[str]:
    """Dotted paths where two JSON values differ."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new)):
            out += _diff(old.get(k), new.get(k), f"{prefix}{k}.")
        return out
    return [] if old == new else [f"{prefix[:-1]} ({old!r} on disk, {new!r} now)"]


def _check_or_write_info(out: Path, info: dict[str, Any]) -> None:
    path = out / INFO_PATH
    canonical = json.loads(dumps(info))
    if not path.exists():
        if any((out / "data").glob("episode_*.parquet")):
            raise DataError(f"{out} holds episode files but no {INFO_PATH}; refusing to mix data")
        atomic_write_text(path, dumps(canonical, indent=2) + "\n")
        return
    old = read_json(path, "data set description")
    try:
        validate_info(old, str(path))
    except DataError as exc:
        raise DataError(f"{out} exists but is not a readable cablefx data set: {exc}") from exc
    keys = (set(old) | set(canonical)) - set(INFO_VOLATILE_KEYS)
    diffs = _diff({k: old.get(k) for k in keys}, {k: canonical.get(k) for k in keys})
    if diffs:
        shown = "; ".join(diffs[:3]) + (f"; and {len(diffs) - 3} more" if len(diffs) > 3 else "")
        raise ConfigError(
            f"{out} holds a data set generated with different settings: {shown}. "
            "Resume with the same settings or choose a new --out directory"
        )


def _finished_episodes(out: Path, n_episodes: int) -> dict[int, dict[str, Any]]:
    """Records of episodes whose file and line agree; rewrites episodes.jsonl to just those."""
    path = out / EPISODES_PATH
    records, torn = read_jsonl(path, "episode index")
    finished: dict[int, dict[str, Any]] = {}
    dropped = 0
    for rec in records:
        index = rec.get("index")
        ok = (
            isinstance(index, int)
            and 0 <= index < n_episodes
            and index not in finished
            and rec.get("file") == episode_file(index)
        )
        if ok:
            f = out / rec["file"]
            ok = f.is_file() and f.stat().st_size == rec.get("bytes")
            ok = ok and sha256_file(f) == rec.get("sha256")
        if ok:
            finished[index] = rec
        else:
            dropped += 1
            logger.warning(
                "episode record %s does not match its file; it will be recomputed", index
            )
    if torn or dropped or [r.get("index") for r in records] != sorted(finished):
        _rewrite_jsonl(path, finished)
    return finished


def _discarded_episodes(out: Path) -> dict[int, dict[str, Any]]:
    path = out / DISCARDED_PATH
    records, torn = read_jsonl(path, "discarded-episode log")
    found = {r["index"]: r for r in records if isinstance(r.get("index"), int)}
    if torn:
        _rewrite_jsonl(path, found)
    return found


def _rewrite_jsonl(path: Path, records: dict[int, dict[str, Any]]) -> None:
    atomic_write_text(path, "".join(dumps(records[i]) + "\n" for i in sorted(records)))


def _record(
    out: Path, res: dict[str, Any], finished: dict[int, dict], discarded: dict[int, dict]
) -> dict[str, Any]:
    """Persist one outcome: the Parquet file first, then its line (the commit point)."""
    i = res["index"]
    if not res["ok"]:
        logger.warning("episode %d discarded: %s", i, res["reason"])
        rec = {"index": i, "reason": res["reason"]}
        append_line(out / DISCARDED_PATH, rec)
        discarded[i] = rec
        return rec
    data: bytes = res["parquet"]
    atomic_write_bytes(out / episode_file(i), data)
    rec = {
        "index": i,
        "file": episode_file(i),
        "n_frames": res["n_frames"],
        "bytes": len(data),
        "sha256": hashlib.sha256(data).hexdigest(),
        "meta": res["meta"],
    }
    append_line(out / EPISODES_PATH, rec)
    finished[i] = rec
    return rec


def _dataset_stats(
    out: Path, config: Any, finished: dict[int, dict[str, Any]], changed: bool
) -> dict[str, Any]:
    """stats.json content: reused when nothing changed, else one streaming pass over the files."""
    path = out / STATS_PATH
    if not changed and path.exists():
        try:
            old = read_json(path, "data set statistics")
        except DataError:
            old = None
        if isinstance(old, dict) and old.get("n_episodes") == len(finished) and "coverage" in old:
            return old
    n_nodes = config.cable.n_nodes
    shapes = {name: frame_shape(name, n_nodes) for name in FEATURES}
    coverage = CoverageStats()

    def files():  # one pass: the statistics and the coverage histograms read each file once
        for i in sorted(finished):
            ep = decode_episode(out / finished[i]["file"], n_nodes, finished[i]["n_frames"])
            coverage.update(ep, finished[i].get("meta"))
            yield ep

    stats = compute_stats(files(), shapes)
    stats["coverage"] = coverage.to_dict()
    return stats


def generate(
    config: Any,
    out_dir: str | os.PathLike[str],
    workers: int | None = None,
    ray_address: str | None = None,
    progress: bool = True,
    episode_fn: Callable[[Any, int], Any] | None = None,
    camera: Any = None,
    trajectory: Any = None,
    wait: bool = False,
) -> GenerateSummary:
    """Simulate every episode of ``config`` into the data set at ``out_dir``.

    Parameters
    ----------
    config : SimConfig
        What to simulate; episode ``i`` is deterministic given ``(config.seed, i)``.
    out_dir : path
        Data set directory, created if needed. An existing data set is resumed when its
        ``meta/info.json`` matches ``config``; a mismatch is a ConfigError.
    workers : int, optional
        Local processes (default ``os.cpu_count()``; 1 runs in this process). With Ray: CPUs
        of a locally started instance and the in-flight bound (default: cluster CPUs).
    ray_address : str, optional
        Run on Ray: ``"local"`` starts a local instance, anything else is passed to
        ``ray.init(address=...)``. Needs ``pip install 'cablefx[ray]'``.
    progress : bool
        Show a progress bar (episodes, simulated seconds, ETA) and print the summary.
    episode_fn : callable, optional
        ``(config, index) -> EpisodeResult``; default ``cablefx.sim.episode.run_episode``.
        Must be picklable by reference (a module-level function or instance) for workers.
    camera : CameraConfig, optional
        Also record the camera measurement (``CAMERA_FEATURES`` columns; the settings go to
        ``info.json["camera"]``, so resuming with other settings is refused).
    trajectory : Trajectory, optional
        A custom motion generator (``cablefx.sim.motions.Trajectory``: ``name`` and a call
        returning a ``JointTrajectory``) for every episode instead of the configured families.
        Recorded in ``info.json["motion"]``: resuming with another generator is refused.
        Must be picklable for workers.
    wait : bool
        When another writer holds ``out_dir`` (its ``.cablefx.lock``), wait for it instead of
        refusing; the data set it leaves is then resumed.

    Returns
    -------
    GenerateSummary
        Counts, samples, mean |F| (N) and |T| (N·m) of the data set.

    Raises
    ------
    ConfigError
        Bad arguments, unwritable ``out_dir``, settings differing from an existing data set,
        Ray requested but missing, ``out_dir`` in use by another writer.
    DataError
        ``out_dir`` holds something that is not a readable cablefx data set.
    """
    t0 = time.perf_counter()
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)):
        raise ConfigError(f"workers must be an integer >= 1, got {workers!r}")
    if workers is not None and workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    if trajectory is not None:
        from cablefx.sim.motions import Trajectory

        if not isinstance(trajectory, Trajectory):
            raise ConfigError(
                f"trajectory must have a name and be callable (cablefx.sim.motions.Trajectory), "
                f"got {trajectory!r}"
            )
    out = Path(out_dir)
    prepare_out_dir(out)
    # One writer per data set: a second run would delete the first's in-flight temporaries
    # and redo the episodes it is computing (docs/data_format.md, "Concurrent writers").
    with output_lock(out, "cablefx simulate", wait=wait):
        return _generate_locked(
            config, out, workers, ray_address, progress, episode_fn, camera, trajectory, t0
        )


def _generate_locked(
    config: Any,
    out: Path,
    workers: int | None,
    ray_address: str | None,
    progress: bool,
    episode_fn: Callable[[Any, int], Any] | None,
    camera: Any,
    trajectory: Any,
    t0: float,
) -> GenerateSummary:
    """The body of :func:`generate`, run while holding ``out``'s lock."""
    from tqdm.auto import tqdm
    from tqdm.contrib.logging import logging_redirect_tqdm

    fn = episode_fn if episode_fn is not None else _default_episode_fn(camera, trajectory)
    _check_or_write_info(out, build_info(config, camera, trajectory))
    remove_stale_temporaries(out)
    n = config.n_episodes
    finished = _finished_episodes(out, n)
    discarded = _discarded_episodes(out)
    todo = [i for i in range(n) if i not in finished and i not in discarded]
    n_skipped = n - len(todo)
    fps = config.sim.record_hz

    if ray_address is not None:
        backend, n_workers = "ray", workers or 0
        outcomes = executors.run_ray(fn, config, todo, ray_address, workers)
    else:
        n_workers = min(workers or os.cpu_count() or 1, max(len(todo), 1))
        if n_workers == 1:
            backend, outcomes = "inline", executors.run_inline(fn, config, todo)
        else:
            backend = "processes"
            outcomes = executors.run_process_pool(fn, config, todo, n_workers)

    sim_total = n * config.frames_per_episode / fps
    sim_done = sum(r["n_frames"] for r in finished.values()) / fps
    n_new = 0
    wall_in_episodes = 0.0
    bar = tqdm(
        total=n, initial=n_skipped, unit="ep", desc="simulate", disable=not progress, smoothing=0.05
    )
    # Route warnings (discarded episodes) above the bar instead of through it.
    redirect = logging_redirect_tqdm([logger]) if progress else contextlib.nullcontext()
    # closing(): an error in the driver (disk full) must still shut the worker pool down now.
    with redirect, bar, contextlib.closing(outcomes):
        for res in outcomes:
            rec = _record(out, res, finished, discarded)
            if res["ok"]:
                n_new += 1
                sim_done += rec["n_frames"] / fps
                w = rec["meta"].get("wall_time")
                wall_in_episodes += w if isinstance(w, (int, float)) else math.nan
            bar.update(1)
            bar.set_postfix_str(f"sim {sim_done:.0f}/{sim_total:.0f} s, {len(discarded)} discarded")

    _rewrite_jsonl(out / EPISODES_PATH, finished)
    stats = _dataset_stats(out, config, finished, changed=n_new > 0)
    atomic_write_text(out / STATS_PATH, dumps(stats, indent=1) + "\n")
    info = read_json(out / INFO_PATH, "data set description")
    info.update(
        total_episodes=len(finished), total_frames=stats["n_frames"], total_discarded=len(discarded)
    )
    atomic_write_text(out / INFO_PATH, dumps(info, indent=2) + "\n")

    wall = time.perf_counter() - t0
    todo_set = set(todo)
    new = [r for i, r in finished.items() if i in todo_set]
    # Settling is simulated too: count it, as the CLI's up-front cost estimate does.
    sim_new = sum(r["n_frames"] for r in new) / fps + len(new) * config.sim.settle_time
    speed = None
    if sim_new > 0:
        # Prefer the episodes' own wall times (pure physics per core); fall back to the run's
        # elapsed time spread over its workers.
        per_core = wall_in_episodes if math.isfinite(wall_in_episodes) else wall * max(n_workers, 1)
        speed = per_core / sim_new
    summary = GenerateSummary(
        out_dir=out,
        n_requested=n,
        n_finished=len(finished),
        n_new=n_new,
        n_skipped=n_skipped,
        n_discarded=len(discarded),
        n_frames=stats["n_frames"],
        sim_seconds=stats["n_frames"] / fps,
        wall_seconds=wall,
        mean_force=_mean(stats, "wrench_force_norm"),
        mean_torque=_mean(stats, "wrench_torque_norm"),
        seconds_per_sim_second=speed,
        backend=backend,
        workers=n_workers,
    )
    if progress:
        print(summary.text(), flush=True)
    return summary


def _mean(stats: dict[str, Any], key: str) -> float:
    m = stats["derived"][key]["mean"]
    return float(m) if isinstance(m, (int, float)) else math.nan
