"""A run directory's ``config.json``: read as plain JSON and validated, never executed."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from cablefx.config.errors import ConfigError


def _reject_constant(name: str) -> None:
    raise ConfigError(f"run config holds the non-JSON constant {name}")


def read_run_config(run_dir: str | Path) -> dict[str, Any]:
    """Read and validate a run's ``config.json`` (plain JSON; nothing is executed).

    Raises
    ------
    ConfigError
        Missing file, not JSON, another format, or a missing / ill-typed key.
    """
    from cablefx.estimator.training import CONFIG_FILE, RUN_FORMAT, RUN_FORMAT_VERSION

    path = Path(run_dir) / CONFIG_FILE
    try:
        cfg = json.loads(path.read_text(), parse_constant=_reject_constant)
    except OSError as exc:
        raise ConfigError(f"{run_dir} is not a cablefx run directory (no {CONFIG_FILE})") from exc
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path} is not valid JSON: {exc}") from exc
    if not isinstance(cfg, dict) or cfg.get("format") != RUN_FORMAT:
        raise ConfigError(f"{path} is not a cablefx run config (format {RUN_FORMAT!r})")
    if cfg.get("format_version") != RUN_FORMAT_VERSION:
        raise ConfigError(f"{path}: unknown format_version {cfg.get('format_version')!r}")

    def need(key: str, types: tuple[type, ...], ok: Any = lambda v: True) -> Any:
        v = cfg.get(key)
        if isinstance(v, bool) or not isinstance(v, types) or not ok(v):
            raise ConfigError(f"{path}: key {key!r} is missing or invalid: {v!r}")
        return v

    need("model", (str,))
    need("representation", (str,))
    need("history", (int,), lambda v: v >= 1)
    need("dt", (int, float), lambda v: math.isfinite(v) and v > 0)
    need("cable_length", (int, float), lambda v: math.isfinite(v) and v > 0)
    n_nodes = need("n_nodes", (int,), lambda v: v >= 2)
    nodes = need("node_indices", (list,))
    if (
        len(nodes) < 2
        or not all(isinstance(i, int) and not isinstance(i, bool) for i in nodes)
        or any(b <= a for a, b in zip(nodes, nodes[1:], strict=False))
        or nodes[0] < 0
        or nodes[-1] >= n_nodes
    ):
        raise ConfigError(f"{path}: node_indices must be increasing node numbers, got {nodes!r}")
    return cfg


def read_run(run_dir: Path, onnx: bool = False) -> tuple[dict[str, Any], Any, Any]:
    """A run's validated config, its model and (``onnx``) its ONNX Runtime session.

    Only ``config.json``, ``feature_config.json`` (JSON), ``model/`` (JSON + safetensors,
    through ``cablefx.models.load``) and, with ``onnx``, ``model.onnx`` are read; the parts are
    cross-checked (feature nodes, model input shape).

    Returns
    -------
    config : dict
    model : fitted cablefx model
    session : onnxruntime.InferenceSession or None
    """
    from cablefx.estimator.training import FEATURES_FILE
    from cablefx.models import load as load_model
    from cablefx.representation import FeatureConfig

    run = Path(run_dir)
    cfg = read_run_config(run)
    fc = FeatureConfig.load(run / FEATURES_FILE)
    if list(fc.node_indices) != list(cfg["node_indices"]):
        raise ConfigError(f"{run}: feature_config.json and config.json name different nodes")
    model = load_model(run / "model")
    if list(getattr(model, "input_shape_", ())) != list(cfg.get("input_shape", [])):
        raise ConfigError(f"{run}: the model's input shape disagrees with config.json")
    session = None
    if onnx:
        from cablefx.models.onnx_export import onnx_session

        path = run / "model.onnx"
        if not path.is_file():
            raise ConfigError(f"{path} not found; run `cablefx export --run {run} --onnx`")
        session = onnx_session(path, threads=1)
    return cfg, model, session
