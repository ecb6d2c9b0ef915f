"""The one JSON sanitiser and writer of cablefx: strict JSON, written atomically.

Every JSON file cablefx writes (data set metadata, run directories, evaluation reports) goes
through :func:`to_jsonable` and :func:`dumps`, and every whole file through
:func:`atomic_write_text` / :func:`write_json`, so that NaN never reaches a file as the
non-standard ``NaN`` token and a reader never sees half a file.
"""

from __future__ import annotations

import functools
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

#: Suffix of the temporary files of an atomic write (``generate`` cleans them up on resume).
TMP_SUFFIX = ".cablefx-tmp"


def to_jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON types.

    NumPy scalars and arrays become numbers and lists, tuples become lists, non-finite floats
    become ``None`` (strict JSON has no NaN or infinity: ``null`` says "no value" instead of
    a plausible-looking number), anything else that is not a JSON type becomes ``str(obj)``.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if obj is None or isinstance(obj, (str, int, float, bool)):
        return obj
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return str(obj)


def dumps(obj: Any, indent: int | None = None, sort_keys: bool = True) -> str:
    """Strict JSON text of ``to_jsonable(obj)`` (deterministic: keys sorted by default)."""
    return json.dumps(to_jsonable(obj), sort_keys=sort_keys, indent=indent, allow_nan=False)


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return  # not supported on this platform (Windows): the file itself is synced
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@functools.lru_cache(maxsize=1)
def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see either the old file or the whole new one.

    The parent directory is created; an OSError (unwritable directory, a file where a
    directory should be, disk full) propagates with the path in it and leaves no temporary.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TMP_SUFFIX)
    try:
        # mkstemp creates 0600; give the file the mode a plain open() would have.
        os.chmod(tmp, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    _fsync_dir(path.parent)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """UTF-8 text version of :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, text.encode("utf-8"))


def write_json(
    path: str | os.PathLike[str], obj: Any, indent: int | None = 2, sort_keys: bool = True
) -> Path:
    """Write ``obj`` as strict JSON (see :func:`dumps`) atomically, with a final newline.

    Returns
    -------
    Path
        ``path``.
    """
    atomic_write_text(path, dumps(obj, indent=indent, sort_keys=sort_keys) + "\n")
    return Path(path)
