"""A run directory's ``config.json``: read as plain JSON, validated and cross-checked against
the run's other files, never executed.

A run written by ``cablefx train`` records, in ``config.json["files"]``, the size and SHA-256
of ``model/config.json``, ``model/weights.safetensors`` (with every tensor's shape) and
``feature_config.json``; ``cablefx export --onnx`` adds ``model.onnx``. Reading the config
checks them, so a file changed or copied in from another run is refused with a
``ConfigError`` naming it. Runs written before the record existed still load, with a warning
that their files are unverified; their structure is still cross-checked (model name,
representation, input shape, frame period, feature configuration). See docs/estimator.md,
"What loading a run refuses".
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
from pathlib import Path
from typing import Any

from cablefx.config.errors import CablefxError, ConfigError
from cablefx.config.ranges import CABLE_LENGTH

logger = logging.getLogger("cablefx.estimator")

#: Files whose size and SHA-256 a run records (relative to the run directory).
RECORDED_FILES = ("model/config.json", "model/weights.safetensors", "feature_config.json")
ONNX_FILE = "model.onnx"
#: Relative tolerance of ``dt`` against the data's frame period ``1 / fps``.
DT_RTOL = 1e-9


def _reject_constant(name: str) -> None:
    raise ConfigError(f"run config holds the non-JSON constant {name}")


def file_record(path: Path) -> dict[str, Any]:
    """``{"bytes", "sha256"}`` of a file (hex digest, read in 1 MiB chunks)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return {"bytes": path.stat().st_size, "sha256": h.hexdigest()}


def weight_shapes(path: Path) -> dict[str, list[int]]:
    """Tensor name -> shape of a safetensors file (its header only; no code runs)."""
    from safetensors import safe_open

    with safe_open(str(path), framework="numpy") as fh:
        return {k: list(fh.get_slice(k).get_shape()) for k in sorted(fh.keys())}


def record_files(run_dir: str | Path) -> dict[str, Any]:
    """The ``files`` block of a run's ``config.json`` for the files now in ``run_dir``."""
    run = Path(run_dir)
    out = {name: file_record(run / name) for name in RECORDED_FILES}
    out["model/weights.safetensors"]["shapes"] = weight_shapes(run / "model/weights.safetensors")
    return out


def read_run_config(
    run_dir: str | Path, check_files: bool = True, check_onnx: bool = True
) -> dict[str, Any]:
    """Read, validate and cross-check a run's ``config.json`` (plain JSON; nothing executed).

    Parameters
    ----------
    run_dir : path
    check_files : bool
        Also check the recorded sizes/hashes and the feature configuration (default); False
        reads only ``config.json`` itself.
    check_onnx : bool
        Also check ``model.onnx`` when there is one (default; ``export`` replaces it and
        passes False).

    Raises
    ------
    ConfigError
        Missing file, not JSON, another format, a missing / ill-typed key, an unknown model or
        representation, an input shape the representation cannot give, a ``dt`` other than
        the data's frame period, a missing or garbage ``feature_config.json`` or one naming
        other nodes, a file that differs from its record.
    """
    from cablefx.estimator.run_files import CONFIG_FILE

    run = Path(run_dir)
    path = run / CONFIG_FILE
    try:
        cfg = json.loads(path.read_text(encoding="utf-8"), parse_constant=_reject_constant)
    except OSError as exc:
        raise ConfigError(f"{run_dir} is not a cablefx run directory (no {CONFIG_FILE})") from exc
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path} is not valid JSON: {exc}") from exc
    _check_keys(cfg, path)
    _check_semantics(cfg, path)
    if check_files:
        _check_feature_config(run, cfg)
        _check_recorded_files(run, cfg, check_onnx)
    return cfg


def _check_keys(cfg: Any, path: Path) -> None:
    from cablefx.estimator.run_files import RUN_FORMAT, RUN_FORMAT_VERSION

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
    need("history", (int,), lambda v: 1 <= v <= 10_000)
    need("dt", (int, float), lambda v: math.isfinite(v) and v > 0)
    # The trained cable's length sets the estimator's plausibility bounds: only the range a
    # cable spec may have (config.ranges.CABLE_LENGTH), never a tampered 693 m.
    need("cable_length", (int, float), lambda v: math.isfinite(v) and CABLE_LENGTH.contains(v))
    n_nodes = need("n_nodes", (int,), lambda v: 2 <= v <= 10**6)
    nodes = need("node_indices", (list,))
    if (
        len(nodes) < 2
        or not all(isinstance(i, int) and not isinstance(i, bool) for i in nodes)
        or any(b <= a for a, b in zip(nodes, nodes[1:], strict=False))
        or nodes[0] < 0
        or nodes[-1] >= n_nodes
    ):
        raise ConfigError(f"{path}: node_indices must be increasing node numbers, got {nodes!r}")
    shape = cfg.get("input_shape")
    if (
        not isinstance(shape, list)
        or not 1 <= len(shape) <= 4
        or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 1 for s in shape)
    ):
        raise ConfigError(f"{path}: 'input_shape' must be 1 to 4 positive ints, got {shape!r}")
    # The tool axis (absent: a run saved before it existed, which has none).
    if not isinstance(cfg.get("tool_axis", False), bool):
        raise ConfigError(f"{path}: 'tool_axis' must be true or false, got {cfg['tool_axis']!r}")
    d = cfg.get("tool_axis_length_m")
    if cfg.get("tool_axis", False) and not (
        isinstance(d, (int, float)) and not isinstance(d, bool) and math.isfinite(d) and 0 < d
    ):
        raise ConfigError(f"{path}: 'tool_axis_length_m' must be a positive length, got {d!r}")


