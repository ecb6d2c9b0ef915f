"""Where the positioning benchmark's feature points come from: the camera chain, at its rate.

A *feature source* is polled by the benchmark's 1 kHz loop once per tick (after ``mj_step1``,
so the scene holds the state at ``t_k``) and hands back a :class:`Frame` whenever a camera frame
becomes available: the measured points (NaN rows for missing ones), their capture time and the
gripper twist read with them. The estimator gets them as
``step(t, positions, twist=..., frame_time=capture_time)``; between frames the controller holds
the last estimate. Three sources, by name (``make_feature_source``):

* ``"white"``: the previous benchmark's measurement (:class:`WhiteNoiseSource`): every feature
  node, the gripper node included, with σ = 5 mm white noise, 10 % dropped, 10 Hz, no latency.
* ``"model"`` (default): a camera measurement model (:class:`ModelledCamera`) around any object
  with ``rate``, ``latency`` and ``measure(t, nodes, speed) -> (positions with NaN,
  capture_time)`` (:class:`CameraModel`), by default :class:`BlurCameraModel`, a documented
  speed-dependent noise + dropout + latency. Cheap: no rendering.
* ``"rendered"``: the camera chain itself (:class:`RenderedCamera`): the scene's marker cubes
  rendered with ``sim.camera.SceneCamera`` over each exposure, averaged (motion blur) and
  measured with ``perception.detect_markers``, as ``cablefx simulate --camera`` records.

For the camera sources the clamped end nodes (node 0 in the gripper, the last node in the
fixture) carry no cube: their positions come from the robot's kinematics and the fixture pose,
exact, as in ``data.load.apply_camera``. See ``docs/drsmc.md``, "Feature sources".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.config.ranges import Range

#: The modelled camera's rate (Hz) and exposure (s) by default: the project's camera, the
#: defaults of ``cablefx.sim.camera.CameraConfig`` (60 Hz, 3 ms; docs/perception.md), so that
#: the positioning benchmark sees the camera the camera stage measures.
CAMERA_FPS, CAMERA_EXPOSURE = 60.0, 0.003


@dataclass(frozen=True)
class Frame:
    """One camera frame as the estimator gets it.

    Attributes
    ----------
    positions : ndarray, shape (m, 3)
        Feature points in the estimator's ``node_indices`` order, world frame, m; NaN rows
        for missing points.
    capture_time : float
        When the points were seen (mid-exposure), s, benchmark clock.
    twist : ndarray, shape (6,)
        Clamp twist ``[v; ω]`` at the capture (the robot's encoders), m/s and rad/s, world.
    orientation : ndarray, shape (3, 3), optional
        Clamp rotation at the capture (the robot's kinematics), world frame: what a tool-axis
        estimator's ``orientation=`` takes.
    """

    positions: np.ndarray
    capture_time: float
    twist: np.ndarray
    orientation: np.ndarray | None = None


class CameraModel(Protocol):
    """A camera measurement model (e.g. one fitted from rendered frames) that can plug in.

    Attributes
    ----------
    rate : float
        Frames per second, Hz.
    latency : float
        Time from the capture to when the frame is available to the estimator, s.
    """

    rate: float
    latency: float

    def measure(self, t: float, nodes: np.ndarray, speed: np.ndarray) -> tuple[np.ndarray, float]:
        """Measure the feature points at the capture instant ``t`` (s).

        Parameters
        ----------
        t : float
            Capture instant, s.
        nodes : ndarray, shape (m, 3)
            True positions of the measured points at ``t``, world frame, m.
        speed : ndarray, shape (m,)
            Their speeds, m/s.

        Returns
        -------
        positions : ndarray, shape (m, 3)
            Measured points, m, NaN rows for points not detected.
        capture_time : float
            The capture time to report with them, s.
        """


def _check(name: str, v: Any, lo: float, hi: float = math.inf, lo_open: bool = False) -> float:
    """``v`` as a float when it is a finite number in the range (ConfigError naming it)."""
    return float(Range(lo, hi, lo_open=lo_open).check(f"feature source {name}", v))


def _table(name: str, pts: Any) -> tuple[np.ndarray, np.ndarray]:
    arr = np.asarray(pts, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 2 or not np.isfinite(arr).all():
        raise ConfigError(f"{name} must be >= 2 finite (blur mm, value) pairs, got {pts!r}")
    if not (np.diff(arr[:, 0]) > 0).all() or arr[0, 0] != 0 or (arr[:, 1] < 0).any():
        raise ConfigError(f"{name} blur lengths must start at 0 and increase, values >= 0")
    return arr[:, 0], arr[:, 1]


#: Mean position error (mm) of the rendered camera against the blur length (speed × exposure,
#: mm), from the camera stage's measurement (docs/experiments.md, "Camera measurement against
#: speed": 0.71 / 0.65 / 4.7 / 14.0 mm at 0.1 / 0.25 / 0.5 / 1.0 m/s with a 10 ms exposure).
BLUR_ERROR_MM = ((0.0, 0.65), (2.5, 0.65), (5.0, 4.7), (10.0, 14.0))
#: Fraction of points missing against the blur length (same measurement: 8 / 5.3 / 10.8 /
#: 46.5 %), the monotone envelope.
BLUR_MISSING = ((0.0, 0.07), (2.5, 0.07), (5.0, 0.108), (10.0, 0.465))


class BlurCameraModel:
    """Speed-dependent camera measurement model, parameterized by the motion blur.

    A point moving at speed ``v`` smears over ``b = v · exposure`` during the exposure; the
    measured error and the chance to lose the point grow with ``b``. Per frame and point:

    * position error: isotropic Gaussian, per axis ``σ(b) = e(b) / sqrt(8/π)`` so that its mean
      norm is ``e(b)``, the mean error of ``error_mm`` interpolated linearly in ``b``
      (extrapolated with the last slope beyond the table);
    * dropout: missing with probability ``p(b)`` (``missing``, clipped to [0, 1]);
    * timing: captured mid-exposure, available ``latency = exposure / 2 + processing`` later.

    The defaults reproduce the rendered 30 Hz, 10 ms camera of the camera stage; a shorter
    exposure shrinks the blur and so the errors (the tables are in blur length, not speed).

    Parameters
    ----------
    rate : float
        Frame rate, Hz.
    exposure : float
        Exposure time, s (<= 1 / rate).
    processing : float
        Detection time added to the latency, s.
    error_mm, missing : sequence of (blur mm, value) pairs
        Tables, first blur 0, increasing.
    seed : int
    """

    def __init__(
        self,
        rate: float = CAMERA_FPS,
        exposure: float = CAMERA_EXPOSURE,
        processing: float = 0.0,
        error_mm: Any = BLUR_ERROR_MM,
        missing: Any = BLUR_MISSING,
        seed: int = 0,
    ) -> None:
        self.rate = _check("rate (Hz)", rate, 0.0, 1000.0, lo_open=True)
        self.exposure = _check("exposure (s)", exposure, 0.0, 1.0 / self.rate)
        self.processing = _check("processing (s)", processing, 0.0, 1.0)
        self.latency = self.exposure / 2 + self.processing
        self._err = _table("error_mm", error_mm)
        self._miss = _table("missing", missing)
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """Restart the random stream (one per benchmark run)."""
        self.rng = np.random.default_rng(seed)

    @staticmethod
    def _interp(b: np.ndarray, table: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        x, y = table
        slope = (y[-1] - y[-2]) / (x[-1] - x[-2])
        return np.where(b <= x[-1], np.interp(b, x, y), y[-1] + slope * (b - x[-1]))

    def sigma_m(self, speed: np.ndarray) -> np.ndarray:
        """Per-axis noise σ (m,), m, at point speeds ``speed`` (m,) m/s."""
        blur_mm = np.asarray(speed, float) * self.exposure * 1e3
        return self._interp(blur_mm, self._err) / math.sqrt(8 / math.pi) * 1e-3

    def missing_probability(self, speed: np.ndarray) -> np.ndarray:
        """Probability (m,) that a point moving at ``speed`` (m,) m/s is not detected."""
        blur_mm = np.asarray(speed, float) * self.exposure * 1e3
        return np.clip(self._interp(blur_mm, self._miss), 0.0, 1.0)

    def measure(self, t: float, nodes: np.ndarray, speed: np.ndarray) -> tuple[np.ndarray, float]:
        """Noisy, gappy points (m, 3) m and the capture time ``t`` (see :class:`CameraModel`)."""
        nodes = np.asarray(nodes, float)
        sig = self.sigma_m(speed)
        pts = nodes + self.rng.normal(0.0, 1.0, nodes.shape) * sig[:, None]
        pts[self.rng.random(len(nodes)) < self.missing_probability(speed)] = np.nan
        return pts, float(t)

    def describe(self) -> dict[str, Any]:
        """JSON-ready settings."""
        return {
            "model": "blur",
            "rate_hz": self.rate,
            "exposure_s": self.exposure,
            "latency_s": self.latency,
            "error_mm_vs_blur_mm": [list(map(float, p)) for p in zip(*self._err, strict=True)],
            "missing_vs_blur_mm": [list(map(float, p)) for p in zip(*self._miss, strict=True)],
        }


class _Source:
    """Shared bookkeeping: the scene, the estimator's node indices and the clamped ends."""

    needs_camera_scene = False

    def start(self, scene: Any, node_indices: Any, seed: int) -> None:
        """Begin a run on ``scene`` (a cable :class:`~cablefx.sim.scene.Scene`) for the nodes
        ``node_indices`` (m,) the estimator wants; ``seed`` drives the noise."""
        idx = np.asarray(node_indices, dtype=int).ravel()
        if idx.size == 0:
            raise ConfigError("the estimator has no feature points (node_indices is empty)")
        n = len(scene.node_body_ids)
        if idx.min() < 0 or idx.max() >= n:
            raise ConfigError(f"feature nodes {idx.tolist()} are outside the cable's 0..{n - 1}")
        self.scene, self.idx = scene, idx
        self.ends = (idx == 0) | (idx == n - 1)  # known from kinematics: never measured
        self._bodies = scene.node_body_ids[idx]


class WhiteNoiseSource(_Source):
    """Every feature node with white noise, some dropped, at a fixed rate, no latency.

    Parameters
    ----------
    noise : float
        Standard deviation of the position noise, m, per axis (all nodes, node 0 included).
    drop : float
        Probability that a point other than node 0 is missing from a frame (NaN row).
    rate : float
        Frames per second, Hz (the control rate must be a multiple of it).
    """

    name = "white"

    def __init__(self, noise: float = 0.005, drop: float = 0.1, rate: float = 10.0) -> None:
        self.noise = _check("noise (m)", noise, 0.0, 1.0)
        self.drop = _check("drop", drop, 0.0, 1.0)
        self.rate = _check("rate (Hz)", rate, 0.0, 1000.0, lo_open=True)

    def start(self, scene: Any, node_indices: Any, seed: int) -> None:
        super().start(scene, node_indices, seed)
        self.rng = np.random.default_rng(seed)
        self.droppable = self.idx != 0
        self._next = 0.0

    def poll(self, k: int, t: float) -> Frame | None:
        """The frame captured at this tick, if one is due (every ``1/rate`` s)."""
        if t < self._next - 1e-9:
            return None
        self._next += 1.0 / self.rate
        d = self.scene.data
        pts = d.xpos[self._bodies] + self.rng.normal(0.0, self.noise, (self.idx.size, 3))
        pts[self.droppable & (self.rng.random(self.idx.size) < self.drop)] = np.nan
        return Frame(pts, t, self.scene.clamp_twist(), self.scene.clamp_pose()[:3, :3])

    def describe(self) -> dict[str, Any]:
        """JSON-ready settings."""
        return {"source": self.name, "rate_hz": self.rate, "noise_m": self.noise, "drop": self.drop}


class ModelledCamera(_Source):
    """A :class:`CameraModel` in the loop: captures at its rate, delivers after its latency.

    At each capture instant ``j / rate`` the model is handed the true positions and speeds of
    the measured (non-end) feature nodes; the frame, with the clamp twist read at the capture,
    is delivered on the first tick at or after ``capture_time + latency``.

    Parameters
    ----------
    model : CameraModel, optional
        Default :class:`BlurCameraModel` (30 Hz, 10 ms exposure).
    **blur_params
        Without ``model``: parameters of the default :class:`BlurCameraModel` (``rate``,
        ``exposure``, ``processing``, ``error_mm``, ``missing``), so that a config file can
        set them.
    """

    name = "model"

    def __init__(self, model: CameraModel | None = None, **blur_params: Any) -> None:
        if model is not None and blur_params:
            raise ConfigError("give a camera model or BlurCameraModel parameters, not both")
        self.model = model if model is not None else BlurCameraModel(**blur_params)
        if not callable(getattr(self.model, "measure", None)):
            raise ConfigError("a camera model needs measure(t, nodes, speed)")
        self.rate = _check("model rate (Hz)", getattr(self.model, "rate", None), 0.0, 1e3, True)
        self.latency = _check("model latency (s)", getattr(self.model, "latency", None), 0.0, 1.0)

    def start(self, scene: Any, node_indices: Any, seed: int) -> None:
        super().start(scene, node_indices, seed)
        if callable(getattr(self.model, "reset", None)):
            self.model.reset(seed)
        self._next, self._queue = 0.0, []

    def poll(self, k: int, t: float) -> Frame | None:
        """Capture when due; return the newest frame whose latency has passed, if any."""
        if t >= self._next - 1e-9:
            self._next += 1.0 / self.rate
            s = self.scene
            true = s.data.xpos[self._bodies].copy()
            meas = ~self.ends
            speed = np.linalg.norm(s.node_velocities()[self.idx[meas]], axis=1)
            pts, tc = self.model.measure(t, true[meas], speed)
            pts = np.asarray(pts, float)
            if pts.shape != (int(meas.sum()), 3) or not np.isfinite(tc) or tc > t:
                raise ConfigError(
                    f"camera model measure() must return ((m, 3) positions, capture time <= t), "
                    f"got shape {pts.shape}, capture time {tc}"
                )
            true[meas] = pts
            frame = Frame(true, float(tc), s.clamp_twist(), s.clamp_pose()[:3, :3])
            self._queue.append((float(tc) + self.latency, frame))
        ready = [f for due, f in self._queue if due <= t + 1e-9]
        if not ready:
            return None
        self._queue = [(due, f) for due, f in self._queue if due > t + 1e-9]
        return ready[-1]  # frames that arrive within one tick: the estimator takes the newest

    def describe(self) -> dict[str, Any]:
        """JSON-ready settings."""
        more = self.model.describe() if callable(getattr(self.model, "describe", None)) else {}
        return {"source": self.name, "rate_hz": self.rate, "latency_s": self.latency, **more}


class RenderedCamera(_Source):
    """The rendered camera chain: marker cubes imaged over each exposure, then detected.

    Frame ``j`` (``j >= 1``) ends its exposure at ``j / fps``; ``subframes`` renders at the
    midpoints of equal slices of the exposure are averaged (the sensor integrates light, so the
    average is the motion blur), and ``perception.detect_markers`` turns the image into cube
    centres. The capture time is the mean of the sub-frame times (mid-exposure) and the frame
    is available at the exposure's end (detection is treated as instantaneous, as in
    ``cablefx simulate --camera``); the twist is the mean over the sub-frames. The scene must be
    built with ``scene_kwargs`` (cubes on the estimator's interior feature nodes, the camera).

    Parameters
    ----------
    config : cablefx.sim.camera.CameraConfig, optional
        Image size, pose, rate, exposure, sub-frames, cube size and mass (its ``nodes`` are
        replaced by the estimator's interior feature nodes).
    """

    name = "rendered"
    needs_camera_scene = True

    def __init__(self, config: Any = None) -> None:
        from cablefx.sim.camera import CameraConfig

        self.config = config if config is not None else CameraConfig()
        if not isinstance(self.config, CameraConfig):
            raise ConfigError(f"rendered source needs a CameraConfig, got {type(config).__name__}")
        self.rate = self.config.fps
        self.latency = self.config.exposure / 2
        self._cam = None

    def camera_config(self, node_indices: Any, n_nodes: int) -> Any:
        """The camera settings with cubes on the interior nodes of ``node_indices``."""
        idx = sorted({int(i) for i in np.ravel(node_indices)} - {0, n_nodes - 1})
        if not idx:
            raise ConfigError("the rendered camera needs interior feature nodes to put cubes on")
        return self.config.replace(nodes=tuple(idx))

    def scene_kwargs(self, node_indices: Any, n_nodes: int) -> dict[str, Any]:
        """``Scene(...)`` keyword arguments: the marker cubes and the camera."""
        cfg = self.camera_config(node_indices, n_nodes)
        return {"markers": cfg.cubes(), "camera": cfg.spec()}

    def start(self, scene: Any, node_indices: Any, seed: int) -> None:
        from cablefx.sim.camera import SceneCamera

        super().start(scene, node_indices, seed)
        if scene.camera is None or scene.markers is None:
            raise ConfigError("the rendered source needs a scene built with its scene_kwargs")
        cubes = list(scene.markers.nodes)
        missing = [int(i) for i in self.idx[~self.ends] if int(i) not in cubes]
        if missing:
            raise ConfigError(f"feature nodes {missing} carry no marker cube in this scene")
        self._rows = np.array([cubes.index(int(i)) for i in self.idx[~self.ends]], dtype=int)
        self._ids = scene.markers.ids_to_points()
        self._n_cubes = len(cubes)
        dt = scene.settings.timestep
        cfg, n = self.config, self.config.subframes
        offs = cfg.exposure * (1 - (np.arange(n) + 0.5) / n)
        self._subs: dict[int, int] = {}  # tick -> frame taking a sub-frame there
        self._ends: dict[int, int] = {}  # tick -> frame ending there
        self._dt, self._acc = dt, {}
        self._j = 1
        if self._cam is not None:
            self._cam.close()
        self._cam = SceneCamera(scene, shadows=cfg.shadows, samples=cfg.samples)
        self.renders, self.frames, self.render_s, self.detect_s = 0, 0, 0.0, 0.0
        self._offs = np.round(offs / dt).astype(int)

    def _plan(self, k: int) -> None:
        """Schedule the sub-frames of the frames whose exposure starts by tick ``k``."""
        while True:
            end = int(round(self._j / self.config.fps / self._dt))
            subs = end - self._offs
            if subs.min() > k:
                return
            if subs.min() >= k:  # never schedule into the past
                for s in subs:
                    self._subs[int(s)] = self._j
                self._ends[end] = self._j
            self._j += 1

    def poll(self, k: int, t: float) -> Frame | None:
        """Render a sub-frame when one is due; at an exposure's end detect and return it."""
        import time

        self._plan(k)
        j = self._subs.pop(k, None)
        if j is not None:
            t0 = time.perf_counter()
            img = self._cam.render().astype(np.float32)
            self.render_s += time.perf_counter() - t0
            self.renders += 1
            acc = self._acc.setdefault(j, [0.0, 0, 0.0, np.zeros(6)])
            acc[0] = acc[0] + img
            acc[1] += 1
            acc[2] += t
            acc[3] = acc[3] + self.scene.clamp_twist()
        j = self._ends.pop(k, None)
        if j is None or j not in self._acc:
            return None
        return self._detect(*self._acc.pop(j))

    def _detect(self, total: Any, n: int, t_sum: float, twist_sum: np.ndarray) -> Frame:
        import time

        from cablefx.perception.detect import detect_markers

        image = np.clip(np.rint(total / n), 0, 255).astype(np.uint8)
        cubes = self.scene.markers
        t0 = time.perf_counter()
        frame = detect_markers(
            image,
            self.scene.camera,
            cubes.marker_size,
            cubes.cube_size,
            self._ids,
            timestamp=t_sum / n,
            n_points=self._n_cubes,
        )
        self.detect_s += time.perf_counter() - t0
        self.frames += 1
        pts = self.scene.data.xpos[self._bodies].copy()  # the ends: from the kinematics
        pts[~self.ends] = np.asarray(frame.positions, float)[self._rows]
        # The rotation at the end of the exposure (a few ms: the clamp turns < 1° in it).
        return Frame(pts, float(t_sum / n), twist_sum / n, self.scene.clamp_pose()[:3, :3])

    def close(self) -> None:
        """Free the renderer."""
        if self._cam is not None:
            self._cam.close()
            self._cam = None

    def describe(self) -> dict[str, Any]:
        """JSON-ready settings and the rendering cost of the last run."""
        out = {"source": self.name, "rate_hz": self.rate, "latency_s": self.latency}
        out["camera"] = {k: v for k, v in self.config.to_dict().items() if k != "nodes"}
        if getattr(self, "frames", 0):
            out["render_ms"] = 1e3 * self.render_s / max(self.renders, 1)
            out["detect_ms"] = 1e3 * self.detect_s / self.frames
        return out


#: The feature sources by name (``make_feature_source``); "model" is the default.
FEATURE_SOURCES = {"white": WhiteNoiseSource, "model": ModelledCamera, "rendered": RenderedCamera}
DEFAULT_SOURCE = "model"


def make_feature_source(name: str = DEFAULT_SOURCE, **params: Any) -> Any:
    """A feature source by name (see the module doc); ``params`` go to its constructor."""
    if name not in FEATURE_SOURCES:
        raise ConfigError(
            f"unknown feature source {name!r}; valid: {', '.join(sorted(FEATURE_SOURCES))}"
        )
    try:
        return FEATURE_SOURCES[name](**params)
    except TypeError as exc:
        raise ConfigError(f"feature source {name!r}: {exc}") from None
