"""The samples of one training call: the data set loaded and split, its feature points, the
X/y of the feature path and the noisy augmentation.

``training.train`` validates its arguments, then builds its samples here; the Table 1/2
sweeps share :func:`augment_samples` (through ``training``, which re-exports it).
"""

from __future__ import annotations

import logging
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, DataError
from cablefx.estimator.feature_path import DEFAULT_POINT_FILTER, EPISODE_FEATURES
from cablefx.estimator.features import RIGID, build_xy, check_nodes

logger = logging.getLogger("cablefx.estimator")

#: Noise of the augmented samples when training on clean data, mm: the paper generates them "at
#: the same noise level of measurement", which clean data do not have; 1 mm is the order of a
#: good stereo camera's error at 1 m and of Table 2's middle rows.
CLEAN_AUGMENT_NOISE_MM = 1.0


def augment_noise_mm(noise_mm: float) -> float:
    """σ of the augmented samples, mm: the measurement's own noise, or
    :data:`CLEAN_AUGMENT_NOISE_MM` for clean data (``noise_mm`` = 0)."""
    return float(noise_mm) if noise_mm > 0 else CLEAN_AUGMENT_NOISE_MM


#: Seed stream of the augmentation noise, apart from the loader's streams (0, 1, 2).
_AUGMENT_STREAM = 7


def _feature_config(ds: Any, m: int | str, feature_config: Any, nodes: Sequence[int] | None) -> Any:
    from cablefx.representation import FeatureConfig, configure_feature_points

    n_nodes, length = ds.n_nodes, ds.cable_length
    if feature_config is not None:
        fc = (
            feature_config
            if isinstance(feature_config, FeatureConfig)
            else FeatureConfig.load(feature_config)
        )
        if fc.n_nodes != n_nodes:
            raise ConfigError(f"feature config is for {fc.n_nodes} nodes, the data have {n_nodes}")
        return fc
    if nodes is None and m != "all" and ds.recording is not None:
        # Algorithm 1 ranks every node of the cable; a recording knows only its markers, so
        # the markers (with the clamp as point 0) ARE the feature points.
        logger.info(
            "%s is a recording: the clamp and its %d markers are the feature points "
            "(Algorithm 1 needs the whole cable; m=%r is not used)",
            ds.root, n_nodes - 1, m,
        )  # fmt: skip
        m = "all"
    if nodes is None and m != "all":
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)):
            raise ConfigError(f"m must be an integer or 'all', got {m!r}")
        frames = ds.frames("train", ["node_pos", "node_vel", "wrench"])
        if not all(np.all(np.isfinite(frames[k])) for k in ("node_pos", "node_vel")):
            # Algorithm 1 needs every node; with missing points it runs on the clean data.
            from cablefx.data.load import load_dataset

            clean = load_dataset(ds.root, seed=ds.seed, features=["node_pos", "node_vel", "wrench"])
            frames = clean.frames("train", ["node_pos", "node_vel", "wrench"])
        return configure_feature_points(
            frames["node_pos"], frames["node_vel"], frames["wrench"], int(m), length=length
        )
    chosen = check_nodes(range(n_nodes) if nodes is None else nodes, n_nodes)
    if ds.point_arc is None:
        arc = np.asarray(chosen) / (n_nodes - 1)
    else:  # a recording: the halves by arc length, not by marker count
        arc = ds.point_arc[list(chosen)] / length
    half0 = arc < 0.5
    return FeatureConfig(
        node_indices=chosen,
        n_nodes=n_nodes,
        length=length,
        m0=float(half0.mean()),
        m1=float(1 - half0.mean()),
        n_per_half=(int(half0.sum()), int((~half0).sum())),
        segment_selections=(),
        node_vip=(),
        settings={"source": _points_source(ds, nodes)},
    )


def _points_source(ds: Any, nodes: Sequence[int] | None) -> str:
    """How a feature configuration without Algorithm 1 chose its points (feature_config.json)."""
    if ds.recording is None:
        return "all nodes" if nodes is None else "given node list"
    which = "the clamp and every marker" if nodes is None else "a given list of the markers"
    return f"{which} of a recording (Algorithm 1 needs the whole cable, which it does not have)"


