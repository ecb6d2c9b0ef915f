"""Rigid-body dynamics of the arm in plain NumPy, from the standard-DH parameters.

Equation of motion (joint space, all quantities in SI units)::

    (M_rb(q) + diag(armature)) qdd + C(q, qd) qd + g(q) + B qd = tau + J(q)^T w_ext

``w_ext`` (6,) is a wrench ``[F (N); T (N·m)]`` acting ON the clamp, expressed in the base
frame with the torque taken about the clamp origin; ``J`` is the geometric clamp Jacobian of
:func:`cablefx.robot.kinematics.jacobian`.  The heavy cable is such a load: if ``w_cable`` is
the wrench the cable exerts on the gripper, the joint torque that cancels it is

    tau_fw = -J(q)^T w_cable = -jacobian_transpose_wrench(q, w_cable).

Two independent implementations are provided and cross-checked in the tests:

* :func:`inverse_dynamics` is the classical recursive Newton-Euler algorithm (a loop over the
  links), general in gravity and external wrench;
* :func:`dynamics_terms` (and :func:`mass_matrix`, :func:`gravity_torque`,
  :func:`coriolis_torque` built on it) evaluates the same physics in "Jacobian-transpose" form,
  ``tau = sum_i Jv_i^T F_i + Jw_i^T N_i``, vectorized over the links.  This is what the 1 kHz
  controllers call: one call returns M, the bias terms and the clamp Jacobian.

The gripper is lumped into link 6 (its mass, COM and inertia are in the flange frame, which is
DH frame 6).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.config.robot import UR5E, RobotSpec

from .kinematics import flange_to_clamp

GRAVITY = np.array([0.0, 0.0, -9.81])  # m/s², base frame
_LOWER_T = np.tril(np.ones((6, 6)))[:, None, :]  # [link i, 1, joint j]: joint j moves link i
# _skew(a) = a @ _SKEW reshaped to (..., 3, 3): the cross-product matrix [a]x.
_SKEW = np.zeros((3, 9))
_SKEW[2, 1], _SKEW[1, 2], _SKEW[2, 3], _SKEW[0, 5], _SKEW[1, 6], _SKEW[0, 7] = -1, 1, 1, -1, -1, 1


@dataclass(frozen=True)
class _Model:
    """Per-robot constants derived once from a :class:`RobotSpec`."""

    a: np.ndarray
    d: np.ndarray
    ca: np.ndarray
    sa: np.ndarray
    mass: np.ndarray  # (6,) kg, link 6 includes the gripper
    com: np.ndarray  # (6, 3) m, COM of link i in DH frame i
    inertia: np.ndarray  # (6, 3, 3) kg·m² about the COM, DH frame i
    armature: np.ndarray  # (6,)
    damping: np.ndarray  # (6,)
    tcp: np.ndarray  # (3,) clamp origin in the flange frame
    template: np.ndarray  # (6, 4, 4) constant rows of the DH transforms
    armature_diag: np.ndarray  # (6, 6)
    weight36: np.ndarray  # (36,) per-link [-m g; 0] under the default gravity
    outboard_mass: np.ndarray  # (6,) mass of links j..6, kg


def _lump_gripper(robot: RobotSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masses, COMs and inertias with the gripper rigidly merged into link 6."""
    mass = np.asarray(robot.mass, float).copy()
    com = np.asarray(robot.com, float).copy()
    inertia = np.asarray(robot.inertia, float).copy()
    g = robot.gripper
    m6, mg = mass[5], float(g.mass)
    c6, cg = com[5], np.asarray(g.com, float)
    m = m6 + mg
    c = (m6 * c6 + mg * cg) / m

    def shift(mass_: float, r: np.ndarray) -> np.ndarray:
        # Parallel-axis (Steiner) term for moving an inertia by r away from its COM.
        return mass_ * (r @ r * np.eye(3) - np.outer(r, r))

    inertia[5] = inertia[5] + shift(m6, c6 - c) + g.inertia() + shift(mg, cg - c)
    mass[5], com[5] = m, c
    return mass, com, inertia


