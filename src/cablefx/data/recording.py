"""Write a data set from one's own recordings: :class:`RecordingWriter`.

In the spirit of LeRobot's ``LeRobotDataset.create`` / ``add_frame`` / ``save_episode``::

    w = RecordingWriter.create("my_set", markers=["m1", "m2", "m3"],
                               arc_lengths=[0.3, 0.6, 0.9], cable_length=1.0, fps=30)
    for frame in episode:
        w.add_frame(t=frame.t, markers=frame.markers,          # (M, 3) m, NaN = unseen
                    cable_wrench=frame.wrench, q=frame.q, qd=frame.qd)
    w.save_episode()
    w.finalize()

The result is an ordinary cablefx data set (``load_dataset``, ``cablefx train``,
``cablefx evaluate``) whose ``meta/info.json`` says ``"source": "recording"``; see
``cablefx.data.recording_info`` for the columns and docs/recordings.md for the conventions.
"""

from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, DataError
from cablefx.config.ranges import MIN_FRAMES
from cablefx.data.format import (
    CLAMP_TWIST_POINT,
    EPISODES_PATH,
    FORMAT_NAME,
    INFO_PATH,
    SCHEMA_VERSION,
    append_line,
    atomic_write_bytes,
    atomic_write_text,
    dumps,
    encode_episode,
    episode_file,
    library_versions,
)
from cablefx.data.recording_info import (
    RECORDING_SOURCE,
    RecordingInfo,
    check_columns,
    check_pose,
    feature_specs,
)

logger = logging.getLogger("cablefx.data")

#: Largest relative difference of an episode's median frame period from 1/fps: the loader's
#: feature path refuses more (estimator/features.py), so the writer refuses it first.
PERIOD_TOLERANCE = 0.01
#: The keyword inputs of :meth:`RecordingWriter.add_frame` besides ``t`` and ``markers``.
INPUTS = ("cable_wrench", "wrist_wrench", "q", "qd", "tcp_pose", "tcp_twist")


def _vector(name: str, value: Any, n: int) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (n,):
        raise DataError(f"{name} must have shape ({n},), got {a.shape}")
    if not np.isfinite(a).all():
        raise DataError(f"{name} must be finite, got {a.tolist()}")
    return a


def _columns(inputs: frozenset[str], decouples: bool = False) -> tuple[str, ...]:
    """The stored columns for a frame given ``inputs`` (the keywords passed); ``decouples``:
    the writer turns ``wrist_wrench`` into the cable's ``wrench`` (a payload was given)."""
    cols = ["time", "node_pos", "clamp_pos", "clamp_quat"]
    if "cable_wrench" in inputs or (decouples and "wrist_wrench" in inputs):
        cols.append("wrench")
    if "wrist_wrench" in inputs:
        cols.append("wrist_wrench")
    if "tcp_twist" in inputs or {"q", "qd"} <= inputs:
        cols.append("clamp_twist")
    cols += [c for c in ("q", "qd") if c in inputs]
    return check_columns(cols, "RecordingWriter")


def _decoupling(payload: Any, sensor_in_clamp: Any) -> tuple[Any, np.ndarray] | None:
    """``create``'s payload options checked: (payload, sensor pose in the clamp) or None."""
    if payload is None:
        if sensor_in_clamp is not None:
            raise ConfigError("sensor_in_clamp is used with a payload only; pass payload too")
        return None
    from cablefx.robot.payload import PayloadParams

    if not isinstance(payload, PayloadParams):
        raise ConfigError(f"payload must be a PayloadParams, got {type(payload).__name__}")
    pose = np.eye(4) if sensor_in_clamp is None else np.asarray(sensor_in_clamp, dtype=float)
    check_pose("sensor_in_clamp", pose)
    return payload, pose


