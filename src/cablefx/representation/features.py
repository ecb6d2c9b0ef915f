"""The cable representations of the paper: OF (Eq. 1), RF (Eq. 2), the helix feature map FM and
the extended feature map EFM (Fig. 4). Layouts are drawn in ``docs/representations.md``.

Every function is pure and vectorised over any leading batch axes: positions and velocities are
shaped (..., m, 3) in metres and m/s in the world frame, point 0 being the gripper (manipulating
point) and point m-1 the fixed clamp.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import Literal

import numpy as np

from cablefx.config.errors import ConfigError

from ._checks import as_state, check_int

PadAt = Literal["outer", "centre"]
Stacking = Literal["helix", "channels"]

# Spiral legs, in (row, col) steps with rows growing downwards as in an image: right, down,
# left, up. Leg lengths run 1, 1, 2, 2, 3, 3, ...
_DIRECTIONS = ((0, 1), (1, 0), (0, -1), (-1, 0))


def helix_cells(n_features: int) -> int:
    """Number of grid cells the helix uses for ``n_features`` features.

    The smallest count of the form k*k or k*(k+1) (1, 2, 4, 6, 9, 12, 16, 20, 25, ...) that is
    >= ``n_features``: exactly the counts at which the spiral closes a full rectangle.

    Parameters
    ----------
    n_features : int
        Features to place, >= 1 (m - 1 for a cable of m feature points).

    Returns
    -------
    int
        Cells in the grid, H * W.
    """
    n = check_int("n_features", n_features, 1)
    k = int(np.floor(np.sqrt(n)))
    for cells in (k * k, k * (k + 1), (k + 1) * (k + 1)):
        if cells >= n:
            return cells
    raise AssertionError("unreachable")  # pragma: no cover


@lru_cache(maxsize=256)
def _spiral(n_cells: int) -> tuple[int, int, np.ndarray, np.ndarray]:
    rows, cols = [0], [0]
    r = c = 0
    leg, d = 1, 0
    while len(rows) < n_cells:
        for _ in range(2):
            dr, dc = _DIRECTIONS[d % 4]
            for _ in range(leg):
                r, c = r + dr, c + dc
                rows.append(r)
                cols.append(c)
            d += 1
        leg += 1
    rr = np.array(rows[:n_cells]) - min(rows[:n_cells])
    cc = np.array(cols[:n_cells]) - min(cols[:n_cells])
    h, w = int(rr.max()) + 1, int(cc.max()) + 1
    assert h * w == n_cells, "the helix closes a rectangle only at k*k and k*(k+1) cells"
    rr.flags.writeable = False
    cc.flags.writeable = False
    return h, w, rr, cc


def helix_layout(
    n_features: int, pad_at: PadAt = "outer"
) -> tuple[int, int, np.ndarray, np.ndarray]:
    """Grid size and cell of every feature in the helix map.

    Parameters
    ----------
    n_features : int
        Number of features (m - 1 relative features for FM).
    pad_at : {"outer", "centre"}
        Where the zero cells go when ``n_features`` does not fill the grid. ``"outer"`` (default)
        keeps the features contiguous from the centre and leaves the last cells of the spiral
        (the outer rim) empty; ``"centre"`` is the literal reading of "zero padding from the front
        of the features": zeros are prepended to the feature sequence, so they take the first
        spiral cells at the centre.

    Returns
    -------
    H, W : int
        Grid height and width (H <= W).
    rows, cols : ndarray of int, shape (n_features,)
        Cell of feature j is ``(rows[j], cols[j])``; feature 0 (nearest the gripper) is at, or with
        ``pad_at="centre"`` next to, the centre.
    """
    n = check_int("n_features", n_features, 1)
    if pad_at not in ("outer", "centre"):
        raise ConfigError(f"pad_at must be 'outer' or 'centre', got {pad_at!r}")
    h, w, rr, cc = _spiral(helix_cells(n))
    start = 0 if pad_at == "outer" else h * w - n
    return h, w, rr[start : start + n], cc[start : start + n]


def _concat(positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    return np.concatenate([positions, velocities], axis=-1)


def original_features(positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """OF, Eq. (1): ``[p_1, v_1, ..., p_m, v_m]``.

    Parameters
    ----------
    positions, velocities : ndarray, shape (..., m, 3)
        Feature-point positions (m) and velocities (m/s), world frame.

    Returns
    -------
    ndarray, shape (..., 6 m)
        Point by point: x, y, z of position, then x, y, z of velocity.
    """
    p, v = as_state(positions, velocities, min_points=1)
    return _concat(p, v).reshape(*p.shape[:-2], 6 * p.shape[-2])


def relative_sequence(positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """RF, Eq. (2), as a sequence: row j holds ``[p_{j+1} - p_j, v_{j+1} - v_j]``.

    Parameters
    ----------
    positions, velocities : ndarray, shape (..., m, 3)
        Feature-point positions (m) and velocities (m/s), world frame, m >= 2.

    Returns
    -------
    ndarray, shape (..., m - 1, 6)
        Channels Δx, Δy, Δz (m), Δvx, Δvy, Δvz (m/s); row 0 is the segment at the gripper.
    """
    p, v = as_state(positions, velocities, min_points=2)
    return _concat(np.diff(p, axis=-2), np.diff(v, axis=-2))


def relative_features(positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """RF, Eq. (2), flat: ``[p_2 - p_1, v_2 - v_1, ..., p_m - p_{m-1}, v_m - v_{m-1}]``.

    Parameters
    ----------
    positions, velocities : ndarray, shape (..., m, 3)
        As in :func:`relative_sequence`.

    Returns
    -------
    ndarray, shape (..., 6 (m - 1))
        The rows of :func:`relative_sequence` concatenated.
    """
    seq = relative_sequence(positions, velocities)
    return seq.reshape(*seq.shape[:-2], 6 * seq.shape[-2])


def _place(seq: np.ndarray, pad_at: PadAt) -> np.ndarray:
    """Put a (..., n, C) sequence on its helix grid: (..., C, H, W)."""
    h, w, rows, cols = helix_layout(seq.shape[-2], pad_at)
    out = np.zeros((*seq.shape[:-2], seq.shape[-1], h, w), dtype=seq.dtype)
    out[..., rows, cols] = np.swapaxes(seq, -1, -2)
    return out


def feature_map(
    positions: np.ndarray, velocities: np.ndarray, pad_at: PadAt = "outer"
) -> np.ndarray:
    """FM: the m - 1 RF rows placed on a helix spiralling out from the centre of a grid.

    Parameters
    ----------
    positions, velocities : ndarray, shape (..., m, 3)
        Feature-point positions (m) and velocities (m/s), world frame, m >= 2 (the paper uses the
        map for m > 5).
    pad_at : {"outer", "centre"}
        Where unused cells go, see :func:`helix_layout`.

    Returns
    -------
    ndarray, shape (..., 6, H, W)
        Channels-first map; ``H * W = helix_cells(m - 1)``, unused cells are zero.
    """
    return _place(relative_sequence(positions, velocities), pad_at)


def extended_feature_map(
    positions: np.ndarray, velocities: np.ndarray, tiles: int = 3, pad_at: PadAt = "outer"
) -> np.ndarray:
    """EFM, variant (a): the FM of one frame repeated ``tiles x tiles`` times around itself.

    Parameters
    ----------
    positions, velocities : ndarray, shape (..., m, 3)
        Feature-point positions (m) and velocities (m/s), world frame.
    tiles : int
        Odd number of copies per side (default 3), so that the original sits in the centre tile
        and every 3x3 convolution at its rim sees the opposite rim as neighbour.
    pad_at : {"outer", "centre"}
        Passed to :func:`feature_map`.

    Returns
    -------
    ndarray, shape (..., 6, tiles H, tiles W)
    """
    t = check_int("tiles", tiles, 1)
    if t % 2 == 0:
        raise ConfigError(f"tiles must be odd so that the original FM is the centre tile, got {t}")
    fm = feature_map(positions, velocities, pad_at)
    return np.tile(fm, (1,) * (fm.ndim - 2) + (t, t))


def sequential_feature_map(
    positions: np.ndarray,
    velocities: np.ndarray,
    stacking: Stacking = "helix",
    pad_at: PadAt = "outer",
) -> np.ndarray:
    """EFM, variant (b): the FMs of T sequential frames, newest in the centre.

    Parameters
    ----------
    positions, velocities : ndarray, shape (..., T, m, 3)
        A history of T frames in time order (index -1 is the current frame).
    stacking : {"helix", "channels"}
        ``"helix"`` (default, the paper's extension): whole FMs are tiles placed on the helix of
        :func:`helix_layout` applied to T, the current frame at the centre tile and older frames
        spiralling outwards; tiles beyond T are zero. ``"channels"``: the T FMs stacked along the
        channel axis in history order, channels ``6k .. 6k + 5`` holding frame k.
    pad_at : {"outer", "centre"}
        Cell padding inside each FM, see :func:`helix_layout`; tiles are always padded outside.

    Returns
    -------
    ndarray
        ``"helix"``: shape (..., 6, Ht H, Wt W) with ``Ht * Wt = helix_cells(T)``;
        ``"channels"``: shape (..., 6 T, H, W).
    """
    p, v = as_state(positions, velocities, min_points=2)
    if p.ndim < 3:
        raise ConfigError(
            "sequential_feature_map needs a history axis: positions shaped (..., T, m, 3), "
            f"got {p.shape}"
        )
    fm = feature_map(p, v, pad_at)  # (..., T, 6, H, W)
    n_t, c, h, w = fm.shape[-4:]
    batch = fm.shape[:-4]
    if stacking == "channels":
        return fm.reshape(*batch, n_t * c, h, w)
    if stacking != "helix":
        raise ConfigError(f"stacking must be 'helix' or 'channels', got {stacking!r}")
    ht, wt, rows, cols = helix_layout(n_t, "outer")
    out = np.zeros((*batch, c, ht, h, wt, w), dtype=fm.dtype)
    # Advanced indices split by a slice put the indexed axis first: the value is (T, ..., 6, H, W).
    out[..., rows, :, cols, :] = np.moveaxis(fm[..., ::-1, :, :, :], -4, 0)
    return out.reshape(*batch, c, ht * h, wt * w)


def stacked_feature_map(
    positions: np.ndarray, velocities: np.ndarray, tiles: int = 3, pad_at: PadAt = "outer"
) -> np.ndarray:
    """EFM with a history: the EFM (variant (a)) of each of T frames, stacked as channels.

    Unlike :func:`sequential_feature_map`, every frame keeps the whole ``tiles x tiles`` map,
    so the current frame's rims still meet themselves (what makes the EFM beat the FM) and a
    convolution sees the same cell of every frame at once: the first layer can difference
    them, i.e. read each point's acceleration. Costs only the first convolution's input.

    Parameters
    ----------
    positions, velocities : ndarray, shape (..., T, m, 3)
        A history of T frames in time order (index -1 is the current frame), m and m/s.
    tiles, pad_at
        Passed to :func:`extended_feature_map`.

    Returns
    -------
    ndarray, shape (..., 6 T, tiles H, tiles W)
        Channels ``6k .. 6k + 5`` hold the EFM of the frame k steps back (0 = current).
    """
    p, v = as_state(positions, velocities, min_points=2)
    if p.ndim < 3:
        raise ConfigError(
            "stacked_feature_map needs a history axis: positions shaped (..., T, m, 3), "
            f"got {p.shape}"
        )
    efm = extended_feature_map(p, v, tiles, pad_at)[..., ::-1, :, :, :]  # (..., T, 6, H, W)
    n_t, c, h, w = efm.shape[-4:]
    return np.ascontiguousarray(efm.reshape(*efm.shape[:-4], n_t * c, h, w))


def map_shape(m: int) -> tuple[int, int, int]:
    """Shape (6, H, W) of the FM of a cable with ``m`` feature points."""
    h, w, _, _ = helix_layout(check_int("m (feature points)", m, 2) - 1)
    return 6, h, w


def difference_gather(
    transform: Callable[[np.ndarray, np.ndarray], np.ndarray], state_shape: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]] | None:
    """Index form of a representation that only copies and differences state entries.

    Every representation above maps a state to entries ``p_i``, ``v_i``, ``p_j - p_i``,
    ``v_j - v_i`` or 0. With ``s = [p.ravel(), v.ravel(), 0]`` such a map is
    ``X.ravel() = s[plus] - s[minus]``, two gathers and one subtraction, far cheaper per frame
    than running the function (validation, ``diff``, helix placement, tiling) each time. The
    float64 difference is the same IEEE operation the function does, so the result is
    bit-identical; it is checked on a random state before it is returned.

    Parameters
    ----------
    transform : callable
        ``transform(positions, velocities)`` on arrays shaped (B, *state_shape), vectorised
        over B, e.g. ``Representation.transform``.
    state_shape : tuple of int
        Shape of one sample's positions, (m, 3) or (T, m, 3).

    Returns
    -------
    (plus, minus, output_shape) or None
        ``plus``, ``minus`` : int arrays, shape (D,), indices into ``s`` (length ``2 n + 1``,
        ``n = prod(state_shape)``; index ``2 n`` is the zero); ``output_shape`` is one
        sample's output shape. None when ``transform`` is not of this form.
    """
    n = int(np.prod(state_shape))
    basis = np.eye(2 * n).reshape(2 * n, 2, *state_shape)
    cols = np.asarray(transform(basis[:, 0], basis[:, 1]), dtype=np.float64)
    out_shape = tuple(int(d) for d in cols.shape[1:])
    a = cols.reshape(2 * n, -1).T  # (D, 2n): coefficient of each state entry in each output
    pos, neg = a == 1.0, a == -1.0
    if not np.all(pos | neg | (a == 0.0)) or pos.sum(1).max() > 1 or neg.sum(1).max() > 1:
        return None
    zero = 2 * n
    plus = np.where(pos.any(1), pos.argmax(1), zero)
    minus = np.where(neg.any(1), neg.argmax(1), zero)
    rng = np.random.default_rng(0)
    p, v = rng.normal(size=(2, 2, *state_shape))
    s = np.concatenate([p.reshape(2, n), v.reshape(2, n), np.zeros((2, 1))], axis=1)
    want = np.asarray(transform(p, v), dtype=np.float64).reshape(2, -1)
    if not np.array_equal(s[:, plus] - s[:, minus], want):
        return None
    return plus, minus, out_shape


class GatherEncoder:
    """A representation as :func:`difference_gather` index maps, with batch-1 buffers.

    Build it with :meth:`build`.

    Parameters
    ----------
    plan : tuple
        ``difference_gather``'s result (not None).
    state_shape : tuple of int
        The ``state_shape`` it was made for.

    Attributes
    ----------
    x1 : ndarray, float32, shape (1, *output_shape)
        The batch-1 output, rewritten in place by :meth:`encode1` (its address never changes,
        so a model runtime may be bound to it). One encoder serves one thread at a time.
    """

    def __init__(
        self, plan: tuple[np.ndarray, np.ndarray, tuple[int, ...]], state_shape: tuple[int, ...]
    ) -> None:
        self.plus, self.minus, self.output_shape = plan
        self.n = int(np.prod(state_shape))
        self._s1 = np.zeros(2 * self.n + 1)  # [p, v, 0]: the last entry stays 0
        self._gp, self._gm = np.empty(len(self.plus)), np.empty(len(self.minus))
        self.x1 = np.zeros((1, *self.output_shape), dtype=np.float32)
        self._x1_flat = self.x1.reshape(-1)

    @classmethod
    def build(
        cls, transform: Callable[[np.ndarray, np.ndarray], np.ndarray], state_shape: tuple[int, ...]
    ) -> GatherEncoder | None:
        """The encoder of ``transform`` on states ``state_shape``, or None if it has no
        index form (see :func:`difference_gather`)."""
        plan = difference_gather(transform, state_shape)
        return None if plan is None else cls(plan, state_shape)

    def encode(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """States (B, *state_shape), m and m/s → representation, float32 (B, *output_shape)."""
        n, b = self.n, len(p)
        s = np.zeros((b, 2 * n + 1))
        s[:, :n] = p.reshape(b, n)
        s[:, n : 2 * n] = v.reshape(b, n)
        # Difference in float64, then round: what the representation and astype(float32) do.
        out = (s[:, self.plus] - s[:, self.minus]).astype(np.float32)
        return out.reshape(b, *self.output_shape)

    def encode1(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:meth:`encode` of one state (any shape with ``n`` entries) into :attr:`x1`."""
        s, n = self._s1, self.n
        s[:n] = p.reshape(n)
        s[n : 2 * n] = v.reshape(n)
        np.take(s, self.plus, out=self._gp)
        np.take(s, self.minus, out=self._gm)
        # The float64 loop, its result rounded into the float32 buffer: bit-equal to encode.
        np.subtract(self._gp, self._gm, out=self._x1_flat, casting="same_kind")
        return self.x1
