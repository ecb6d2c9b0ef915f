"""Plain-NumPy model of the arm: kinematics and dynamics from ``config.robot``, the wrist
payload and the cable's wrench from the wrist, and the robot interface (docs/robot_loop.md)."""

from .dynamics import (
    DynamicsTerms,
    clamp_jacobian,
    coriolis_torque,
    dynamics_terms,
    forward_dynamics,
    gravity_torque,
    inverse_dynamics,
    jacobian_transpose_wrench,
    kinetic_energy,
    mass_matrix,
    potential_energy,
)
from .interface import (
    RobotError,
    RobotInterface,
    RobotState,
    available_robots,
    make_robot,
    register_robot,
)
from .kinematics import (
    clamp_pose,
    dh_batch,
    fk_batch,
    fk_frames,
    ik_branch_batch,
    ik_position,
    jacobian,
)
from .payload import (
    PayloadFit,
    PayloadParams,
    cable_wrench_from_wrist,
    calibrate_payload,
    calibration_poses,
    identify_payload,
)

__all__ = [
    "PayloadFit",
    "PayloadParams",
    "RobotError",
    "RobotInterface",
    "RobotState",
    "available_robots",
    "cable_wrench_from_wrist",
    "calibrate_payload",
    "calibration_poses",
    "identify_payload",
    "make_robot",
    "register_robot",
    "DynamicsTerms",
    "clamp_jacobian",
    "clamp_pose",
    "coriolis_torque",
    "dh_batch",
    "fk_batch",
    "dynamics_terms",
    "fk_frames",
    "forward_dynamics",
    "gravity_torque",
    "ik_branch_batch",
    "ik_position",
    "inverse_dynamics",
    "jacobian",
    "jacobian_transpose_wrench",
    "kinetic_energy",
    "mass_matrix",
    "potential_energy",
]