class RecordingWriter:
    """Writes a recorded data set episode by episode (see the module docstring).

    Use :meth:`create`; the constructor is internal. Every frame of a data set must pass the
    same inputs (the first frame fixes them). A refused call changes nothing.
    """

    def __init__(self, root: Path, info: RecordingInfo) -> None:
        self.root = root
        self.info = info
        self._inputs: frozenset[str] | None = None
        self._columns: tuple[str, ...] = ()
        self._frames: list[dict[str, np.ndarray]] = []
        self._records: list[dict[str, Any]] = []
        self._closed = False
        self._payload: Any = None
        self._sensor_in_clamp = np.eye(4)

    @classmethod
    def create(
        cls,
        root: str | os.PathLike[str],
        *,
        markers: Any,
        arc_lengths: Any,
        cable_length: float,
        fps: float,
        cable_mass: float | None = None,
        base_pose: Any = None,
        source: str = "RecordingWriter",
        payload: Any = None,
        sensor_in_clamp: Any = None,
    ) -> RecordingWriter:
        """Start a new recorded data set at ``root``.

        Parameters
        ----------
        root : path
            A directory that does not exist or is empty.
        markers : sequence of str or int
            Marker names in order from the gripper, or their number M (named ``m1`` ... ``mM``).
        arc_lengths : sequence of float, shape (M,)
            Each marker's nominal arc length from the clamp along the cable, m, increasing.
        cable_length : float
            m.
        fps : float
            Nominal frame rate, Hz (timestamps need not be uniform; each episode's median
            period must be within 1 % of 1/fps).
        cable_mass : float, optional
            kg; enables the loader's wrench plausibility bound.
        base_pose : array_like, shape (4, 4), optional
            World pose of the robot base (used to turn ``q``/``qd`` into the clamp's pose and
            twist), m; default identity.
        source : str
            What the data come from (kept in ``info.json``).
        payload : PayloadParams, optional
            The gripper's identified payload (``cablefx.robot.payload.identify_payload``). With
            it, each frame's ``wrist_wrench`` is also turned into the cable's wrench at the clamp
            in world axes (``cable_wrench_from_wrist``), the training target; the raw reading
            is kept beside it and the payload is saved in ``info.json``.
        sensor_in_clamp : array_like, shape (4, 4), optional
            Pose of the F/T sensor frame in the clamp (TCP) frame, m; default identity (the
            sensor frame is the TCP frame, as ``RtdeRobot`` reports it).

        Raises
        ------
        ConfigError
            A bad argument, or ``root`` holds files.
        """
        if isinstance(markers, int) and not isinstance(markers, bool):
            markers = [f"m{i + 1}" for i in range(markers)]
        base = np.eye(4) if base_pose is None else np.asarray(base_pose, dtype=float)
        info = RecordingInfo(
            markers=tuple(markers) if not isinstance(markers, str) else (markers,),
            arc_lengths=tuple(np.atleast_1d(np.asarray(arc_lengths, dtype=float)).tolist()),
            cable_length=cable_length,
            fps=fps,
            cable_mass=cable_mass,
            base_pose=tuple(tuple(r) for r in base.tolist()),
            source=str(source),
        )
        out = Path(root)
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise ConfigError(f"{out} exists and is not an empty directory; choose another root")
        decouple = _decoupling(payload, sensor_in_clamp)
        (out / "meta").mkdir(parents=True, exist_ok=True)
        (out / "data").mkdir(exist_ok=True)
        writer = cls(out, info)
        if decouple is not None:
            writer._payload, writer._sensor_in_clamp = decouple
        return writer

    # Frames -----------------------------------------------------------------------------------
    def add_frame(self, *, t: float, markers: Any, **inputs: Any) -> None:
        """Buffer one frame of the current episode.

        Parameters
        ----------
        t : float
            Timestamp, s, strictly greater than the episode's previous one (any clock).
        markers : array_like, shape (M, 3)
            Marker positions, world frame, m; a row of NaN = that marker unseen.
        cable_wrench : array_like, shape (6,), optional
            Cable wrench on the clamp [F; T], world axes, T about the clamp origin, N and N·m:
            the training target.
        wrist_wrench : array_like, shape (6,), optional
            The raw wrist F/T reading [F; T] in its sensor frame, N and N·m (stored as is;
            training needs it converted to ``cable_wrench``). One of the two is needed.
        q, qd : array_like, shape (6,), optional
            Joint positions (rad) and velocities (rad/s); ``q`` gives the clamp pose by
            cablefx's UR5e kinematics, ``q`` with ``qd`` the clamp twist.
        tcp_pose : array_like, shape (4, 4), optional
            World pose of the clamp (the TCP set to the clamp origin), m; used instead of ``q``.
        tcp_twist : array_like, shape (6,), optional
            Clamp twist [v; ω], world frame, m/s and rad/s.

        Raises
        ------
        DataError
            A wrong shape, a non-finite wrench or joint value, a half-seen marker, a time that
            does not increase, inputs different from the first frame's.
        ConfigError
            An unknown keyword, neither ``q`` nor ``tcp_pose``, or a closed writer.
        """
        frame = self._frame(t, markers, inputs)
        if self._inputs is None:
            self._columns = _columns(frozenset(inputs), self._payload is not None)
            self._inputs = frozenset(inputs)
        self._frames.append(frame)

    def _frame(self, t: Any, markers: Any, inputs: dict[str, Any]) -> dict[str, np.ndarray]:
        """The stored columns of one frame, validated (nothing is kept on a refusal)."""
        if self._closed:
            raise ConfigError("this RecordingWriter is finalized; create a new one")
        unknown = sorted(set(inputs) - set(INPUTS))
        if unknown:
            raise ConfigError(f"add_frame: unknown inputs {unknown}; valid: t, markers, {INPUTS}")
        given = frozenset(k for k, v in inputs.items() if v is not None)
        if len(given) != len(inputs):
            raise ConfigError("add_frame: leave out an input rather than passing None")
        if not {"cable_wrench", "wrist_wrench"} & given:
            raise ConfigError(
                "add_frame needs cable_wrench (world axes, at the clamp) or wrist_wrench"
            )
        if not {"q", "tcp_pose"} & given:
            raise ConfigError("add_frame needs the joint positions q or the clamp's tcp_pose")
        if "qd" in given and "q" not in given:
            raise ConfigError("add_frame: qd needs q (the Jacobian of q maps qd to the twist)")
        if self._inputs is not None and given != self._inputs:
            raise DataError(
                f"add_frame: this frame passes {sorted(given)}, the first frame passed "
                f"{sorted(self._inputs)}; every frame of a data set passes the same inputs"
            )
        time = float(t) if isinstance(t, (int, float, np.floating)) else np.nan
        if isinstance(t, bool) or not np.isfinite(time):
            raise DataError(f"add_frame: t must be a finite time in s, got {t!r}")
        if self._frames and not time > float(self._frames[-1]["time"]):
            last = float(self._frames[-1]["time"])
            raise DataError(f"add_frame: t = {time!r} s does not increase (previous {last!r} s)")
        return {"time": np.float64(time), **self._state(markers, inputs)}

    def _state(self, markers: Any, inputs: dict[str, Any]) -> dict[str, np.ndarray]:
        """node_pos, clamp pose and twist, wrenches and joints of one frame."""
        m = self.info.n_markers
        pts = np.asarray(markers, dtype=np.float64)
        if pts.shape != (m, 3):
            raise DataError(f"markers must have shape ({m}, 3), got {pts.shape}")
        seen = np.isfinite(pts)
        if np.isinf(pts).any() or (seen.any(axis=1) & ~seen.all(axis=1)).any():
            raise DataError("markers: a marker is seen (3 finite coordinates) or unseen (3 NaN)")
        out: dict[str, np.ndarray] = {}
        for key, col in (("cable_wrench", "wrench"), ("wrist_wrench", "wrist_wrench")):
            if key in inputs:
                out[col] = _vector(key, inputs[key], 6)
        for key in ("q", "qd"):
            if key in inputs:
                out[key] = _vector(key, inputs[key], 6)
        base = np.asarray(self.info.base_pose)
        if "tcp_pose" in inputs:
            pose = np.asarray(inputs["tcp_pose"], dtype=np.float64)
            try:
                check_pose("tcp_pose", pose)
            except ConfigError as exc:
                raise DataError(str(exc)) from None
        else:
            from cablefx.robot import clamp_pose

            pose = base @ clamp_pose(out["q"])
        from scipy.spatial.transform import Rotation

        x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
        out["clamp_pos"], out["clamp_quat"] = pose[:3, 3].copy(), np.array([w, x, y, z])
        if "tcp_twist" in inputs:
            out["clamp_twist"] = _vector("tcp_twist", inputs["tcp_twist"], 6)
        elif "qd" in inputs:
            from cablefx.robot import jacobian

            tw = jacobian(out["q"]) @ out["qd"]  # base frame; rotate both halves to world
            r = base[:3, :3]
            out["clamp_twist"] = np.concatenate([r @ tw[:3], r @ tw[3:]])
        if self._payload is not None and "wrist_wrench" in out and "wrench" not in out:
            from cablefx.robot.payload import cable_wrench_from_wrist

            sensor = pose @ self._sensor_in_clamp
            out["wrench"] = cable_wrench_from_wrist(
                out["wrist_wrench"], sensor, pose[:3, 3].copy(), self._payload
            )
        out["node_pos"] = np.vstack([out["clamp_pos"][None], pts])
        return out

    def clear_episode(self) -> None:
        """Drop the frames buffered since the last :meth:`save_episode`."""
        self._frames = []

    # Episodes ---------------------------------------------------------------------------------
    def save_episode(self, meta: dict[str, Any] | None = None) -> int:
        """Write the buffered frames as the next episode (atomically) and return its index.

        ``meta`` (JSON-ready) is kept in the episode's ``meta/episodes.jsonl`` record, next to
        ``t0_s`` (the first frame's timestamp, s: ``time`` starts at 0 in every episode),
        ``duration_s`` and ``mean_speed`` (the clamp's mean speed, m/s).

        Raises
        ------
        DataError
            Fewer than ``MIN_FRAMES`` frames, or a median frame period off 1/fps by > 1 %.
        """
        if self._closed:
            raise ConfigError("this RecordingWriter is finalized; create a new one")
        frames = self._frames
        if len(frames) < MIN_FRAMES:
            raise DataError(f"an episode needs at least {MIN_FRAMES} frames, got {len(frames)}")
        arrays = {c: np.stack([f[c] for f in frames]) for c in self._columns}
        t0 = float(arrays["time"][0])
        arrays["time"] = arrays["time"] - t0
        period = float(np.median(np.diff(arrays["time"])))
        if abs(period * self.info.fps - 1.0) > PERIOD_TOLERANCE:
            raise DataError(
                f"the episode's median frame period {period:.6g} s is not 1/fps = "
                f"{1 / self.info.fps:.6g} s (within {PERIOD_TOLERANCE:.0%}); create the writer "
                "with the recording's actual rate"
            )
        index = len(self._records)
        n_nodes = self.info.n_markers + 1
        data = encode_episode(arrays, n_nodes, index, features=self._columns)
        atomic_write_bytes(self.root / episode_file(index), data)
        speed = np.linalg.norm(np.diff(arrays["clamp_pos"], axis=0), axis=1).sum()
        duration = float(arrays["time"][-1])
        rec = {
            "index": index,
            "file": episode_file(index),
            "n_frames": len(frames),
            "bytes": len(data),
            "sha256": hashlib.sha256(data).hexdigest(),
            "meta": {
                **(meta or {}),
                "t0_s": t0,
                "duration_s": duration,
                "mean_speed": float(speed / duration),
                "unseen_fraction": float(np.isnan(arrays["node_pos"][:, 1:, 0]).mean()),
            },
        }
        append_line(self.root / EPISODES_PATH, rec)
        self._records.append(rec)
        self._frames = []
        self._write_info()
        return index

    def _write_info(self) -> None:
        from cablefx import __version__

        info = {
            "format": FORMAT_NAME,
            "schema_version": SCHEMA_VERSION,
            "source": RECORDING_SOURCE,
            "fps": self.info.fps,
            "n_nodes": self.info.n_markers + 1,
            "data_path": "data/episode_{index:06d}.parquet",
            "features": feature_specs(self.info.n_markers, self._columns),
            "recording": self.info.to_dict(),
            "clamp_twist_point": CLAMP_TWIST_POINT,
            **({} if self._payload is None else {"payload": self._payload.to_dict()}),
            "sensor_in_clamp": self._sensor_in_clamp.tolist(),
            "total_episodes": len(self._records),
            "total_frames": sum(r["n_frames"] for r in self._records),
            "cablefx_version": __version__,
            "libraries": library_versions(),
        }
        atomic_write_text(self.root / INFO_PATH, dumps(info, indent=2) + "\n")

    def finalize(self) -> Path:
        """Close the writer and return the data set's root (loadable with ``load_dataset``).

        Raises
        ------
        DataError
            Frames are buffered but not saved (``save_episode`` or ``clear_episode`` first), or
            no episode was saved.
        """
        if self._frames:
            raise DataError(
                f"{len(self._frames)} frames are not saved: call save_episode() or clear_episode()"
            )
        if not self._records:
            raise DataError(f"{self.root}: no episode was saved; a data set needs one")
        self._closed = True
        logger.info("%s: %d recorded episodes", self.root, len(self._records))
        return self.root

    @property
    def n_episodes(self) -> int:
        """Episodes saved so far."""
        return len(self._records)


def feature_points(clamp_pos: np.ndarray, markers: np.ndarray) -> np.ndarray:
    """The estimator's input for a recording-trained run: the clamp, then the markers.

    Parameters
    ----------
    clamp_pos : ndarray, shape (..., 3)
        The clamp origin from the robot, world frame, m.
    markers : ndarray, shape (..., M, 3)
        Marker positions, world frame, m; NaN = unseen.

    Returns
    -------
    ndarray, shape (..., M + 1, 3)
        What ``CableEffectEstimator.predict`` / ``step`` take for such a run.
    """
    c = np.asarray(clamp_pos, dtype=np.float64)
    return np.concatenate([c[..., None, :], np.asarray(markers, dtype=np.float64)], axis=-2)
