import pytest

from cablefx.sim.static import clamp_frame

# The library's helper, under the name these tests have always used.
clamp_pose = clamp_frame


@pytest.fixture
def pose():
    return clamp_pose
