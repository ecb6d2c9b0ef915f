"""Episodes → model inputs ``X`` and targets ``y``: the one encoding shared by training,
evaluation and the estimator.

Every frame of an episode becomes one sample. Sequential EFM (``efm_seq``) needs the
``history − 1`` frames before a sample, so the first ``history − 1`` frames of every episode are
**dropped** (not padded) here: padding would invent a cable at rest that never was. The streaming
estimator, which must answer from the first frame on, pads instead (documented there).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, DataError
from cablefx.estimator.feature_path import (
    DEFAULT_GRIPPER_VELOCITY,
    DEFAULT_POINT_FILTER,
    FILL_TAU,
    LEGACY_GRIPPER_VELOCITY,
    FeaturePath,
)
from cablefx.estimator.history import complete_rows
from cablefx.estimator.tool_axis import axis_of_quat
from cablefx.representation import get

#: Pseudo-representation of the rigid-payload baseline: X is the clamp rotation (N, 3, 3).
RIGID = "rigid"
__all__ = ["FILL_TAU", "RIGID", "build_run_xy", "build_xy", "check_nodes", "quat_to_matrix"]
#: Half-width of the window over which the per-sample clamp speed is averaged, s.
SPEED_WINDOW_S = 0.5


def representation_names() -> tuple[str, ...]:
    """Names ``build_xy`` accepts: the representation registry plus ``"rigid"``."""
    from cablefx.representation import names

    return (*names(), RIGID)


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions.

    Parameters
    ----------
    quat : ndarray, shape (..., 4)
        Quaternions w, x, y, z (normalised here).

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    q = np.asarray(quat, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _episode_speed(ep: dict[str, np.ndarray], dt: float) -> float:
    clamp = ep["clamp_pos"] if "clamp_pos" in ep else ep["node_pos"][:, 0]
    if len(clamp) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(clamp, axis=0), axis=1).mean() / dt)


def _window_speed(ep: dict[str, np.ndarray], dt: float) -> np.ndarray:
    if "clamp_twist" in ep:
        speed = np.linalg.norm(ep["clamp_twist"][:, :3], axis=1)
    else:
        clamp = ep["node_pos"][:, 0]
        speed = np.linalg.norm(np.gradient(clamp, dt, axis=0), axis=1) if len(clamp) > 1 else [0]
    half = max(int(round(SPEED_WINDOW_S / dt)), 0)
    if half == 0 or len(speed) < 2:
        return np.asarray(speed, dtype=float)
    kernel = np.ones(2 * half + 1)
    # Normalise by the samples actually inside the window so the edges are not biased low.
    # mode="full" sliced to the centred part is mode="same" for any length: "same" returns
    # max(len(speed), len(kernel)) samples, too many for episodes shorter than the window.
    n = len(speed)
    num = np.convolve(speed, kernel, mode="full")[half : half + n]
    den = np.convolve(np.ones_like(speed), kernel, mode="full")[half : half + n]
    return num / den


def check_nodes(node_indices: Sequence[int], n_nodes: int) -> tuple[int, ...]:
    """Validate a feature-node list: integers, strictly increasing, in [0, n_nodes), m >= 2."""
    try:
        nodes = tuple(int(i) for i in node_indices)
    except (TypeError, ValueError):
        raise ConfigError(f"node indices must be integers, got {node_indices!r}") from None
    if len(nodes) < 2 or any(b <= a for a, b in zip(nodes, nodes[1:], strict=False)):
        raise ConfigError(f"node indices must be >= 2 strictly increasing integers, got {nodes}")
    if nodes[0] < 0 or nodes[-1] >= n_nodes:
        raise ConfigError(f"node indices must lie in [0, {n_nodes - 1}], got {nodes}")
    return nodes


def encode(
    representation: str, positions: np.ndarray, velocities: np.ndarray, history: int = 1
) -> np.ndarray:
    """Encode filled feature points with a registered representation.

    Parameters
    ----------
    representation : str
        A registry name (not ``rigid``).
    positions, velocities : ndarray, shape (N, m, 3), or (N, history, m, 3) with a history
        Feature-point positions (m) and velocities (m/s), no NaN.
    history : int
        Frames per sample (``efm_seq`` / ``efm_stack`` only).

    Returns
    -------
    ndarray, shape (N, *rep.output_shape(m))
    """
    rep = get(representation)
    if rep.needs_history and positions.shape[-3] != history:
        raise DataError(f"history axis has {positions.shape[-3]} frames, expected {history}")
    return rep.transform(positions, velocities)


def _fresh(frame_time: np.ndarray) -> np.ndarray:
    """(T,) whether each record carries a new frame: its capture time advances past every
    earlier one (a camera slower than the records repeats a frame; NaN = no frame yet)."""
    ft = np.where(np.isfinite(frame_time), frame_time, -np.inf)
    fresh = np.isfinite(frame_time)
    fresh[1:] &= ft[1:] > np.maximum.accumulate(ft)[:-1]
    return fresh


def _episode_twist(path: FeaturePath, ep: dict, keep: np.ndarray) -> np.ndarray | None:
    """The episode's (T, 6) gripper twist when the path needs it, validated."""
    if path.gripper_velocity == "difference":
        return None
    hint = "train with --gripper-velocity difference for a data set without it"
    if "clamp_twist" not in ep:
        raise DataError(
            f"gripper_velocity='twist' needs the episodes' clamp_twist (the recorded gripper "
            f"twist); {hint}"
        )
    twist = np.asarray(ep["clamp_twist"], dtype=np.float64)
    if twist.shape != (len(keep), 6) or not np.isfinite(twist[keep]).all():
        raise DataError(
            f"gripper_velocity='twist' needs a finite (T, 6) clamp_twist in every episode; {hint}"
        )
    return twist


