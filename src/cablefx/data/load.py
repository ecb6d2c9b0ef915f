"""Load a data set into NumPy, applying measurement noise and missing points at load time.

One clean data set serves every noise level of the paper's Table 2: the noise, the re-derived
velocities and the missing points are made at load time, deterministically from ``seed``
(``data/measurement.py``); the loaded set is a :class:`~cablefx.data.dataset.Dataset`.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import CablefxError, DataError
from cablefx.data.dataset import Dataset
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
from cablefx.data.measurement import (
    _STREAM_CAMERA,
    _STREAM_SPLIT,
    KNOWN_NODES,
    apply_camera,
    apply_measurement,
    derive_velocities,
)
from cablefx.sim.config import SimConfig
from cablefx.sim.schema import CAMERA_FEATURES, FEATURES

# Dataset and the measurement functions: re-exported, callers import them from here.
__all__ = [
    "KNOWN_NODES",
    "MEASUREMENTS",
    "VELOCITY_FILTERS",
    "Dataset",
    "apply_camera",
    "apply_measurement",
    "derive_velocities",
    "load_dataset",
    "split_episodes",
]

logger = logging.getLogger("cablefx.data")

VELOCITY_FILTERS = ("backward", "central", "simulator")
MEASUREMENTS = ("truth", "camera")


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
