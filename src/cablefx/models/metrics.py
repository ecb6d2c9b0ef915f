"""Error measures of a predicted cable wrench, as the paper reports them (plain numpy).

Every function takes ``y_true`` and ``y_pred`` of shape (N, 6) = [Fx, Fy, Fz, Tx, Ty, Tz]
in N and N·m, samples in time order where that matters (it does not for any of these).
Force and torque errors are Euclidean norms of the 3-vector error of each sample.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cablefx.config.errors import DataError

#: Default floor of the Eq. 6 denominators, as a fraction of the mean true norm.
DEFAULT_RATIO_FLOOR = 0.05


def _pair(y_true: Any, y_pred: Any) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(y_true, dtype=np.float64)
    p = np.asarray(y_pred, dtype=np.float64)
    if t.ndim != 2 or t.shape[1] != 6 or t.shape != p.shape or t.shape[0] == 0:
        raise DataError(
            f"y_true and y_pred must both have shape (N, 6), N >= 1; got {t.shape}, {p.shape}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
        raise DataError("y_true and y_pred must be finite")
    return t, p


def wrench_scale_factor(y: Any) -> float:
    """The paper's torque scale a = Σ‖F‖ / Σ‖T‖, so that [F, a·T] balances both.

    Parameters
    ----------
    y : array_like, shape (N, 6)
        Wrench samples, N and N·m.

    Returns
    -------
    float
        a, in N / (N·m) = 1/m.

    Raises
    ------
    DataError
        All torques are zero (a would be infinite).
    """
    t, _ = _pair(y, y)
    num = np.linalg.norm(t[:, :3], axis=1).sum()
    den = np.linalg.norm(t[:, 3:], axis=1).sum()
    if den <= 1e-12 * max(num, 1.0):
        raise DataError("all training torques are zero: the scale a = Σ‖F‖/Σ‖T‖ is undefined")
    if num <= 0:
        # Force-free data: weigh torques as they are rather than zeroing them.
        return 1.0
    return float(num / den)


def paper_loss(y_true: Any, y_pred: Any, a: float, k: float = 1.0) -> float:
    """Eq. 3: MSE([F, aT], [F̂, aT̂]) + k·mean(1 − cos([F, aT], [F̂, aT̂])).

    Parameters
    ----------
    y_true, y_pred : array_like, shape (N, 6)
        True and predicted wrench, N and N·m.
    a : float
        Torque scale (see ``wrench_scale_factor``), 1/m.
    k : float
        Weight of the cosine term.

    Returns
    -------
    float
        The loss; its MSE part is in N² (mean over the 6 components and all samples).
    """
    t, p = _pair(y_true, y_pred)
    scale = np.array([1.0, 1.0, 1.0, a, a, a])
    ts, ps = t * scale, p * scale
    mse = float(np.mean((ts - ps) ** 2))
    # Same epsilon as torch.nn.functional.cosine_similarity, so training and evaluation agree.
    denom = np.maximum(np.linalg.norm(ts, axis=1) * np.linalg.norm(ps, axis=1), 1e-8)
    cos = np.sum(ts * ps, axis=1) / denom
    return mse + k * float(np.mean(1.0 - cos))


def force_errors(y_true: Any, y_pred: Any) -> np.ndarray:
    """‖F_err(t)‖ per sample, shape (N,), N."""
    t, p = _pair(y_true, y_pred)
    return np.linalg.norm(t[:, :3] - p[:, :3], axis=1)


def torque_errors(y_true: Any, y_pred: Any) -> np.ndarray:
    """‖T_err(t)‖ per sample, shape (N,), N·m."""
    t, p = _pair(y_true, y_pred)
    return np.linalg.norm(t[:, 3:] - p[:, 3:], axis=1)


def mean_force_error(y_true: Any, y_pred: Any) -> float:
    """Mean ‖F_err‖ over samples, N."""
    return float(force_errors(y_true, y_pred).mean())


def max_force_error(y_true: Any, y_pred: Any) -> float:
    """Largest ‖F_err‖ over samples, N."""
    return float(force_errors(y_true, y_pred).max())


def mean_torque_error(y_true: Any, y_pred: Any) -> float:
    """Mean ‖T_err‖ over samples, N·m."""
    return float(torque_errors(y_true, y_pred).mean())


def max_torque_error(y_true: Any, y_pred: Any) -> float:
    """Largest ‖T_err‖ over samples, N·m."""
    return float(torque_errors(y_true, y_pred).max())


def frame_error_ratios(
    y_true: Any, y_pred: Any, floor: float = DEFAULT_RATIO_FLOOR
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 6 per frame: ‖F_err(t)‖/‖F_real(t)‖ and ‖T_err(t)‖/‖T_real(t)‖, floored as
    :func:`error_ratio` floors them over this set of frames (their means are its result).

    Parameters
    ----------
    y_true, y_pred : array_like, shape (N, 6)
        True and predicted wrench, N and N·m.
    floor : float
        Denominator floor as a fraction of the set's mean true norm (see ``error_ratio``).

    Returns
    -------
    force, torque : ndarray, shape (N,)
        Per-frame ratios, dimensionless.
    """
    if not floor >= 0:
        raise DataError(f"floor must be >= 0, got {floor}")
    t, p = _pair(y_true, y_pred)
    out = []
    for sl in (slice(0, 3), slice(3, 6)):
        real = np.linalg.norm(t[:, sl], axis=1)
        err = np.linalg.norm(t[:, sl] - p[:, sl], axis=1)
        den = np.maximum(real, max(floor * float(real.mean()), 1e-12))
        out.append(err / den)
    return out[0], out[1]


