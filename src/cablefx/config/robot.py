"""UR5e parameters from Universal Robots' published DH page.

Kinematics (a, d, alpha), link masses and centres of mass are the published values. Universal
Robots does not publish inertias: each link's inertia here is that of a solid cylinder of the
link's mass with the radius and length listed in ``LINK_SHAPES`` (see ``docs/robot.md``).
Both the MuJoCo model and the controllers' nominal model are built from this one module.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# Standard DH: T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
DH_A = np.array([0.0, -0.425, -0.3922, 0.0, 0.0, 0.0])
DH_D = np.array([0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996])
DH_ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])
LINK_MASS = np.array([3.761, 8.058, 2.846, 1.37, 1.3, 0.365])
# Centre of mass of link i, in DH frame i, m (published).
LINK_COM = np.array(
    [
        [0.0, -0.02561, 0.00193],
        [0.2125, 0.0, 0.11336],
        [0.15, 0.0, 0.0265],
        [0.0, -0.0018, 0.01634],
        [0.0, 0.0018, 0.01634],
        [0.0, 0.0, -0.001159],
    ]
)
# Cylinder used for each link's inertia: (axis in DH frame i, radius m, length m).
LINK_SHAPES = (
    ("y", 0.060, 0.150),
    ("x", 0.060, 0.425),
    ("x", 0.045, 0.392),
    ("y", 0.045, 0.120),
    ("y", 0.045, 0.120),
    ("z", 0.0375, 0.050),
)
TORQUE_LIMIT = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])  # N·m
VELOCITY_LIMIT = np.full(6, np.pi)  # rad/s (180 deg/s)
RATED_PAYLOAD = 5.0  # kg


def cylinder_inertia(mass: float, axis: str, radius: float, length: float) -> np.ndarray:
    """Inertia (3, 3) of a solid cylinder about its centre, kg·m², axis one of 'x', 'y', 'z'."""
    i_ax = 0.5 * mass * radius**2
    i_perp = mass * (3 * radius**2 + length**2) / 12.0
    diag = np.full(3, i_perp)
    diag["xyz".index(axis)] = i_ax
    return np.diag(diag)


def _default_inertias() -> np.ndarray:
    return np.stack(
        [cylinder_inertia(m, *shape) for m, shape in zip(LINK_MASS, LINK_SHAPES, strict=True)]
    )


@dataclass(frozen=True)
class GripperSpec:
    """A parallel gripper on the flange (a Robotiq Hand-E class device).

    Parameters
    ----------
    mass : float
        kg, including the F/T sensor adapter.
    com : tuple
        Centre of mass in the flange frame, m.
    tcp : tuple
        Clamp origin (where node 0 of the cable sits) in the flange frame, m. The cable leaves
        the clamp along the flange +z axis, which is the clamp frame's +x axis.
    """

    mass: float = 0.9
    com: tuple[float, float, float] = (0.0, 0.0, 0.06)
    size: tuple[float, float, float] = (0.04, 0.04, 0.06)  # half sizes of its box, m
    tcp: tuple[float, float, float] = (0.0, 0.0, 0.15)

    def inertia(self) -> np.ndarray:
        """Inertia of the box (3, 3), kg·m², about its COM."""
        a, b, c = (2 * s for s in self.size)
        m = self.mass
        return np.diag(
            [m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12]
        )


@dataclass(frozen=True, eq=False)
class RobotSpec:
    """Rigid-body description of a 6-axis arm in standard DH form (UR5e by default)."""

    a: np.ndarray = field(default_factory=lambda: DH_A.copy())
    d: np.ndarray = field(default_factory=lambda: DH_D.copy())
    alpha: np.ndarray = field(default_factory=lambda: DH_ALPHA.copy())
    mass: np.ndarray = field(default_factory=lambda: LINK_MASS.copy())
    com: np.ndarray = field(default_factory=lambda: LINK_COM.copy())
    inertia: np.ndarray = field(default_factory=_default_inertias)
    torque_limit: np.ndarray = field(default_factory=lambda: TORQUE_LIMIT.copy())
    velocity_limit: np.ndarray = field(default_factory=lambda: VELOCITY_LIMIT.copy())
    gripper: GripperSpec = field(default_factory=GripperSpec)
    # Rotor inertia seen at each joint (kg·m²): harmonic-drive motors reflect a few hundredths.
    armature: np.ndarray = field(
        default_factory=lambda: np.array([0.1, 0.1, 0.1, 0.02, 0.02, 0.02])
    )
    joint_damping: np.ndarray = field(default_factory=lambda: np.full(6, 0.5))  # N·m·s/rad


UR5E = RobotSpec()
