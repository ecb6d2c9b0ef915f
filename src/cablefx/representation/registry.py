"""Registry of the cable representations by name, so configs and the CLI can pick one by string."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError

from ._checks import check_int
from .features import (
    extended_feature_map,
    feature_map,
    helix_cells,
    helix_layout,
    original_features,
    relative_features,
    relative_sequence,
    sequential_feature_map,
    stacked_feature_map,
)


@dataclass(frozen=True)
class Representation:
    """A named cable representation.

    Attributes
    ----------
    name : str
        Registry key.
    description : str
        One line saying what the output is.
    needs_history : bool
        True when ``transform`` expects a history axis: inputs shaped (..., T, m, 3).
    vector_axis : int or None
        The axis of one sample's output along which the entries come in consecutive triples
        (x, y, z) of world-frame vectors (positions, their differences, velocities), or None
        when the output has no such layout. It is what lets a trainer rotate an encoded
        sample about the vertical axis without re-encoding it
        (``cablefx.models.augment.YawAugment``): every built-in representation has one.
    """

    name: str
    description: str
    needs_history: bool
    _transform: Callable[..., np.ndarray]
    _shape: Callable[..., tuple[int, ...]]
    vector_axis: int | None = None

    def transform(self, positions: np.ndarray, velocities: np.ndarray, **kw: Any) -> np.ndarray:
        """Representation of the cable state.

        Parameters
        ----------
        positions, velocities : ndarray, shape (..., m, 3), or (..., T, m, 3) if ``needs_history``
            Feature-point positions (m) and velocities (m/s), world frame, point 0 at the gripper.
        **kw
            Options of the underlying function (``pad_at``, ``tiles``, ``stacking``).

        Returns
        -------
        ndarray, shape (..., *output_shape(m, ...))
        """
        return self._transform(positions, velocities, **kw)

    def output_shape(self, m: int, **kw: Any) -> tuple[int, ...]:
        """Shape of one sample's output for ``m`` feature points (and ``history=T`` if needed)."""
        return self._shape(check_int("m (feature points)", m, 2), **kw)


def _fm_shape(m: int, pad_at: str = "outer") -> tuple[int, ...]:
    h, w, _, _ = helix_layout(m - 1, pad_at)  # type: ignore[arg-type]
    return (6, h, w)


def _efm_shape(m: int, tiles: int = 3, pad_at: str = "outer") -> tuple[int, ...]:
    _, h, w = _fm_shape(m, pad_at)
    return (6, tiles * h, tiles * w)


def _efm_seq_shape(
    m: int, history: int | None = None, stacking: str = "helix", pad_at: str = "outer"
) -> tuple[int, ...]:
    if history is None:
        raise ConfigError("output_shape of 'efm_seq' needs history=T (frames per sample)")
    t = check_int("history", history, 1)
    _, h, w = _fm_shape(m, pad_at)
    if stacking == "channels":
        return (6 * t, h, w)
    ht, wt, _, _ = helix_layout(t)
    assert ht * wt == helix_cells(t)
    return (6, ht * h, wt * w)


def _efm_stack_shape(
    m: int, history: int | None = None, tiles: int = 3, pad_at: str = "outer"
) -> tuple[int, ...]:
    if history is None:
        raise ConfigError("output_shape of 'efm_stack' needs history=T (frames per sample)")
    c, h, w = _efm_shape(m, tiles, pad_at)
    return (c * check_int("history", history, 1), h, w)


_REGISTRY: dict[str, Representation] = {
    r.name: r
    for r in (
        Representation(
            "of", "Eq. (1): [p1, v1, ..., pm, vm], (6m,)", False, original_features,
            lambda m: (6 * m,), 0,
        ),
        Representation(
            "rf", "Eq. (2) flat: [dp1, dv1, ...], (6(m-1),)", False, relative_features,
            lambda m: (6 * (m - 1),), 0,
        ),
        Representation(
            "rf_seq", "Eq. (2) as a sequence for LSTMs, (m-1, 6)", False, relative_sequence,
            lambda m: (m - 1, 6), 1,
        ),
        Representation("fm", "helix feature map, (6, H, W)", False, feature_map, _fm_shape, 0),
        Representation(
            "efm", "extended map, the FM repeated tiles x tiles times, (6, tH, tW)", False,
            extended_feature_map, _efm_shape, 0,
        ),
        Representation(
            "efm_seq", "extended map of T sequential FMs, newest at the centre", True,
            sequential_feature_map, _efm_seq_shape, 0,
        ),
        Representation(
            "efm_stack", "the EFMs of T sequential frames stacked as channels, newest first",
            True, stacked_feature_map, _efm_stack_shape, 0,
        ),
    )
}  # fmt: skip


def names() -> tuple[str, ...]:
    """Names of the registered representations."""
    return tuple(_REGISTRY)


def get(name: str) -> Representation:
    """The representation registered as ``name`` (case-insensitive).

    Raises
    ------
    ConfigError
        If ``name`` is unknown; the message lists the valid names.
    """
    key = name.lower().strip() if isinstance(name, str) else name
    if key not in _REGISTRY:
        raise ConfigError(
            f"unknown cable representation {name!r}; valid names: {', '.join(_REGISTRY)}"
        )
    return _REGISTRY[key]