def error_ratio(
    y_true: Any, y_pred: Any, floor: float = DEFAULT_RATIO_FLOOR
) -> tuple[float, float]:
    """Eq. 6 averaged over time: (mean ‖F_err‖/‖F_real‖, mean ‖T_err‖/‖T_real‖).

    Where the true wrench passes near zero (a torque changing sign, say) the ratio of one
    sample would explode and dominate the average, so each denominator is floored:
    ``max(‖F_real(t)‖, floor · mean_t ‖F_real‖)`` (the same for torque), and at 1e-12 in
    absolute terms so that an all-zero signal gives a finite ratio
    (:func:`frame_error_ratios` gives the per-frame terms).

    Parameters
    ----------
    y_true, y_pred : array_like, shape (N, 6)
        True and predicted wrench, N and N·m.
    floor : float
        Denominator floor as a fraction of the mean true norm; 0 disables it (apart from
        the absolute 1e-12).

    Returns
    -------
    (float, float)
        Force and torque error ratios, dimensionless (0.05 = 5 %).
    """
    force, torque = frame_error_ratios(y_true, y_pred, floor)
    return float(np.mean(force)), float(np.mean(torque))


def accuracy(y_true: Any, y_pred: Any, floor: float = DEFAULT_RATIO_FLOOR) -> tuple[float, float]:
    """1 − ``error_ratio``: (force accuracy, torque accuracy), dimensionless.

    Can be negative when the errors exceed the signal.
    """
    fr, tr = error_ratio(y_true, y_pred, floor)
    return 1.0 - fr, 1.0 - tr


def summary(
    y_true: Any,
    y_pred: Any,
    a: float | None = None,
    k: float = 1.0,
    floor: float = DEFAULT_RATIO_FLOOR,
) -> dict[str, float]:
    """Every measure above in one JSON-ready dict.

    Parameters
    ----------
    y_true, y_pred : array_like, shape (N, 6)
        True and predicted wrench, N and N·m.
    a : float, optional
        Torque scale of the loss; defaults to ``wrench_scale_factor(y_true)``. Pass the
        model's training ``a_`` to report the loss the model was trained on.
    k : float
        Cosine weight of the loss.
    floor : float
        See ``error_ratio``.

    Returns
    -------
    dict
        ``loss``, ``force_mae_N``, ``force_max_N``, ``torque_mae_Nm``, ``torque_max_Nm``,
        ``force_error_ratio``, ``torque_error_ratio``, ``force_accuracy``,
        ``torque_accuracy``, ``n_samples``.
    """
    t, p = _pair(y_true, y_pred)
    if a is None:
        a = wrench_scale_factor(t)
    fe, te = force_errors(t, p), torque_errors(t, p)
    fr, tr = error_ratio(t, p, floor)
    return {
        "loss": paper_loss(t, p, a, k),
        "force_mae_N": float(fe.mean()),
        "force_max_N": float(fe.max()),
        "torque_mae_Nm": float(te.mean()),
        "torque_max_Nm": float(te.max()),
        "force_error_ratio": fr,
        "torque_error_ratio": tr,
        "force_accuracy": 1.0 - fr,
        "torque_accuracy": 1.0 - tr,
        "n_samples": int(t.shape[0]),
    }
