"""The training pipeline: data set → feature points → X/y (+ noisy augmentation) → model → run dir.

A run directory is written to a temporary sibling and renamed into place, so it either exists
complete or not at all; an existing complete run is returned as is unless ``force=True``.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cablefx.config.errors import CablefxError, ConfigError
from cablefx.estimator.feature_path import (
    DEFAULT_GRIPPER_VELOCITY,
    DEFAULT_POINT_FILTER,
    DEFAULT_TOOL_AXIS,
    GRIPPER_VELOCITIES,
    POINT_FILTERS,
)
from cablefx.estimator.features import RIGID, representation_names
from cablefx.estimator.run_files import (  # the run's files; re-exported for their callers
    RUN_FORMAT,
    RUN_FORMAT_VERSION,
    info_hash,
    is_complete_run,
    write_run,
)
from cablefx.estimator.run_record import _fit_metrics, _run_record
from cablefx.estimator.training_samples import (  # the samples; re-exported for the sweeps
    CLEAN_AUGMENT_NOISE_MM,
    _load_split,
    _samples,
    _Settings,
    augment_noise_mm,
    augment_samples,
    mirror_samples,
    run_arc,
)

__all__ = [
    "CLEAN_AUGMENT_NOISE_MM",
    "RUN_FORMAT",
    "RUN_FORMAT_VERSION",
    "augment_noise_mm",
    "augment_samples",
    "mirror_samples",
    "info_hash",
    "is_complete_run",
    "run_arc",
    "train",
    "write_run",
    "yaw_augment",
]

logger = logging.getLogger("cablefx.estimator")


def _model_params(model: str, params: dict[str, Any], fixed: dict[str, Any]) -> dict[str, Any]:
    from cablefx.models.registry import param_names

    accepted = param_names(model)
    out = dict(params)
    for key, value in fixed.items():
        if key in accepted and value is not None:
            out.setdefault(key, value)
    return out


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
    mirror: bool = False,
    yaw_augment_deg: float = 0.0,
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
        ``of``, ``rf``, ``rf_seq``, ``fm``, ``efm``, ``efm_seq``, ``efm_stack``; ``model="rigid"``
        always uses the clamp rotation (``"rigid"``), whatever is given.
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
        Frames per ``efm_seq`` / ``efm_stack`` sample.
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
    mirror : bool
        Add the training episodes' mirror images through the base frame's y = 0 plane
        (``cablefx.data.mirror``): twice the training samples from the same simulation, each
        one a physical episode of the same distribution when the set-up is symmetric about
        y = 0 (the generator's default). The validation episodes stay as measured. Recorded in
        config.json (``mirror``, ``n_mirrored_samples``); docs/trajectories.md, "Mirror images
        as training data".
    yaw_augment_deg : float
        Turn every training sample and its wrench about the vertical (world z) axis by a
        random angle in ±``yaw_augment_deg`` degrees, drawn afresh for each mini-batch
        (``cablefx.models.augment.YawAugment``): the same training steps, a new heading every
        epoch. Physical wherever gravity is the only preferred direction (any cable, chiral
        ones too): a turned sample stands for the cell turned with its fixture, a wider set-up
        than the data's (the generator's fixture keeps its world orientation). Needs a network
        and a representation with ``vector_axis``. 0 (default) = off,
        180 = any heading. Recorded in config.json (``yaw_augment_deg``); docs/trajectories.md,
        "Rotations about the vertical as training data".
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
    if not isinstance(mirror, bool):
        raise ConfigError(f"mirror must be True or False, got {mirror!r}")
    yaw = yaw_augment(model, representation, yaw_augment_deg)
    s = _Settings(data_dir, representation, noise_mm, missing, augment, seed, history,
                  val_fraction, gripper_velocity, point_filter, camera_model,
                  tool_axis and representation != RIGID, mirror,
                  0.0 if yaw is None else float(yaw.max_deg))  # fmt: skip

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
        data = (xy.X, xy.y, xy.X_val, xy.y_val)
        est = _make_and_fit(models, model, params, model_params, data, yaw)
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


def yaw_augment(model: Any, representation: str, max_deg: Any, vector_axis: int | None = None):
    """The per-batch yaw augmentation ``train(yaw_augment_deg=)`` asks for, or None for 0.

    Parameters
    ----------
    model : str
        Registered model name; it must be trained by mini-batches (``supports_augment``).
    representation : str
        Registered representation name; it must have a ``vector_axis``.
    max_deg : float
        Largest rotation, degrees, in [0, 180]; 0 = no augmentation.
    vector_axis : int, optional
        Overrides the representation's (a caller that lays the samples out its own way, e.g.
        Table 1's OF/RF maps).

    Raises
    ------
    ConfigError
        A bad angle, a model that is not a network, or a representation without the layout.
    """
    import cablefx.models as models
    from cablefx.models.augment import YawAugment
    from cablefx.representation import get

    if isinstance(max_deg, bool) or not isinstance(max_deg, int | float) or not 0 <= max_deg <= 180:
        raise ConfigError(f"yaw_augment_deg must be a number in [0, 180] degrees, got {max_deg!r}")
    if max_deg == 0:
        return None
    if not models.model_class(model).supports_augment:
        raise ConfigError(
            f"yaw_augment_deg needs a network trained by mini-batches (mlp, cnn, bilstm, rcen); "
            f"model {model!r} is not one"
        )
    if vector_axis is None:
        if representation == RIGID:
            raise ConfigError("yaw_augment_deg does not apply to the rigid baseline")
        vector_axis = get(representation).vector_axis
    if vector_axis is None:
        raise ConfigError(
            f"representation {representation!r} declares no vector_axis, so its samples cannot "
            "be turned about the vertical; train without yaw_augment_deg"
        )
    return YawAugment(float(max_deg), int(vector_axis))


def _make_and_fit(
    models: Any, model: str, params: dict, given: dict, data: tuple, augment: Any = None
) -> Any:
    """The fitted model; a hyperparameter the model cannot use (``channels=-4``, a string
    where a number belongs) is a ConfigError naming the parameters, not a torch traceback."""
    try:
        est = models.make(model, **params)
        est.fit(*data, **({} if augment is None else {"augment": augment}))
    except CablefxError:
        raise
    except (ValueError, TypeError, RuntimeError, OverflowError, ZeroDivisionError) as exc:
        shown = ", ".join(f"{k}={v!r}" for k, v in given.items()) or "the defaults"
        raise ConfigError(
            f"model {model!r} cannot be trained with {shown}: {type(exc).__name__}: {exc}"
        ) from exc
    return est
