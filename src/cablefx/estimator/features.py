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
from cablefx.representation import fill_missing, get

#: Pseudo-representation of the rigid-payload baseline: X is the clamp rotation (N, 3, 3).
RIGID = "rigid"
#: Decay time of Eq. 4 used when filling missing points, s (docs/missing_points.md).
FILL_TAU = 0.05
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


def fill_points(
    pos: np.ndarray, vel: np.ndarray, dt: float, arc: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Fill the missing feature points of one episode (offline Eq. 4).

    Parameters
    ----------
    pos, vel : ndarray, shape (T, m, 3)
        Feature-point positions (m) and velocities (m/s); NaN where missing.
    dt : float
        Frame period, s.
    arc : ndarray, shape (m,), optional
        Arc positions of the points along the cable, m.

    Returns
    -------
    pos, vel : ndarray, shape (T, m, 3)
        Filled. Velocities that were measured are kept; the others (a missing point, or the
        frame after one when velocities were re-derived) take the backward difference of the
        filled positions, the scheme the loader uses for noisy data.
    """
    if np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)):
        return pos, vel
    filled = fill_missing(pos, dt=dt, tau=FILL_TAU, arc=arc, scheme="backward")
    bad = ~np.all(np.isfinite(vel), axis=-1)
    v = np.where(bad[..., None], filled.velocities, vel)
    return filled.positions, v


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
    positions, velocities : ndarray, shape (N, m, 3), or (N, history, m, 3) for ``efm_seq``
        Feature-point positions (m) and velocities (m/s), no NaN.
    history : int
        Frames per sample (``efm_seq`` only).

    Returns
    -------
    ndarray, shape (N, *rep.output_shape(m))
    """
    rep = get(representation)
    if rep.needs_history and positions.shape[-3] != history:
        raise DataError(f"history axis has {positions.shape[-3]} frames, expected {history}")
    return rep.transform(positions, velocities)


def build_xy(
    episodes: Sequence[dict[str, np.ndarray]],
    node_indices: Sequence[int],
    representation: str,
    history: int = 1,
    dt: float = 0.05,
    episode_meta: Sequence[dict[str, Any]] | None = None,
    arc: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Turn episodes into model inputs and targets.

    Parameters
    ----------
    episodes : sequence of dict
        Episode dicts as ``load_dataset`` returns them: ``node_pos`` (T, n_nodes, 3) m,
        ``node_vel`` (T, n_nodes, 3) m/s, ``wrench`` (T, 6) N and N·m, ``time`` (T,) s, and
        ``clamp_quat`` (T, 4) for ``rigid``. NaN node positions (missing points) are filled by
        Eq. 4 (offline, τ = ``FILL_TAU``) on the selected feature points.
    node_indices : sequence of int
        The m feature nodes, increasing; 0 is the gripper.
    representation : str
        ``of``, ``rf``, ``rf_seq``, ``fm``, ``efm``, ``efm_seq`` or ``rigid`` (X = clamp rotation).
    history : int
        Frames per ``efm_seq`` sample (consecutive frames, ``dt`` apart); must be 1 for the
        others. The first ``history − 1`` frames of each episode are dropped.
    dt : float
        Frame period, s; must agree with the episodes' ``time`` (1 % tolerance).
    episode_meta : sequence of dict, optional
        Per-episode metadata; its ``mean_speed`` (m/s) is used when present, else the mean
        clamp speed is computed from ``clamp_pos`` (or node 0).
    arc : ndarray, shape (m,), optional
        Arc positions of the feature points for the filler, m; default ``node_indices``
        (proportional to arc length, which is all Eq. 4 needs).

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
    if representation not in representation_names():
        get(representation)  # raises ConfigError listing the names
    if isinstance(history, bool) or not isinstance(history, (int, np.integer)) or history < 1:
        raise ConfigError(f"history must be an integer >= 1, got {history!r}")
    seq = representation != RIGID and get(representation).needs_history
    if history != 1 and not seq:
        raise ConfigError(
            f"history={history} needs representation 'efm_seq', not {representation!r}"
        )
    if not dt > 0:
        raise ConfigError(f"dt must be > 0 s, got {dt!r}")
    if not episodes:
        raise DataError("build_xy got no episodes")
    if episode_meta is not None and len(episode_meta) != len(episodes):
        raise DataError(f"{len(episode_meta)} metadata records for {len(episodes)} episodes")
    n_nodes = episodes[0]["node_pos"].shape[1]
    nodes = list(check_nodes(node_indices, n_nodes))
    arc = np.asarray(nodes, dtype=float) if arc is None else np.asarray(arc, dtype=float)

    xs, ys, infos = [], [], []
    for k, ep in enumerate(episodes):
        t = np.asarray(ep["time"], dtype=float)
        n_t = len(t)
        if n_t > 1:
            frame_dt = float(np.median(np.diff(t)))
            if abs(frame_dt - dt) > 0.01 * dt:
                raise ConfigError(
                    f"dt={dt} s disagrees with episode {k}'s frame period {frame_dt} s"
                )
        first = history - 1 if seq else 0
        if n_t <= first:
            continue
        if representation == RIGID:
            x = quat_to_matrix(ep["clamp_quat"])
        else:
            p, v = fill_points(ep["node_pos"][:, nodes], ep["node_vel"][:, nodes], dt, arc)
            if seq:
                # (T − h + 1, m, 3, h) windows; move the window axis in front of the points.
                pw = np.lib.stride_tricks.sliding_window_view(p, history, axis=0)
                vw = np.lib.stride_tricks.sliding_window_view(v, history, axis=0)
                p, v = np.moveaxis(pw, -1, 1), np.moveaxis(vw, -1, 1)
            x = get(representation).transform(p, v)
        xs.append(np.asarray(x, dtype=np.float32))
        ys.append(np.asarray(ep["wrench"][first:], dtype=np.float64))
        meta_speed = None if episode_meta is None else episode_meta[k].get("mean_speed")
        speed = float(meta_speed) if meta_speed is not None else _episode_speed(ep, dt)
        n = n_t - first
        infos.append(
            {
                "episode": np.full(n, k, dtype=np.int64),
                "frame": np.arange(first, n_t, dtype=np.int64),
                "time": t[first:],
                "episode_speed": np.full(n, speed),
                "window_speed": _window_speed(ep, dt)[first:],
            }
        )
    if not xs:
        raise DataError(f"no episode is longer than history - 1 = {history - 1} frames")
    info = {key: np.concatenate([i[key] for i in infos]) for key in infos[0]}
    return np.concatenate(xs), np.concatenate(ys), info
