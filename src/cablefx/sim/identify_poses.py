"""Static poses for cable identification: the input format, its checks, and a simulated design.

A set of static poses holds, per pose, the gripper (clamp) pose, the fixture pose and the
measured cable wrench at the clamp, optionally with marker positions on the cable. It is read
from JSON or NPZ with the keys below (``docs/identification.md``) and checked whole before any
solve starts: a bad file is refused with a :class:`~cablefx.config.errors.DataError` naming the
key and the problem.

========================  ==============  ===================================================
key                       shape           meaning
========================  ==============  ===================================================
``gripper_pose``          (N, 4, 4)       clamp pose, world frame, m; the cable leaves along +x
``fixture_pose``          (N, 4, 4)       fixture clamp pose, world frame, m; same convention
``wrench``                (N, 6)          cable on the clamp, [F (N); T (N·m)], world axes,
                                          torque about the clamp origin (``cable_wrench``)
``markers`` (optional)    (N, K, 3)       marker positions, world frame, m; NaN = unseen
``marker_arc_length``     (K,)            each marker's arc length from the gripper clamp, m
========================  ==============  ===================================================
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from cablefx.config.cable import CableSpec
from cablefx.config.errors import ConfigError, DataError
from cablefx.config.jsonio import atomic_write_bytes, write_json
from cablefx.config.npz import read_npz
from cablefx.sim.scene import check_pose
from cablefx.sim.static import clamp_frame, static_wrench

REQUIRED_KEYS = ("gripper_pose", "fixture_pose", "wrench")
MARKER_KEYS = ("markers", "marker_arc_length")

#: Where the design's fixture clamp sits (the quick preset's fixture box centre), m.
DESIGN_FIXTURE = (0.4, 0.0, -0.3)
#: The eight poses of the design, relative to the fixture: (azimuth deg, height m, exit, roll
#: rad). The gripper is 0.4 m from the fixture horizontally; "in-down" leaves the clamp down
#: and back towards the fixture at 45°, "out" horizontally away from it. No pose points
#: straight down: that loop is bistable (it sags to either side, docs/identification.md).
#: Why these: docs/identification.md, "Pose design".
DESIGN = (
    (0.0, 0.45, "in-down", 1.0),
    (90.0, 0.45, "in-down", 1.0),
    (180.0, 0.45, "in-down", 1.0),
    (270.0, 0.45, "in-down", 1.0),
    (90.0, 0.75, "out", 1.0),
    (270.0, 0.75, "out", 1.0),
    (90.0, 0.75, "out", 0.0),
    (270.0, 0.75, "out", 0.0),
)


@dataclass(frozen=True)
class StaticPoses:
    """N static poses with the measured cable wrench (and optionally markers).

    Parameters
    ----------
    gripper_pose, fixture_pose : ndarray (N, 4, 4)
        Clamp poses, world frame, m.
    wrench : ndarray (N, 6)
        Measured cable wrench on the gripper clamp, [F (N); T (N·m)], world axes.
    markers : ndarray (N, K, 3) or None
        Marker positions, m; NaN where a marker was not seen.
    marker_arc_length : ndarray (K,) or None
        Arc length of each marker from the gripper clamp, m (given together with ``markers``).

    Raises
    ------
    DataError
        A wrong shape, a non-finite value (NaN is allowed only for unseen markers), a matrix
        that is not a rigid transform, or markers without arc lengths (or the reverse).
    """

    gripper_pose: np.ndarray
    fixture_pose: np.ndarray
    wrench: np.ndarray
    markers: np.ndarray | None = None
    marker_arc_length: np.ndarray | None = None

    def __post_init__(self) -> None:
        g = _array("gripper_pose", self.gripper_pose, 3)
        n = g.shape[0]
        if n == 0 or g.shape[1:] != (4, 4):
            raise DataError(f"gripper_pose must have shape (N, 4, 4) with N >= 1, got {g.shape}")
        f = _array("fixture_pose", self.fixture_pose, 3)
        _same("fixture_pose", f.shape, (n, 4, 4))
        w = _array("wrench", self.wrench, 2)
        _same("wrench", w.shape, (n, 6))
        for name, a in (("gripper_pose", g), ("fixture_pose", f), ("wrench", w)):
            if not np.all(np.isfinite(a)):
                i = int(np.argwhere(~np.isfinite(a.reshape(n, -1)))[0, 0])
                raise DataError(f"{name} of pose {i} contains NaN or inf")
        for name, a in (("gripper_pose", g), ("fixture_pose", f)):
            for i in range(n):
                try:
                    check_pose(f"{name}[{i}]", a[i])
                except ConfigError as exc:
                    raise DataError(str(exc)) from None
                if not np.allclose(a[i, 3], [0, 0, 0, 1]):
                    raise DataError(f"{name}[{i}] last row must be (0, 0, 0, 1), got {a[i, 3]}")
        object.__setattr__(self, "gripper_pose", g)
        object.__setattr__(self, "fixture_pose", f)
        object.__setattr__(self, "wrench", w)
        self._check_markers(n)

    def _check_markers(self, n: int) -> None:
        if (self.markers is None) != (self.marker_arc_length is None):
            raise DataError("markers and marker_arc_length must be given together")
        if self.markers is None:
            return
        m = _array("markers", self.markers, 3)
        s = _array("marker_arc_length", self.marker_arc_length, 1)
        if s.shape[0] == 0:
            raise DataError("marker_arc_length must name at least one marker")
        _same("markers", m.shape, (n, s.shape[0], 3))
        if not np.all(np.isfinite(s)) or np.any(s < 0):
            raise DataError(f"marker_arc_length must be finite and >= 0 m, got {s.tolist()}")
        if np.any(np.isinf(m)):
            raise DataError("markers contain inf (use NaN for an unseen marker)")
        partly = np.isnan(m).any(axis=2) & ~np.isnan(m).all(axis=2)
        if partly.any():
            i, k = (int(v) for v in np.argwhere(partly)[0])
            raise DataError(f"marker {k} of pose {i} is NaN in some coordinates only")
        object.__setattr__(self, "markers", m)
        object.__setattr__(self, "marker_arc_length", s)

    @property
    def n_poses(self) -> int:
        """Number of poses N."""
        return int(self.wrench.shape[0])

    def check_cable(self, spec: CableSpec) -> None:
        """Raise DataError when a marker lies beyond the cable's length or a pose is too far
        apart for it (the clamps more than 0.97 L apart would put the cable in tension)."""
        if self.marker_arc_length is not None and np.any(self.marker_arc_length > spec.length):
            raise DataError(
                f"marker_arc_length {self.marker_arc_length.max():g} m exceeds the cable "
                f"length {spec.length:g} m"
            )
        chord = np.linalg.norm(self.gripper_pose[:, :3, 3] - self.fixture_pose[:, :3, 3], axis=1)
        far = np.flatnonzero(chord > 0.97 * spec.length)
        if far.size:
            raise DataError(
                f"pose {int(far[0])}: the clamps are {chord[far[0]]:.3f} m apart, more than "
                f"0.97 x the cable length {spec.length:g} m (the cable would be in tension)"
            )


def _array(name: str, value: object, ndim: int) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"{name} must be an array of numbers") from None
    if a.ndim != ndim:
        raise DataError(f"{name} must have {ndim} dimensions, got shape {a.shape}")
    return a


def _same(name: str, shape: tuple, want: tuple) -> None:
    if shape != want:
        raise DataError(f"{name} must have shape {want} (N = poses), got {shape}")


def load_poses(path: str | os.PathLike[str]) -> StaticPoses:
    """Read a poses file (``.json`` or ``.npz``, keys in the module docstring).

    Raises
    ------
    DataError
        Not readable as JSON / NPZ, a missing or unknown key, or a value that fails the checks
        of :class:`StaticPoses`.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"poses file {path} does not exist")
    if path.suffix.lower() == ".npz":
        raw = read_npz(path)
    elif path.suffix.lower() == ".json":
        try:
            raw = json.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise DataError(f"{path} is not valid JSON ({exc})") from None
        if not isinstance(raw, dict):
            raise DataError(f"{path} must hold a JSON object with keys {list(REQUIRED_KEYS)}")
        # Strict JSON has no NaN: an unseen marker is written as null.
        if raw.get("markers") is not None:
            raw["markers"] = _nulls_to_nan(raw["markers"])
    else:
        raise DataError(f"poses file {path} must end in .json or .npz")
    missing = [k for k in REQUIRED_KEYS if k not in raw]
    unknown = sorted(set(raw) - set(REQUIRED_KEYS) - set(MARKER_KEYS))
    if missing or unknown:
        raise DataError(
            f"{path}: missing keys {missing}, unknown keys {unknown}; valid: "
            f"{list(REQUIRED_KEYS)} and optionally {list(MARKER_KEYS)}"
        )
    try:
        return StaticPoses(**{k: raw.get(k) for k in (*REQUIRED_KEYS, *MARKER_KEYS)})
    except DataError as exc:
        raise DataError(f"{path}: {exc}") from None


