"""Data sets: the on-disk format, generation and loading.

``cablefx.data.generate.generate`` writes a data set, :func:`load_dataset` reads one. The
generator is deliberately not re-exported here, so that ``cablefx.data.generate`` stays the
module. See ``docs/data_format.md`` for the layout.
"""

from cablefx.data.format import SCHEMA_VERSION
from cablefx.data.load import Dataset, derive_velocities, load_dataset, split_episodes

__all__ = ["SCHEMA_VERSION", "Dataset", "derive_velocities", "load_dataset", "split_episodes"]
