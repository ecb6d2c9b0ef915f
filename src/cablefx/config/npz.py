"""Reading ``.npz`` files without ever unpickling: the one reader for every ``.npz`` input
(recordings, identification poses).

``np.load`` on an ``.npz`` may hand back object arrays that unpickle on access; here each
``.npy`` member is read with ``np.lib.format.read_array(allow_pickle=False)``, so nothing read
from a file is ever executed (an object array is an error).
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np

from cablefx.config.errors import DataError


def read_npz(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` file by name, read with pickles refused.

    Parameters
    ----------
    path : path
        A zip of ``.npy`` members (what ``np.savez`` / ``np.savez_compressed`` write).

    Returns
    -------
    dict of str to ndarray

    Raises
    ------
    DataError
        The file cannot be read, a member is not an ``.npy`` array, or an array holds objects.
    """
    path = Path(path)
    out = {}
    try:
        with zipfile.ZipFile(path) as zf:
            for name in zf.namelist():
                if not name.endswith(".npy"):
                    raise DataError(f"{path}: {name!r} is not an array (.npy) member")
                with zf.open(name) as fh:
                    out[name[: -len(".npy")]] = np.lib.format.read_array(fh, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise DataError(f"cannot read {path} as an .npz file ({exc})") from None
    return out
