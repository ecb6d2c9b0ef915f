"""Bookkeeping of the stage cache: versions, canonical JSON, output hashes, atomic JSON files."""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

from cablefx.config.jsonio import write_json

#: Every stage folder's own record; excluded from its output hash.
STAGE_FILE = "stage.json"

PACKAGES = (
    "cablefx",
    "numpy",
    "scipy",
    "scikit-learn",
    "torch",
    "mujoco",
    "pyarrow",
    "onnxruntime",
    "matplotlib",
    "ray",
)


def package_versions() -> dict[str, str]:
    """Installed versions of the packages that decide the numbers (without importing them)."""
    from importlib import metadata

    out = {"python": sys.version.split()[0]}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def _outputs(folder: Path) -> dict[str, int]:
    """Relative path -> size of every file of a stage folder except its stage.json."""
    files = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and not (p.parent == folder and p.name == STAGE_FILE):
            files[p.relative_to(folder).as_posix()] = p.stat().st_size
    return files


def outputs_hash(folder: Path) -> str:
    """SHA-256 over the relative paths and contents of a stage's files (stage.json excluded)."""
    h = hashlib.sha256()
    for rel in _outputs(folder):
        h.update(rel.encode() + b"\0")
        with open(folder / rel, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        h.update(b"\0")
    return h.hexdigest()


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _write_json_atomic(path: Path, obj: Any) -> None:
    write_json(path, obj)


def _module_missing(modname: str) -> str | None:
    """Why ``modname`` cannot be used (it or a parent is missing), or None when it imports."""
    import importlib

    try:
        importlib.import_module(modname)
    except ModuleNotFoundError as exc:
        if exc.name and (modname == exc.name or modname.startswith(exc.name + ".")):
            if modname.split(".")[0] != "cablefx":  # an optional dependency, e.g. cv2
                return f"module {modname} is not installed (see the extras in pyproject.toml)"
            return f"module {modname} does not exist yet"
        raise
    return None
