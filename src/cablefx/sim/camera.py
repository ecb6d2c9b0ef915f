"""MuJoCo side of the camera measurement: marker-cube MJCF, the camera element, rendering, and
the per-episode recorder of ``cablefx simulate --camera`` (:class:`CameraConfig`,
:class:`CameraRecorder`).

Camera conventions: :class:`cablefx.perception.CameraSpec` poses are OpenCV camera frames
(+z forward, +y down the image); a MuJoCo camera looks along its −z with +y up the image. The
two differ by a half turn about x: ``R_mujoco = R_opencv @ diag(1, -1, -1)``.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, fields
from typing import Any

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError, SimulationError
from cablefx.config.ranges import Range
from cablefx.perception.camera import CameraSpec, look_at
from cablefx.perception.detect import detect_markers
from cablefx.perception.markers import FACE_FRAMES, MarkerCubes, face_texture_png

CAMERA_NAME = "camera"
PLATE_THICKNESS = 0.001  # m: thin enough that the marker faces lie on the cube surface
OPENCV_TO_MUJOCO = np.diag([1.0, -1.0, -1.0])
MARKER_WHITE = 0.65  # texture tint: headlight (0.7) + the scene's top light (0.7) stay < 1


def _v(x: np.ndarray | tuple | list) -> str:
    return " ".join(f"{float(v):.10g}" for v in np.ravel(x))


def _quat(r: np.ndarray) -> str:
    x, y, z, w = Rotation.from_matrix(r).as_quat()
    return _v([w, x, y, z])


def mujoco_camera_rotation(pose: np.ndarray) -> np.ndarray:
    """MuJoCo camera orientation (3, 3) in the world for an OpenCV ``T_world_camera``."""
    return np.asarray(pose, float)[:3, :3] @ OPENCV_TO_MUJOCO


def check_renderable(camera: CameraSpec) -> None:
    """MuJoCo renders square pixels around the image centre and without distortion."""
    if not (
        np.isclose(camera.fx, camera.fy, rtol=1e-9)
        and np.isclose(camera.cx, (camera.width - 1) / 2)
        and np.isclose(camera.cy, (camera.height - 1) / 2)
        and not np.any(camera.dist)
    ):
        raise ValueError(
            "MuJoCo renders only ideal cameras: fx == fy, centred principal point, no distortion "
            "(use CameraSpec.from_fovy)"
        )


def camera_xml(camera: CameraSpec, name: str = CAMERA_NAME) -> str:
    """A fixed ``<camera>`` for the worldbody; ``fovy`` is in degrees whatever the compiler."""
    check_renderable(camera)
    return (
        f'<camera name="{name}" pos="{_v(camera.pose[:3, 3])}" '
        f'quat="{_quat(mujoco_camera_rotation(camera.pose))}" fovy="{camera.fovy_deg:.10g}"/>'
    )


def visual_xml(camera: CameraSpec) -> str:
    """Off-screen buffer large enough for the camera, and a headlight (it travels with the
    rendering camera, as a ring light on a real one)."""
    return (
        f'<visual><global offwidth="{camera.width}" offheight="{camera.height}"/>'
        '<headlight ambient="0.2 0.2 0.2" diffuse="0.5 0.5 0.5" specular="0 0 0"/></visual>'
    )


def marker_assets(cubes: MarkerCubes) -> tuple[str, dict[str, bytes]]:
    """``<asset>`` body (textures and materials) and the PNG files it names.

    Material ``aruco{id}`` shows marker ``id``; ``cube_plain`` is the white of the bare faces.
    The markers' white is a light grey (``MARKER_WHITE``) so that no light in the scene
    saturates it: a clipped white eats into the anti-aliased edge pixels, shrinking the
    imaged marker by a fraction of a pixel and pushing its estimate ~1 % too far away.
    """
    xml = ['<material name="cube_plain" rgba="1 1 1 1" specular="0" shininess="0"/>']
    files = {}
    for j in range(len(cubes.nodes)):
        for f in cubes.faces:
            i = cubes.marker_id(j, f)
            files[f"aruco{i}.png"] = face_texture_png(cubes, i)
            xml.append(
                f'<texture name="aruco{i}" type="2d" file="aruco{i}.png"/>'
                f'<material name="aruco{i}" texture="aruco{i}" rgba="{_v([MARKER_WHITE] * 3)} 1" '
                'specular="0" shininess="0"/>'
            )
    return "".join(xml), files


def cube_geoms(cubes: MarkerCubes, cube: int) -> str:
    """Six thin plates forming cube ``cube`` around its node (in the node's segment frame).

    Each plate is its own geom so each face shows its own texture: MuJoCo maps a 2-D texture
    onto every face of a box, and a plate's outer (+z) face shows the image upright, as the
    marker frame of OpenCV expects. The cube's mass is spread evenly over the plates.
    """
    s, th = cubes.cube_size, PLATE_THICKNESS
    mass = cubes.mass / 6
    out = []
    for face, frame in FACE_FRAMES.items():
        mat = f"aruco{cubes.marker_id(cube, face)}" if face in cubes.faces else "cube_plain"
        out.append(
            f'<geom name="cube{cube}_{face}" type="box" size="{s / 2:.10g} {s / 2:.10g} '
            f'{th / 2:.10g}" pos="{_v((s - th) / 2 * frame[:, 2])}" quat="{_quat(frame)}" '
            f'mass="{mass:.10g}" material="{mat}"/>'
        )
    return "".join(out)


def add_box_geom(scene: mujoco.MjvScene, pos: np.ndarray, size: np.ndarray, rgba=None) -> None:
    """Append an extra opaque box (centre (3,), half sizes (3,), m) to a rendering scene
    (an occluder that is only seen, never simulated)."""
    if scene.ngeom >= scene.maxgeom:
        raise RuntimeError("rendering scene is full")
    rgba = np.array([0.4, 0.3, 0.2, 1.0] if rgba is None else rgba, dtype=np.float32)
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        mujoco.mjtGeom.mjGEOM_BOX,
        np.asarray(size, float),
        np.asarray(pos, float),
        np.eye(3).ravel(),
        rgba,
    )
    scene.ngeom += 1


class SceneCamera:
    """Off-screen renderer of a :class:`cablefx.sim.scene.Scene` built with ``camera=``.

    Parameters
    ----------
    scene : Scene
        Built with a ``camera`` (its ``CameraSpec`` gives the image size).
    shadows : bool, optional
        Draw shadows (default: as the model says, i.e. on). Off is ~3x cheaper on a software
        renderer (the shadow map is a 4096² depth pass) and changes no marker pixel that the
        diffuse ring light reaches.
    samples : int, optional
        Multisample anti-aliasing samples (default: the model's, 4); 0 is ~3x cheaper again.
    """

    def __init__(self, scene, shadows: bool | None = None, samples: int | None = None) -> None:
        if scene.camera is None:
            raise ValueError("the scene was built without a camera")
        self.scene, self.camera = scene, scene.camera
        if samples is not None:
            # Read when the OpenGL context is made: a visual-only setting, physics unchanged.
            scene.model.vis.quality.offsamples = int(samples)
        try:
            self._renderer = mujoco.Renderer(scene.model, self.camera.height, self.camera.width)
        except mujoco.FatalError as exc:
            raise SimulationError(
                "cannot render the camera: no OpenGL context "
                f"(MUJOCO_GL={os.environ.get('MUJOCO_GL', '<unset>')!s}). Without a display set "
                "MUJOCO_GL=egl (or osmesa) before mujoco is first imported"
            ) from exc
        if shadows is not None:
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)

    def render(self, boxes: list[tuple[np.ndarray, np.ndarray]] = ()) -> np.ndarray:
        """RGB image (height, width, 3), uint8, row 0 at the top, of the current state.

        ``boxes``: extra opaque boxes ``(centre, half sizes)`` drawn into this frame only.
        """
        r = self._renderer
        r.update_scene(self.scene.data, camera=CAMERA_NAME)
        for pos, size in boxes:
            add_box_geom(r.scene, pos, size)
        return r.render()

    def close(self) -> None:
        """Free the OpenGL context."""
        self._renderer.close()

    def __enter__(self) -> SceneCamera:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ------------------------------------------------------------------ recording during episodes
#: Interior nodes of the quick data set's Algorithm-1 points (0 4 8 12 15 19 23 30 40 50): the
#: default cube positions when no feature configuration is given. The end nodes sit in the
#: gripper and fixture clamps, whose poses are known, so they carry no cube.
DEFAULT_CAMERA_NODES = (4, 8, 12, 15, 19, 23, 30, 40)


def _num(name: str, v: Any, lo: float, hi: float = math.inf, lo_open: bool = True) -> None:
    """Refuse ``v`` unless it is a finite number in the range (ConfigError naming it)."""
    Range(lo, hi, lo_open=lo_open).check(f"camera {name}", v)


@dataclass(frozen=True)
class CameraConfig:
    """The simulated camera measurement of ``cablefx simulate --camera``.

    Parameters
    ----------
    width, height : int
        Image size, px.
    fovy : float
        Vertical field of view, degrees (ideal pinhole, centred principal point).
    eye, target : tuple of 3 floats
        Camera position and the point it looks at, world frame, m; image "up" is world +z.
        The default views the workspace from +x, in front of the robot, ~1.1 m from the cable.
    fps : float
        Frame rate, Hz. Frame ``k`` ends its exposure at ``k / fps`` s after recording starts
        (k >= 1). Default 60 Hz at 3 ms, as industrial cameras run (the paper's camera ran at
        30 Hz; this class's defaults until issue 13 were 30 Hz, 10 ms, 4 sub-frames: at
        1 m/s a 10 mm smear lost most markers, docs/perception.md "Exposure and blur").
    exposure : float
        Exposure time, s (<= 1 / fps). Motion blur is approximated by averaging ``subframes``
        renders taken at the midpoints of equal slices of the exposure (each rounded to a
        physics step, so a slice must be at least one step long).
    subframes : int
        Renders averaged per frame (1: no blur; the image is the mid-exposure state). 3 over
        3 ms: about 1 px of image motion between sub-frames at 1 m/s.
    nodes : tuple of int
        Cable nodes carrying a marker cube (interior nodes only), i.e. the configured feature
        points minus the two clamped ends.
    cube_size, marker_size, cube_mass : float
        Cube edge (m), black-square side (m), mass of one cube (kg, added to the cable). The
        default 40 mm cubes image their 30 mm markers at ~28 px from 1.1 m; measured on a
        0.25 m/s episode: 1.2 mm mean / 6.2 mm p95 error, against 6.7 / 18 mm with the 25 mm
        cubes of :class:`MarkerCubes` (18 px markers: the depth is the weak direction).
    shadows : bool
        Render shadows (costly in software rendering; see :class:`SceneCamera`).
    samples : int
        MSAA samples of the off-screen buffer (0: none; the sub-frame average anti-aliases).
    """

    width: int = 1280
    height: int = 960
    fovy: float = 45.0
    eye: tuple[float, float, float] = (1.45, 0.0, 0.1)
    target: tuple[float, float, float] = (0.4, 0.0, 0.05)
    fps: float = 60.0
    exposure: float = 0.003
    subframes: int = 3
    nodes: tuple[int, ...] = DEFAULT_CAMERA_NODES
    cube_size: float = 0.04
    marker_size: float = 0.03
    cube_mass: float = 0.01
    shadows: bool = False
    samples: int = 0

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"camera {name} must be an integer >= 1, got {v!r}")
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 0:
            raise ConfigError(f"camera samples must be an integer >= 0, got {self.samples!r}")
        _num("fovy (deg)", self.fovy, 0.0, 179.0)
        R.SUBFRAMES.check("camera subframes", self.subframes)
        R.CAMERA_FPS.check("camera fps", self.fps)
        R.EXPOSURE.check("camera exposure", self.exposure)
        # A frame's exposure cannot outlast its frame period (the sensor reads out between).
        _num("exposure (s)", self.exposure, 0.0, 1.0 / self.fps)
        _num("cube_size (m)", self.cube_size, 0.0, 0.2)
        _num("marker_size (m)", self.marker_size, 0.0, self.cube_size)
        _num("cube_mass (kg)", self.cube_mass, 0.0, 1.0, lo_open=False)
        for name in ("eye", "target"):
            v = tuple(getattr(self, name))
            if len(v) != 3:
                raise ConfigError(f"camera {name} must have 3 coordinates (m), got {v!r}")
            for x in v:
                _num(name, x, -math.inf)
            object.__setattr__(self, name, tuple(float(x) for x in v))
        try:
            nodes = tuple(int(i) for i in self.nodes)
        except (TypeError, ValueError):
            raise ConfigError(f"camera nodes must be integers, got {self.nodes!r}") from None
        if not nodes or len(set(nodes)) != len(nodes) or min(nodes) < 1:
            raise ConfigError(f"camera nodes must be distinct interior nodes >= 1, got {nodes}")
        object.__setattr__(self, "nodes", nodes)

    def spec(self) -> CameraSpec:
        """The calibrated camera (intrinsics and ``T_world_camera``)."""
        return CameraSpec.from_fovy(
            self.width, self.height, self.fovy, look_at(self.eye, self.target)
        )

    def cubes(self) -> MarkerCubes:
        """The marker cubes on ``nodes``."""
        return MarkerCubes(self.nodes, self.cube_size, self.marker_size, self.cube_mass)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (stored in the data set's ``meta/info.json``)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CameraConfig:
        """Inverse of :meth:`to_dict`; unknown keys are a ConfigError."""
        known = {f.name for f in fields(cls)}
        if not isinstance(d, dict) or set(d) - known:
            bad = sorted(set(d) - known) if isinstance(d, dict) else d
            raise ConfigError(f"unknown camera settings {bad}; valid: {sorted(known)}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})

    def replace(self, **changes: Any) -> CameraConfig:
        """A validated copy with some fields changed."""
        return CameraConfig(**{**asdict(self), **changes})


@dataclass
class CameraTotals:
    """Cost of the camera measurement in one episode (wall seconds and counts)."""

    frames: int = 0
    renders: int = 0
    render_s: float = 0.0
    detect_s: float = 0.0

    def meta(self) -> dict[str, float]:
        """Episode-metadata entries: counts, ms per render (one sub-frame), ms per detection."""
        return {
            "camera_frames": self.frames,
            "camera_renders": self.renders,
            "camera_render_ms": 1e3 * self.render_s / max(self.renders, 1),
            "camera_detect_ms": 1e3 * self.detect_s / max(self.frames, 1),
        }


class CameraRecorder:
    """Renders and measures the camera frames of one episode while the physics steps.

    Only the frames that some record will report are rendered: a record at step ``r`` reports
    the latest frame whose exposure ended at or before ``r`` (what a real-time estimator has),
    so with a 30 Hz camera and 20 Hz records one frame in three is never needed.

    Parameters
    ----------
    scene : Scene
        Built with ``markers=config.cubes()`` and ``camera=config.spec()``.
    config : CameraConfig
    timestep : float
        Physics step, s; the sub-frames are rounded to physics steps.
    steps_per_record : int
        Physics steps between two records.
    n_records : int
        Records of the episode.
    """

    def __init__(
        self, scene, config: CameraConfig, timestep: float, steps_per_record: int, n_records: int
    ) -> None:
        if config.exposure / config.subframes < timestep * (1 - 1e-9):
            raise ConfigError(
                f"camera exposure / subframes = {config.exposure / config.subframes:g} s is "
                f"shorter than the physics step {timestep:g} s"
            )
        self.config, self.scene = config, scene
        self.spec, self.cubes = scene.camera, scene.markers
        self._ids = self.cubes.ids_to_points()
        self._nodes = list(self.cubes.nodes)
        n = config.subframes
        record_steps = (np.arange(n_records) + 1) * steps_per_record
        n_cam = int(np.floor(record_steps[-1] * timestep * config.fps + 1e-9)) if n_records else 0
        ends = np.round(np.arange(1, n_cam + 1) / config.fps / timestep).astype(int)
        offs = config.exposure * (1 - (np.arange(n) + 0.5) / n)  # before the exposure end, s
        self._subs: dict[int, list[int]] = {}  # step -> frames taking a sub-frame there
        useful = sorted({int(np.searchsorted(ends, r, side="right")) - 1 for r in record_steps})
        for k in useful:
            if k < 0:
                continue
            # Half-up rounding: offsets exactly between two steps (3 ms over 3 sub-frames at
            # 1 kHz: 2.5, 1.5, 0.5 steps) go to distinct steps; np.round's half-to-even put
            # two of them on the same step. Offsets off the half keep their old steps.
            steps = ends[k] - np.floor(offs / timestep + 0.5 + 1e-9).astype(int)
            if steps.min() < 1:
                continue  # exposure began before recording: no frame
            for s in steps:
                self._subs.setdefault(int(s), []).append(k)
        self._acc: dict[int, list] = {}  # frame -> [image sum, count, time sum, truth sum]
        self.latest: tuple[float, np.ndarray, np.ndarray] | None = None
        self.totals = CameraTotals()
        self._cam = SceneCamera(scene, shadows=config.shadows, samples=config.samples)

    def after_step(self, step: int) -> None:
        """Call after physics step ``step`` (1-based since recording started)."""
        frames = self._subs.get(step)
        if not frames:
            return
        import time

        t0 = time.perf_counter()
        img = self._cam.render().astype(np.float32)
        self.totals.render_s += time.perf_counter() - t0
        self.totals.renders += 1
        truth = self.scene.node_positions()[self._nodes]
        now = float(self.scene.data.time)
        for k in frames:
            acc = self._acc.setdefault(k, [0.0, 0, 0.0, 0.0])
            acc[0] = acc[0] + img
            acc[1] += 1
            acc[2] += now
            acc[3] = acc[3] + truth
            if acc[1] == self.config.subframes:
                self._finish(k)

    def _finish(self, k: int) -> None:
        import time

        total, n, t_sum, truth_sum = self._acc.pop(k)
        # A sensor integrates light linearly over the exposure: the mean of the sub-frames.
        image = np.clip(np.rint(total / n), 0, 255).astype(np.uint8)
        t0 = time.perf_counter()
        frame = detect_markers(
            image,
            self.spec,
            self.cubes.marker_size,
            self.cubes.cube_size,
            self._ids,
            timestamp=t_sum / n,
            n_points=len(self._nodes),
        )
        self.totals.detect_s += time.perf_counter() - t0
        self.totals.frames += 1
        self.last_image = image
        self.latest = (frame.timestamp, frame.positions, truth_sum / n)

    def record(self, out: dict[str, np.ndarray], f: int) -> None:
        """Write the latest frame's measurement into record ``f`` of ``out``."""
        if self.latest is None:
            out["camera_time"][f] = np.nan
            out["camera_pos"][f] = np.nan
            out["camera_true_pos"][f] = np.nan
            return
        t, pos, truth = self.latest
        out["camera_time"][f] = t
        out["camera_pos"][f] = pos
        out["camera_true_pos"][f] = truth

    def close(self) -> None:
        """Free the renderer."""
        self._cam.close()
