"""Plain-NumPy rigid-body model of the arm: kinematics (and dynamics) from ``config.robot``."""

from .kinematics import clamp_pose, fk_frames, ik_position, jacobian

__all__ = ["clamp_pose", "fk_frames", "ik_position", "jacobian"]
