"""Saving and loading models: ``config.json`` + ``weights.safetensors``, nothing pickled.

Loading reads only those two files, with ``json`` and ``safetensors`` (neither can run
code), instantiates only a class registered in this process (the built-in ones, or one
given to ``register_model``), and checks every key, shape and value before use; anything
unexpected raises ``ModelFormatError``.

config.json keys
----------------
format, format_version
    ``"cablefx.model"``, 1.
cablefx_version
    Version that wrote it (informational).
model, params
    Registry name and hyperparameters (``make(model, **params)`` rebuilds it); for a network
    the fields of its two ``configuration`` dataclasses.
input_shape
    Sample shape the model was fitted on, e.g. ``[6, 4, 4]``.
networks also: a, k, normalization, training
    Torque scale a, cosine weight k, ``{x_mean, x_std, y_mean, y_std}`` and the training
    record (best validation loss, history, runs, parameter count).
plsr also: n_components_
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.utils.validation import check_is_fitted

from cablefx import __version__
from cablefx.config.jsonio import dumps, to_jsonable

from .base import CableEffectModel, ModelFormatError
from .registry import available, make, model_class, param_names

CONFIG_NAME = "config.json"
WEIGHTS_NAME = "weights.safetensors"
FORMAT = "cablefx.model"
FORMAT_VERSION = 1
MAX_CONFIG_BYTES = 64 * 2**20
_BASE_KEYS = {"format", "format_version", "cablefx_version", "model", "params", "input_shape"}


def save_model(model: CableEffectModel, directory: str | Path) -> Path:
    """Write a fitted model into ``directory``; see the module docstring for the layout.

    Parameters
    ----------
    model : CableEffectModel
        A fitted model.
    directory : str or Path
        Created if missing.

    Returns
    -------
    Path
    """
    from safetensors.numpy import save_file

    check_is_fitted(model, "input_shape_")
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    meta = model._state_meta()
    state: dict[str, Any] = {}
    if "normalization" in meta:  # a network: lift the keys the estimator reads to the top
        state = {
            "a": meta["a"],
            "k": float(model.k),
            "normalization": meta["normalization"],
            "training": {k: v for k, v in meta.items() if k not in ("a", "normalization")},
        }
    else:
        state = meta
    config = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "cablefx_version": __version__,
        "model": model.name,
        "params": to_jsonable(model.get_params()),
        "input_shape": list(model.input_shape_),
        **state,
    }
    tensors = {k: np.ascontiguousarray(v) for k, v in model._state_tensors().items()}
    # Write-then-rename, so an interrupted save never leaves a half-written pair behind.
    tmp_w, tmp_c = d / (WEIGHTS_NAME + ".tmp"), d / (CONFIG_NAME + ".tmp")
    save_file(tensors, str(tmp_w), metadata={"format": FORMAT})
    tmp_c.write_text(dumps(config, indent=1, sort_keys=False) + "\n", encoding="utf-8")
    os.replace(tmp_w, d / WEIGHTS_NAME)
    os.replace(tmp_c, d / CONFIG_NAME)
    return d


def _reject_constant(name: str) -> None:
    raise ModelFormatError(f"{CONFIG_NAME} holds the non-standard JSON constant {name}")


def read_config(directory: str | Path) -> dict[str, Any]:
    """Parse and structurally validate ``directory/config.json``.

    Returns
    -------
    dict
        The config, with ``input_shape`` as a tuple of ints.

    Raises
    ------
    ModelFormatError
    """
    d = Path(directory)
    if not d.is_dir():
        raise ModelFormatError(f"model directory {str(d)!r} does not exist")
    path = d / CONFIG_NAME
    if not path.is_file():
        raise ModelFormatError(f"{str(d)!r} has no {CONFIG_NAME}: not a saved cablefx model")
    if path.stat().st_size > MAX_CONFIG_BYTES:
        raise ModelFormatError(f"{CONFIG_NAME} is larger than {MAX_CONFIG_BYTES} bytes")
    try:
        cfg = json.loads(path.read_bytes().decode("utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFormatError(
            f"{path} is not valid UTF-8 JSON (a pickle or other binary file?): {exc}"
        ) from None
    if not isinstance(cfg, dict):
        raise ModelFormatError(f"{CONFIG_NAME} must hold a JSON object")
    missing = _BASE_KEYS - set(cfg)
    if missing:
        raise ModelFormatError(f"{CONFIG_NAME} lacks key(s): {', '.join(sorted(missing))}")
    if cfg["format"] != FORMAT or cfg["format_version"] != FORMAT_VERSION:
        raise ModelFormatError(
            f"{CONFIG_NAME} is format {cfg['format']!r} v{cfg['format_version']!r};"
            f" this cablefx reads {FORMAT!r} v{FORMAT_VERSION}"
        )
    name = cfg["model"]
    if name not in available():
        raise ModelFormatError(
            f"{CONFIG_NAME} names unknown model {name!r}; valid names: {', '.join(available())}"
        )
    # The fitted state a model may add to config.json is declared by its class.
    extra = set(cfg) - _BASE_KEYS - model_class(name).saved_state_keys
    if extra:
        raise ModelFormatError(
            f"{CONFIG_NAME} has unexpected key(s) for a {name} model: {', '.join(sorted(extra))}"
        )
    params = cfg["params"]
    if not isinstance(params, dict):
        raise ModelFormatError("'params' must be a JSON object")
    bad = sorted(set(params) - set(param_names(name)))
    if bad:
        raise ModelFormatError(f"'params' has unknown hyperparameter(s) for {name}: {bad}")
    shape = cfg["input_shape"]
    if (
        not isinstance(shape, list)
        or not 1 <= len(shape) <= 4
        or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 1 for s in shape)
        or math.prod(shape) > 10**7
    ):
        raise ModelFormatError(f"'input_shape' must be 1 to 4 positive ints, got {shape!r}")
    cfg["input_shape"] = tuple(shape)
    return cfg


def _params_for(name: str, params: dict[str, Any]) -> dict[str, Any]:
    # JSON turns tuples into lists; give back the type of the default so get_params round-trips.
    defaults = model_class(name)().get_params()
    out = {}
    for k, v in params.items():
        if isinstance(v, dict):
            raise ModelFormatError(f"hyperparameter {k!r} must not be a JSON object")
        if isinstance(v, list) and isinstance(defaults.get(k), tuple):
            v = tuple(v)
        out[k] = v
    return out


def load_model(directory: str | Path) -> CableEffectModel:
    """Load a model written by ``save``; never executes code from the directory.

    Parameters
    ----------
    directory : str or Path

    Returns
    -------
    CableEffectModel
        Fitted, ready to ``predict``.

    Raises
    ------
    ModelFormatError
        Missing or malformed files, unknown model, unexpected keys, wrong tensor shapes.
    """
    from safetensors import SafetensorError
    from safetensors.numpy import load_file

    cfg = read_config(directory)
    name = cfg["model"]
    model = make(name, **_params_for(name, cfg["params"]))
    wpath = Path(directory) / WEIGHTS_NAME
    if not wpath.is_file():
        raise ModelFormatError(f"{str(directory)!r} has no {WEIGHTS_NAME}")
    try:
        tensors = load_file(str(wpath))
    except (SafetensorError, OSError, ValueError) as exc:
        raise ModelFormatError(f"{wpath} is not a valid safetensors file: {exc}") from None
    meta = {k: v for k, v in cfg.items() if k not in _BASE_KEYS}
    if "training" in meta:
        if not isinstance(meta["training"], dict):
            raise ModelFormatError("'training' must be a JSON object")
        meta = {**meta.pop("training"), **meta}
        if meta.get("k") != model.k:
            raise ModelFormatError(f"'k' ({meta.get('k')!r}) differs from params.k ({model.k!r})")
    try:
        model._load_state(cfg["input_shape"], meta, tensors)
    except ModelFormatError:
        raise
    except (ValueError, TypeError, KeyError, RuntimeError) as exc:
        raise ModelFormatError(f"cannot rebuild the {name} model from {directory}: {exc}") from exc
    model.input_shape_ = cfg["input_shape"]
    return model