def _build(robot: RobotSpec) -> _Model:
    mass, com, inertia = _lump_gripper(robot)
    alpha = np.asarray(robot.alpha, float)
    template = np.zeros((6, 4, 4))
    template[:, 2, 1] = np.sin(alpha)
    template[:, 2, 2] = np.cos(alpha)
    template[:, 2, 3] = np.asarray(robot.d, float)
    template[:, 3, 3] = 1.0
    return _Model(
        a=np.asarray(robot.a, float),
        d=np.asarray(robot.d, float),
        ca=np.cos(alpha),
        sa=np.sin(alpha),
        mass=mass,
        com=com,
        inertia=inertia,
        armature=np.asarray(robot.armature, float),
        damping=np.asarray(robot.joint_damping, float),
        tcp=flange_to_clamp(robot)[:3, 3].copy(),
        template=template,
        armature_diag=np.diag(np.asarray(robot.armature, float)),
        weight36=np.hstack([mass[:, None] * -GRAVITY, np.zeros((6, 3))]).reshape(36),
        outboard_mass=mass[::-1].cumsum()[::-1].copy(),
    )


_CACHE: dict[int, tuple[RobotSpec, _Model]] = {}


def _model(robot: RobotSpec) -> _Model:
    # RobotSpec holds arrays, so it is not hashable; key on identity and keep the spec alive
    # in the cache so an id cannot be reused by another object.
    hit = _CACHE.get(id(robot))
    if hit is not None and hit[0] is robot:
        return hit[1]
    model = _build(robot)
    _CACHE[id(robot)] = (robot, model)
    return model


