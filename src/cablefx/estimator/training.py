"""The training pipeline: data set → feature points → X/y (+ noisy augmentation) → model → run dir.

A run directory is written to a temporary sibling and renamed into place, so it either exists
complete or not at all; an existing complete run is returned as is unless ``force=True``.
"""

from __future__ import annotations

import logging
import os
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cablefx import __version__
from cablefx.config.errors import CablefxError, ConfigError, DataError
from cablefx.estimator.feature_path import (
    DEFAULT_GRIPPER_VELOCITY,
    DEFAULT_POINT_FILTER,
    DEFAULT_TOOL_AXIS,
    EPISODE_FEATURES,
    FILL_TAU,
    GRIPPER_VELOCITIES,
    POINT_FILTERS,
)
from cablefx.estimator.features import RIGID, build_xy, check_nodes, representation_names
from cablefx.estimator.run_files import (  # the run's files; re-exported for their callers
    RUN_FORMAT,
    RUN_FORMAT_VERSION,
    info_hash,
    is_complete_run,
    write_run,
)
from cablefx.perception.tracking import TrackerConfig

logger = logging.getLogger("cablefx.estimator")

#: Noise of the augmented samples when training on clean data, mm: the paper generates them "at
#: the same noise level of measurement", which clean data do not have; 1 mm is the order of a
#: good stereo camera's error at 1 m and of Table 2's middle rows.
CLEAN_AUGMENT_NOISE_MM = 1.0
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


def _model_params(model: str, params: dict[str, Any], fixed: dict[str, Any]) -> dict[str, Any]:
    from cablefx.models.registry import param_names

    accepted = param_names(model)
    out = dict(params)
    for key, value in fixed.items():
        if key in accepted and value is not None:
            out.setdefault(key, value)
    return out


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


