"""MuJoCo simulation: the scene, the static solver, trajectories (motion families) and episodes.

Importing this package does not import MuJoCo; the names below load it when first used.
"""

from __future__ import annotations

from cablefx.lazy import lazy_getattr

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


__getattr__ = lazy_getattr(__name__, _LAZY)


__all__ = sorted(_LAZY)
