"""Importers of one's own recordings into a cablefx data set (docs/recordings.md).

Every importer builds whole-recording arrays and hands them to :func:`from_arrays`, which
writes through :class:`~cablefx.data.recording.RecordingWriter` (the one writer).
``from_rosbag`` needs the optional extra ``ros`` (rosbags); it is imported on first use.
"""

from __future__ import annotations

from typing import Any

from cablefx.data.importers.align import align
from cablefx.data.importers.arrays import from_arrays, from_npz
from cablefx.data.importers.csvfile import from_csv

__all__ = [
    "BagAlignment",
    "RosTopics",
    "align",
    "from_arrays",
    "from_csv",
    "from_npz",
    "from_rosbag",
]


def __getattr__(name: str) -> Any:
    # The bag importer imports rosbags only when a bag is read, but its module is light too;
    # loading it lazily keeps `import cablefx.data.importers` free of it all the same.
    if name in ("from_rosbag", "RosTopics", "BagAlignment", "UR_JOINTS"):
        from cablefx.data.importers import rosbag

        return getattr(rosbag, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