def _episode_axis(path: FeaturePath, ep: dict, keep: np.ndarray) -> np.ndarray | None:
    """The episode's (T, 3) clamp axis from ``clamp_quat`` when the path has the tool axis."""
    if not path.tool_axis:
        return None
    hint = "train with --no-tool-axis for a data set without it"
    quat = np.asarray(ep.get("clamp_quat", np.empty((0, 4))), dtype=np.float64)
    if quat.shape != (len(keep), 4) or not np.isfinite(quat[keep]).all():
        raise DataError(
            f"tool_axis needs a finite (T, 4) clamp_quat (the gripper clamp's orientation) in "
            f"every episode; {hint}"
        )
    return axis_of_quat(np.where(np.isfinite(quat), quat, [1.0, 0.0, 0.0, 0.0]))


def _episode_inputs(path: FeaturePath, ep: dict, nodes: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """One episode's model inputs (K, …) and the frame index (K,) each belongs to.

    The points are differenced over their capture times: ``frame_time`` when the episode has
    one (camera measurements: the frame's own timestamp, 1/30 or 2/30 s apart at 20 Hz
    records), else ``time``. A record whose frame is not new gets the input of the last new
    frame, as ``step(..., frame_time=)`` reuses its estimate; frames the estimator would refuse
    are skipped, as a refused ``step`` is; new frames whose history would reach before the
    first one (the first ``history − 1`` at the data's rate) only fill history.
    """
    p = np.asarray(ep["node_pos"][:, nodes], dtype=np.float64)
    keep = path.usable(~np.isnan(p).any(axis=-1))
    twist = _episode_twist(path, ep, keep)
    ft = np.asarray(ep.get("frame_time", ep["time"]), dtype=np.float64)
    fresh = keep & _fresh(ft)
    axis = _episode_axis(path, ep, keep)
    pf, vf = path.states(p, ft, twist, keep=fresh, axis=axis)
    pf, vf = path.windows(pf, vf, pad=False, times=ft[fresh])
    x = path.encode(pf, vf)
    sources = np.flatnonzero(fresh)
    if path.history > 1:  # the frames whose history lies within the episode (windows' rows)
        sources = sources[complete_rows(ft[fresh], path.dt, path.history)]
    if fresh[keep].all():
        return x, sources
    rows = np.flatnonzero(keep)
    j = np.searchsorted(sources, rows, side="right") - 1
    return x[j[j >= 0]], rows[j >= 0]


def build_xy(
    episodes: Sequence[dict[str, np.ndarray]],
    node_indices: Sequence[int],
    representation: str,
    history: int = 1,
    dt: float = 0.05,
    episode_meta: Sequence[dict[str, Any]] | None = None,
    arc: np.ndarray | None = None,
    gripper_velocity: str = DEFAULT_GRIPPER_VELOCITY,
    point_filter: str = DEFAULT_POINT_FILTER,
    tracker: dict[str, Any] | None = None,
    cable_length: float = 1.0,
    tool_axis: bool = False,
    tool_length: float | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Turn episodes into model inputs and targets, through the one :class:`FeaturePath`.

    Parameters
    ----------
    episodes : sequence of dict
        Episode dicts as ``load_dataset`` returns them: ``node_pos`` (T, n_nodes, 3) m,
        ``wrench`` (T, 6) N and N·m, ``time`` (T,) s, ``clamp_twist`` (T, 6) with
        ``gripper_velocity="twist"``, and ``clamp_quat`` (T, 4) for ``rigid``. NaN node
        positions (missing points) are filled by Eq. 4 (τ = ``FILL_TAU``) on the selected
        feature points and every velocity is re-derived from the positions and ``time``
        exactly as the streaming estimator derives it (``node_vel`` is not read).
    node_indices : sequence of int
        The m feature nodes, increasing; 0 is the gripper.
    representation : str
        ``of``, ``rf``, ``rf_seq``, ``fm``, ``efm``, ``efm_seq``, ``efm_stack`` or ``rigid``
        (X = clamp rotation).
    history : int
        Frames per ``efm_seq`` / ``efm_stack`` sample (the frames nearest ``dt``, 2 ``dt``, …
        before, :mod:`cablefx.estimator.history`); must be 1 for the others. Frames whose
        history would reach before the episode's first frame are dropped (the first
        ``history − 1`` at the data's rate).
    dt : float
        Frame period, s; must agree with the episodes' ``time`` (1 % tolerance).
    episode_meta : sequence of dict, optional
        Per-episode metadata; its ``mean_speed`` (m/s) is used when present, else the mean
        clamp speed is computed from ``clamp_pos`` (or node 0).
    arc : ndarray, shape (m,), optional
        Arc positions of the feature points for the filler (Eq. 4), m; default
        ``node_indices`` (proportional to arc length on a simulated cable, which is all Eq. 4
        needs); a recording's markers' arc lengths (``Dataset.point_arc[node_indices]``).
    gripper_velocity : {"difference", "twist"}
        Node 0's velocity: the backward difference like the others, or ``clamp_twist[:, :3]``.
    point_filter : {"difference", "kalman"}
        The points as measured, or tracked by the marker tracker first (``FeaturePath``).
    tracker : dict, optional
        ``TrackerConfig`` fields for ``"kalman"``.
    cable_length : float
        The cable's length, m: the plausibility bounds, the tracker's arc lengths and the
        tool-axis point's distance.
    tool_axis : bool
        Insert the virtual clamp-axis point after the gripper point (the episodes'
        ``clamp_quat`` gives the orientation; :mod:`cablefx.estimator.tool_axis`).
    tool_length : float, optional
        Its distance from the gripper, m (default the arc length to feature point 1).

    Returns
    -------
    X : ndarray, float32, shape (N, *input_shape)
    y : ndarray, float64, shape (N, 6)
        Cable wrench on the gripper clamp [Fx, Fy, Fz, Tx, Ty, Tz], N and N·m.
    info : dict of ndarray, each shape (N,)
        ``episode`` (position in ``episodes``), ``frame`` (frame index in its episode),
        ``time`` (s), ``episode_speed`` (m/s, the episode's mean speed) and ``window_speed``
        (m/s, clamp speed averaged over ±``SPEED_WINDOW_S``).
    """
    nodes, path, first = _checked_path(
        episodes, node_indices, representation, history, dt, episode_meta, arc, gripper_velocity,
        {"point_filter": point_filter, "tracker": tracker, "cable_length": cable_length,
         "tool_axis": tool_axis, "tool_length": tool_length},
    )  # fmt: skip
    xs, ys, infos = [], [], []
    for k, ep in enumerate(episodes):
        meta = None if episode_meta is None else episode_meta[k]
        samples = _episode_samples(k, ep, path, nodes, first, dt, meta)
        if samples is not None:
            xs.append(samples[0])
            ys.append(samples[1])
            infos.append(samples[2])
    if not xs:
        raise DataError(f"no episode has more than history - 1 = {history - 1} usable frames")
    info = {key: np.concatenate([i[key] for i in infos]) for key in infos[0]}
    return np.concatenate(xs), np.concatenate(ys), info


def _checked_path(
    episodes: Sequence[dict[str, np.ndarray]],
    node_indices: Sequence[int],
    representation: str,
    history: int,
    dt: float,
    episode_meta: Sequence[dict[str, Any]] | None,
    arc: np.ndarray | None,
    gripper_velocity: str,
    filtering: dict[str, Any] | None = None,
) -> tuple[list[int], FeaturePath | None, int]:
    """``build_xy``'s arguments checked (ConfigError / DataError naming the problem): the
    feature nodes, the :class:`FeaturePath` (None for ``rigid``) and the number of leading
    frames of an episode that only fill the history (``history − 1`` with a history)."""
    if representation not in representation_names():
        get(representation)  # raises ConfigError listing the names
    if isinstance(history, bool) or not isinstance(history, (int, np.integer)) or history < 1:
        raise ConfigError(f"history must be an integer >= 1, got {history!r}")
    seq = representation != RIGID and get(representation).needs_history
    if history != 1 and not seq:
        raise ConfigError(
            f"history={history} needs a representation with a history ('efm_seq' or "
            f"'efm_stack'), not {representation!r}"
        )
    if not dt > 0:
        raise ConfigError(f"dt must be > 0 s, got {dt!r}")
    if not episodes:
        raise DataError("build_xy got no episodes")
    if episode_meta is not None and len(episode_meta) != len(episodes):
        raise DataError(f"{len(episode_meta)} metadata records for {len(episodes)} episodes")
    n_nodes = episodes[0]["node_pos"].shape[1]
    nodes = list(check_nodes(node_indices, n_nodes))
    first = history - 1 if seq else 0
    if representation == RIGID:
        return nodes, None, first
    path = FeaturePath(
        representation, nodes, dt, history=history, gripper_velocity=gripper_velocity,
        arc=arc, n_nodes=n_nodes, **(filtering or {}),
    )  # fmt: skip
    return nodes, path, first


def _target(ep: dict[str, np.ndarray], k: int) -> np.ndarray:
    """Episode ``k``'s training target, the cable wrench at the clamp (T, 6), or a DataError
    saying how to get it from a recording that has only the raw wrist reading."""
    if "wrench" not in ep:
        from cablefx.data.recording_info import require_target

        require_target({"features": ep}, f"episode {k}")
    return np.asarray(ep["wrench"], dtype=np.float64)


def _episode_samples(
    k: int,
    ep: dict[str, np.ndarray],
    path: FeaturePath | None,
    nodes: list[int],
    first: int,
    dt: float,
    meta: dict[str, Any] | None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]] | None:
    """Episode ``k``'s X (K, …) float32, y (K, 6) and per-sample info (``build_xy``'s), or
    None when it yields no sample (``first`` frames or fewer, or none usable).

    ``path`` None is the rigid baseline: X is the clamp rotation of every frame.
    """
    t = np.asarray(ep["time"], dtype=float)
    n_t = len(t)
    if n_t > 1:
        frame_dt = float(np.median(np.diff(t)))
        if abs(frame_dt - dt) > 0.01 * dt:
            raise ConfigError(f"dt={dt} s disagrees with episode {k}'s frame period {frame_dt} s")
    if n_t <= first:
        return None
    if path is None:
        x, rows = quat_to_matrix(ep["clamp_quat"]), np.arange(n_t)
    else:
        x, rows = _episode_inputs(path, ep, nodes)
    if len(x) == 0:
        return None
    meta_speed = None if meta is None else meta.get("mean_speed")
    speed = float(meta_speed) if meta_speed is not None else _episode_speed(ep, dt)
    n = len(rows)
    info = {
        "episode": np.full(n, k, dtype=np.int64),
        "frame": rows.astype(np.int64),
        "time": t[rows],
        "episode_speed": np.full(n, speed),
        "window_speed": _window_speed(ep, dt)[rows],
    }
    x = np.asarray(x, dtype=np.float32)
    return x, _target(ep, k)[rows], info


def build_run_xy(
    config: dict[str, Any],
    episodes: Sequence[dict[str, np.ndarray]],
    episode_meta: Sequence[dict[str, Any]] | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """:func:`build_xy` with a run's own settings (its ``config.json``): the model inputs the
    run's real-time estimator computes for the same measurements, frame for frame.

    Parameters
    ----------
    config : dict
        A run's config (``read_run_config``); a run saved before ``gripper_velocity`` was
        recorded is served as ``"legacy"`` (the twist for node 0, as it was trained); one saved
        without ``point_filter`` as ``"difference"``, one without ``tool_axis`` without it.
    episodes, episode_meta
        As for :func:`build_xy`.
    """
    return build_xy(
        episodes,
        config["node_indices"],
        config["representation"],
        config["history"],
        config["dt"],
        episode_meta,
        gripper_velocity=config.get("gripper_velocity", LEGACY_GRIPPER_VELOCITY),
        point_filter=config.get("point_filter", DEFAULT_POINT_FILTER),
        tracker=config.get("tracker"),
        cable_length=float(config.get("cable_length", 1.0)),
        arc=config.get("arc_lengths"),
        tool_axis=bool(config.get("tool_axis", False)),
        tool_length=config.get("tool_axis_length_m"),
    )
