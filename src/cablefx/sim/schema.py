"""What one recorded episode holds: feature names, per-frame shapes and units.

The data layer writes exactly these arrays (one row per recorded frame) and describes them in
``meta/info.json``. ``N`` stands for the number of cable nodes (``n_segments + 1``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

# name -> (per-frame shape, with "N" for the node count; unit; description)
FEATURES: dict[str, tuple[tuple[Any, ...], str, str]] = {
    "time": ((), "s", "time since recording started"),
    "node_pos": (
        ("N", 3),
        "m",
        "cable node positions, world frame; node 0 is in the gripper clamp",
    ),
    "node_vel": (("N", 3), "m/s", "cable node velocities, world frame"),
    "wrench": (
        (6,),
        "N, N·m",
        "cable wrench on the gripper clamp [F; T], world frame, T about the clamp origin",
    ),
    "fixture_wrench": (
        (6,),
        "N, N·m",
        "cable wrench on the ground fixture [F; T], world frame, T about its clamp origin",
    ),
    "wrist_wrench": (
        (6,),
        "N, N·m",
        "wrist F/T sensor (gripper + cable) [F; T], world frame, T about the flange",
    ),
    "clamp_pos": ((3,), "m", "gripper clamp origin, world frame"),
    "clamp_quat": ((4,), "1", "gripper clamp orientation, world frame, quaternion w x y z"),
    "clamp_twist": ((6,), "m/s, rad/s", "gripper clamp twist [v; omega], world frame"),
    "q": ((6,), "rad", "joint positions"),
    "qd": ((6,), "rad/s", "joint velocities"),
    "tau": ((6,), "N·m", "joint actuator torques"),
    "q_ref": ((6,), "rad", "reference joint positions"),
}


def frame_shape(name: str, n_nodes: int) -> tuple[int, ...]:
    """Concrete per-frame shape of feature ``name`` for a cable with ``n_nodes`` nodes."""
    shape, _, _ = FEATURES[name]
    return tuple(n_nodes if s == "N" else s for s in shape)


@dataclass
class EpisodeResult:
    """One simulated episode.

    Attributes
    ----------
    arrays : dict of str to ndarray
        Every key of ``FEATURES``, each shaped (T, *frame_shape), float64 (time (T,)).
    meta : dict
        JSON-ready facts about the episode: index, seed, mean clamp speed (m/s), fixture pose,
        duration (s), number of frames, wall time (s), physics steps.
    """

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def validate(self, n_nodes: int) -> None:
        """Raise ValueError when an array is missing, misshaped or not finite."""
        t = len(self.arrays["time"])
        for name in FEATURES:
            if name not in self.arrays:
                raise ValueError(f"episode lacks feature {name!r}")
            a = self.arrays[name]
            if a.shape != (t, *frame_shape(name, n_nodes)):
                raise ValueError(
                    f"feature {name!r} has shape {a.shape}, "
                    f"expected {(t, *frame_shape(name, n_nodes))}"
                )
            if not np.all(np.isfinite(a)):
                raise ValueError(f"feature {name!r} holds non-finite values")
