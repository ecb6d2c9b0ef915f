"""A run directory's files: their names, the completeness mark, the data set's identity, and
the atomic writer (docs/estimator.md, "Run directory").
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from cablefx.config.errors import DataError
from cablefx.config.jsonio import write_json
from cablefx.estimator.run_config import record_files

RUN_FORMAT = "cablefx.run"
RUN_FORMAT_VERSION = 1
#: Files of a finished run directory (besides ``model/`` and the optional ``model.onnx``).
CONFIG_FILE, FEATURES_FILE, METRICS_FILE, HISTORY_FILE = (
    "config.json",
    "feature_config.json",
    "metrics.json",
    "history.json",
)


def info_hash(data_dir: str | os.PathLike[str]) -> str:
    """SHA-256 (hex) of the data set's ``meta/info.json`` with its totals, which a resumed
    generation rewrites, left out: it identifies the configuration the episodes came from."""
    from cablefx.data.format import INFO_PATH, read_json

    root = Path(data_dir)
    if not (root / INFO_PATH).is_file():
        raise DataError(f"{root} is not a cablefx data set (no {INFO_PATH})")
    info = read_json(root / INFO_PATH, "data set description")
    if not isinstance(info, dict):
        raise DataError(f"{root / INFO_PATH} is not a JSON object")
    for key in ("total_episodes", "total_frames", "total_discarded"):
        info.pop(key, None)
    return hashlib.sha256(json.dumps(info, sort_keys=True).encode()).hexdigest()


def is_complete_run(run_dir: str | os.PathLike[str]) -> bool:
    """True when ``run_dir`` holds a finished run (its ``config.json`` says so)."""
    cfg = Path(run_dir) / CONFIG_FILE
    try:
        data = json.loads(cfg.read_text())
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and data.get("format") == RUN_FORMAT


def write_run(
    out: Path, est: Any, fc: Any, config: dict, metrics: dict, history: dict, force: bool
) -> None:
    """Write a run directory atomically: a temporary sibling renamed into place.

    ``config.json`` is written last (its presence marks the run complete) with the sizes,
    hashes and tensor shapes of the other files (``files``), which reading the run checks.
    ``force`` replaces an existing run (swapped out by a second rename).
    """
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".cablefx-tmp", dir=out.parent))
    try:
        est.save(tmp / "model")
        fc.save(tmp / FEATURES_FILE)
        for name, data in ((METRICS_FILE, metrics), (HISTORY_FILE, history)):
            write_json(tmp / name, data, sort_keys=False)
        # Sizes, hashes and tensor shapes, checked when the run is read (run_config.py).
        config = {**config, "files": record_files(tmp)}
        # config.json last: its presence marks the run complete.
        write_json(tmp / CONFIG_FILE, config, sort_keys=False)
        os.chmod(tmp, 0o755)
        if out.exists() and force:
            trash = out.with_name(f".{out.name}.old-{os.getpid()}")
            os.replace(out, trash)
            os.replace(tmp, out)
            shutil.rmtree(trash, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


#: config.json keys that record when, with which version, how fast and into which files a run
#: was made, not what it learned from or how: runs that differ only in these are one training.
VOLATILE_KEYS: tuple[str, ...] = ("created_unix", "cablefx_version", "timing", "files")


def training_differences(
    run_dir: str | os.PathLike[str], reference: str | os.PathLike[str], **expected: Any
) -> list[str]:
    """The config.json keys in which run ``run_dir`` was not trained as ``reference`` was.

    ``reference``'s recorded settings, with the keys of ``expected`` replaced by their values
    (e.g. ``noise_mm=2.0``: "the reference's training at another noise"), are compared key by
    key with ``run_dir``'s, leaving out :data:`VOLATILE_KEYS`. An empty list means the two were
    specified alike: the same model, hyperparameters, representation, feature nodes, data set,
    split, augmentation, velocities and seed, so the same code fits the same network (bit for
    bit at the same torch thread count: docs/experiments.md, "Wall time").

    Returns
    -------
    list of str
        The differing keys, sorted; ``["config.json"]`` when either run has no readable one.
    """
    configs = []
    for path in (run_dir, reference):
        try:
            cfg = json.loads((Path(path) / CONFIG_FILE).read_text())
        except (OSError, ValueError):
            return [CONFIG_FILE]
        if not isinstance(cfg, dict) or cfg.get("format") != RUN_FORMAT:
            return [CONFIG_FILE]
        configs.append({k: v for k, v in cfg.items() if k not in VOLATILE_KEYS})
    have, want = configs[0], {**configs[1], **json.loads(json.dumps(expected))}
    return sorted(k for k in set(have) | set(want) if have.get(k) != want.get(k))
