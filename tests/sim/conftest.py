import numpy as np
import pytest


def clamp_pose(position, x_axis, y_hint=(0.0, 1.0, 0.0)):
    """A 4x4 clamp pose at ``position`` whose +x axis (the cable's way out) is ``x_axis``."""
    x = np.asarray(x_axis, float)
    x /= np.linalg.norm(x)
    h = np.asarray(y_hint, float)
    if abs(h @ x) > 0.9:
        h = np.array([1.0, 0.0, 0.0])
    z = np.cross(x, h)
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    t = np.eye(4)
    t[:3, :3] = np.stack([x, y, z], axis=1)
    t[:3, 3] = position
    return t


@pytest.fixture
def pose():
    return clamp_pose