def _nulls_to_nan(value: object) -> object:
    if isinstance(value, list):
        return [_nulls_to_nan(v) for v in value]
    return np.nan if value is None else value


def save_poses(path: str | os.PathLike[str], poses: StaticPoses) -> Path:
    """Write ``poses`` atomically as ``.json`` (NaN markers as null) or ``.npz``."""
    path = Path(path)
    arrays = {k: getattr(poses, k) for k in (*REQUIRED_KEYS, *MARKER_KEYS)}
    arrays = {k: v for k, v in arrays.items() if v is not None}
    if path.suffix.lower() == ".json":
        return write_json(path, arrays)
    if path.suffix.lower() != ".npz":
        raise ConfigError(f"poses file {path} must end in .json or .npz")
    import io

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())
    return path


def design_poses(fixture: tuple[float, float, float] = DESIGN_FIXTURE) -> tuple[list, list]:
    """The eight identification poses of :data:`DESIGN` around a fixture pointing up.

    Parameters
    ----------
    fixture : (3,) float
        Fixture clamp position, world frame, m.

    Returns
    -------
    fixture_poses, gripper_poses : list of ndarray (4, 4)
    """
    f = np.asarray(fixture, float)
    fix = clamp_frame(f, (0.0, 0.0, 1.0), (0.0, 1.0, 0.0))
    grips = []
    for az, height, exit_, roll in DESIGN:
        u = np.array([np.cos(np.radians(az)), np.sin(np.radians(az)), 0.0])
        d = -0.7 * u + [0.0, 0.0, -0.7] if exit_ == "in-down" else u
        hint = (0.0, 1.0, 0.0) if abs(d[1]) < 0.9 else (1.0, 0.0, 0.0)
        g = clamp_frame(f + 0.4 * u + [0.0, 0.0, height], d, hint)
        # Roll about the exit axis: twists the cable, which is what makes GJ observable.
        g[:3, :3] = g[:3, :3] @ Rotation.from_euler("x", roll).as_matrix()
        grips.append(g)
    return [fix.copy() for _ in grips], grips


