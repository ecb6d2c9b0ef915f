"""Length scaling, Eq. (5) and the text after it: reuse a model trained on a cable of length L0 for
a cable of length L1 = lam * L0 of the same cross-section and material.

Features of the L1 cable are mapped onto the L0 model's input (positions / lam about the clamp,
velocities / lam**beta), and the model's wrench is mapped back (force * lam, torque * lam**2).
``docs/length_scaling.md`` derives the exponents and says where the rule breaks: bending and
twisting stiffness do not scale like weight.
"""

from __future__ import annotations

import numpy as np

from cablefx.config.errors import DataError

from ._checks import as_points, check_positive

#: Froude scaling (t ~ sqrt(lam)): the one under which gravity and inertia scale alike.
FROUDE_VELOCITY_EXPONENT = 0.5
#: The paper's literal reading, "proportionate features lam p_i and lam v_i".
PAPER_VELOCITY_EXPONENT = 1.0


def _lam(lam: float) -> float:
    return check_positive("lam (length ratio L1 / L0)", lam)


def _wrench(name: str, wrench: np.ndarray) -> np.ndarray:
    w = np.asarray(wrench, dtype=float)
    if w.ndim < 1 or w.shape[-1] != 6:
        raise DataError(
            f"{name} must be shaped (..., 6) as [Fx, Fy, Fz, Tx, Ty, Tz], got {w.shape}"
        )
    return w


def features_to_reference(
    positions: np.ndarray,
    velocities: np.ndarray,
    lam: float,
    origin: np.ndarray | None = None,
    velocity_exponent: float = FROUDE_VELOCITY_EXPONENT,
) -> tuple[np.ndarray, np.ndarray]:
    """Map the state of the L1 = lam L0 cable onto the L0 model's input.

    Parameters
    ----------
    positions, velocities : ndarray, shape (..., m, 3)
        Feature points of the L1 cable, m and m/s, configured with the same pattern (same node
        fractions along the cable) as the L0 model.
    lam : float
        Length ratio L1 / L0.
    origin : ndarray, shape (3,), optional
        Centre of the similarity, m: the fixed clamp (what the poses were scaled about). Only OF
        depends on it; RF, FM and EFM are translation-invariant. Default: the world origin.
    velocity_exponent : float
        beta in ``v0 = v1 / lam**beta``; 0.5 (default, Froude time scaling) or 1.0 for the paper's
        literal ``lam v``.

    Returns
    -------
    positions, velocities : ndarray, shape (..., m, 3)
        The equivalent L0 state, m and m/s.
    """
    lam = _lam(lam)
    p = as_points("positions", positions)
    v = as_points("velocities", velocities)
    if p.shape != v.shape:
        raise DataError(f"positions {p.shape} and velocities {v.shape} must have the same shape")
    o = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
    if o.shape != (3,):
        raise DataError(f"origin must be a point (3,), got shape {o.shape}")
    return o + (p - o) / lam, v / lam**velocity_exponent


def wrench_from_reference(
    wrench: np.ndarray,
    lam: float,
    force_exponent: float = 1.0,
    torque_exponent: float = 2.0,
    lever: np.ndarray | None = None,
) -> np.ndarray:
    """Rescale the L0 model's wrench to the L1 = lam L0 cable.

    Parameters
    ----------
    wrench : ndarray, shape (..., 6)
        ``[F, T]`` predicted by the L0 model for the mapped state, N and N·m (the physical wrench,
        not the network's ``[F, a T]`` output).
    lam : float
        Length ratio L1 / L0.
    force_exponent, torque_exponent : float
        ``F1 = lam**force_exponent F0`` (default 1: weight ~ lam) and
        ``T1 = lam**torque_exponent T0`` (default 2: force times a lever arm ~ lam) for torques
        about the point where the cable is attached to the gripper.
    lever : ndarray, shape (3,), optional
        Vector from the torque reference point (e.g. the F/T sensor) to the cable's attachment
        point, m, in the wrench's frame. That offset belongs to the gripper, which is not scaled,
        so its part ``lever x F`` of the torque scales like the force; it is taken out before
        scaling and put back after. None (default): torques are about the attachment point.

    Returns
    -------
    ndarray, shape (..., 6)
        Wrench on the L1 cable's gripper, N and N·m.
    """
    lam = _lam(lam)
    w = _wrench("wrench", wrench).copy()
    r = np.zeros(3) if lever is None else np.asarray(lever, dtype=float)
    if r.shape != (3,):
        raise DataError(f"lever must be a vector (3,), got shape {r.shape}")
    torque_at_cable = w[..., 3:] - np.cross(r, w[..., :3])
    w[..., :3] *= lam**force_exponent
    w[..., 3:] = lam**torque_exponent * torque_at_cable + np.cross(r, w[..., :3])
    return w


def wrench_to_reference(
    wrench: np.ndarray,
    lam: float,
    force_exponent: float = 1.0,
    torque_exponent: float = 2.0,
    lever: np.ndarray | None = None,
) -> np.ndarray:
    """Inverse of :func:`wrench_from_reference`: an L1 wrench expressed at the L0 scale."""
    return wrench_from_reference(wrench, 1.0 / _lam(lam), force_exponent, torque_exponent, lever)


def time_scale(lam: float, velocity_exponent: float = FROUDE_VELOCITY_EXPONENT) -> float:
    """Ratio t1 / t0 of corresponding times: ``lam**(1 - beta)`` (sqrt(lam) for Froude).

    Use it to scale ``dt`` (and the EFM history spacing) when replaying an L0 trajectory on L1.
    """
    return _lam(lam) ** (1.0 - velocity_exponent)


def bending_number(bend_stiffness: float, mass: float, length: float, g: float = 9.81) -> float:
    """Ratio of bending to gravity moments, ``EI / (w L^3)`` with ``w = mass g / length``.

    Two cables are similar (the scaling rule is exact for them, statically) only when this number
    is the same; for the same cross-section it falls as ``1 / lam**3``. It is the cube of the
    bending length over L, ``(EI / w)**(1/3) / L``, so small values are needed before bending stops
    mattering: measured with the static solver (docs/length_scaling.md), forces follow the rule
    within ~1 % only near B ~ 2e-4 (B ~ 0.01 still gives 16-100 %), and clamp torques, which are
    elastic moments, do not follow ``lam**2`` at any B unless EI scales with ``lam**3``.

    Parameters
    ----------
    bend_stiffness : float
        EI, N·m².
    mass : float
        Cable mass, kg.
    length : float
        Cable length, m.
    g : float
        Gravity, m/s².

    Returns
    -------
    float
        Dimensionless.
    """
    ei = check_positive("bend_stiffness EI (N·m²)", bend_stiffness, allow_zero=True)
    w = check_positive("mass (kg)", mass) * check_positive("g (m/s²)", g) / length
    return ei / (w * check_positive("length (m)", length) ** 3)
