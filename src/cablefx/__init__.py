"""cablefx: learn the wrench a heavy cable exerts on the robot that handles it, and use it.

Heavy submodules (MuJoCo, torch) are imported only when their names are first used.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "CableSpec": "cablefx.config",
    "CableEffectEstimator": "cablefx.estimator",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cablefx' has no attribute {name!r}")


__all__ = ["CableEffectEstimator", "CableSpec", "__version__"]
