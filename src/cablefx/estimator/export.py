"""Export a run's model to ONNX, checked on samples encoded like the model's inputs."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.estimator.run_config import ONNX_FILE


def export_run_onnx(
    run_dir: str | os.PathLike[str], atol: float = 1e-5, n_check: int = 64, seed: int = 0
) -> tuple[Path, float]:
    """Write ``RUN/model.onnx`` and check it against the model's ``predict``.

    The check samples are the first validation frames of the run's data set, encoded as in
    training, when that data set is still where the run says; otherwise synthetic inputs
    around the model's input statistics (random rotations for ``rigid``).

    Parameters
    ----------
    run_dir : path
    atol : float
        Largest allowed absolute difference, N or N·m (default 1e-5).
    n_check : int
        Samples checked.
    seed : int

    Returns
    -------
    (Path, float)
        The ONNX file and the largest difference found.

    Raises
    ------
    ExportError
        The ONNX output differs by more than ``atol`` (nothing is written).
    """
    import cablefx.models as models
    from cablefx.estimator.estimator import read_run_config
    from cablefx.estimator.features import quat_to_matrix
    from cablefx.models.onnx_export import onnx_session

    run = Path(run_dir)
    cfg = read_run_config(run, check_onnx=False)  # the old model.onnx is being replaced
    model = models.load(run / "model")
    shape = tuple(model.input_shape_)
    rng = np.random.default_rng(seed)
    X = _data_samples(cfg, n_check)
    if X is not None:
        pass
    elif cfg["model"] == "rigid":
        X = quat_to_matrix(rng.standard_normal((n_check, 4)))
    elif hasattr(model, "x_mean_") and hasattr(model, "x_std_") and model.x_std_.shape == shape:
        X = model.x_mean_ + model.x_std_ * rng.standard_normal((n_check, *shape))
    else:
        mean = getattr(model, "x_mean_", np.zeros(shape)).reshape(shape)
        X = mean * (1 + 0.1 * rng.standard_normal((n_check, *shape)))
    X = X.astype(np.float32).astype(np.float64)
    if not atol > 0:
        raise ConfigError(f"atol must be > 0, got {atol}")
    path = models.export_onnx(model, run / ONNX_FILE, X, atol=atol)
    got = onnx_session(path).run(None, {"features": X.astype(np.float32)})[0]
    _record_onnx(run, path)
    return path, float(np.max(np.abs(got - model.predict(X))))


def _record_onnx(run: Path, path: Path) -> None:
    """Add ``model.onnx``'s size and SHA-256 to the run's record (runs that have one)."""
    from cablefx.config.jsonio import write_json
    from cablefx.estimator.run_config import file_record
    from cablefx.estimator.run_files import CONFIG_FILE

    raw = json.loads((run / CONFIG_FILE).read_text(encoding="utf-8"))
    if isinstance(raw.get("files"), dict):  # runs written before the record stay unverified
        raw["files"][ONNX_FILE] = file_record(path)
        write_json(run / CONFIG_FILE, raw, sort_keys=False)


def _data_samples(cfg: dict, n: int) -> np.ndarray | None:
    from cablefx.config.errors import CablefxError
    from cablefx.data.load import load_dataset
    from cablefx.estimator.feature_path import EPISODE_FEATURES
    from cablefx.estimator.features import build_run_xy
    from cablefx.estimator.run_files import info_hash

    data = cfg.get("data", {})
    try:
        if info_hash(data["path"]) != data.get("info_hash"):
            return None
        ds = load_dataset(data["path"], features=EPISODE_FEATURES)
        ep = ds.episode(int(data["val_index"][0]))
        X, _, _ = build_run_xy(cfg, [ep])
    except (CablefxError, OSError, KeyError, IndexError, TypeError, ValueError):
        return None
    return X[:: max(len(X) // n, 1)][:n].astype(np.float64)
