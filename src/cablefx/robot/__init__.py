"""Plain-NumPy rigid-body model of the arm: kinematics and dynamics from ``config.robot``."""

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
from .kinematics import (
    clamp_pose,
    dh_batch,
    fk_batch,
    fk_frames,
    ik_branch_batch,
    ik_position,
    jacobian,
)

__all__ = [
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
