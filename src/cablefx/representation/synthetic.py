"""Smooth synthetic cables for tests and benchmarks, so this package can be checked without the
simulator. The shapes are inextensible (nodes are equally spaced in arc length); the wrench is a
made-up function of the nodes near the gripper, not physics.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import cumulative_trapezoid


def bent_cable(
    length: float = 1.1,
    n_nodes: int = 51,
    bend: float = 0.9,
    twist: float = 0.3,
    phase: float = 0.0,
    origin: np.ndarray | None = None,
) -> np.ndarray:
    """Nodes of a sine-bent cable of exact arc length, gripper at node 0.

    The tangent's elevation is ``bend sin(2 pi s / L + phase) - 0.4`` and its azimuth
    ``twist cos(pi s / L)``, both in rad, s the arc length.

    Parameters
    ----------
    length : float
        Cable length, m.
    n_nodes : int
        Nodes, equally spaced in arc length.
    bend, twist, phase : float
        Shape parameters, rad.
    origin : ndarray, shape (3,), optional
        Position of node 0, m.

    Returns
    -------
    ndarray, shape (n_nodes, 3)
        Node positions, m.
    """
    fine = 40 * (n_nodes - 1)
    s = np.linspace(0.0, length, fine + 1)
    th = bend * np.sin(2 * np.pi * s / length + phase) - 0.4
    ph = twist * np.cos(np.pi * s / length)
    d = np.stack([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), np.sin(th)], axis=-1)
    x = cumulative_trapezoid(d, s, axis=0, initial=0)[::40]
    return x + (np.zeros(3) if origin is None else np.asarray(origin, dtype=float))


def manipulation_data(
    n_samples: int = 20_000,
    n_nodes: int = 51,
    length: float = 1.1,
    dt: float = 0.01,
    decay: float = 0.2,
    focus: str = "gripper",
    jitter: float = 0.005,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A synthetic "manipulation episode": moving cable shapes and a wrench that depends on them.

    The wrench is ``F = 40 sum_j a_j (p_j - p_0) + 2 sum_j a_j v_j`` and
    ``T = 0.5 (sum_j a_j (p_j - p_0)) x g + 0.1 sum_j a_j v_j``, with
    ``a_j = exp(-s_j / decay)``: nodes near the gripper matter most, as the
    diminishing-rigidity argument of the paper says
    (``focus="clamp"`` measures s from the clamp instead, to test the other half). Each node also
    gets its own slowly varying random offset of about ``jitter`` m, so that nodes are not all
    functions of the same four shape parameters and PLSR can tell them apart.

    Returns
    -------
    positions, velocities : ndarray, shape (n_samples, n_nodes, 3)
        m and m/s.
    wrench : ndarray, shape (n_samples, 6)
        N and N·m.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n_samples) * dt
    s = np.linspace(0.0, length, n_nodes)
    freq = rng.uniform(0.05, 0.4, size=4)
    bend = 0.9 + 0.4 * np.sin(2 * np.pi * freq[0] * t)
    twist = 0.3 + 0.3 * np.sin(2 * np.pi * freq[1] * t + 1.0)
    phase = 0.5 * np.sin(2 * np.pi * freq[2] * t + 2.0)
    # Per-sample tangent angles, vectorised over time: (T, nodes).
    th = bend[:, None] * np.sin(2 * np.pi * s / length + phase[:, None]) - 0.4
    ph = twist[:, None] * np.cos(np.pi * s / length)
    d = np.stack([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), np.sin(th)], axis=-1)
    pos = cumulative_trapezoid(d, s, axis=1, initial=0)
    pos += 0.2 * np.sin(2 * np.pi * freq[3] * t)[:, None, None] * np.array([1.0, 0.5, 0.0])
    # Independent per-node wiggle: white noise smoothed over ~0.5 s, rescaled to ``jitter``.
    kernel = np.hanning(int(0.5 / dt) + 1)
    noise = rng.normal(size=(n_samples + kernel.size - 1, n_nodes, 3))
    wiggle = np.apply_along_axis(np.convolve, 0, noise, kernel / kernel.sum(), mode="valid")
    pos += jitter * wiggle / wiggle.std()
    vel = np.gradient(pos, dt, axis=0)
    dist = s if focus == "gripper" else length - s
    a = np.exp(-dist / decay)[None, :, None]
    rel = pos - pos[:, :1]
    force = 40 * (a * rel).sum(axis=1) + 2 * (a * vel).sum(axis=1)
    torque = np.cross((a * rel).sum(axis=1), [0.0, 0.0, -9.81]) * 0.5 + 0.1 * (a * vel).sum(axis=1)
    wrench = np.concatenate([force, torque], axis=1)
    wrench += rng.normal(scale=0.02 * wrench.std(axis=0), size=wrench.shape)
    return pos, vel, wrench