def train(
    data_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    model: Any = "rcen",
    representation: str = "efm",
    m: int | str = 10,
    feature_config: Any = None,
    noise_mm: float = 0.0,
    missing: float = 0.0,
    augment: float = 0.1,
    n_runs: int = 1,
    seed: int = 0,
    max_epochs: int | None = None,
    threads: int | None = None,
    progress: bool = True,
    force: bool = False,
    nodes: Sequence[int] | None = None,
    history: int = 1,
    val_fraction: float = 0.2,
    gripper_velocity: str = DEFAULT_GRIPPER_VELOCITY,
    point_filter: str = DEFAULT_POINT_FILTER,
    camera_model: Any = None,
    tool_axis: bool = DEFAULT_TOOL_AXIS,
    **model_params: Any,
) -> Path:
    """Train a cable effect model on a data set and write a run directory.

    Parameters
    ----------
    data_dir : path
        Data set written by ``cablefx simulate``.
    out_dir : path
        Run directory to create (atomically). A complete run there is returned untouched unless
        ``force``; any other existing path is refused.
    model : str or CableEffectModel
        Registered model name (``rigid``, ``plsr``, ``mlp``, ``cnn``, ``bilstm``, ``rcen``, or
        a user's, see ``models.register_model``), or an unfitted instance of a registered class:
        its hyperparameters are used, ``**model_params`` override them.
    representation : str
        ``of``, ``rf``, ``rf_seq``, ``fm``, ``efm``, ``efm_seq``; ``model="rigid"`` always uses
        the clamp rotation (``"rigid"``), whatever is given.
    m : int or "all"
        Feature points to configure with Algorithm 1 on the training episodes; ``"all"`` uses
        every node. Ignored when ``feature_config`` or ``nodes`` is given.
    feature_config : FeatureConfig or path, optional
        A configuration to use as is.
    noise_mm : float
        Measurement noise σ applied at load time to the training and validation data, mm.
    missing : float
        Probability of a missing point per frame; missing points are filled by Eq. 4.
    augment : float
        Extra training samples, as a fraction of the training set (paper: 0.1), re-encoded from
        the clean positions with fresh noise of σ = ``noise_mm`` (``CLEAN_AUGMENT_NOISE_MM`` =
        1 mm when ``noise_mm`` is 0). 0 disables it.
    n_runs : int
        Restarts of a network; the lowest validation loss wins (paper: 5).
    seed : int
        Seeds the split, the noise, the augmentation and the network.
    max_epochs : int, optional
        Epoch bound of a network (model default 200); early stopping usually ends sooner.
    threads : int, optional
        Torch intra-op threads while training; default ``os.cpu_count()``.
    progress : bool
        Progress bar with the losses.
    force : bool
        Retrain and replace a complete run at ``out_dir``.
    nodes : sequence of int, optional
        Explicit feature nodes.
    history : int
        Frames per ``efm_seq`` sample.
    val_fraction : float
        Share of episodes held out for validation / early stopping.
    gripper_velocity : {"difference", "twist"}
        Node 0's velocity in the model inputs: the gripper twist's linear part (default; the
        episodes' ``clamp_twist``, and ``predict``/``step`` then need ``twist=``), or the
        backward difference of its positions like every other point (serving needs no twist).
        Recorded in config.json.
    point_filter : {"difference", "kalman"}
        The points as measured, or tracked by the marker tracker (default ``TrackerConfig``)
        before encoding (``FeaturePath``); recorded in config.json.
    camera_model : CameraModel or path, optional
        Train for what that camera delivers: applied at load time to the training and
        validation episodes (``load_dataset(camera_model=)``); the augmentation re-encodes
        the clean positions. Recorded in config.json.
    tool_axis : bool
        Give the model the clamp axis as one more point (the episodes' ``clamp_quat``;
        ``predict``/``step`` then need ``orientation=``): docs/estimator.md, "The tool axis".
        Recorded in config.json (``tool_axis``, ``tool_axis_length_m``).
    **model_params
        Hyperparameters of the model (``channels=32``, ``patience=10``, ...).

    Returns
    -------
    Path
        The run directory.
    """
    import cablefx.models as models

    if isinstance(model, models.CableEffectModel):  # an instance: its class's name, its params
        model, model_params = model.name, {**model.get_params(), **model_params}
    out = Path(out_dir)
    if out.exists() and not force:
        if is_complete_run(out):
            logger.info("%s is a finished run; not retrained (force=True to redo it)", out)
            return out
        raise ConfigError(f"{out} exists and is not a finished cablefx run; choose another --out")
    representation = _checked_representation(model, representation, gripper_velocity, augment)
    if point_filter not in POINT_FILTERS:
        raise ConfigError(f"point_filter must be one of {POINT_FILTERS}, got {point_filter!r}")
    if not isinstance(tool_axis, bool):
        raise ConfigError(f"tool_axis must be True or False, got {tool_axis!r}")
    s = _Settings(data_dir, representation, noise_mm, missing, augment, seed, history,
                  val_fraction, gripper_velocity, point_filter, camera_model,
                  tool_axis and representation != RIGID)  # fmt: skip

    t_wall, t_cpu = time.perf_counter(), time.process_time()
    import torch

    n_threads = int(threads or os.cpu_count() or 1)
    if n_threads < 1:
        raise ConfigError(f"threads must be >= 1, got {threads!r}")
    prev_threads = torch.get_num_threads()
    torch.set_num_threads(n_threads)
    try:
        ds, fc = _load_split(s, m, feature_config, nodes)
        t_features = time.perf_counter() - t_wall
        xy = _samples(s, ds, fc)
        params = _model_params(
            model,
            model_params,
            {"n_runs": n_runs, "seed": seed, "max_epochs": max_epochs, "progress": progress},
        )
        t_fit = time.perf_counter()
        est = _make_and_fit(models, model, params, model_params, (xy.X, xy.y, xy.X_val, xy.y_val))
        fit_s = time.perf_counter() - t_fit
        metrics = _fit_metrics(est, xy)
        timing = {
            "wall_s": time.perf_counter() - t_wall,
            "cpu_s": time.process_time() - t_cpu,
            "fit_wall_s": fit_s,
            "feature_config_wall_s": t_features,
            "threads": n_threads,
        }
        config = _run_record(s, ds, fc, xy, model, params, est, timing)
        history_data = getattr(est, "history_", {"train_loss": [], "val_loss": []})
        write_run(out, est, fc, config, metrics, history_data, force)
    finally:
        torch.set_num_threads(prev_threads)
    return out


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


@dataclass(frozen=True)
class _Samples:
    """Training and validation samples; the first ``n_train`` of ``X``/``y`` are the
    encoded training frames, the ``n_aug`` after them the augmentation."""

    X: np.ndarray
    y: np.ndarray
    X_val: np.ndarray
    y_val: np.ndarray
    n_train: int
    n_aug: int
    aug_noise: float


def _checked_representation(
    model: str, representation: str, gripper_velocity: str, augment: float
) -> str:
    """The representation to train on (``rigid`` for the rigid model), after refusing an
    unknown model, representation, gripper velocity or augmentation before any loading."""
    import cablefx.models as models

    models.model_class(model)  # an unknown name fails before any loading
    if model == RIGID:
        representation = RIGID
    if representation not in representation_names():
        raise ConfigError(
            f"unknown representation {representation!r}; valid: {', '.join(representation_names())}"
        )
    if gripper_velocity not in GRIPPER_VELOCITIES:
        raise ConfigError(
            f"gripper_velocity must be one of {GRIPPER_VELOCITIES}, got {gripper_velocity!r}"
        )
    if not 0 <= augment <= 1:
        raise ConfigError(f"augment must be a fraction in [0, 1], got {augment!r}")
    return representation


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
    aug_noise = float(s.noise_mm) if s.noise_mm > 0 else CLEAN_AUGMENT_NOISE_MM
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
    return _Samples(X, y, X_val, y_val, n_train, n_aug, aug_noise)


