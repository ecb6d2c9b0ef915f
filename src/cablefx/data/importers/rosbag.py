"""Recordings from ROS 2 bags (rosbag2 SQLite ``.db3`` and MCAP), read with ``rosbags``.

Needs the optional extra ``ros`` (``pip install 'cablefx[ros]'``). Topics and conventions
(docs/recordings.md, "ROS 2 bags"):

* markers: one ``geometry_msgs/msg/PoseArray`` topic, one pose per marker in marker order, an
  unseen marker as a NaN position (or, with ``unseen="zero_quaternion"``, an all-zero
  orientation); or one ``geometry_msgs/msg/PoseStamped`` topic per marker, a marker unseen in
  a frame when its topic has no message within ``sync_tolerance`` of the frame;
* the wrench: ``geometry_msgs/msg/WrenchStamped``, the raw wrist reading (``wrench_kind=
  "wrist"``, sensor frame) or an already decoupled cable wrench at the clamp, world axes
  (``"cable"``);
* the joints: ``sensor_msgs/msg/JointState``, picked by ``joint_names``; velocities when every
  message has them; and/or the clamp pose as ``geometry_msgs/msg/PoseStamped``, world frame.

The marker frames are the time base; the other streams are aligned onto it by
:func:`~cablefx.data.importers.align.align` (``method``, ``max_age``) and a frame a stream does
not cover is dropped. A gap in the marker stream longer than ``episode_gap`` starts a new
episode.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, DataError
from cablefx.data.importers.align import METHODS, align
from cablefx.data.importers.arrays import from_arrays
from cablefx.data.importers.csvfile import pose_matrices

logger = logging.getLogger("cablefx.data")

#: The UR ROS 2 driver's joint names, base to wrist.
UR_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
POSE_ARRAY = "geometry_msgs/msg/PoseArray"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
JOINT_STATE = "sensor_msgs/msg/JointState"
STAMPS = ("header", "bag")
UNSEEN = ("nan", "zero_quaternion")
WRENCH_KINDS = ("wrist", "cable")
ROS_HINT = "reading ROS 2 bags needs the rosbags package: pip install 'cablefx[ros]'"


@dataclass(frozen=True)
class RosTopics:
    """Which topics of a bag hold what (see the module docstring).

    Parameters
    ----------
    markers : str or tuple of str
        A PoseArray topic, or one PoseStamped topic per marker in marker order.
    wrench : str
        The WrenchStamped topic.
    joints : str or None
        The JointState topic (None: none recorded; then ``tcp`` is needed).
    tcp : str or None
        A PoseStamped topic with the clamp's world pose.
    wrench_kind : {"wrist", "cable"}
        What ``wrench`` publishes: the raw wrist reading (sensor frame) or the cable wrench at
        the clamp, world axes.
    """

    markers: str | tuple[str, ...]
    wrench: str = "/wrench"
    joints: str | None = "/joint_states"
    tcp: str | None = None
    wrench_kind: str = "wrist"

    def __post_init__(self) -> None:
        names = (self.markers,) if isinstance(self.markers, str) else tuple(self.markers)
        if not isinstance(self.markers, str):
            object.__setattr__(self, "markers", names)
        for n in (*names, self.wrench, self.joints, self.tcp):
            if n is not None and not (isinstance(n, str) and n.startswith("/")):
                raise ConfigError(f"a topic name starts with '/', got {n!r}")
        if not names:
            raise ConfigError("markers must name a PoseArray topic or one topic per marker")
        if self.joints is None and self.tcp is None:
            raise ConfigError("a bag import needs the joints topic or the tcp topic")
        if self.wrench_kind not in WRENCH_KINDS:
            raise ConfigError(
                f"wrench_kind must be one of {WRENCH_KINDS}, got {self.wrench_kind!r}"
            )


@dataclass(frozen=True)
class BagAlignment:
    """How the streams of a bag become frames (docs/recordings.md, "Aligning the streams").

    Parameters
    ----------
    method : {"linear", "nearest"}
        How F/T and joints are sampled at the marker times (the TCP pose: always nearest).
    max_age : float
        Largest time between a marker frame and a used F/T, joint or TCP sample, s.
    stamps : {"header", "bag"}
        Message times: the header stamp (when it was measured) or the bag's receive time.
    unseen : {"nan", "zero_quaternion"}
        How a PoseArray marks an unseen marker.
    sync_tolerance : float
        Per-marker topics: stamps within this many s are one frame, s.
    episode_gap : float
        A gap between marker frames longer than this starts a new episode, s.
    """

    method: str = "linear"
    max_age: float = 0.02
    stamps: str = "header"
    unseen: str = "nan"
    sync_tolerance: float = 1e-3
    episode_gap: float = 1.0

    def __post_init__(self) -> None:
        for name, value, valid in (
            ("method", self.method, METHODS),
            ("stamps", self.stamps, STAMPS),
            ("unseen", self.unseen, UNSEEN),
        ):
            if value not in valid:
                raise ConfigError(f"{name} must be one of {valid}, got {value!r}")
        for name in ("max_age", "sync_tolerance", "episode_gap"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < np.inf:
                raise ConfigError(f"{name} must be a non-negative number of s, got {v!r}")


def _stamp(msg: Any, bag_ns: int, stamps: str) -> int:
    if stamps == "bag":
        return int(bag_ns)
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


def _xyz(p: Any) -> list[float]:
    return [p.x, p.y, p.z]


def _read_topics(bag: Path, topics: RosTopics, align_: BagAlignment) -> dict[str, list]:
    """Per topic, the list of (stamp ns, message) in bag order."""
    try:
        from rosbags.rosbag2 import Reader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ConfigError(ROS_HINT) from None
    marker_topics = (topics.markers,) if isinstance(topics.markers, str) else topics.markers
    marker_type = POSE_ARRAY if isinstance(topics.markers, str) else POSE_STAMPED
    want = dict.fromkeys(marker_topics, marker_type)
    want[topics.wrench] = WRENCH_STAMPED
    if topics.joints:
        want[topics.joints] = JOINT_STATE
    if topics.tcp:
        want[topics.tcp] = POSE_STAMPED
    store = get_typestore(Stores.LATEST)
    try:
        reader = Reader(bag)
    except Exception as exc:  # rosbags raises its own errors for a missing/invalid bag
        raise DataError(f"{bag} is not a readable ROS 2 bag: {exc}") from None
    with reader:
        have = {c.topic: c.msgtype for c in reader.connections}
        for topic, msgtype in want.items():
            if topic not in have:
                raise DataError(f"{bag}: no topic {topic!r}; the bag has {sorted(have)}")
            if have[topic] != msgtype:
                raise DataError(f"{bag}: topic {topic!r} is {have[topic]}, expected {msgtype}")
        out: dict[str, list] = {t: [] for t in want}
        conns = [c for c in reader.connections if c.topic in want]
        for conn, bag_ns, raw in reader.messages(connections=conns):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            out[conn.topic].append((_stamp(msg, bag_ns, align_.stamps), msg))
    for topic, msgs in out.items():
        if not msgs:
            raise DataError(f"{bag}: topic {topic!r} has no messages")
    return out


def _pose_array(msgs: list, n_markers: int, unseen: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.array([s for s, _ in msgs], dtype=np.int64)
    pts = np.full((len(msgs), n_markers, 3), np.nan)
    for k, (_, m) in enumerate(msgs):
        if len(m.poses) != n_markers:
            raise DataError(f"a PoseArray has {len(m.poses)} poses, expected {n_markers} markers")
        for i, pose in enumerate(m.poses):
            o = pose.orientation
            if unseen == "zero_quaternion" and o.w == o.x == o.y == o.z == 0:
                continue
            pts[k, i] = _xyz(pose.position)
    return t, pts


def _per_marker(streams: list[list], tol_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """Frames from one PoseStamped stream per marker: stamps within ``tol_ns`` are one frame."""
    stamps = np.unique(np.concatenate([[s for s, _ in msgs] for msgs in streams]))
    start = np.r_[True, np.diff(stamps) > tol_ns]
    base = stamps[start]
    pts = np.full((len(base), len(streams), 3), np.nan)
    for i, msgs in enumerate(streams):
        t = np.array([s for s, _ in msgs], dtype=np.int64)
        k = np.clip(np.searchsorted(base, t, side="right") - 1, 0, len(base) - 1)
        near = np.abs(t - base[k]) <= tol_ns
        for j in np.flatnonzero(near):
            pts[k[j], i] = _xyz(msgs[j][1].pose.position)
    return base, pts


def _joints(msgs: list, names: tuple[str, ...], topic: str) -> tuple[np.ndarray, ...]:
    t = np.array([s for s, _ in msgs], dtype=np.int64)
    q = np.empty((len(msgs), 6))
    qd = np.empty((len(msgs), 6))
    has_qd = True
    for k, (_, m) in enumerate(msgs):
        try:
            idx = [list(m.name).index(n) for n in names]
        except ValueError:
            raise DataError(
                f"{topic}: a JointState names {list(m.name)}, not all of {list(names)} "
                "(pass joint_names=)"
            ) from None
        q[k] = np.asarray(m.position)[idx]
        if len(m.velocity) == len(m.name):
            qd[k] = np.asarray(m.velocity)[idx]
        else:
            has_qd = False
    return t, q, (qd if has_qd else None)


def from_rosbag(
    bag: str | os.PathLike[str],
    root: str | os.PathLike[str],
    *,
    topics: RosTopics,
    arc_lengths: Any,
    cable_length: float,
    alignment: BagAlignment | None = None,
    marker_names: Any = None,
    joint_names: tuple[str, ...] = UR_JOINTS,
    **options: Any,
) -> Path:
    """Write a recorded data set from a ROS 2 bag (SQLite or MCAP: told by its metadata).

    Parameters
    ----------
    bag : path
        The bag directory (with ``metadata.yaml``), or a ``.db3``/``.mcap`` file inside it.
    root : path
        The data set to create.
    topics : RosTopics
        Topic names and what they hold.
    arc_lengths, cable_length
        As for :func:`~cablefx.data.importers.from_arrays`, m.
    alignment : BagAlignment, optional
        Time base and alignment settings (default ``BagAlignment()``).
    marker_names : sequence of str, optional
        Default: the per-marker topic names, else ``m1`` ... ``mM``.
    joint_names : tuple of str
        The six joints, base to wrist, as named in the JointState messages.
    **options
        ``fps``, ``cable_mass``, ``base_pose`` of :func:`~cablefx.data.importers.from_arrays`.

    Returns
    -------
    Path
        The data set root.
    """
    path = Path(bag)
    if path.is_file():
        path = path.parent
    al = alignment if alignment is not None else BagAlignment()
    if not isinstance(topics, RosTopics) or not isinstance(al, BagAlignment):
        raise ConfigError("topics must be a RosTopics and alignment a BagAlignment")
    if len(tuple(joint_names)) != 6:
        raise ConfigError(f"joint_names must name the 6 joints, got {joint_names!r}")
    n_markers = len(np.atleast_1d(np.asarray(arc_lengths)))
    msgs = _read_topics(path, topics, al)
    base, pts, names = _marker_frames(msgs, topics, al, n_markers)
    t0 = int(base[0])  # seconds relative to the first frame keep float64's resolution
    inputs, ok = _aligned(msgs, topics, al, tuple(joint_names), base, t0)
    if not ok.any():
        raise DataError(
            f"{path}: no marker frame has F/T and joint samples within max_age = {al.max_age} s"
        )
    if not ok.all():
        logger.warning("%s: %d of %d marker frames dropped (a stream older than %g s)",
                       path, int((~ok).sum()), len(ok), al.max_age)  # fmt: skip
    keep = {k: v[ok] for k, v in inputs.items()}
    if "tcp_pose" in keep:
        keep["tcp_pose"] = pose_matrices(keep["tcp_pose"][:, :3], keep["tcp_pose"][:, 3:])
    t_kept = (base[ok] - t0) * 1e-9
    episode = np.cumsum(np.r_[0, np.diff(t_kept) > al.episode_gap])
    return from_arrays(
        root, t=t_kept, markers=pts[ok], arc_lengths=arc_lengths, cable_length=cable_length,
        episode=episode, marker_names=marker_names if marker_names is not None else names,
        source=f"rosbag:{path.name}", **options, **keep,
    )  # fmt: skip


def _marker_frames(
    msgs: dict[str, list], topics: RosTopics, al: BagAlignment, n_markers: int
) -> tuple[np.ndarray, np.ndarray, list[str] | None]:
    """The marker frames: stamps (F,) int ns, sorted; positions (F, M, 3) m, NaN = unseen;
    the marker names the topics give (per-marker topics), else None."""
    if isinstance(topics.markers, str):
        base, pts = _pose_array(msgs[topics.markers], n_markers, al.unseen)
        names = None
    else:
        if len(topics.markers) != n_markers:
            raise ConfigError(f"{len(topics.markers)} marker topics for {n_markers} arc_lengths")
        base, pts = _per_marker([msgs[t] for t in topics.markers], int(al.sync_tolerance * 1e9))
        names = [t.strip("/").replace("/", "_") for t in topics.markers]
    order = np.argsort(base, kind="stable")
    return base[order], pts[order], names


def _aligned(
    msgs: dict[str, list],
    topics: RosTopics,
    al: BagAlignment,
    joint_names: tuple[str, ...],
    base: np.ndarray,
    t0: int,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The F/T, joint and TCP streams sampled at the marker frames ``base`` (int ns), and
    which frames every stream covers (``align``; times relative to ``t0`` ns)."""

    def rel(ns: Any) -> np.ndarray:
        return (np.asarray(ns, dtype=np.int64) - t0) * 1e-9

    bt = rel(base)
    inputs, ok = {}, np.ones(len(bt), dtype=bool)

    def put(name: str, t: np.ndarray, v: np.ndarray, method: str) -> None:
        nonlocal ok
        a, covered = align(bt, rel(t), v, method=method, max_age=al.max_age, name=name)
        inputs[name], ok = a, ok & covered

    w = msgs[topics.wrench]
    wt = np.array([s for s, _ in w], dtype=np.int64)
    wv = np.array([[*_xyz(m.wrench.force), *_xyz(m.wrench.torque)] for _, m in w])
    put("cable_wrench" if topics.wrench_kind == "cable" else "wrist_wrench", wt, wv, al.method)
    if topics.joints:
        jt, q, qd = _joints(msgs[topics.joints], joint_names, topics.joints)
        put("q", jt, q, al.method)
        if qd is not None:
            put("qd", jt, qd, al.method)
    if topics.tcp:
        tcp = msgs[topics.tcp]
        tt = np.array([s for s, _ in tcp], dtype=np.int64)
        pv = np.array([[*_xyz(m.pose.position), *_quat(m.pose.orientation)] for _, m in tcp])
        put("tcp_pose", tt, pv, "nearest")  # a pose is not interpolated component-wise
    return inputs, ok


def _quat(o: Any) -> list[float]:
    return [o.w, o.x, o.y, o.z]
