"""Load a data set into NumPy, applying measurement noise and missing points at load time.

One clean data set serves every noise level of the paper's Table 2: the noise, the re-derived
velocities and the missing points are made here, deterministically from ``seed``.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import CablefxError, DataError
from cablefx.data.format import (
    EPISODE_FILE_RE,
    EPISODES_PATH,
    INFO_PATH,
    STATS_PATH,
    camera_points,
    decode_episode,
    read_json,
    read_jsonl,
    recording_info,
    validate_info,
)
from cablefx.data.integrity import check_episode_values, stats_bounds, verify_episode_file
from cablefx.sim.config import SimConfig
from cablefx.sim.schema import CAMERA_FEATURES, FEATURES

logger = logging.getLogger("cablefx.data")

VELOCITY_FILTERS = ("backward", "central", "simulator")
MEASUREMENTS = ("truth", "camera")
# Node 0 sits in the gripper clamp: its pose comes from the robot's joint encoders and forward
# kinematics, not from the camera, so it is neither noisy nor ever missing.
KNOWN_NODES = (0,)

# Independent random streams per purpose, so that e.g. the split does not change with the noise
# level and the missing-point pattern is the same at every noise level.
_STREAM_SPLIT, _STREAM_NOISE, _STREAM_MISSING, _STREAM_CAMERA = 0, 1, 2, 3


@dataclass
class Dataset:
    """A loaded data set.

    Attributes
    ----------
    root : Path
    info : dict
        ``meta/info.json``.
    stats : dict or None
        ``meta/stats.json`` (statistics of the clean data), None when generation never finished.
    config : SimConfig or None
        The configuration the data set was generated from; None for a recording.
    episodes : list of dict
        Per episode, feature name -> float64 array (T, *frame_shape); ``node_pos`` in m,
        ``node_vel`` in m/s, after noise/missing points were applied.
    episode_index : list of int
        The generation index of each entry of ``episodes``.
    episode_meta : list of dict
        Each episode's metadata from ``meta/episodes.jsonl``.
    train_index, val_index : list of int
        Generation indices in the training / validation split.
    noise_mm, missing, seed, velocity_filter, measurement
        The load options used.
    camera_model : CameraModel or None
        The camera measurement model applied at load time, if any.
    recording : RecordingInfo or None
        The description of a recorded data set (``cablefx.data.recording``), None for a
        simulated one: then ``node_pos`` holds the clamp (point 0) and the markers, and only the
        recorded columns are loaded (docs/recordings.md).
    """

    root: Path
    info: dict[str, Any]
    stats: dict[str, Any] | None
    config: SimConfig | None
    episodes: list[dict[str, np.ndarray]]
    episode_index: list[int]
    episode_meta: list[dict[str, Any]]
    train_index: list[int]
    val_index: list[int]
    noise_mm: float = 0.0
    missing: float = 0.0
    seed: int = 0
    velocity_filter: str | None = None
    measurement: str = "truth"
    camera_model: Any = None
    recording: Any = None
    _pos: dict[int, int] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self._pos = {idx: k for k, idx in enumerate(self.episode_index)}

    def __len__(self) -> int:
        return len(self.episodes)

    @property
    def fps(self) -> float:
        """Recording rate, Hz."""
        return float(self.info["fps"])

    @property
    def n_nodes(self) -> int:
        """Points per ``node_pos`` frame: the cable's nodes, or a recording's clamp + markers."""
        return int(self.info["n_nodes"])

    @property
    def cable_length(self) -> float:
        """Length of the cable, m."""
        if self.recording is not None:
            return float(self.recording.cable_length)
        return float(self.config.cable.length)

    @property
    def point_arc(self) -> np.ndarray | None:
        """A recording's arc length of every ``node_pos`` point, m, shape (n_nodes,); None for
        a simulated set, whose nodes are evenly spaced (their index is their arc position)."""
        return None if self.recording is None else self.recording.point_arc

    @property
    def camera_nodes(self) -> tuple[int, ...] | None:
        """Cable nodes measured by the camera (marker cubes), None without camera columns."""
        cam = self.info.get("camera")
        return tuple(int(i) for i in cam["nodes"]) if isinstance(cam, dict) else None

    @property
    def n_frames(self) -> int:
        """Frames over all loaded episodes."""
        return sum(len(ep["time"]) for ep in self.episodes)

    def episode(self, index: int) -> dict[str, np.ndarray]:
        """The episode with generation index ``index``."""
        return self.episodes[self._pos[index]]

    @property
    def train(self) -> list[dict[str, np.ndarray]]:
        """Training episodes (about 1 - val_fraction of them)."""
        return [self.episode(i) for i in self.train_index]

    @property
    def val(self) -> list[dict[str, np.ndarray]]:
        """Validation episodes."""
        return [self.episode(i) for i in self.val_index]

    def frames(
        self, split: str = "all", features: Sequence[str] | None = None
    ) -> dict[str, np.ndarray]:
        """Frames of a split concatenated along time.

        Parameters
        ----------
        split : {'all', 'train', 'val'}
        features : sequence of str, optional
            Default: every loaded feature.

        Returns
        -------
        dict of str to ndarray
            name -> (S, *frame_shape), S the frames of the split, plus ``episode_index`` (S,)
            int64 naming each frame's episode.
        """
        if split == "all":
            indices = list(self.episode_index)
        elif split in ("train", "val"):
            indices = self.train_index if split == "train" else self.val_index
        else:
            raise DataError(f"split must be 'all', 'train' or 'val', got {split!r}")
        eps = [self.episode(i) for i in indices]
        names = list(features) if features is not None else list(self.episodes[0])
        unknown = [n for n in names if n not in self.episodes[0]]
        if unknown:
            raise DataError(f"features {unknown} are not loaded; loaded: {list(self.episodes[0])}")
        out = {
            name: np.concatenate([ep[name] for ep in eps]) if eps else np.empty((0,))
            for name in names
        }
        out["episode_index"] = np.concatenate(
            [
                np.full(len(ep["time"]), i, dtype=np.int64)
                for i, ep in zip(indices, eps, strict=True)
            ]
            or [np.empty(0, dtype=np.int64)]
        )
        return out


def _check_options(noise_mm: float, missing: float, val_fraction: float, vf: str | None) -> None:
    for name, v, lo, hi in (
        ("noise_mm", noise_mm, 0.0, math.inf),
        ("missing", missing, 0.0, 1.0),
        ("val_fraction", val_fraction, 0.0, 1.0),
    ):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
            raise DataError(f"{name} must be a number in [{lo}, {hi}], got {v!r}")
    if val_fraction >= 1.0:
        raise DataError(f"val_fraction must be < 1, got {val_fraction}")
    if vf is not None and vf not in VELOCITY_FILTERS:
        raise DataError(f"velocity_filter must be None or one of {VELOCITY_FILTERS}, got {vf!r}")


def split_episodes(indices: Sequence[int], val_fraction: float, seed: int) -> tuple[list, list]:
    """Deterministic split of episode indices into (train, val), both sorted.

    ``round(val_fraction * E)`` episodes go to validation (at least one when
    ``val_fraction > 0`` and there are two or more episodes).
    """
    idx = sorted(indices)
    n_val = int(round(val_fraction * len(idx)))
    if val_fraction > 0 and len(idx) >= 2:
        n_val = min(max(n_val, 1), len(idx) - 1)
    perm = np.random.default_rng([seed, _STREAM_SPLIT]).permutation(len(idx))
    val = sorted(idx[k] for k in perm[:n_val])
    val_set = set(val)
    return [i for i in idx if i not in val_set], val


def derive_velocities(pos: np.ndarray, t: np.ndarray, scheme: str = "backward") -> np.ndarray:
    """Velocities from positions by finite differences along time.

    Parameters
    ----------
    pos : ndarray, shape (T, N, 3)
        Positions, m (NaN where missing).
    t : ndarray, shape (T,)
        Frame times, s.
    scheme : {'backward', 'central'}
        'backward' is the paper's ``v(t) = (p(t) - p(t - dt)) / dt`` (eq. 4), with frame 0 taking
        the forward difference; 'central' is second-order central differences (one-sided at the
        ends), which amplify noise less.

    Returns
    -------
    ndarray, shape (T, N, 3)
        m/s; NaN wherever a position used is missing.
    """
    if len(t) < 2:
        return np.full_like(pos, np.nan)
    if scheme == "central":
        return np.gradient(pos, t, axis=0)
    vel = np.empty_like(pos)
    vel[1:] = np.diff(pos, axis=0) / np.diff(t)[:, None, None]
    vel[0] = vel[1]
    return vel


def apply_measurement(
    ep: dict[str, np.ndarray],
    index: int,
    noise_mm: float,
    missing: float,
    seed: int,
    velocity_filter: str | None,
) -> dict[str, np.ndarray]:
    """Apply noise / missing points / re-derived velocities to one episode (in place).

    Noise is ``noise_mm * z / 1000`` m with ``z`` standard normal drawn from
    ``default_rng([seed, 1, index])``; a node-frame is missing (NaN position) with probability
    ``missing`` from ``default_rng([seed, 2, index])``. The nodes in ``KNOWN_NODES`` are exempt.
    """
    pos = ep["node_pos"]
    n_t, n = pos.shape[:2]
    measured = np.ones(n, dtype=bool)
    measured[list(KNOWN_NODES)] = False
    if noise_mm > 0:
        z = np.random.default_rng([seed, _STREAM_NOISE, index]).standard_normal(pos.shape)
        pos[:, measured] += (noise_mm * 1e-3) * z[:, measured]
    mask = None
    if missing > 0:
        mask = np.random.default_rng([seed, _STREAM_MISSING, index]).random((n_t, n)) < missing
        mask[:, ~measured] = False
        pos[mask] = np.nan
    if "node_vel" in ep:
        vel = ep["node_vel"]
        if velocity_filter != "simulator":
            derived = derive_velocities(pos, ep["time"], velocity_filter or "backward")
            vel[:, measured] = derived[:, measured]
        elif mask is not None:
            vel[mask] = np.nan
    return ep


def apply_camera(ep: dict[str, np.ndarray], camera_nodes: Sequence[int]) -> dict[str, np.ndarray]:
    """Replace the true node states by what the camera measured (in place).

    The cube nodes take ``camera_pos`` (NaN where not detected); the clamped end nodes (node 0
    in the gripper, the last node in the fixture) keep their true states, known from the robot
    and fixture poses; every other node becomes NaN (nothing measures it). Velocities of the
    cube nodes are backward differences over the *camera* timestamps, since consecutive records
    can report frames 1/30 s or 2/30 s apart.

    Parameters
    ----------
    ep : dict
        Needs ``node_pos`` (T, N, 3) m, ``camera_pos`` (T, M, 3) m, ``camera_time`` (T,) s;
        ``node_vel`` (T, N, 3) m/s when loaded.
    camera_nodes : sequence of int
        The M cube nodes.
    """
    pos = ep["node_pos"]
    n = pos.shape[1]
    nodes = list(camera_nodes)
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    cam = ep["camera_pos"]
    pos[:, ~keep] = np.nan
    pos[:, nodes] = cam
    # The capture time of the measured points: the feature path differences over it.
    ep["frame_time"] = np.asarray(ep["camera_time"], dtype=np.float64)
    if "node_vel" in ep:
        vel = ep["node_vel"]
        vel[:, ~keep] = np.nan
        tc = ep["camera_time"]
        v = np.full_like(cam, np.nan)
        if len(tc) > 1:
            dt = np.diff(tc)
            with np.errstate(invalid="ignore", divide="ignore"):
                v[1:] = np.diff(cam, axis=0) / dt[:, None, None]
            # A repeated frame (camera slower than the records) carries the last velocity.
            for k in np.flatnonzero(~(dt > 0)):
                v[k + 1] = v[k]
            v[0] = v[1]
        vel[:, nodes] = v
    return ep


def load_dataset(
    path: str | os.PathLike[str],
    noise_mm: float = 0.0,
    missing: float = 0.0,
    seed: int = 0,
    val_fraction: float = 0.2,
    velocity_filter: str | None = None,
    features: Sequence[str] | None = None,
    measurement: str = "truth",
    verify: bool = True,
    camera_model: Any = None,
) -> Dataset:
    """Load a data set written by :func:`cablefx.data.generate`.

    Parameters
    ----------
    path : path
        The data set directory.
    noise_mm : float
        σ of white Gaussian noise added to every measured node position, mm. When > 0,
        ``node_vel`` of the measured nodes is re-derived from the noisy positions.
    missing : float
        Probability, per frame and node, that a measured node position is missing (NaN); its
        velocity is then NaN too. Node 0 (in the gripper) is known from robot kinematics and
        never noisy or missing.
    seed : int
        Seeds the split, the noise and the missing points (independent streams).
    val_fraction : float
        Fraction of episodes in the validation split (the paper: 0.2).
    velocity_filter : {None, 'backward', 'central', 'simulator'}
        How the measured nodes' velocities are obtained. None (default) and 'backward': the
        paper's backward difference of the (noisy) positions, at every noise level including
        zero, because a camera measures no velocities and a model must see at training time the
        velocities it will be given at run time (``CableEffectEstimator.step`` derives them the
        same way). 'central': central differences. 'simulator': keep the simulator's exact
        instantaneous velocities (then a clean load equals the stored arrays exactly).
    features : sequence of str, optional
        Load only these features (default all, the camera columns included when the data set
        has them); ``time`` is always loaded.
    measurement : {'truth', 'camera'}
        'camera' (a ``simulate --camera`` data set only): ``node_pos``/``node_vel`` become the
        camera measurement, see :func:`apply_camera`; noise and missing points must then be 0
        (the camera makes its own) and velocity_filter may not be 'simulator'.

    verify : bool
        Check every episode file's SHA-256 against ``meta/episodes.jsonl`` (default). False
        skips only the hash (sizes, finiteness and plausibility are always checked); see
        ``docs/data_format.md`` for what loading refuses and what the hash costs.
    camera_model : CameraModel or path, optional
        A fitted :class:`~cablefx.perception.camera_model.CameraModel` (or its JSON): every
        episode's true node states become what that camera would deliver (frame times, lost
        points, position errors drawn from ``default_rng([seed, 3, index])``), then as with
        ``measurement="camera"``. Takes no noise_mm, missing or measurement='camera'.

    Returns
    -------
    Dataset
        With noise_mm=0, missing=0 and velocity_filter='simulator' the arrays equal the stored
        ones exactly.

    Raises
    ------
    DataError
        Missing, corrupt, unknown-version or inconsistent data set; bad options.
    """
    _check_options(noise_mm, missing, val_fraction, velocity_filter)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise DataError(f"seed must be a non-negative integer, got {seed!r}")
    root = Path(path)
    if not (root / INFO_PATH).is_file():
        raise DataError(f"{root} is not a cablefx data set (no {INFO_PATH})")
    info = read_json(root / INFO_PATH, "data set description")
    validate_info(info, str(root / INFO_PATH))
    recording, config = recording_info(info), None
    n_nodes = info["n_nodes"]
    if recording is None:
        try:
            config = SimConfig.from_dict(info["config"])
        except (CablefxError, TypeError) as exc:
            raise DataError(f"{root / INFO_PATH}: invalid config: {exc}") from exc
        if config.cable.n_nodes != n_nodes:
            raise DataError(f"{root / INFO_PATH}: n_nodes {n_nodes} disagrees with the cable spec")
    stats = (
        read_json(root / STATS_PATH, "data set statistics")
        if (root / STATS_PATH).exists()
        else None
    )

    n_points = camera_points(info)
    valid = list(FEATURES) + (list(CAMERA_FEATURES) if n_points else [])
    if measurement not in MEASUREMENTS:
        raise DataError(f"measurement must be one of {MEASUREMENTS}, got {measurement!r}")
    if measurement == "camera":
        if not n_points:
            raise DataError(f"{root} has no camera measurements (generate with simulate --camera)")
        if noise_mm > 0 or missing > 0 or velocity_filter == "simulator":
            raise DataError(
                "measurement='camera' takes no noise_mm, missing or velocity_filter='simulator'"
            )
    model = _camera_model(camera_model, measurement, noise_mm, missing, velocity_filter, n_nodes)
    names = valid if features is None else list(dict.fromkeys(["time", *features]))
    if recording is not None:
        # A recording has only what a real cell measures: a schema column it lacks (the
        # simulator's node_vel, tau, ...) is not loaded, and whoever needs it says so.
        valid = list(info["features"])
        names = [n for n in names if n in valid or n not in FEATURES]
    if model is not None:
        names = list(dict.fromkeys([*names, "node_pos", "node_vel"]))
    if measurement == "camera":
        names = list(dict.fromkeys([*names, "node_pos", *CAMERA_FEATURES]))
    unknown = [n for n in names if n not in valid]
    if unknown:
        hint = " (camera columns need a simulate --camera data set)" if not n_points else ""
        raise DataError(f"unknown features {unknown}; valid: {valid}{hint}")

    records, torn = read_jsonl(root / EPISODES_PATH, "episode index")
    if torn:
        logger.warning("%s ends in a cut-off line (interrupted run); it is ignored", EPISODES_PATH)
    episodes, indices, metas = [], [], []
    seen: set[int] = set()
    bounds = stats_bounds(stats, [r for r in records if isinstance(r.get("n_frames"), int)])
    for rec in sorted(
        records, key=lambda r: r.get("index", -1) if isinstance(r.get("index"), int) else -1
    ):
        _check_record(rec, root, seen)
        seen.add(rec["index"])
        verify_episode_file(root, rec, verify)
        ep = decode_episode(root / rec["file"], n_nodes, rec["n_frames"], names, n_points)
        where = f"episode {rec['index']} ({root / rec['file']})"
        check_episode_values(ep, where, config or recording, bounds)
        if model is not None:
            model.apply(ep, np.random.default_rng([seed, _STREAM_CAMERA, rec["index"]]))
            apply_camera(ep, model.nodes)
        elif measurement == "camera":
            apply_camera(ep, info["camera"]["nodes"])
        elif "node_pos" in ep and (noise_mm > 0 or missing > 0 or velocity_filter != "simulator"):
            apply_measurement(ep, rec["index"], noise_mm, missing, seed, velocity_filter)
        episodes.append(ep)
        indices.append(rec["index"])
        metas.append(rec.get("meta", {}))
    if not episodes:
        raise DataError(f"{root} holds no finished episodes")
    train, val = split_episodes(indices, val_fraction, seed)
    return Dataset(
        root=root,
        info=info,
        stats=stats,
        config=config,
        episodes=episodes,
        episode_index=indices,
        episode_meta=metas,
        train_index=train,
        val_index=val,
        noise_mm=float(noise_mm),
        missing=float(missing),
        seed=int(seed),
        velocity_filter=velocity_filter,
        measurement=measurement,
        camera_model=model,
        recording=recording,
    )


def _camera_model(
    camera_model: Any, measurement: str, noise_mm: float, missing: float, vf: Any, n_nodes: int
) -> Any:
    """The load's camera model (loaded and checked against the options), or None."""
    if camera_model is None:
        return None
    from cablefx.config.errors import ConfigError
    from cablefx.perception.camera_model import CameraModel

    if measurement != "truth" or noise_mm > 0 or missing > 0 or vf == "simulator":
        raise DataError(
            "camera_model takes no noise_mm, missing, measurement='camera' or "
            "velocity_filter='simulator' (the model makes the camera's own errors)"
        )
    try:
        model = (
            camera_model
            if isinstance(camera_model, CameraModel)
            else CameraModel.load(camera_model)
        )
    except ConfigError as exc:
        raise DataError(str(exc)) from None
    if max(model.nodes) >= n_nodes - 1 or min(model.nodes) < 1:
        raise DataError(
            f"the camera model measures nodes {list(model.nodes)}: interior nodes of a cable with "
            f"{n_nodes} nodes expected"
        )
    return model


def _check_record(rec: dict[str, Any], root: Path, seen: set[int]) -> None:
    where = f"{root / EPISODES_PATH}"
    index, file, n_frames = rec.get("index"), rec.get("file"), rec.get("n_frames")
    if isinstance(index, bool) or not isinstance(index, int) or index < 0:
        raise DataError(f"{where}: record without a valid episode index: {rec!r:.200}")
    if index in seen:
        raise DataError(f"{where}: episode {index} is listed twice")
    # Only names of the documented form: a record can never point outside data/.
    m = EPISODE_FILE_RE.match(file) if isinstance(file, str) else None
    if m is None or int(m.group(1)) != index:
        raise DataError(f"{where}: episode {index} has an invalid file name {file!r}")
    if isinstance(n_frames, bool) or not isinstance(n_frames, int) or n_frames < 0:
        raise DataError(f"{where}: episode {index} has an invalid n_frames {n_frames!r}")