def _fit_metrics(est: Any, xy: _Samples) -> dict[str, Any]:
    """Summaries of the fitted model on its training frames (augmentation left out) and on
    the validation frames."""
    from cablefx.models.metrics import summary

    a = getattr(est, "a_", None)
    n = xy.n_train
    return {
        "train": summary(xy.y[:n], est.predict(xy.X[:n]), a=a),
        "val": summary(xy.y_val, est.predict(xy.X_val), a=a),
    }


def _run_record(
    s: _Settings,
    ds: Any,
    fc: Any,
    xy: _Samples,
    model: str,
    params: dict[str, Any],
    est: Any,
    timing: dict[str, Any],
) -> dict[str, Any]:
    """The run's ``config.json`` (less its ``files``, which ``run_files.write_run`` adds)."""
    return {
        "format": RUN_FORMAT,
        "format_version": RUN_FORMAT_VERSION,
        "cablefx_version": __version__,
        "created_unix": time.time(),
        "data": {
            "path": str(Path(s.data_dir).resolve()),
            "info_hash": info_hash(s.data_dir),
            "n_episodes": len(ds.episodes),
            "train_index": list(ds.train_index),
            "val_index": list(ds.val_index),
            "val_fraction": s.val_fraction,
            "fps": ds.fps,
        },
        "model": model,
        "model_params": params,
        "representation": s.representation,
        "history": int(s.history),
        "dt": 1.0 / ds.fps,
        "cable_length": ds.cable_length,
        "n_nodes": ds.n_nodes,
        "node_indices": list(fc.node_indices),
        **_recording_record(ds, fc),
        "m": len(fc.node_indices),
        "input_shape": list(est.input_shape_),
        "noise_mm": float(s.noise_mm),
        "missing": float(s.missing),
        **({"camera_model": ds.camera_model.to_dict()} if ds.camera_model is not None else {}),
        "augment": float(s.augment),
        "augment_noise_mm": xy.aug_noise if xy.n_aug else 0.0,
        "seed": int(s.seed),
        "n_train_samples": xy.n_train,
        "n_augmented_samples": xy.n_aug,
        "n_val_samples": len(xy.y_val),
        # The truth: every velocity is re-derived from the (noisy) positions by the feature
        # path; node 0 from the twist only in "twist" mode.
        "velocities": "backward difference of the measured positions over the frame times",
        "gripper_velocity": s.gripper_velocity,
        "point_filter": s.point_filter,
        **({"tracker": TrackerConfig().to_dict()} if s.point_filter == "kalman" else {}),
        "tool_axis": s.tool_axis,
        **({"tool_axis_length_m": _tool_length(ds, fc)} if s.tool_axis else {}),
        "fill_tau_s": FILL_TAU,
        "timing": timing,
    }


def _tool_length(ds: Any, fc: Any) -> float:
    """The tool-axis point's distance from the gripper, m, as the feature path drew it."""
    from cablefx.estimator.tool_axis import tool_length

    arc = run_arc(ds, fc.node_indices)
    nodes = fc.node_indices
    return tool_length(nodes, ds.n_nodes, ds.cable_length, None if arc is None else arc)


def _recording_record(ds: Any, fc: Any) -> dict[str, Any]:
    """config.json's entries of a run trained on a recording (none for a simulated set): the
    feature points' arc lengths, m (Eq. 4 fills on them), and what the points are."""
    if ds.recording is None:
        return {}
    names = ("clamp", *ds.recording.markers)
    return {
        "arc_lengths": run_arc(ds, fc.node_indices),
        "feature_points": [names[i] for i in fc.node_indices],
        "feature_point_source": fc.settings.get("source"),
    }


def _make_and_fit(models: Any, model: str, params: dict, given: dict, data: tuple) -> Any:
    """The fitted model; a hyperparameter the model cannot use (``channels=-4``, a string
    where a number belongs) is a ConfigError naming the parameters, not a torch traceback."""
    try:
        est = models.make(model, **params)
        est.fit(*data)
    except CablefxError:
        raise
    except (ValueError, TypeError, RuntimeError, OverflowError, ZeroDivisionError) as exc:
        shown = ", ".join(f"{k}={v!r}" for k, v in given.items()) or "the defaults"
        raise ConfigError(
            f"model {model!r} cannot be trained with {shown}: {type(exc).__name__}: {exc}"
        ) from exc
    return est
