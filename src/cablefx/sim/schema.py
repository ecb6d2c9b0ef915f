"""What one recorded episode holds: feature names, per-frame shapes and units.

The data layer writes exactly these arrays (one row per recorded frame) and describes them in
``meta/info.json``. ``N`` stands for the number of cable nodes (``n_segments + 1``), ``M`` for
the number of camera-measured feature points (marker cubes) of a ``simulate --camera`` data set.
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


# Optional columns of a data set recorded with the camera (``cablefx simulate --camera``). Each
# record holds the latest camera frame whose exposure ended at or before the record's time.
CAMERA_FEATURES: dict[str, tuple[tuple[Any, ...], str, str]] = {
    "camera_time": (
        (),
        "s",
        "mid-exposure time of the camera frame reported at this record (on the 'time' clock); "
        "NaN before the first frame",
    ),
    "camera_pos": (
        ("M", 3),
        "m",
        "camera-measured marker-cube centres (feature points), world frame; NaN = not detected",
    ),
    "camera_true_pos": (
        ("M", 3),
        "m",
        "true cube centres of that frame, averaged over its exposure sub-frames, world frame",
    ),
}


def frame_shape(name: str, n_nodes: int, n_points: int | None = None) -> tuple[int, ...]:
    """Concrete per-frame shape of feature ``name`` for a cable with ``n_nodes`` nodes (and
    ``n_points`` camera-measured points for the camera columns)."""
    shape, _, _ = FEATURES[name] if name in FEATURES else CAMERA_FEATURES[name]
    if "M" in shape and n_points is None:
        raise ValueError(f"feature {name!r} needs the number of camera points")
    return tuple(n_nodes if s == "N" else n_points if s == "M" else s for s in shape)


@dataclass
class EpisodeResult:
    """One simulated episode.

    Attributes
    ----------
    arrays : dict of str to ndarray
        Every key of ``FEATURES``, each shaped (T, *frame_shape), float64 (time (T,)); with the
        camera also every key of ``CAMERA_FEATURES``.
    meta : dict
        JSON-ready facts about the episode: index, seed, mean clamp speed (m/s), fixture pose,
        duration (s), number of frames, wall time (s), physics steps.
    """

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def validate(self, n_nodes: int) -> None:
        """Raise ValueError when an array is missing, misshaped or not finite (the camera
        columns, when present, may hold NaN: points not detected)."""
        t = len(self.arrays["time"])
        cams = [k for k in CAMERA_FEATURES if k in self.arrays]
        if cams and len(cams) != len(CAMERA_FEATURES):
            raise ValueError(f"episode has only some camera columns: {cams}")
        if cams:
            m = self.arrays["camera_pos"].shape[1] if self.arrays["camera_pos"].ndim == 3 else -1
            for name in cams:
                want = (t, *frame_shape(name, n_nodes, m))
                if self.arrays[name].shape != want:
                    raise ValueError(
                        f"feature {name!r} has shape {self.arrays[name].shape}, expected {want}"
                    )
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