def _vec6(x: np.ndarray, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.shape != (6,):
        raise ConfigError(f"{name} must have shape (6,), got {x.shape}")
    if not np.isfinite(x).all():
        raise ConfigError(f"{name} contains NaN or inf: {x}")
    return x


def _frames(q: np.ndarray, m: _Model) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (7, 3, 3) and origins (7, 3) of DH frames 0..6 in the base frame."""
    ct, st = np.cos(q), np.sin(q)
    local = m.template.copy()  # rows 3 and 4 of a DH transform do not depend on q
    local[:, :2, :] = np.array(
        [ct, -st * m.ca, st * m.sa, m.a * ct, st, ct * m.ca, -ct * m.sa, m.a * st]
    ).T.reshape(6, 2, 4)
    world = np.empty((7, 4, 4))
    world[0] = np.eye(4)
    for i in range(6):
        np.matmul(world[i], local[i], out=world[i + 1])
    return world[:, :3, :3], world[:, :3, 3]


def _skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrices (..., 3, 3) of vectors (..., 3)."""
    return (a @ _SKEW).reshape(a.shape[:-1] + (3, 3))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross costs ~25 µs per call on small arrays here; this is the same formula.
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


class DynamicsTerms(NamedTuple):
    """Everything a model-based controller needs at one instant.

    Attributes
    ----------
    mass : ndarray, shape (6, 6)
        Joint-space inertia including rotor armature, kg·m².
    coriolis : ndarray, shape (6,)
        C(q, qd)·qd, N·m.
    gravity : ndarray, shape (6,)
        g(q): torque that holds the arm still against gravity, N·m.
    damping : ndarray, shape (6,)
        Viscous joint friction B·qd, N·m.
    jacobian : ndarray, shape (6, 6)
        Geometric clamp Jacobian in the base frame, rows [v (m/s); omega (rad/s)].
    """

    mass: np.ndarray
    coriolis: np.ndarray
    gravity: np.ndarray
    damping: np.ndarray
    jacobian: np.ndarray

    @property
    def bias(self) -> np.ndarray:
        """C·qd + g + B·qd (6,), N·m."""
        return self.coriolis + self.gravity + self.damping


def dynamics_terms(
    q: np.ndarray,
    qd: np.ndarray | None = None,
    robot: RobotSpec = UR5E,
    gravity: np.ndarray = GRAVITY,
    check: bool = True,
) -> DynamicsTerms:
    """M(q), C(q, qd)·qd, g(q), B·qd and the clamp Jacobian in one vectorized pass.

    Parameters
    ----------
    q, qd : ndarray, shape (6,)
        Joint angles (rad) and velocities (rad/s); ``qd=None`` means zero.
    robot : RobotSpec
        Arm description; the gripper is lumped into link 6.
    gravity : ndarray, shape (3,)
        Gravitational acceleration in the base frame, m/s².
    check : bool
        Validate shapes and finiteness (the controllers validate once themselves).

    Returns
    -------
    DynamicsTerms
    """
    if check:
        q = _vec6(q, "q")
        qd = np.zeros(6) if qd is None else _vec6(qd, "qd")
    elif qd is None:
        qd = np.zeros(6)
    m = _model(robot)
    rot, org = _frames(q, m)
    z = rot[:6, :, 2]  # joint axes z_0..z_5
    o = org[:6]  # joint origins o_0..o_5
    r_link = rot[1:]  # link i+1 lives in frame i+1
    pts = np.empty((7, 3))  # link COMs, then the clamp origin, base frame
    pts[:6] = org[1:] + np.einsum("iab,ib->ia", r_link, m.com)
    pts[6] = org[6] + rot[6] @ m.tcp
    c = pts[:6]

    # z_j x (p_i - o_j) for every joint j and point p_i (link COMs, then the clamp) as one
    # matrix product: [z_j]x stacked over j, times all points, minus z_j x o_j.
    s_z = _skew(z)
    lever = (s_z.reshape(18, 3) @ pts.T).reshape(6, 3, 7)  # [joint, xyz, point]
    lever -= s_z @ o[:, :, None]
    jac_links = np.empty((6, 6, 6))  # [link, (v; w), joint]
    jac_links[:, :3] = lever[:, :, :6].transpose(2, 1, 0) * _LOWER_T
    jac_links[:, 3:] = z.T[None, :, :] * _LOWER_T
    j_flat = jac_links.reshape(36, 6)
    i_w = r_link @ m.inertia @ r_link.transpose(0, 2, 1)  # (6, 3, 3) about COMs, base frame

    # M = sum_i Jv_i^T m_i Jv_i + Jw_i^T I_i Jw_i, as one product with the links' momenta.
    momenta = np.empty((6, 6, 6))
    momenta[:, :3] = m.mass[:, None, None] * jac_links[:, :3]
    momenta[:, 3:] = i_w @ jac_links[:, 3:]
    mass = j_flat.T @ momenta.reshape(36, 6) + m.armature_diag

    if gravity is GRAVITY:
        g_torque = m.weight36 @ j_flat
    else:
        weight = np.zeros((6, 6))
        weight[:, :3] = m.mass[:, None] * -np.asarray(gravity, float)
        g_torque = weight.reshape(36) @ j_flat

    # Velocity-product accelerations (qdd = 0) propagated outward, then mapped back by J^T.
    zq = z * qd[:, None]
    w = zq.cumsum(axis=0)  # angular velocity of links 1..6
    s_w = _skew(w)
    alpha = np.zeros((6, 3))
    # Axis j is carried by link j-1, so it turns at that link's rate: d(z_j)/dt = w_{j-1} x z_j.
    alpha[1:] = (s_w[:-1] @ zq[1:, :, None])[:, :, 0].cumsum(axis=0)
    # (alpha x) + (w x)(w x): the acceleration operator of a point fixed on each link.
    acc_op = _skew(alpha) + s_w @ s_w
    arms = np.empty((2, 6, 3, 1))
    arms[0, :, :, 0] = org[1:] - org[:-1]
    arms[1, :, :, 0] = c - org[1:]
    acc = (acc_op @ arms)[..., 0]
    aw = np.empty((6, 3, 2))
    aw[:, :, 0] = alpha
    aw[:, :, 1] = w
    i_aw = i_w @ aw
    wrench = np.empty((6, 6))  # inertial wrench of each link: [m a_c; I alpha + w x I w]
    wrench[:, :3] = m.mass[:, None] * (acc[0].cumsum(axis=0) + acc[1])
    wrench[:, 3:] = i_aw[:, :, 0] + (s_w @ i_aw[:, :, 1:])[:, :, 0]
    cor = wrench.reshape(36) @ j_flat

    jac = np.empty((6, 6))
    jac[:3] = lever[:, :, 6].T
    jac[3:] = z.T
    return DynamicsTerms(mass, cor, g_torque, m.damping * qd, jac)


def mass_matrix(q: np.ndarray, robot: RobotSpec = UR5E) -> np.ndarray:
    """Joint-space inertia M(q) (6, 6), kg·m², including rotor armature on the diagonal."""
    return dynamics_terms(q, None, robot).mass


def gravity_torque(
    q: np.ndarray, robot: RobotSpec = UR5E, gravity: np.ndarray = GRAVITY, check: bool = True
) -> np.ndarray:
    """g(q) (6,), N·m: the joint torque that holds the arm still against gravity.

    Cheaper than :func:`dynamics_terms` (no Jacobians): joint j carries the first moment
    ``r_j = Σ_{i>=j} m_i (c_i - o_j)`` of the links outboard of it, so
    ``g_j = z_j · (r_j x (-gravity))``.
    """
    if check:
        q = _vec6(q, "q")
    m = _model(robot)
    rot, org = _frames(q, m)
    c = org[1:] + np.einsum("iab,ib->ia", rot[1:], m.com)
    outboard_mc = (m.mass[:, None] * c)[::-1].cumsum(axis=0)[::-1]
    r = outboard_mc - m.outboard_mass[:, None] * org[:6]
    # r x f = r^T [f]x as a row, with f = -gravity the holding force per unit mass.
    return np.einsum("ia,ia->i", rot[:6, :, 2], r @ _skew(-np.asarray(gravity, float)))


def coriolis_torque(q: np.ndarray, qd: np.ndarray, robot: RobotSpec = UR5E) -> np.ndarray:
    """C(q, qd)·qd (6,), N·m: centrifugal and Coriolis torques (no gravity, no friction)."""
    return dynamics_terms(q, qd, robot).coriolis


def clamp_jacobian(q: np.ndarray, robot: RobotSpec = UR5E) -> np.ndarray:
    """Geometric Jacobian (6, 6) of the clamp origin in the base frame (fast path)."""
    return dynamics_terms(q, None, robot).jacobian


def jacobian_transpose_wrench(
    q: np.ndarray, wrench: np.ndarray, robot: RobotSpec = UR5E
) -> np.ndarray:
    """Joint torques J(q)^T·w (6,), N·m, of a clamp wrench ``w``.

    Parameters
    ----------
    q : ndarray, shape (6,)
        Joint angles, rad.
    wrench : ndarray, shape (6,)
        ``[F (N); T (N·m)]`` in the base frame, torque about the clamp origin.

    Returns
    -------
    ndarray, shape (6,)
        The joint-space image of ``wrench``.  If ``wrench`` is what the cable exerts on the
        gripper, this is the torque the cable applies to the joints, and the feedforward that
        cancels it is its negative.
    """
    wrench = _vec6(wrench, "wrench")
    return dynamics_terms(q, None, robot).jacobian.T @ wrench


def inverse_dynamics(
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    robot: RobotSpec = UR5E,
    gravity: np.ndarray = GRAVITY,
    f_ext: np.ndarray | None = None,
    damping: bool = True,
) -> np.ndarray:
    """Joint torques (6,), N·m, that produce ``qdd`` - recursive Newton-Euler.

    Parameters
    ----------
    q, qd, qdd : ndarray, shape (6,)
        Joint angles (rad), velocities (rad/s), accelerations (rad/s²).
    robot : RobotSpec
        Arm description; gripper lumped into link 6, armature added as ``armature * qdd``.
    gravity : array_like, shape (3,)
        Gravitational acceleration in the base frame, m/s².
    f_ext : ndarray, shape (6,), optional
        Wrench ``[F; T]`` acting ON the clamp (base frame, torque about the clamp origin).
        The returned torque is what the motors must supply given that load, i.e.
        ``M qdd + C qd + g + B qd - J^T f_ext``.
    damping : bool
        Include the viscous joint damping ``B qd``.

    Returns
    -------
    ndarray, shape (6,)
    """
    q, qd, qdd = _vec6(q, "q"), _vec6(qd, "qd"), _vec6(qdd, "qdd")
    m = _model(robot)
    rot, org = _frames(q, m)
    z = rot[:6, :, 2]
    w = np.zeros(3)
    wd = np.zeros(3)
    a_o = -np.asarray(gravity, float)  # gravity as a base acceleration
    ws, wds, acs, coms = [], [], [], []
    for i in range(6):
        w_new = w + z[i] * qd[i]
        wd = wd + z[i] * qdd[i] + _cross(w, z[i]) * qd[i]
        w = w_new
        seg = org[i + 1] - org[i]
        a_o = a_o + _cross(wd, seg) + _cross(w, _cross(w, seg))
        c = org[i + 1] + rot[i + 1] @ m.com[i]
        rc = c - org[i + 1]
        acs.append(a_o + _cross(wd, rc) + _cross(w, _cross(w, rc)))
        ws.append(w)
        wds.append(wd)
        coms.append(c)

    f = np.zeros(3)  # force of link i+1 on link i ... carried outward-in
    n = np.zeros(3)  # its moment about o_{i}
    if f_ext is not None:
        f_ext = _vec6(f_ext, "f_ext")
        p = org[6] + rot[6] @ m.tcp
        # The load acts on link 6; shifting it to o_6 gives the "outboard" force and moment.
        f = -f_ext[:3]
        n = -(f_ext[3:] + _cross(p - org[6], f_ext[:3]))
    tau = np.empty(6)
    for i in range(5, -1, -1):
        i_w = rot[i + 1] @ m.inertia[i] @ rot[i + 1].T
        force = m.mass[i] * acs[i]
        moment = i_w @ wds[i] + _cross(ws[i], i_w @ ws[i])
        n = moment + _cross(coms[i] - org[i], force) + n + _cross(org[i + 1] - org[i], f)
        f = force + f
        tau[i] = z[i] @ n
    tau += m.armature * qdd
    if damping:
        tau += m.damping * qd
    return tau


def forward_dynamics(
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    robot: RobotSpec = UR5E,
    f_ext: np.ndarray | None = None,
    gravity: np.ndarray = GRAVITY,
) -> np.ndarray:
    """Joint accelerations qdd (6,), rad/s², under motor torque ``tau`` and clamp load ``f_ext``.

    ``f_ext`` has the convention of :func:`inverse_dynamics` (wrench ON the clamp).
    """
    terms = dynamics_terms(q, qd, robot, gravity=gravity)
    rhs = _vec6(tau, "tau") - terms.bias
    if f_ext is not None:
        rhs = rhs + terms.jacobian.T @ _vec6(f_ext, "f_ext")
    return np.linalg.solve(terms.mass, rhs)


def kinetic_energy(q: np.ndarray, qd: np.ndarray, robot: RobotSpec = UR5E) -> float:
    """½ qdᵀ M(q) qd, J (rotor armature included)."""
    qd = _vec6(qd, "qd")
    return 0.5 * float(qd @ mass_matrix(q, robot) @ qd)


def potential_energy(
    q: np.ndarray, robot: RobotSpec = UR5E, gravity: np.ndarray = GRAVITY
) -> float:
    """Gravitational potential energy -Σ m_i gᵀ c_i, J, relative to the base origin."""
    m = _model(robot)
    rot, org = _frames(_vec6(q, "q"), m)
    c = org[1:] + np.einsum("iab,ib->ia", rot[1:], m.com)
    return float(-(m.mass @ c) @ np.asarray(gravity, float))