def _check_semantics(cfg: dict[str, Any], path: Path) -> None:
    """Model and representation registered, input shape and dt consistent with the rest."""
    from cablefx.estimator.features import representation_names
    from cablefx.models import available

    if cfg["model"] not in available():
        raise ConfigError(
            f"{path}: unknown model {cfg['model']!r}; valid: {', '.join(available())}"
        )
    rep = cfg["representation"]
    if rep not in representation_names():
        raise ConfigError(
            f"{path}: unknown representation {rep!r}; valid: {', '.join(representation_names())}"
        )
    shape, want = cfg["input_shape"], _representation_shape(cfg)
    # A model may reshape its input (bilstm: (sequence, features)); the size must agree.
    if math.prod(shape) != math.prod(want):
        raise ConfigError(
            f"{path}: input_shape {shape} does not fit representation {rep!r} with "
            f"{_n_points(cfg)} points (it gives {list(want)}): config.json and "
            "the model disagree"
        )
    fps = cfg.get("data", {}).get("fps") if isinstance(cfg.get("data"), dict) else None
    if isinstance(fps, (int, float)) and not isinstance(fps, bool) and fps > 0:
        if abs(cfg["dt"] * fps - 1.0) > DT_RTOL:
            raise ConfigError(
                f"{path}: dt {cfg['dt']!r} s is not the data's frame period 1/{fps:g} Hz = "
                f"{1 / fps:g} s"
            )


def _representation_shape(cfg: dict[str, Any]) -> tuple[int, ...]:
    """The sample shape the run's representation gives for its nodes (and history)."""
    from cablefx.estimator.features import RIGID
    from cablefx.representation import get

    if cfg["representation"] == RIGID:
        return (3, 3)  # the clamp rotation matrix
    rep = get(cfg["representation"])
    kw = {"history": cfg["history"]} if rep.needs_history else {}
    return tuple(rep.output_shape(_n_points(cfg), **kw))


def _n_points(cfg: dict[str, Any]) -> int:
    """Points the run's model sees: its feature points, plus the tool-axis point."""
    return len(cfg["node_indices"]) + bool(cfg.get("tool_axis", False))


def _check_feature_config(run: Path, cfg: dict[str, Any]) -> None:
    from cablefx.estimator.run_files import FEATURES_FILE
    from cablefx.representation import FeatureConfig

    fc = FeatureConfig.load(run / FEATURES_FILE)  # ConfigError naming the file
    if list(fc.node_indices) != list(cfg["node_indices"]):
        raise ConfigError(
            f"{run / FEATURES_FILE} names nodes {list(fc.node_indices)}, config.json "
            f"{cfg['node_indices']}"
        )


def _check_recorded_files(run: Path, cfg: dict[str, Any], check_onnx: bool) -> None:
    files = cfg.get("files")
    onnx = run / ONNX_FILE
    check_onnx = check_onnx and onnx.is_file()
    if files is None:
        logger.warning(
            "%s was written before cablefx recorded file hashes: its files are unverified", run
        )
        if check_onnx:
            check_onnx_shape(onnx, cfg)
        return
    if not isinstance(files, dict):
        raise ConfigError(f"{run / 'config.json'}: 'files' must be a JSON object")
    for name in RECORDED_FILES:
        _check_one(run, name, files.get(name))
    shapes = files["model/weights.safetensors"].get("shapes")
    if shapes is not None and shapes != weight_shapes(run / "model/weights.safetensors"):
        raise ConfigError(f"{run / 'model/weights.safetensors'}: tensor shapes differ from record")
    if check_onnx:
        if ONNX_FILE not in files:
            raise ConfigError(
                f"{onnx} is not recorded in config.json: not exported from this run (copied "
                f"in?); re-export with `cablefx export --run {run} --onnx` or delete it"
            )
        _check_one(run, ONNX_FILE, files[ONNX_FILE])


def _check_one(run: Path, name: str, rec: Any) -> None:
    path = run / name
    if not isinstance(rec, dict) or not isinstance(rec.get("sha256"), str):
        raise ConfigError(f"{run / 'config.json'}: no valid record of {name}")
    if not path.is_file():
        raise ConfigError(f"{path} is missing from the run")
    got = file_record(path)
    if got["bytes"] != rec.get("bytes") or got["sha256"] != rec["sha256"]:
        raise ConfigError(
            f"{path} differs from the file this run recorded (size or SHA-256): changed, "
            "corrupted or copied from another run"
        )


def check_onnx_shape(path: Path, cfg: dict[str, Any]) -> None:
    """Refuse an ONNX graph whose input is not ``(N, *cfg["input_shape"])``."""
    shape = cfg["input_shape"]
    try:
        import onnx

        model = onnx.load(str(path), load_external_data=False)
        dims = model.graph.input[0].type.tensor_type.shape.dim
        got = [d.dim_value if d.HasField("dim_value") else None for d in dims][1:]
    except (CablefxError, ImportError):
        raise
    except Exception as exc:  # noqa: BLE001 - protobuf raises its own error types
        raise ConfigError(f"{path} is not a readable ONNX graph: {exc}") from None
    if got != list(shape):
        raise ConfigError(
            f"{path} takes inputs {got}, the run's model {shape}: copied from another run?"
        )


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
    from cablefx.models import load as load_model

    run = Path(run_dir)
    cfg = read_run_config(run)  # the files cross-checked against their record
    model = load_model(run / "model")
    if list(getattr(model, "input_shape_", ())) != list(cfg.get("input_shape", [])):
        raise ConfigError(f"{run}: the model's input shape disagrees with config.json")
    session = None
    if onnx:
        from cablefx.models.onnx_export import onnx_session

        path = run / ONNX_FILE
        if not path.is_file():
            raise ConfigError(f"{path} not found; run `cablefx export --run {run} --onnx`")
        session = onnx_session(path, threads=1)
    return cfg, model, session
