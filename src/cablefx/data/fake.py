"""A fast stand-in for the physics, for tests and for developing code that consumes data sets.

:class:`FakeEpisode` returns arrays of the recorded-episode schema without MuJoCo: a cable hanging
between a moving clamp and a fixture, plausible wrenches, deterministic given (seed, index). It is
a picklable callable so process pools and Ray workers can import it by name.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cablefx.config.errors import SimulationError
from cablefx.sim.schema import EpisodeResult

if TYPE_CHECKING:
    from cablefx.sim.config import SimConfig

GRAVITY = 9.81


@dataclass(frozen=True)
class FakeEpisode:
    """Fake episode function with the signature of ``cablefx.sim.episode.run_episode``.

    Parameters
    ----------
    sleep : float
        Wall time to spend per episode, s (to test interruption and progress).
    unstable : tuple of int
        Episode indices that raise SimulationError, like physics that blew up.
    nonfinite : tuple of int
        Episode indices that return a NaN in ``node_vel``.
    call_log : str, optional
        File to which each call appends "index\\n" (to check which episodes were computed).
    """

    sleep: float = 0.0
    unstable: tuple[int, ...] = ()
    nonfinite: tuple[int, ...] = ()
    call_log: str | None = None

    def __call__(self, config: SimConfig, index: int) -> EpisodeResult:
        """Simulate (fake) episode ``index`` of ``config``; see ``run_episode``."""
        t0 = time.perf_counter()
        if self.call_log is not None:
            with open(self.call_log, "a") as fh:
                fh.write(f"{index}\n")
                fh.flush()
                os.fsync(fh.fileno())
        if self.sleep:
            time.sleep(self.sleep)
        if index in self.unstable:
            raise SimulationError(f"episode {index}: joint accelerations exceeded max_qacc (fake)")
        arrays, meta = _fake_arrays(config, index)
        if index in self.nonfinite:
            arrays["node_vel"][len(arrays["time"]) // 2, 1, 0] = np.nan
        meta["wall_time"] = time.perf_counter() - t0
        return EpisodeResult(arrays=arrays, meta=meta)


def _fake_arrays(config: SimConfig, index: int) -> tuple[dict[str, np.ndarray], dict]:
    rng = np.random.default_rng([config.seed, index])
    n_t, n = config.frames_per_episode, config.cable.n_nodes
    dt = 1.0 / config.sim.record_hz
    t = np.arange(n_t) * dt
    fixture = np.asarray(config.fixture.center) + rng.uniform(-1, 1, 3) * np.asarray(
        config.fixture.half_size
    )
    center, half = np.asarray(config.trajectory.center), np.asarray(config.trajectory.half_size)
    freq = rng.uniform(0.1, 0.5, 3)
    phase = rng.uniform(0, 2 * np.pi, 3)
    clamp = center + half * np.sin(2 * np.pi * freq * t[:, None] + phase)  # (T, 3)
    s = np.linspace(0.0, 1.0, n)  # arc parameter, 0 at the clamp
    chord = clamp[:, None, :] + s[None, :, None] * (fixture - clamp)[:, None, :]
    sag = 0.3 * config.cable.length * s * (1 - s)
    node_pos = chord - sag[None, :, None] * np.array([0.0, 0.0, 1.0])
    node_vel = np.gradient(node_pos, dt, axis=0)
    weight = config.cable.mass * GRAVITY
    force = np.array([0.0, 0.0, -weight / 2]) + 0.1 * weight * np.sin(
        2 * np.pi * freq * t[:, None] + phase[::-1]
    )
    torque = (
        0.1
        * np.cross(node_pos[:, 1] - node_pos[:, 0], force)
        / (config.cable.length / config.cable.n_segments)
    )
    wrench = np.concatenate([force, torque], axis=1)
    q = rng.uniform(-1, 1, 6) + 0.3 * np.sin(2 * np.pi * 0.2 * t[:, None] + rng.uniform(0, 6, 6))
    arrays = {
        "time": t,
        "node_pos": node_pos,
        "node_vel": node_vel,
        "wrench": wrench,
        "fixture_wrench": -wrench + np.array([0, 0, weight, 0, 0, 0]),
        "wrist_wrench": wrench + np.array([0, 0, -9.81 * 0.9, 0, 0, 0]),
        "clamp_pos": clamp,
        "clamp_quat": np.tile([1.0, 0.0, 0.0, 0.0], (n_t, 1)),
        "clamp_twist": np.concatenate([np.gradient(clamp, dt, axis=0), np.zeros((n_t, 3))], 1),
        "q": q,
        "qd": np.gradient(q, dt, axis=0),
        "tau": rng.normal(0, 5, (n_t, 6)),
        "q_ref": q + rng.normal(0, 1e-3, (n_t, 6)),
    }
    meta = {
        "index": index,
        "seed": config.seed,
        "mean_clamp_speed": float(np.linalg.norm(np.diff(clamp, axis=0), axis=1).mean() / dt),
        "fixture_pos": fixture.tolist(),
        "duration": n_t * dt,
        "n_frames": n_t,
        "physics_steps": n_t * config.sim.steps_per_record,
    }
    return arrays, meta


@dataclass(frozen=True)
class FakeCameraEpisode:
    """:class:`FakeEpisode` plus fake camera columns (``CAMERA_FEATURES``), no rendering.

    Each record reports a "frame" taken half a record period earlier: ``camera_true_pos`` is
    the true position of the ``nodes`` then (linearly interpolated), ``camera_pos`` that plus
    1 mm along x, NaN for every ``every_missing``-th record and point.
    """

    nodes: tuple[int, ...] = (1, 2, 3)
    every_missing: int = 7

    def __call__(self, config: SimConfig, index: int) -> EpisodeResult:
        """The fake episode with camera columns."""
        res = FakeEpisode()(config, index)
        a = res.arrays
        t, pos = a["time"], a["node_pos"][:, list(self.nodes)]
        half = 0.5 / config.sim.record_hz
        prev = np.concatenate([pos[:1], pos[:-1]])
        truth = 0.5 * (pos + prev)
        meas = truth + np.array([1e-3, 0.0, 0.0])
        k = np.arange(meas.shape[0] * meas.shape[1]).reshape(meas.shape[:2])
        meas[k % self.every_missing == 0] = np.nan
        a["camera_time"] = t - half
        a["camera_pos"] = meas
        a["camera_true_pos"] = truth
        return res