def run_arc(ds: Any, node_indices: Sequence[int]) -> list[float] | None:
    """The ``arc_lengths`` a run on ``ds`` records and fills Eq. 4 on: a recording's feature
    points' arc lengths, m; None for a simulated set (its node indices are the arc)."""
    arc = ds.point_arc
    return None if arc is None else [float(a) for a in arc[list(node_indices)]]


def mirror_samples(
    episodes: list[dict[str, np.ndarray]], index: Sequence[int], build: Any
) -> tuple[np.ndarray, np.ndarray, int]:
    """The episodes' mirror images through the y = 0 plane, encoded by ``build``.

    Each mirror image is a physical episode (``cablefx.data.mirror``): as measured, noise and
    missing points included (mirrored with them), so ``train`` and the Table 1 rows get the
    same extra samples from the same function.

    Parameters
    ----------
    episodes : list of dict
        Training episodes as loaded (``EPISODE_FEATURES``), not changed.
    index : sequence of int
        Their generation indices (passed to ``build`` with them).
    build : callable
        Episodes, indices → ``(X, y, info)`` (``build_xy`` with the run's settings).

    Returns
    -------
    X, y, n : the mirrored inputs, their targets (n, 6) [N; N·m] and n.
    """
    from cablefx.data.mirror import mirror_episode

    X, y, _ = build([mirror_episode(e) for e in episodes], index)
    return X, y, len(y)


def augment_samples(
    clean_eps: list[dict[str, np.ndarray]],
    train_index: Sequence[int],
    noise_mm: float,
    fraction: float,
    seed: int,
    build: Any,
) -> tuple[np.ndarray, np.ndarray, int]:
    """``fraction`` × N extra samples re-encoded from positions with fresh measurement noise.

    The one augmentation of the paper ("10 % extra samples at the measurement noise level"),
    used by ``train`` and the Table 1/2 sweeps alike.

    Parameters
    ----------
    clean_eps : list of dict
        Clean training episodes (``node_pos`` (T, n_nodes, 3) m, ...), copied, not changed.
    train_index : sequence of int
        Their generation indices (seed the noise per episode).
    noise_mm : float
        σ of the fresh noise, mm.
    fraction : float
        Extra samples as a fraction of all the samples ``build`` makes.
    seed : int
    build : callable
        Episodes → ``(X, y, info)`` (``build_xy`` with the run's settings).

    Returns
    -------
    X, y, n : the extra inputs, their targets (n, 6) and n.
    """
    from cablefx.data.load import apply_measurement

    noisy = []
    for idx, ep in zip(train_index, clean_eps, strict=True):
        e = {k: v.copy() for k, v in ep.items()}
        # Noise from a stream the loader never uses, so it is independent of the training noise.
        apply_measurement(e, idx, noise_mm, 0.0, seed * 1000 + _AUGMENT_STREAM, None)
        noisy.append(e)
    X, y, _ = build(noisy)
    n = int(round(fraction * len(y)))
    pick = np.sort(np.random.default_rng([seed, _AUGMENT_STREAM]).choice(len(y), n, replace=False))
    return X[pick], y[pick], n


def _check_twists(data_dir: Any, episodes: Sequence[dict[str, np.ndarray]], info: dict) -> None:
    """Refuse a twist run on a data set whose episodes lack a finite ``clamp_twist`` (T, 6);
    warn on a set whose twist was recorded off the clamp origin (info.json without
    ``clamp_twist_point``), which a robot's ``jacobian(q) @ qd`` would not reproduce."""
    from cablefx.data.format import CLAMP_TWIST_POINT

    if info.get("clamp_twist_point", "clamp_body_inertial") != CLAMP_TWIST_POINT:
        warnings.warn(
            f"{data_dir}: clamp_twist was recorded at the clamp body's inertial frame, 0.15 m "
            "from the clamp (cablefx before clamp_twist_point in info.json), not where a "
            "robot's jacobian(q) @ qd puts it; regenerate the data set (cablefx simulate) for "
            "a twist run that serves as it was trained",
            stacklevel=3,
        )
    for k, ep in enumerate(episodes):
        tw = ep.get("clamp_twist")
        if tw is None or np.shape(tw) != (len(ep["time"]), 6) or not np.isfinite(tw).all():
            raise DataError(
                f"{data_dir}: episode {k} has no finite clamp_twist (T, 6), which "
                "gripper_velocity='twist' (the default) trains on; train with "
                "--gripper-velocity difference"
            )


