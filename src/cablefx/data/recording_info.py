"""What a recorded (real-cell) data set is: :class:`RecordingInfo` and its column table.

A recording holds only what a real cell measures (docs/recordings.md): marker positions with
each marker's nominal arc length along the cable, timestamps, the cable wrench at the clamp
(world axes, the training target) and/or the raw wrist F/T reading (sensor frame), and the
gripper's pose from the joints or the TCP. It is stored in the data-set layout of
``data/format.py`` with ``"source": "recording"`` in ``meta/info.json`` and this dataclass
under ``"recording"``; the simulator-only columns and the ``SimConfig`` are absent.

The feature points of a recording are its ``node_pos`` columns: point 0 is the clamp origin
(known from the robot, arc length 0), points 1..M the markers in the order given, NaN where a
marker was not seen. ``n_nodes`` of ``info.json`` is therefore M + 1.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.config.ranges import CABLE_LENGTH, CABLE_MASS, RECORD_HZ

#: ``info.json`` ``"source"`` of a recorded data set (a simulated one has no ``"source"``).
RECORDING_SOURCE = "recording"
#: Columns every recording has.
REQUIRED_COLUMNS = ("time", "node_pos", "clamp_pos", "clamp_quat")
#: Columns a recording may have; at least one of the two wrenches.
OPTIONAL_COLUMNS = ("wrench", "wrist_wrench", "clamp_twist", "q", "qd")
WRENCH_COLUMNS = ("wrench", "wrist_wrench")
#: What a recording's columns mean where it differs from the simulator's (sim/schema.py).
DESCRIPTIONS = {
    "time": "time since the episode's first frame",
    "node_pos": (
        "feature points, world frame: 0 = the clamp origin (from the robot), 1..M = the markers "
        "in order; NaN = unseen"
    ),
    "wrench": "cable wrench on the gripper clamp [F; T], world axes, T about the clamp origin",
    "wrist_wrench": "raw wrist F/T reading [F; T], sensor frame (gripper + cable + bias)",
    "clamp_pos": "gripper clamp origin (the TCP), world frame",
    "clamp_quat": "gripper clamp orientation, world frame, quaternion w x y z",
    "clamp_twist": "gripper clamp twist [v; omega], world frame",
    "q": "joint positions",
    "qd": "joint velocities",
}
#: Why a wrist-only recording cannot be trained on, and what to do (named in every refusal).
WRIST_ONLY_HINT = (
    "holds only the raw wrist F/T reading (wrist_wrench, sensor frame), not the cable wrench at "
    "the clamp in world axes that a model is trained on: remove the gripper's payload and express "
    "the reading at the clamp with the payload decoupling: record with "
    "RecordingWriter.create(..., payload=identify_payload(...).params) (cablefx.robot.payload), "
    "or pass cable_wrench_from_wrist(...) as cable_wrench"
)
#: Slack on the last marker's arc length beyond the cable length (nominal positions, stretch).
ARC_SLACK = 0.05


@dataclass(frozen=True)
class RecordingInfo:
    """The description of a recorded data set (``meta/info.json`` ``"recording"``).

    Parameters
    ----------
    markers : tuple of str
        Marker names, in feature-point order from the gripper (M >= 1, unique).
    arc_lengths : tuple of float
        Each marker's nominal arc length along the cable from the clamp, m, strictly
        increasing, in (0, (1 + ARC_SLACK) cable_length].
    cable_length : float
        Cable length, m (the plausibility bounds and length scaling use it).
    fps : float
        Nominal frame rate, Hz; each episode's median frame period must lie within 1 % of 1/fps.
    cable_mass : float, optional
        Cable mass, kg; when given, loading refuses a wrench above 100 cable weights.
    robot : str
        The arm whose kinematics turned ``q`` into the clamp pose ("ur5e").
    base_pose : tuple of tuple of float
        World pose of the robot base, (4, 4) row-major, m (identity: base = world).
    source : str
        Free text: what wrote the set (``RecordingWriter``, an importer and its input).
    """

    markers: tuple[str, ...]
    arc_lengths: tuple[float, ...]
    cable_length: float
    fps: float
    cable_mass: float | None = None
    robot: str = "ur5e"
    base_pose: tuple[tuple[float, ...], ...] = tuple(tuple(r) for r in np.eye(4).tolist())
    source: str = "RecordingWriter"

    def __post_init__(self) -> None:
        markers = tuple(self.markers)
        if not markers or not all(isinstance(n, str) and n for n in markers):
            raise ConfigError(f"markers must be one or more non-empty names, got {self.markers!r}")
        if len(set(markers)) != len(markers):
            raise ConfigError(f"marker names must be unique, got {list(markers)}")
        CABLE_LENGTH.check("cable_length", self.cable_length)
        RECORD_HZ.check("fps", self.fps)
        if self.cable_mass is not None:
            CABLE_MASS.check("cable_mass", self.cable_mass)
        arc = _floats("arc_lengths", self.arc_lengths)
        if len(arc) != len(markers):
            raise ConfigError(f"{len(arc)} arc_lengths for {len(markers)} markers: give one each")
        hi = (1 + ARC_SLACK) * float(self.cable_length)
        if arc[0] <= 0 or any(b <= a for a, b in zip(arc, arc[1:], strict=False)) or arc[-1] > hi:
            raise ConfigError(
                f"arc_lengths must increase strictly in (0, {hi:g}] m (arc 0 is the clamp, known "
                f"from the robot: leave it out), got {list(arc)}"
            )
        if self.robot != "ur5e":
            raise ConfigError(f"robot must be 'ur5e' (the arm cablefx models), got {self.robot!r}")
        base = np.asarray(self.base_pose, dtype=float)
        check_pose("base_pose", base)
        object.__setattr__(self, "markers", markers)
        object.__setattr__(self, "arc_lengths", arc)
        object.__setattr__(self, "base_pose", tuple(tuple(r) for r in base.tolist()))
        object.__setattr__(self, "cable_length", float(self.cable_length))
        object.__setattr__(self, "fps", float(self.fps))

    @property
    def n_markers(self) -> int:
        """M, the number of markers."""
        return len(self.markers)

    @property
    def point_arc(self) -> np.ndarray:
        """Arc length of every feature point (the clamp, then the markers), m, shape (M + 1,)."""
        return np.array((0.0, *self.arc_lengths))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        d = asdict(self)
        d["markers"], d["arc_lengths"] = list(self.markers), list(self.arc_lengths)
        d["base_pose"] = [list(r) for r in self.base_pose]
        return d

    @classmethod
    def from_dict(cls, d: Any) -> RecordingInfo:
        """Inverse of :meth:`to_dict`; unknown or missing keys are a ConfigError."""
        if not isinstance(d, dict):
            raise ConfigError(f"a recording description must be an object, got {type(d).__name__}")
        known = {f.name for f in fields(cls)}
        if set(d) - known:
            raise ConfigError(f"unknown recording fields {sorted(set(d) - known)}")
        try:
            return cls(**d)
        except TypeError as exc:
            raise ConfigError(f"recording description: {exc}") from None


def _floats(name: str, values: Any) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a list of numbers, got {values!r}") from None
    if any(isinstance(v, bool) for v in values) or not all(math.isfinite(v) for v in out):
        raise ConfigError(f"{name} must hold finite numbers, got {values!r}")
    return out


def check_pose(name: str, pose: np.ndarray, tol: float = 1e-6) -> None:
    """Raise ConfigError unless ``pose`` is a finite rigid transform (4, 4), m.

    The rotation block must be orthonormal with determinant +1 within ``tol`` and the last row
    ``[0, 0, 0, 1]``: a pose from a robot controller is one, anything else is a wrong argument.
    """
    if pose.shape != (4, 4) or not np.isfinite(pose).all():
        raise ConfigError(f"{name} must be a finite (4, 4) pose, got shape {pose.shape}")
    r = pose[:3, :3]
    if (
        np.abs(r @ r.T - np.eye(3)).max() > tol
        or abs(np.linalg.det(r) - 1) > tol
        or np.abs(pose[3] - (0, 0, 0, 1)).max() > tol
    ):
        raise ConfigError(
            f"{name} is not a rigid transform (orthonormal rotation, last row 0 0 0 1)"
        )


def feature_specs(n_markers: int, columns: tuple[str, ...]) -> dict[str, dict[str, Any]]:
    """The ``features`` block of a recording's ``info.json``: name -> dtype, shape, unit,
    description, for ``columns`` (a subset of the required and optional columns)."""
    from cablefx.sim.schema import FEATURES, frame_shape

    return {
        name: {
            "dtype": "float64",
            "shape": list(frame_shape(name, n_markers + 1)),
            "unit": FEATURES[name][1],
            "description": DESCRIPTIONS[name],
        }
        for name in columns
    }


def require_target(info: dict[str, Any], where: Any) -> None:
    """Raise DataError unless the data set described by ``info`` (its ``info.json``) holds
    the training target, the cable wrench at the clamp; a wrist-only recording is told how to
    get it (:data:`WRIST_ONLY_HINT`)."""
    from cablefx.config.errors import DataError

    if "wrench" in info.get("features", {}):
        return
    if "wrist_wrench" in info.get("features", {}):
        raise DataError(f"{where} {WRIST_ONLY_HINT}")
    raise DataError(f"{where} has no cable wrench (column 'wrench') to train or evaluate on")


def check_columns(columns: Any, where: str) -> tuple[str, ...]:
    """The recording's column names, after refusing a set without the required columns or
    without any wrench, or with a column a recording cannot have (ConfigError)."""
    cols = tuple(columns)
    unknown = [c for c in cols if c not in REQUIRED_COLUMNS + OPTIONAL_COLUMNS]
    missing = [c for c in REQUIRED_COLUMNS if c not in cols]
    if unknown or missing:
        raise ConfigError(
            f"{where}: a recording's columns are {list(REQUIRED_COLUMNS)} plus any of "
            f"{list(OPTIONAL_COLUMNS)}; missing {missing}, unknown {unknown}"
        )
    if not any(c in cols for c in WRENCH_COLUMNS):
        raise ConfigError(f"{where}: a recording needs a wrench column ({list(WRENCH_COLUMNS)})")
    return cols
