"""Han's tracking differentiator (discrete fhan) and a linear extended state observer."""

from __future__ import annotations

import numpy as np

from cablefx.config.errors import ConfigError


def fhan(x1: np.ndarray, x2: np.ndarray, r: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Han's discrete time-optimal synthesis function, elementwise.

    Parameters
    ----------
    x1, x2 : ndarray, shape (n,)
        Position error to the target (rad) and velocity (rad/s).
    r : ndarray or float
        Acceleration bound, rad/s².
    h : ndarray or float
        Filter factor (the step the synthesis assumes), s.

    Returns
    -------
    ndarray, shape (n,)
        Acceleration (rad/s²), |·| <= r, that brings (x1, x2) to (0, 0) fastest in discrete time.
    """
    d = r * h
    d0 = h * d
    y = x1 + h * x2
    a0 = np.sqrt(d * d + 8.0 * r * np.abs(y))
    a = np.where(np.abs(y) > d0, x2 + 0.5 * (a0 - d) * np.sign(y), x2 + y / h)
    return np.where(np.abs(a) > d, -r * np.sign(a), -r * a / d)


class TrackingDifferentiator:
    """Second-order TD: ``x1 -> v``, ``x2 ≈ dv/dt``, acceleration bounded by ``r``.

    ``x1[k+1] = x1 + h x2``, ``x2[k+1] = x2 + h fhan(x1 - v, x2, r, h0)`` (Han).  Because fhan
    treats ``v`` as a set point, a ramp ``v = c t`` is followed at the braking distance
    ``c²/(2r)`` behind.  When the caller knows the reference's derivatives it may pass them,
    and the TD then works on the deviation from the moving reference:
    ``x2[k+1] = x2 + h (v̈ + fhan(x1 - v, x2 - v̇, r, h0))`` - zero lag on smooth references,
    while jumps and corners are still smoothed with an extra acceleration bounded by ``r``.

    Parameters
    ----------
    dt : float
        Sample period h, s.
    r : float or ndarray, shape (n,)
        Acceleration bound (speed factor), rad/s².
    h0 : float, optional
        Filter factor, s (default ``dt``); larger smooths noise at the price of lag.
    n : int
        Number of channels.
    """

    def __init__(self, dt: float, r: float | np.ndarray, h0: float | None = None, n: int = 6):
        self.dt = float(dt)
        self.r = np.broadcast_to(np.asarray(r, float), (n,)).copy()
        self.h0 = self.dt if h0 is None else float(h0)
        if np.any(self.r <= 0) or not np.isfinite(self.r).all():
            raise ConfigError(f"tracking differentiator r must be positive and finite, got {r}")
        if not self.h0 >= self.dt:
            raise ConfigError(f"tracking differentiator h0 must be >= dt, got {h0}")
        self.n = n
        self.x1: np.ndarray | None = None
        self.x2 = np.zeros(n)
        self.acc = np.zeros(n)

    def reset(self, x1: np.ndarray | None = None, x2: np.ndarray | None = None) -> None:
        """Start from position ``x1`` and velocity ``x2`` (zero); ``None`` waits for the input."""
        self.x1 = None if x1 is None else np.array(x1, float)
        self.x2 = np.zeros(self.n) if x2 is None else np.array(x2, float)
        self.acc = np.zeros(self.n)

    def step(
        self, v: np.ndarray, v_dot: np.ndarray | None = None, v_ddot: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one period toward ``v`` (n,); returns (position, velocity, acceleration).

        The returned values are those at the current instant (before the advance).

        ``v_dot``, ``v_ddot`` (n,): optional known derivatives of ``v`` (see the class doc).
        """
        if self.x1 is None:
            self.x1 = np.array(v, float)
        if v_dot is None:
            self.acc = fhan(self.x1 - v, self.x2, self.r, self.h0)
        else:
            self.acc = fhan(self.x1 - v, self.x2 - v_dot, self.r, self.h0)
            if v_ddot is not None:
                self.acc = self.acc + v_ddot
        # Output the state at this instant with the acceleration applied over the coming
        # period; returning the advanced state would lead the reference by one sample.
        out = (self.x1, self.x2, self.acc)
        self.x1 = self.x1 + self.dt * self.x2
        self.x2 = self.x2 + self.dt * self.acc
        return out


def eso_gain(dt: float, bandwidth: float) -> np.ndarray:
    """Correction gain L (3,) placing all three error poles of the discrete ESO at e^{-ω_o dt}.

    The observer is the "current" form: predict with the exact discretization of
    ``x1' = x2, x2' = x3 + u, x3' = 0``, then correct with the newest position.  Its error
    obeys ``e[k+1] = (I - L C) A e[k]``, i.e. the pair (A, C A); L follows from Ackermann.
    """
    h = float(dt)
    a = np.array([[1.0, h, 0.5 * h * h], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
    c_a = np.array([[1.0, 0.0, 0.0]]) @ a
    obs = np.vstack([c_a, c_a @ a, c_a @ a @ a])
    beta = np.exp(-bandwidth * h)
    eye = np.eye(3)
    # Desired characteristic polynomial (z - beta)^3 evaluated at A.
    phi = (a - beta * eye) @ (a - beta * eye) @ (a - beta * eye)
    return phi @ np.linalg.solve(obs, np.array([0.0, 0.0, 1.0]))


class ExtendedStateObserver:
    """Linear ESO per joint (bandwidth parameterization), discrete "current" form.

    Joint model: ``qdd = u + d`` with ``u`` the nominal-model acceleration the controller
    applied and ``d`` the lumped disturbance (rad/s²), modelled as constant.  States
    ``z = (q̂, q̂d, d̂)``.

    Parameters
    ----------
    dt : float
        Sample period, s.
    bandwidth : float or ndarray, shape (n,)
        ω_o, rad/s: all error poles at ``exp(-ω_o dt)`` (continuous-time ``-ω_o``).
    n : int
        Number of joints.
    """

    def __init__(self, dt: float, bandwidth: float | np.ndarray, n: int = 6) -> None:
        bw = np.broadcast_to(np.asarray(bandwidth, float), (n,))
        if np.any(bw <= 0) or not np.isfinite(bw).all():
            raise ConfigError(f"ESO bandwidth must be positive and finite, got {bandwidth}")
        h = float(dt)
        self.dt, self.n, self.bandwidth = h, n, bw.copy()
        self.a = np.array([[1.0, h, 0.5 * h * h], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
        self.b = np.array([0.5 * h * h, h, 0.0])
        self.gain = np.stack([eso_gain(h, w) for w in bw], axis=1)  # (3, n)
        self.z: np.ndarray | None = None

    def reset(self, q: np.ndarray | None = None, qd: np.ndarray | None = None) -> None:
        """Start at ``q``, ``qd`` with zero disturbance (``None``: at the first measurement)."""
        if q is None:
            self.z = None
            return
        self.z = np.zeros((3, self.n))
        self.z[0] = q
        self.z[1] = 0.0 if qd is None else qd

    def step(self, q: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Update with the measured position ``q`` (n,) and last tick's applied ``u`` (n,).

        Returns the state estimate ``z`` (3, n): rows q̂ (rad), q̂d (rad/s), d̂ (rad/s²).
        """
        if self.z is None:
            self.reset(q)
            return self.z
        pred = self.a @ self.z + np.outer(self.b, u_prev)
        self.z = pred + self.gain * (q - pred[0])
        return self.z

    @property
    def disturbance(self) -> np.ndarray:
        """d̂ (n,), rad/s² (zeros before the first update)."""
        return np.zeros(self.n) if self.z is None else self.z[2]
