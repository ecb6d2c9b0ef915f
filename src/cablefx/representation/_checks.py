"""Input validation shared by the representation functions."""

from __future__ import annotations

import numpy as np

from cablefx.config.errors import ConfigError, DataError


def as_points(name: str, array: object, min_points: int = 1) -> np.ndarray:
    """Return ``array`` as a float array shaped (..., m, 3), or raise DataError saying why."""
    a = np.asarray(array, dtype=float)
    if a.ndim < 2 or a.shape[-1] != 3:
        raise DataError(f"{name} must be shaped (..., m, 3), got shape {a.shape}")
    if a.shape[-2] < min_points:
        raise DataError(
            f"{name} needs at least {min_points} feature points (axis -2), got {a.shape[-2]}"
        )
    return a


def check_finite(name: str, a: np.ndarray) -> None:
    """Raise DataError naming the first non-finite entry; missing points must be filled first."""
    bad = ~np.isfinite(a)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise DataError(
            f"{name} holds {int(bad.sum())} NaN/inf values (first at index {where}); fill missing "
            "points first with cablefx.representation.missing"
        )


def as_state(
    positions: object, velocities: object, min_points: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """Validate a (positions, velocities) pair of equal shape (..., m, 3) without NaN."""
    p = as_points("positions", positions, min_points)
    v = as_points("velocities", velocities, min_points)
    if p.shape != v.shape:
        raise DataError(f"positions {p.shape} and velocities {v.shape} must have the same shape")
    check_finite("positions", p)
    check_finite("velocities", v)
    return p, v


def check_int(name: str, value: object, minimum: int) -> int:
    """Return ``value`` as an int >= minimum, or raise ConfigError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ConfigError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def check_positive(name: str, value: object, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float > 0 (or >= 0), or raise ConfigError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ConfigError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return v