def simulate_poses(
    spec: CableSpec,
    sigma_force: float = 0.3,
    sigma_torque: float = 0.03,
    seed: int = 0,
    marker_arc_length: np.ndarray | None = None,
    sigma_marker: float = 0.0,
    fixture: tuple[float, float, float] = DESIGN_FIXTURE,
) -> StaticPoses:
    """The design's poses with wrenches from the static solver for ``spec``, plus Gaussian noise.

    Each wrench is a cold-started static solve at ``tol=1e-7``, so the "measurement" shares
    the identification's model but none of its warm starts (docs/identification.md).

    Parameters
    ----------
    spec : CableSpec
        The true cable.
    sigma_force, sigma_torque : float
        Noise σ per force component (N) and torque component (N·m).
    seed : int
        Noise seed.
    marker_arc_length : ndarray (K,), optional
        Also record markers at these arc lengths (m), with ``sigma_marker`` (m) of noise.

    Returns
    -------
    StaticPoses
    """
    rng = np.random.default_rng(seed)
    fixes, grips = design_poses(fixture)
    wrenches, markers = [], []
    for fix, grip in zip(fixes, grips, strict=True):
        sol = static_wrench(spec, fix, grip, tol=1e-7)
        wrenches.append(sol.gripper_wrench)
        if marker_arc_length is not None:
            markers.append(markers_at(sol.nodes, spec, np.asarray(marker_arc_length, float)))
    w = np.array(wrenches)
    w += rng.normal(size=w.shape) * np.r_[[sigma_force] * 3, [sigma_torque] * 3]
    if marker_arc_length is None:
        return StaticPoses(np.array(grips), np.array(fixes), w)
    m = np.array(markers)
    m += rng.normal(size=m.shape) * sigma_marker
    return StaticPoses(np.array(grips), np.array(fixes), w, m, np.asarray(marker_arc_length))


def markers_at(nodes: np.ndarray, spec: CableSpec, arc: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``arc`` (K,) m along the node polyline ``nodes`` (n+1, 3): (K, 3)."""
    s = np.arange(spec.n_nodes) * spec.segment_length
    return np.stack([np.interp(arc, s, nodes[:, j]) for j in range(3)], axis=1)
