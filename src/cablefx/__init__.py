"""cablefx: learn the wrench a heavy cable exerts on the robot that handles it, and use it.

Heavy submodules (MuJoCo, torch) are imported only when their names are first used.
"""

from __future__ import annotations

import os
import sys

from cablefx.lazy import lazy_getattr

# MuJoCo chooses its OpenGL backend once, when it is imported. Its default (GLFW) needs a
# display, so on a headless Linux machine the camera could not render at all (nor in the
# worker processes, which inherit this environment); EGL renders off-screen, on the CPU too.
# Only a default: a MUJOCO_GL the user set, or a display, wins.
if (
    sys.platform.startswith("linux")
    and not os.environ.get("DISPLAY")
    and "mujoco" not in sys.modules
):
    os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"

_LAZY = {
    "CableSpec": "cablefx.config",
    "CableEffectEstimator": "cablefx.estimator",
}


__getattr__ = lazy_getattr(__name__, _LAZY)


__all__ = ["CableEffectEstimator", "CableSpec", "__version__"]
