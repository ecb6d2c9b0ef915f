"""Rendering on a headless machine with no MUJOCO_GL set (the reproduce camera stage once
failed exactly so: MuJoCo picked GLFW, which needs a display)."""

import os
import subprocess
import sys

SCRIPT = """
import numpy as np
import cablefx.sim.camera as cam
from cablefx.config import CableSpec
from cablefx.perception import CameraSpec, MarkerCubes, look_at
from cablefx.sim.config import SimSettings
from cablefx.sim.scene import Scene
spec = CameraSpec.from_fovy(64, 48, 45.0, look_at([0.2, -0.75, 0.1], [0.2, 0.0, 0.0]))
scene = Scene(CableSpec(), SimSettings(n_subchains=5), None, markers=MarkerCubes(nodes=(5,)),
              camera=spec)
img = cam.SceneCamera(scene, shadows=False, samples=0).render()
assert img.shape == (48, 64, 3) and img.dtype == np.uint8, img.shape
print("rendered", img.mean())
"""


def _env(**extra):
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("MUJOCO_GL", "DISPLAY", "PYOPENGL_PLATFORM")
    }
    env.update(extra)
    return env


def test_renders_without_mujoco_gl_or_display():
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], env=_env(), capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "rendered" in out.stdout


def test_a_backend_that_cannot_render_gets_a_clear_error():
    # GLFW without a display cannot make a context: the error must say what to set.
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        env=_env(MUJOCO_GL="glfw"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode != 0
    assert "MUJOCO_GL=egl" in out.stderr
