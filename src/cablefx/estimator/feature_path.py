"""The one feature path: measurements → model inputs, offline over episodes and streaming.

Training, evaluation, the experiments, the ONNX export check and the real-time estimator all
turn feature-point *measurements* into model inputs here, so what a controller feeds the model
is what it was trained and evaluated on (docs/estimator.md, "The feature path").

A measurement is a frame of feature-point positions (m, 3), world frame, m, NaN = missing; its
time, s; and optionally the gripper twist (6,) ``[v; ω]``, m/s and rad/s, world frame (the robot
knows it from its encoders). The path

1. checks the frame is a plausible measurement of the cable (:meth:`FeaturePath.plausible`),
2. fills missing points by Eq. 4 (:class:`~cablefx.representation.MissingPointFiller`),
3. derives velocities by backward differences over the actual frame times (zero on the first
   frame of a stream), node 0 from the twist when the run was trained that way; or, with
   ``point_filter="kalman"``, runs every point through the marker tracker first
   (:class:`~cablefx.perception.tracking.MarkerTracker`: Kalman filter, gating, the cable's
   geometry, short gaps predicted) and takes positions and velocities from its filter,
4. with the tool axis (``tool_axis=True``), inserts the virtual point ``p₀ + d·x̂`` on the
   clamp axis after the gripper point (:mod:`cablefx.estimator.tool_axis`; the clamp
   orientation is then required with every frame),
5. stacks the history of ``efm_seq`` / ``efm_stack``: the frames nearest ``dt``, 2 ``dt``, …
   before (:mod:`cablefx.estimator.history`; offline, frames without a whole history are
   dropped for training, or padded with the first frame as a stream would), and
6. encodes with the run's representation.

:meth:`FeaturePath.states` (whole episode) equals running :meth:`FeaturePath.stream` frame by
frame, by construction: both fill every frame with the same filler, and the offline mode only
vectorises the steps that carry no state (the plausibility test and the encoding).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from cablefx.config.errors import ConfigError, DataError
from cablefx.estimator import tool_axis as ta
from cablefx.estimator.history import complete_rows, lag_indices, last_row
from cablefx.perception.tracking import MarkerTracker, TrackerConfig
from cablefx.representation import MissingPointFiller, get

#: Decay time of Eq. 4 used when filling missing points, s (docs/missing_points.md).
FILL_TAU = 0.05
#: Episode features a feature path (and the rigid baseline, the speed bins) reads from a data
#: set; ``node_vel`` only for Algorithm 1 (``configure``): model velocities are re-derived here.
EPISODE_FEATURES = ("node_pos", "node_vel", "wrench", "clamp_pos", "clamp_quat", "clamp_twist")
#: How node 0's (the gripper's) velocity is obtained; recorded in a run's config.json.
GRIPPER_VELOCITIES = ("difference", "twist")
#: The default, chosen by measurement (docs/estimator.md, "Node 0's velocity"): the twist is
#: what the robot knows exactly from its encoders, and it beat the difference by 22 %.
DEFAULT_GRIPPER_VELOCITY = "twist"
#: How a caller gets the twist a "twist" run needs (named in every refusal).
TWIST_HOWTO = (
    "pass twist=[v; ω] (m/s, rad/s, world frame) with every frame: the robot's reported TCP "
    "speed, or cablefx.robot.jacobian(q) @ qd (base frame: rotate both halves into the world "
    "frame if the base is not at the world origin); or train the run with "
    "--gripper-velocity difference (train(..., gripper_velocity='difference')), which needs no "
    "twist"
)
#: Runs saved before ``gripper_velocity`` was recorded: the simulator's node-0 velocity in
#: training, differences for the others; served as "twist" with the difference as fallback.
LEGACY_GRIPPER_VELOCITY = "legacy"
#: Fewest measured points of a frame that is still trusted (besides: not both ends missing).
DEFAULT_MIN_POINTS = 3
#: A measured coordinate may lie at most this many cable lengths from the world origin.
COORD_LIMIT_LENGTHS = 100.0
#: Measured points of one frame may span at most this many cable lengths (the chord between two
#: points of a cable is at most their arc length; the margin covers stretch and noise).
SPAN_LIMIT_LENGTHS = 1.5
#: Measured points of one frame spanning less than this many cable lengths: a collapsed cable.
COLLAPSE_LENGTHS = 1e-3
#: Largest plausible gripper speed, m/s, and angular speed, rad/s (the UR5e: 1 m/s, 3 rad/s).
TWIST_LIMITS = (10.0, 100.0)
#: Largest plausible feature-point speed, m/s: a faster difference is a glitch, not a motion.
SPEED_LIMIT = 100.0

#: How the points' positions and velocities are obtained from the measurements; recorded in a
#: run's config.json (absent = "difference", every run saved before the option existed).
POINT_FILTERS = ("difference", "kalman")
#: The default: what the presets train on (docs/perception.md, "Marker tracking": the tracker
#: is chosen per run, e.g. for camera inputs, not for the simulator's exact points).
DEFAULT_POINT_FILTER = "difference"
#: Whether new runs get the tool-axis point (docs/estimator.md, "The tool axis": chosen by
#: measurement); runs saved before it was recorded have none (config.json without the key).
DEFAULT_TOOL_AXIS = False

Gripper = Literal["difference", "twist", "legacy"]


class FeaturePath:
    """Measurements → model inputs for one run (see the module docstring).

    Parameters
    ----------
    representation : str
        A registered representation name.
    node_indices : sequence of int
        The m feature nodes, increasing; 0 is the gripper.
    dt : float
        Frame period of the run, s (the nominal rate; differences use the actual times).
    history : int
        Frames per ``efm_seq`` / ``efm_stack`` sample, 1 otherwise.
    cable_length : float
        Length of the cable being measured, m (the plausibility bounds scale with it).
    gripper_velocity : {"difference", "twist", "legacy"}
        Node 0's velocity: differenced like the others, or the twist's linear part (the twist is
        then required); ``"legacy"`` uses the twist when given, else the difference.
    tau : float
        Eq. 4 decay time, s.
    min_points : int
        Fewest measured points of a usable frame; a frame with both ends missing is never usable.
    point_filter : {"difference", "kalman"}
        Points as measured (Eq. 4 fill, backward-difference velocities), or tracked first by a
        :class:`~cablefx.perception.tracking.MarkerTracker` (filtered positions and
        velocities; Eq. 4 fills only points lost longer than the tracker's ``max_gap``).
    n_nodes : int, optional
        Nodes of the cable (``"kalman"`` without ``arc``): node i lies ``i · L / (n_nodes − 1)``
        m along it, the arc lengths of the tracker's geometry test.
    tracker : TrackerConfig or dict, optional
        The tracker's settings (``"kalman"`` only; default ``TrackerConfig()``).
    arc : sequence of float, shape (m,), optional
        Arc position of each feature point along the cable for Eq. 4, increasing (any unit: the
        fill is invariant to scale). Default the node indices, which are proportional to arc
        length on a simulated cable; a recording passes its markers' arc lengths, m
        (``Dataset.point_arc``), and the run records them (config.json ``arc_lengths``); given,
        they are also the tracker's arc lengths, m.
    tool_axis : bool
        Insert the virtual clamp-axis point after the gripper point (needs node 0 as feature
        point 0, and the clamp orientation with every frame).
    tool_length : float, optional
        Its distance from the gripper on the trained cable, m; default the arc length to
        feature point 1 (:func:`~cablefx.estimator.tool_axis.tool_length`).
    """

    def __init__(
        self,
        representation: str,
        node_indices: Sequence[int],
        dt: float,
        *,
        history: int = 1,
        cable_length: float = 1.0,
        gripper_velocity: Gripper = DEFAULT_GRIPPER_VELOCITY,
        tau: float = FILL_TAU,
        min_points: int = DEFAULT_MIN_POINTS,
        point_filter: str = DEFAULT_POINT_FILTER,
        n_nodes: int | None = None,
        tracker: TrackerConfig | dict | None = None,
        arc: Sequence[float] | None = None,
        tool_axis: bool = False,
        tool_length: float | None = None,
    ) -> None:
        self.rep = get(representation)
        self.node_indices = tuple(int(i) for i in node_indices)
        self.m = len(self.node_indices)
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt must be a positive finite period in s, got {dt!r}")
        self.dt = float(dt)
        self.history = int(history) if self.rep.needs_history else 1
        if not cable_length > 0 or not math.isfinite(cable_length):
            raise ConfigError(f"cable_length must be a positive length in m, got {cable_length!r}")
        self.cable_length = float(cable_length)
        if gripper_velocity not in (*GRIPPER_VELOCITIES, LEGACY_GRIPPER_VELOCITY):
            raise ConfigError(
                f"gripper_velocity must be one of {GRIPPER_VELOCITIES}, got {gripper_velocity!r}"
            )
        if gripper_velocity != "difference" and self.node_indices[0] != 0:
            raise ConfigError(
                "gripper_velocity='twist' needs node 0 (the gripper) as feature point 0; add "
                "node 0 or use gripper_velocity='difference' (--gripper-velocity difference)"
            )
        self.gripper_velocity = gripper_velocity
        self.tau = float(tau)
        self.min_points = int(min_points)
        self._arc_given = arc is not None
        self.arc = np.asarray(self.node_indices if arc is None else arc, dtype=float)
        increasing = np.isfinite(self.arc).all() and (np.diff(self.arc) > 0).all()
        if self.arc.shape != (self.m,) or not increasing:
            raise ConfigError(
                f"arc must hold {self.m} finite, strictly increasing arc positions (one per "
                f"feature point), got {np.asarray(arc).tolist()!r:.200}"
            )
        self._tracking(point_filter, n_nodes, tracker)
        self._tool_axis(tool_axis, tool_length)
        self.set_length(self.cable_length)

    def _tool_axis(self, tool_axis: Any, length: float | None) -> None:
        """Validate and keep the tool-axis settings (ConfigError naming the problem)."""
        arc = self.arc if self._arc_given else None
        self.tool_axis, self.tool_length0 = ta.settings(
            tool_axis, length, self.node_indices, self.n_nodes, self.cable_length, arc
        )
        #: Points the model sees: the m feature points, plus the tool-axis point.
        self.n_inputs = self.m + self.tool_axis

    def _tracking(self, point_filter: str, n_nodes: int | None, tracker: Any) -> None:
        """Validate and keep the point-filter settings (ConfigError naming the problem)."""
        if point_filter not in POINT_FILTERS:
            raise ConfigError(f"point_filter must be one of {POINT_FILTERS}, got {point_filter!r}")
        self.point_filter = point_filter
        self.tracker_config = (
            tracker
            if isinstance(tracker, TrackerConfig)
            else TrackerConfig.from_dict(tracker or {})
        )
        self.n_nodes = None if n_nodes is None else int(n_nodes)
        if (
            point_filter == "kalman"
            and not self._arc_given
            and (self.n_nodes is None or self.n_nodes < 2 or self.node_indices[-1] >= self.n_nodes)
        ):
            raise ConfigError(
                f"point_filter='kalman' needs the cable's n_nodes (> {self.node_indices[-1]}) for "
                f"the markers' arc lengths, got {n_nodes!r}"
            )

    def tracker(self) -> MarkerTracker | None:
        """A fresh tracker for the current length (``"kalman"``), else None."""
        if self.point_filter != "kalman":
            return None
        if self._arc_given:  # a recording's markers: their arc lengths, m
            return MarkerTracker(self.arc, self.tracker_config)
        spacing = self.length / (self.n_nodes - 1)
        return MarkerTracker(self.arc * spacing, self.tracker_config)

    @property
    def needs_twist(self) -> bool:
        """Whether every measurement must come with the gripper twist."""
        return self.gripper_velocity == "twist"

    def set_length(self, length: float) -> None:
        """Bounds for a cable of ``length`` m (the estimator's L1 under length scaling)."""
        self.length = float(length)
        self._coord_lim = COORD_LIMIT_LENGTHS * float(length)
        self._span_hi = SPAN_LIMIT_LENGTHS * float(length)
        self._span_lo = COLLAPSE_LENGTHS * float(length)
        if self.tool_axis:  # the virtual point scales with the cable (Eq. 5's similarity)
            self.tool_length = self.tool_length0 * float(length) / self.cable_length

    # Checks -----------------------------------------------------------------------------------
    def usable(self, measured: np.ndarray) -> np.ndarray:
        """(…, m) measured mask → (…) whether enough points (and an end) were measured."""
        ends = measured[..., 0] | measured[..., -1]
        return (measured.sum(axis=-1) >= self.min_points) & ends

    def plausible(self, p: np.ndarray, measured: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """Whether frames are plausible measurements of the cable, and why not.

        Parameters
        ----------
        p : ndarray, shape (T, m, 3)
            Positions, m (NaN where not measured).
        measured : ndarray of bool, shape (T, m)

        Returns
        -------
        ok : ndarray of bool, shape (T,)
        reasons : list of str
            One per refused frame, in order.
        """
        q = np.where(measured[..., None], p, 0.0)
        with np.errstate(invalid="ignore", over="ignore"):
            far = (np.abs(q) > self._coord_lim).any(axis=(-1, -2))
            hi = np.where(measured[..., None], q, -np.inf).max(axis=-2)
            lo = np.where(measured[..., None], q, np.inf).min(axis=-2)
            span = np.linalg.norm(np.where(np.isfinite(hi - lo), hi - lo, 0.0), axis=-1)
        wide = ~far & (span > self._span_hi)
        flat = ~far & (span < self._span_lo) & (measured.sum(axis=-1) >= 2)
        ok = ~(far | wide | flat)
        reasons = []
        for k in np.flatnonzero(~ok):
            if far[k]:
                reasons.append(
                    f"frame {k}: a coordinate beyond {self._coord_lim:g} m "
                    f"({COORD_LIMIT_LENGTHS:g} cable lengths) from the origin"
                )
            elif wide[k]:
                reasons.append(
                    f"frame {k}: the points span {span[k]:.3g} m, more than {self._span_hi:.3g} m "
                    f"({SPAN_LIMIT_LENGTHS:g} cable lengths)"
                )
            else:
                reasons.append(f"frame {k}: the cable collapsed to a point (span {span[k]:.2g} m)")
        return ok, reasons

    # Offline ----------------------------------------------------------------------------------
    def states(
        self,
        positions: np.ndarray,
        times: np.ndarray,
        twist: np.ndarray | None = None,
        keep: np.ndarray | None = None,
        axis: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Filled positions and velocities of one episode, exactly as a fresh stream gives them.

        Parameters
        ----------
        positions : ndarray, float64, shape (T, m, 3)
            m; NaN = missing.
        times : ndarray, shape (T,)
            Frame times, s, strictly increasing.
        twist : ndarray, shape (T, 6), optional
            Gripper twist per frame (used in twist mode).
        keep : ndarray of bool, shape (T,), optional
            Frames the stream would accept; the others are skipped, as a refused ``step`` is.
        axis : ndarray, shape (T, 3), optional
            Unit clamp +x axis per frame, world frame (required with ``tool_axis``).

        Returns
        -------
        p, v : ndarray, shape (K, n_inputs, 3)
            For the K kept frames: m and m/s (the tool-axis point at index 1 when on).
        """
        rows = np.arange(len(positions)) if keep is None else np.flatnonzero(keep)
        p = positions[rows]
        t = np.asarray(times, dtype=np.float64)[rows]
        if len(t) > 1 and not (np.diff(t) > 0).all():
            raise DataError("frame times must be strictly increasing")
        tracker = self.tracker()
        if tracker is not None:
            filler = MissingPointFiller(self.m, self.dt, tau=self.tau, arc=self.arc)
            out = [tracked_frame(tracker, filler, p[i], float(t[i])) for i in range(len(t))]
            pf = np.array([o[0] for o in out]).reshape(-1, self.m, 3)
            vf = np.array([o[1] for o in out]).reshape(-1, self.m, 3)
        elif np.isfinite(p).all():
            # Nothing missing: Eq. 4 is the identity; the backward differences vectorise.
            pf = p.copy()
            vf = np.zeros_like(pf)
            if len(t) > 1:
                vf[1:] = np.diff(pf, axis=0) / np.diff(t)[:, None, None]
        else:
            filler = MissingPointFiller(self.m, self.dt, tau=self.tau, arc=self.arc)
            out = [filler.update(p[i], t=float(t[i])) for i in range(len(t))]
            pf = np.array([o[0] for o in out]).reshape(-1, self.m, 3)
            vf = np.array([o[1] for o in out]).reshape(-1, self.m, 3)
        use_twist = twist is not None and self.gripper_velocity != "difference"
        if use_twist:
            vf[:, 0] = twist[rows, :3]
        if not self.tool_axis:
            return pf, vf
        if axis is None:
            raise DataError(f"this run was trained with the tool axis: {ta.ORIENTATION_HOWTO}")
        a = ta.axis_point(pf[:, 0], axis[rows], self.tool_length)
        if use_twist:
            va = ta.axis_velocity(vf[:, 0], axis[rows], self.tool_length, twist[rows, 3:])
        else:  # differenced like node 0 (as the stream does: zero on the first frame)
            va = np.zeros_like(a)
            if len(t) > 1:
                va[1:] = np.diff(a, axis=0) / np.diff(t)[:, None]
        return ta.insert(pf, vf, a, va)

    def windows(
        self, p: np.ndarray, v: np.ndarray, pad: bool, times: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(K, m, 3) states → (K', history, m, 3) histories (``efm_seq``, ``efm_stack``), else
        unchanged.

        Lag j of a frame is the frame nearest to ``dt·j`` s before it
        (:func:`~cablefx.estimator.history.lag_indices`; ``times`` s, default ``dt`` apart):
        at the training rate the last ``history`` frames. ``pad``: K' = K, a history before the
        first frame is the first frame repeated (a stream's start); otherwise those frames are
        dropped (training invents no cable at rest).
        """
        h = self.history
        if h == 1:
            return p, v
        t = np.arange(len(p)) * self.dt if times is None else np.asarray(times, np.float64)
        idx = lag_indices(t, self.dt, h)
        if not pad:
            idx = idx[complete_rows(t, self.dt, h)]
        return p[idx], v[idx]

    def encode(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Filled states → model input, float32; non-finite (float32 overflow) is refused."""
        with np.errstate(over="ignore", invalid="ignore"):
            x = np.ascontiguousarray(self.rep.transform(p, v), dtype=np.float32)
        if not np.isfinite(x).all():
            raise DataError("the encoded input is not finite in float32 (absurd velocities?)")
        return x

    def stream(self) -> FeatureStream:
        """A fresh streaming state (one per episode / control loop)."""
        return FeatureStream(self)


def tracked_frame(
    tracker: MarkerTracker, filler: MissingPointFiller, p: np.ndarray, t: float
) -> tuple[np.ndarray, np.ndarray]:
    """One frame through the tracker, then Eq. 4 for the points it lost: (m, 3) m and m/s.

    The offline and the streaming path both call this, so they agree by construction. The
    filter's velocity is used wherever the tracker has one; the filler's difference only for
    the points it had to fill.
    """
    tr = tracker.update(p, t)
    pf, vf = filler.update(tr.positions, t=t)
    have = np.isfinite(tr.velocities).all(axis=1)
    return pf, np.where(have[:, None], tr.velocities, vf)


class FeatureStream:
    """Streaming mode of a :class:`FeaturePath`: one frame at a time, transactional.

    :meth:`push` advances the filler and returns the new states; :meth:`commit` keeps them,
    :meth:`rollback` returns to the state before the push. The filler's state is a tuple of
    arrays that are replaced, never written in place, so the snapshot taken by ``push`` is O(1)
    and a frame refused anywhere between push and commit leaves no trace.
    """

    def __init__(self, path: FeaturePath) -> None:
        self.path = path
        self.filler = MissingPointFiller(path.m, path.dt, tau=path.tau, arc=path.arc)
        self.tracker = path.tracker()
        #: The frames a later history may still take: (positions, velocities, time) each.
        self.hist: tuple[tuple[np.ndarray, np.ndarray, float], ...] = ()
        #: The stream's first frame time, and how far the last history was from its lags (in
        #: dt; see :func:`~cablefx.estimator.history.lag_error`).
        self.start: float | None = None
        self.lag_error = 0.0
        self.frame_time: float | None = None
        self._before: Any = None
        self._tracker_before: Any = None
        self._pending: Any = None
        #: The last committed tool-axis point and its frame time (differenced in
        #: "difference" runs), or None.
        self.axis_last: tuple[np.ndarray, float] | None = None

    def push(
        self,
        p: np.ndarray,
        t: float,
        complete: bool,
        twist: np.ndarray | None,
        axis: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """States (1, n_inputs, 3) or (1, history, n_inputs, 3) of a new frame at ``t`` s.

        ``p`` is float64 (m, 3) with NaN only for missing points, already found usable and
        plausible; ``complete`` says nothing is missing; ``axis`` (3,) the validated unit
        clamp axis (required with the tool axis). Follow with :meth:`commit` or
        :meth:`rollback`.
        """
        if self.path.tool_axis and axis is None:
            raise DataError(f"this run was trained with the tool axis: {ta.ORIENTATION_HOWTO}")
        filler, tracker = self.filler, self.tracker
        self._before = before = filler.snapshot()
        self._tracker_before = None if tracker is None else tracker.snapshot()
        try:
            if tracker is not None:
                pf, vf = tracked_frame(tracker, filler, p, t)
            elif complete:
                pf, vf = filler.update_measured(p, t)
            else:
                pf, vf = filler.update(p, t=t)
        except BaseException:
            filler.restore(before)
            if tracker is not None:
                tracker.restore(self._tracker_before)
            raise
        use_twist = twist is not None and self.path.gripper_velocity != "difference"
        if use_twist:
            vf[0] = twist[:3]  # vf is a fresh array (the filler keeps positions, not it)
        axis_now = None
        if self.path.tool_axis:
            tw = twist if use_twist else None
            pf, vf, axis_now = ta.stream_point(pf, vf, t, tw, axis, self.path.tool_length,
                                               self.axis_last)  # fmt: skip
        h = self.path.history
        if h == 1:
            self._pending = ((), t, axis_now, 0.0)
            return pf[None], vf[None]
        hist = (*self.hist, (pf, vf, t))
        start = t if self.start is None else self.start
        row, err = last_row([f[2] for f in hist], self.path.dt, h, start)
        # Frames older than the oldest one taken now are never taken again (the lags' times
        # only move on), so the stream keeps just the rest.
        self._pending = (hist[row[0] :], t, axis_now, err)
        frames = [hist[i] for i in row]
        return (
            np.stack([f[0] for f in frames])[None],
            np.stack([f[1] for f in frames])[None],
        )

    def commit(self) -> None:
        """Keep the state of the last :meth:`push`."""
        self.hist, self.frame_time, axis_now, self.lag_error = self._pending
        if self.start is None:
            self.start = self.frame_time
        if axis_now is not None:
            self.axis_last = axis_now
        self._pending = self._before = None

    def rollback(self) -> None:
        """Forget the last :meth:`push`: the stream is as it was before it."""
        if self._before is not None:
            self.filler.restore(self._before)
            if self.tracker is not None:
                self.tracker.restore(self._tracker_before)
        self._pending = self._before = self._tracker_before = None
