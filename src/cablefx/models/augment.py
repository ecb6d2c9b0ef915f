"""Per-batch rotations of the training samples about the vertical axis (yaw augmentation).

Gravity is the only direction the cable's physics singles out: the cable's stiffness is
isotropic, nothing collides, and the fixture end is one of the feature points. A whole
episode turned about the vertical (world z) axis is therefore itself a physical episode, with
every position, velocity, force and torque turned the same way (a rotation is proper, so axial
vectors such as torques turn like polar ones). Unlike the mirror image (``cablefx.data.mirror``)
it also holds for a chiral cable, e.g. a helically stranded loom. The fixture's clamp turns
too: a turned sample stands for a cell whose fixture is rolled by the turn (the generator's
keeps its world orientation, ``FixtureConfig.initial_twist``), a wider set-up than the
training data's, measured to help on unseen episodes (tests/sim/test_yaw_physics.py checks the
simulator's invariance itself).

The rotation acts on the *encoded* sample, so the trainer can draw a fresh angle per sample
and batch at no extra samples per epoch: every built-in representation holds its vectors as
consecutive (x, y, z) triples along one axis (``Representation.vector_axis``), and the
relative representations (RF, FM, EFM) are translation-invariant, so the rotation centre
does not matter. OF holds absolute positions: they turn about the world origin (the robot
base), which moves the samples out of the training workspace; still physical, but wider.

docs/trajectories.md, "Rotations about the vertical as training data" gives the reasoning and
the measurements.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import torch

from cablefx.config.errors import ConfigError, DataError

#: The wrench's (x, y) index pairs: [Fx, Fy, Fz, Tx, Ty, Tz] (scaled or not: each 3-vector is
#: scaled by one factor, which a rotation commutes with).
WRENCH_PAIRS = ((0, 1), (3, 4))


def vector_pairs(sample_shape: tuple[int, ...], vector_axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices of the x and the y entry of every (x, y, z) triple of one sample.

    Parameters
    ----------
    sample_shape : tuple of int
        Shape of one encoded sample (without the batch axis).
    vector_axis : int
        The axis along which the triples lie (``Representation.vector_axis``).

    Returns
    -------
    (ix, iy) : ndarray of int, each shape (k,)
        Indices into the flattened sample; entry ``ix[j]`` and ``iy[j]`` are one vector's x and y.

    Raises
    ------
    DataError
        The axis is out of range or its length is not a multiple of 3.
    """
    shape = tuple(int(s) for s in sample_shape)
    if not 0 <= vector_axis < len(shape):
        raise DataError(f"vector_axis {vector_axis} is out of range for samples of shape {shape}")
    if shape[vector_axis] % 3:
        raise DataError(
            f"samples of shape {shape} do not hold (x, y, z) triples along axis {vector_axis} "
            f"(length {shape[vector_axis]} is not a multiple of 3)"
        )
    idx = np.moveaxis(np.arange(int(np.prod(shape))).reshape(shape), vector_axis, -1)
    idx = idx.reshape(*idx.shape[:-1], -1, 3)
    return idx[..., 0].ravel(), idx[..., 1].ravel()


def _turn(a: torch.Tensor, b: torch.Tensor, c: torch.Tensor, s: torch.Tensor):
    return c * a - s * b, s * a + c * b


@dataclass(frozen=True)
class YawAugment:
    """Turn each training sample and its wrench about the vertical by a random angle.

    Called by the trainer once per mini-batch (``cablefx.models.trainer.train(augment=)``); the
    angles are uniform in ``[-max_deg, max_deg]``, one per sample, drawn from the trainer's
    seeded generator (a run is reproducible).

    Parameters
    ----------
    max_deg : float
        Largest rotation, degrees, in (0, 180]; 180 = any heading.
    vector_axis : int
        The sample axis holding the (x, y, z) triples (``Representation.vector_axis``).
    """

    max_deg: float
    vector_axis: int

    def __post_init__(self) -> None:
        d = self.max_deg
        if isinstance(d, bool) or not isinstance(d, int | float) or not math.isfinite(d):
            raise ConfigError(f"yaw augmentation max_deg must be a finite number, got {d!r}")
        if not 0 < d <= 180:
            raise ConfigError(f"yaw augmentation max_deg must be in (0, 180] degrees, got {d}")
        a = self.vector_axis
        if isinstance(a, bool) or not isinstance(a, int) or a < 0:
            raise ConfigError(f"vector_axis must be an int >= 0, got {a!r}")

    def check(self, sample_shape: tuple[int, ...]) -> None:
        """Refuse samples that do not hold triples along ``vector_axis`` (DataError)."""
        vector_pairs(sample_shape, self.vector_axis)

    def rotate(
        self, X: torch.Tensor, y: torch.Tensor, angles: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The samples and wrenches turned by ``angles``.

        Parameters
        ----------
        X : Tensor, shape (B, *sample_shape)
            Encoded samples (world-frame vectors as triples along ``vector_axis``).
        y : Tensor, shape (B, 6)
            Their wrenches [F; T] (any common scale per 3-vector).
        angles : Tensor, shape (B,)
            Rotation about +z of each sample, rad (counter-clockwise seen from above).

        Returns
        -------
        (Tensor, Tensor)
            New tensors of the same shapes; the inputs are not modified.
        """
        ix, iy = (i.to(X.device) for i in _pairs(self.vector_axis, tuple(X.shape[1:])))
        c, s = torch.cos(angles).to(X.dtype), torch.sin(angles).to(X.dtype)
        flat = X.reshape(X.shape[0], -1).clone()
        flat[:, ix], flat[:, iy] = _turn(flat[:, ix], flat[:, iy], c[:, None], s[:, None])
        w = y.clone()
        for a, b in WRENCH_PAIRS:
            w[:, a], w[:, b] = _turn(y[:, a], y[:, b], c, s)
        return flat.reshape(X.shape), w

    def __call__(
        self, X: torch.Tensor, y: torch.Tensor, generator: torch.Generator
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """One batch turned by fresh angles drawn from ``generator`` (CPU)."""
        u = torch.rand(X.shape[0], generator=generator, dtype=torch.float64)
        angles = ((2.0 * u - 1.0) * math.radians(self.max_deg)).to(X.device)
        return self.rotate(X, y, angles)


@lru_cache(maxsize=64)
def _pairs(vector_axis: int, shape: tuple[int, ...]) -> tuple[torch.Tensor, torch.Tensor]:
    """``vector_pairs`` as index tensors, memoised: the trainer asks once per batch."""
    ix, iy = vector_pairs(shape, vector_axis)
    return torch.as_tensor(ix), torch.as_tensor(iy)