@dataclass(frozen=True)
class _Settings:
    """The settings of one training call that shape its samples and its record, as given:
    the loader and ``build_xy`` validate them, the record converts them."""

    data_dir: str | os.PathLike[str]
    representation: str
    noise_mm: float  # mm
    missing: float
    augment: float
    seed: int
    history: int
    val_fraction: float
    gripper_velocity: str
    point_filter: str = DEFAULT_POINT_FILTER
    camera_model: Any = None
    tool_axis: bool = False
    mirror: bool = False
    yaw_augment_deg: float = 0.0


@dataclass(frozen=True)
class _Samples:
    """Training and validation samples; the first ``n_train`` of ``X``/``y`` are the
    encoded training frames, the ``n_aug`` after them the augmentation, the ``n_mirror`` after
    those the training episodes' mirror images."""

    X: np.ndarray
    y: np.ndarray
    X_val: np.ndarray
    y_val: np.ndarray
    n_train: int
    n_aug: int
    aug_noise: float
    n_mirror: int = 0


def _load_split(
    s: _Settings, m: int | str, feature_config: Any, nodes: Sequence[int] | None
) -> tuple[Any, Any]:
    """The data set, measured and split as ``s`` says, and its feature configuration."""
    from cablefx.data.load import load_dataset
    from cablefx.data.recording_info import require_target

    ds = load_dataset(
        s.data_dir,
        noise_mm=s.noise_mm,
        camera_model=s.camera_model,
        missing=s.missing,
        seed=s.seed,
        val_fraction=s.val_fraction,
        features=EPISODE_FEATURES,
    )
    require_target(ds.info, s.data_dir)
    if not ds.val_index:
        raise DataError(f"{s.data_dir} has too few episodes for a validation split")
    if s.gripper_velocity == "twist" and s.representation != RIGID:
        _check_twists(s.data_dir, [*ds.train, *ds.val], ds.info)
    if s.representation == RIGID and feature_config is None and nodes is None:
        m = "all"  # the rigid baseline reads no feature points: skip Algorithm 1
    return ds, _feature_config(ds, m, feature_config, nodes)


def _samples(s: _Settings, ds: Any, fc: Any) -> _Samples:
    """X/y of the training and validation episodes through the feature path, with the
    augmentation (re-encoded from the clean positions) appended to the training samples."""
    from cablefx.data.load import load_dataset

    dt = 1.0 / ds.fps
    meta_of = dict(zip(ds.episode_index, ds.episode_meta, strict=True))

    arc = run_arc(ds, fc.node_indices)

    def build(eps: list[dict[str, np.ndarray]], idx: Sequence[int] | None = None) -> Any:
        meta = None if idx is None else [meta_of[i] for i in idx]
        return build_xy(
            eps, fc.node_indices, s.representation, s.history, dt, meta,
            arc=arc, gripper_velocity=s.gripper_velocity, point_filter=s.point_filter,
            cable_length=float(ds.cable_length), tool_axis=s.tool_axis,
        )  # fmt: skip

    X, y, _ = build(ds.train, ds.train_index)
    X_val, y_val, _ = build(ds.val, ds.val_index)
    n_train = len(y)
    aug_noise = augment_noise_mm(s.noise_mm)
    n_aug = 0
    if s.augment > 0 and s.representation != RIGID:
        clean = (
            ds.train
            if s.noise_mm == 0 and s.missing == 0 and s.camera_model is None
            else load_dataset(
                s.data_dir, seed=s.seed, val_fraction=s.val_fraction, features=EPISODE_FEATURES
            ).train
        )
        Xa, ya, n_aug = augment_samples(clean, ds.train_index, aug_noise, s.augment, s.seed, build)
        X, y = np.concatenate([X, Xa]), np.concatenate([y, ya])
    n_mirror = 0
    if s.mirror:
        Xm, ym, n_mirror = mirror_samples(ds.train, ds.train_index, build)
        X, y = np.concatenate([X, Xm]), np.concatenate([y, ym])
    return _Samples(X, y, X_val, y_val, n_train, n_aug, aug_noise, n_mirror)
