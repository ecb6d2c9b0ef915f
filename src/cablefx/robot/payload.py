"""The gripper's payload on the wrist F/T sensor, and the cable's wrench behind it (plain NumPy).

A wrist sensor reads everything beyond it: the gripper's weight, its own bias, and whatever
the gripper holds or touches (here the cable). :func:`identify_payload` finds the payload
(mass, centre of mass, force and torque bias) from static poses *without* the cable by the
standard linear least squares; :func:`cable_wrench_from_wrist` removes it from a reading and
expresses the rest at the gripper clamp in world axes, the frame of the simulator's ``wrench``
column and of :class:`cablefx.estimator.CableEffectEstimator`. See docs/robot_loop.md.

Conventions
-----------
* A reading is ``[F (N); T (N·m)]`` in the sensor frame, torque about the sensor origin: the
  wrench the tool side (gripper, cable, contacts) exerts on the sensor. A payload at rest
  reads ``F = m Rᵀ g`` (g = (0, 0, -9.81) m/s² in world axes, so it pulls "down").
* A sensor pose is the (4, 4) world pose of the sensor frame (rotation ``R``: sensor axes
  in world axes).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, DataError
from cablefx.config.jsonio import write_json
from cablefx.robot.interface import HOLD_TIME, average_wrench, joint_vector, move_joints

#: Standard gravity in world axes, m/s² (z up, as the simulator's scene).
GRAVITY = (0.0, 0.0, -9.81)
#: ``format`` tag of a payload JSON file.
PAYLOAD_FORMAT = "cablefx.payload/1"
#: Smallest ratio of the smallest to the largest singular value of the (column-scaled)
#: identification matrix: below it the poses do not determine the payload.
MIN_CONDITION = 1e-3
#: Fewest poses accepted (3N equations, 6 unknowns in the torque fit); use 6 or more.
MIN_POSES = 3
_MAX_COM = 2.0  # m: a centre of mass further than this from the sensor is not a gripper
_MAX_MASS = 100.0  # kg


def _vec3(name: str, value: Any) -> tuple[float, float, float]:
    a = np.asarray(value, dtype=float) if not isinstance(value, str) else np.array([np.nan])
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} must be 3 finite numbers, got {value!r}")
    return (float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True)
class PayloadParams:
    """What the wrist sensor reads from the gripper alone.

    Parameters
    ----------
    mass : float
        Mass beyond the sensor, kg (gripper, adapter, sensor's tool plate), in [0, 100].
    com : tuple of 3 floats
        Its centre of mass in the sensor frame, m (within 2 m of the sensor origin).
    force_bias : tuple of 3 floats
        Sensor force offset, N, sensor frame.
    torque_bias : tuple of 3 floats
        Sensor torque offset, N·m, sensor frame.
    gravity : tuple of 3 floats
        Gravity in world axes, m/s² (default ``GRAVITY``); its norm must lie in [1, 20].
    """

    mass: float
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    force_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity: tuple[float, float, float] = field(default=GRAVITY)

    def __post_init__(self) -> None:
        m = self.mass
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not math.isfinite(m):
            raise ConfigError(f"payload mass must be a finite number of kg, got {m!r}")
        if not 0.0 <= m <= _MAX_MASS:
            raise ConfigError(f"payload mass must lie in [0, {_MAX_MASS:g}] kg, got {m!r}")
        object.__setattr__(self, "mass", float(m))
        for name in ("com", "force_bias", "torque_bias", "gravity"):
            object.__setattr__(self, name, _vec3(f"payload {name}", getattr(self, name)))
        if np.linalg.norm(self.com) > _MAX_COM:
            raise ConfigError(f"payload com {self.com} m is more than {_MAX_COM:g} m away")
        if not 1.0 <= np.linalg.norm(self.gravity) <= 20.0:
            raise ConfigError(f"payload gravity {self.gravity} m/s² must have a norm in [1, 20]")

    # JSON ------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the JSON file's content), units in the key docs of this class."""
        return {"format": PAYLOAD_FORMAT, **{k: list(v) if isinstance(v, tuple) else v
                                             for k, v in asdict(self).items()}}  # fmt: skip

    @classmethod
    def from_dict(cls, d: Any, source: str = "payload") -> PayloadParams:
        """Validated params from :meth:`to_dict`'s layout; anything else is a ``ConfigError``."""
        if not isinstance(d, dict):
            raise ConfigError(f"{source}: expected a JSON object, got {type(d).__name__}")
        if d.get("format") != PAYLOAD_FORMAT:
            raise ConfigError(
                f"{source}: format must be {PAYLOAD_FORMAT!r}, got {d.get('format')!r}"
            )
        keys = {"mass", "com", "force_bias", "torque_bias", "gravity"}
        extra, missing = set(d) - keys - {"format"}, keys - set(d)
        if extra or missing:
            raise ConfigError(f"{source}: unknown keys {sorted(extra)}, missing {sorted(missing)}")
        try:
            return cls(**{k: d[k] for k in keys})
        except ConfigError as e:
            raise ConfigError(f"{source}: {e}") from None

    def save(self, path: str | Path) -> Path:
        """Write the JSON file atomically (``config.jsonio``) and read it back to verify."""
        path = Path(path)
        write_json(path, self.to_dict(), indent=2)
        if PayloadParams.load(path) != self:
            raise DataError(f"{path}: the payload read back differs from the one written")
        return path

    @classmethod
    def load(cls, path: str | Path) -> PayloadParams:
        """Read a file written by :meth:`save`; a malformed file is a ``ConfigError``."""
        import json

        path = Path(path)
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as e:
            raise ConfigError(f"{path}: cannot read a payload JSON file ({e})") from None
        return cls.from_dict(d, source=str(path))

    def reading(self, rotations: Any) -> np.ndarray:
        """Reading (6,) or (T, 6) the payload alone gives at sensor rotations (3, 3) or (T, 3, 3).

        ``[m Rᵀg + f_bias; c × m Rᵀg + t_bias]``, N and N·m, sensor frame.
        """
        r = np.asarray(rotations, dtype=float)
        g = np.einsum("...ji,j->...i", r, np.asarray(self.gravity)) * self.mass
        return np.concatenate(
            [g + self.force_bias, np.cross(self.com, g) + self.torque_bias], axis=-1
        )


@dataclass(frozen=True)
class PayloadFit:
    """The result of :func:`identify_payload`.

    Attributes
    ----------
    params : PayloadParams
    mass_std : float
        Standard error of the mass, kg.
    com_std, force_bias_std, torque_bias_std : ndarray, shape (3,)
        Standard errors, m, N, N·m (first order, from the residuals of the fit).
    force_rms, torque_rms : float
        RMS residual per component, N and N·m (≈ the sensor noise of a good fit).
    n_poses : int
    conditioning : float
        Smallest / largest singular value of the worse of the two column-scaled fits.
    """

    params: PayloadParams
    mass_std: float
    com_std: np.ndarray
    force_bias_std: np.ndarray
    torque_bias_std: np.ndarray
    force_rms: float
    torque_rms: float
    n_poses: int
    conditioning: float

    def summary(self) -> dict[str, Any]:
        """Plain dict of the params, their standard errors and the residuals."""
        return {"params": self.params.to_dict(), "mass_std": self.mass_std,
                "com_std": self.com_std.tolist(), "force_bias_std": self.force_bias_std.tolist(),
                "torque_bias_std": self.torque_bias_std.tolist(), "force_rms": self.force_rms,
                "torque_rms": self.torque_rms, "n_poses": self.n_poses,
                "conditioning": self.conditioning}  # fmt: skip


def check_rotations(name: str, r: Any, n: int | None = None) -> np.ndarray:
    """Validate (N, 3, 3) (or (3, 3)) proper rotation matrices; returns a float array."""
    r = np.asarray(r, dtype=float) if not isinstance(r, str) else np.empty(0)
    if r.ndim < 2 or r.shape[-2:] != (3, 3) or (n is not None and r.shape[:-2] != (n,)):
        want = "(3, 3)" if n is None else f"({n}, 3, 3)"
        raise DataError(f"{name} must have shape {want}, got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise DataError(f"{name} contains NaN or inf")
    rrt = np.einsum("...ij,...kj->...ik", r, r)
    if not np.allclose(rrt, np.eye(3), atol=1e-6) or np.any(np.linalg.det(r) < 0):
        raise DataError(f"{name}: not proper rotation matrices (R Rᵀ ≠ I or det R < 0)")
    return r


def _skew(v: np.ndarray) -> np.ndarray:
    """(N, 3) vectors → (N, 3, 3) matrices with ``skew(v) @ x = v × x``."""
    z = np.zeros(len(v))
    return np.stack(
        [
            np.stack([z, -v[:, 2], v[:, 1]], -1),
            np.stack([v[:, 2], z, -v[:, 0]], -1),
            np.stack([-v[:, 1], v[:, 0], z], -1),
        ],
        axis=1,
    )


def _lstsq(a: np.ndarray, b: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Solve ``a x = b``: (x, covariance of x, rms residual, conditioning); refuses degenerate."""
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0] = 1.0
    s = np.linalg.svd(a / scale, compute_uv=False)
    cond = float(s[-1] / s[0])
    if cond < MIN_CONDITION:
        raise ConfigError(
            f"identify_payload: the poses are degenerate for the {what} (conditioning "
            f"{cond:.1e} < {MIN_CONDITION:g}): the gravity direction in the sensor frame must "
            "differ between poses, about at least two different axes (tilt the tool, e.g. "
            "±90° about two sensor axes and upside down)"
        )
    x, *_ = np.linalg.lstsq(a, b, rcond=None)
    res = b - a @ x
    dof = max(len(b) - a.shape[1], 1)
    var = float(res @ res) / dof
    cov = var * np.linalg.inv(a.T @ a)
    return x, cov, math.sqrt(float(res @ res) / len(b)), cond


def identify_payload(sensor_rotations: Any, wrenches: Any, g: Any = GRAVITY) -> PayloadFit:
    """Identify the payload from static poses without the cable (linear least squares).

    The force fit solves ``f_i = m Rᵢᵀ g + f_b`` for (m, f_b), the torque fit
    ``τ_i = (m c) × Rᵢᵀ g + τ_b`` for (m c, τ_b); c = (m c) / m. Each pose should be held
    still and its reading averaged over a few hundred samples (docs/robot_loop.md).

    Parameters
    ----------
    sensor_rotations : array_like, shape (N, 3, 3)
        Sensor orientation in world axes at each pose (from the robot's forward kinematics).
    wrenches : array_like, shape (N, 6)
        Sensor readings ``[F (N); T (N·m)]``, sensor frame, torque about the sensor origin.
    g : array_like, shape (3,)
        Gravity in world axes, m/s².

    Returns
    -------
    PayloadFit

    Raises
    ------
    ConfigError
        Fewer than 3 poses, degenerate poses (too few distinct gravity directions), a
        non-positive identified mass.
    DataError
        Wrong shapes, NaN/inf, rotations that are not rotations.
    """
    w = np.asarray(wrenches, dtype=float) if not isinstance(wrenches, str) else np.empty(0)
    if w.ndim != 2 or w.shape[1] != 6:
        raise DataError(f"wrenches must have shape (N, 6), got {w.shape}")
    n = len(w)
    if n < MIN_POSES:
        raise ConfigError(f"identify_payload needs at least {MIN_POSES} poses (use 6+), got {n}")
    if not np.all(np.isfinite(w)):
        raise DataError("wrenches contain NaN or inf")
    r = check_rotations("sensor_rotations", sensor_rotations, n)
    grav = np.asarray(_vec3("g", g))
    gs = np.einsum("nji,j->ni", r, grav)  # gravity in each pose's sensor frame
    eye = np.broadcast_to(np.eye(3), (n, 3, 3))
    a_f = np.concatenate([gs[:, :, None], eye], axis=2).reshape(3 * n, 4)
    x_f, cov_f, rms_f, cond_f = _lstsq(a_f, w[:, :3].reshape(-1), "mass and force bias")
    a_t = np.concatenate([-_skew(gs), eye], axis=2).reshape(3 * n, 6)
    x_t, cov_t, rms_t, cond_t = _lstsq(a_t, w[:, 3:].reshape(-1), "centre of mass and torque bias")
    m, mc = float(x_f[0]), x_t[:3]
    m_std = math.sqrt(cov_f[0, 0])
    if not m > 0:
        raise ConfigError(
            f"identify_payload: identified mass {m:.4g} ± {m_std:.2g} kg is not positive: "
            "check the sign of the readings (load on the sensor) and of g"
        )
    com = mc / m
    # First order: c = mc / m with independent force and torque fits.
    com_std = np.sqrt(np.diag(cov_t)[:3] + (com * m_std) ** 2) / m
    params = PayloadParams(m, tuple(com), tuple(x_f[1:]), tuple(x_t[3:]), tuple(grav))
    return PayloadFit(
        params, m_std, com_std, np.sqrt(np.diag(cov_f)[1:]), np.sqrt(np.diag(cov_t)[3:]),
        rms_f, rms_t, n, min(cond_f, cond_t),
    )  # fmt: skip


def _stack(name: str, a: Any, shape: tuple[int, ...]) -> tuple[np.ndarray, bool]:
    """``a`` as (T, *shape) float array, and whether it was a single sample."""
    a = np.asarray(a, dtype=float) if not isinstance(a, str) else np.empty(0)
    single = a.shape == shape
    if not single and (a.ndim != len(shape) + 1 or a.shape[1:] != shape):
        raise DataError(f"{name} must have shape {shape} or (T, {', '.join(map(str, shape))})")
    a = a[None] if single else a
    if not np.all(np.isfinite(a)):
        raise DataError(f"{name} contains NaN or inf")
    return a, single


def cable_wrench_from_wrist(
    wrist_wrench: Any, sensor_pose: Any, clamp_point: Any, payload: PayloadParams
) -> np.ndarray:
    """The wrench beyond the payload, at the gripper clamp in world axes (the cable's wrench).

    ``wrist − payload.reading(R)`` is rotated into world axes and its torque moved from the
    sensor origin ``o`` to the clamp point ``p``: ``T_p = T_o + (o − p) × F``. With the cable
    as the only thing the gripper touches, this is the wrench the cable exerts on the gripper
    clamp, the simulator's ``wrench`` column (docs/data_format.md). At rest it is exact; in
    motion it also holds the gripper's inertial wrench (``m a``), which this static model
    does not remove.

    Parameters
    ----------
    wrist_wrench : array_like, shape (6,) or (T, 6)
        Readings ``[F (N); T (N·m)]``, sensor frame, torque about the sensor origin.
    sensor_pose : array_like, shape (4, 4) or (T, 4, 4)
        World pose of the sensor frame at each reading.
    clamp_point : array_like, shape (3,) or (T, 3)
        Gripper clamp origin in world coordinates, m (the TCP).
    payload : PayloadParams

    Returns
    -------
    ndarray, shape (6,) or (T, 6)
        ``[F (N); T (N·m) about the clamp]``, world axes.
    """
    if not isinstance(payload, PayloadParams):
        raise ConfigError(f"payload must be a PayloadParams, got {type(payload).__name__}")
    if (
        type(wrist_wrench) is np.ndarray
        and type(sensor_pose) is np.ndarray
        and type(clamp_point) is np.ndarray
        and wrist_wrench.shape == (6,)
        and sensor_pose.shape == (4, 4)
        and clamp_point.shape == (3,)
    ):
        out = _one_sample(wrist_wrench, sensor_pose, clamp_point, payload)
        if out is not None:
            return out
    w, single = _stack("wrist_wrench", wrist_wrench, (6,))
    pose, _ = _stack("sensor_pose", sensor_pose, (4, 4))
    p, _ = _stack("clamp_point", clamp_point, (3,))
    t = len(w)
    if len(pose) not in (1, t) or len(p) not in (1, t):
        raise DataError(f"sensor_pose and clamp_point must have 1 or {t} rows, like wrist_wrench")
    r = check_rotations("sensor_pose rotation", pose[:, :3, :3])
    ext = w - payload.reading(r)
    f = np.einsum("nij,nj->ni", r, ext[:, :3]) if len(r) == t else ext[:, :3] @ r[0].T
    tq = np.einsum("nij,nj->ni", r, ext[:, 3:]) if len(r) == t else ext[:, 3:] @ r[0].T
    out = np.concatenate([f, tq + np.cross(pose[:, :3, 3] - p, f)], axis=1)
    return out[0] if single else out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross costs ~8 µs on two 3-vectors; this ~1 µs (the 1 kHz loop's decoupling)
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _one_sample(w: np.ndarray, pose: np.ndarray, p: np.ndarray, payload: PayloadParams):
    """The control loop's case, ~10 µs; None when a check fails (the general path then
    raises the precise error)."""
    r = pose[:3, :3]
    if not (np.isfinite(w).all() and np.isfinite(pose).all() and np.isfinite(p).all()):
        return None
    if np.abs(r @ r.T - _EYE3).max() > 1e-6 or _cross(r[:, 0], r[:, 1]) @ r[:, 2] < 0:
        return None
    g = (payload.mass * np.asarray(payload.gravity)) @ r  # Rᵀ (m g)
    f = r @ (w[:3] - g - payload.force_bias)
    t = r @ (w[3:] - _cross(np.asarray(payload.com), g) - payload.torque_bias)
    return np.concatenate([f, t + _cross(pose[:3, 3] - p, f)])


_EYE3 = np.eye(3)


#: Wrist offsets (q4, q5, q6), rad, of :func:`calibration_poses`.
WRIST_OFFSETS = (
    (0, 0, 0),
    (1.2, 0, 0),
    (-1.2, 0, 0),
    (0, 1.3, 0),
    (0, -1.3, 1.5),
    (0.8, 0.8, -1.5),
)


def calibration_poses(q_center: Any) -> np.ndarray:
    """Six static poses (6, 6), rad, for a 6-axis arm with a spherical-ish wrist (UR).

    ``q_center`` with its three wrist joints turned by ``WRIST_OFFSETS``: gravity takes six
    well spread directions in the sensor frame (conditioning 0.36 from the data sets' home
    pose), while the arm's position barely changes. Check the tool clears everything first.
    """
    q = joint_vector("q_center", q_center, limit=2 * np.pi)
    return q + np.array([[0, 0, 0, *w] for w in WRIST_OFFSETS], dtype=float)


def calibrate_payload(
    robot: Any,
    poses: Any,
    *,
    move_time: float = 2.0,
    settle: float = 0.5,
    samples: int = 250,
    g: Any = GRAVITY,
) -> PayloadFit:
    """Visit static ``poses`` (N, 6) rad with the cable off, average the wrist, identify.

    The calibration of docs/robot_loop.md on any :class:`cablefx.robot.interface.RobotInterface`:
    for each pose, :func:`~cablefx.robot.interface.move_joints` there in ``move_time`` s, hold
    ``settle`` s, average ``samples`` readings; then :func:`identify_payload`.
    """
    qs = [joint_vector(f"poses[{i}]", q, limit=2 * np.pi) for i, q in enumerate(poses)]
    HOLD_TIME.check("settle (s)", settle)
    if len(qs) < MIN_POSES:
        raise ConfigError(f"calibrate_payload needs at least {MIN_POSES} poses (use 6+)")
    rots, readings = [], []
    for q in qs:
        state = move_joints(robot, q, move_time)
        for _ in range(int(round(settle / robot.period))):
            robot.servo_j(q)
            robot.wait_period()
        w, state = average_wrench(robot, samples, hold=q)
        rots.append(state.sensor_pose[:3, :3])
        readings.append(w)
    return identify_payload(np.array(rots), np.array(readings), g)
