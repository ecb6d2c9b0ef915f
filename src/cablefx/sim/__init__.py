"""MuJoCo simulation: the scene, the static solver, trajectories (motion families) and episodes.

Importing this package does not import MuJoCo; the names below load it when first used.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "static_wrench": "cablefx.sim.static",
    "clamp_frame": "cablefx.sim.static",
    "StaticSolution": "cablefx.sim.static",
    "Scene": "cablefx.sim.scene",
    "run_episode": "cablefx.sim.episode",
    "SimConfig": "cablefx.sim.config",
    "get_preset": "cablefx.sim.config",
    "Trajectory": "cablefx.sim.motions",
    "register_trajectory": "cablefx.sim.motions",
    "get_trajectory": "cablefx.sim.motions",
    "timed_reference": "cablefx.sim.motions",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cablefx.sim' has no attribute {name!r}")


__all__ = sorted(_LAZY)
