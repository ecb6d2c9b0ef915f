"""A plausible starting shape for the cable between two clamps (plain NumPy/SciPy).

The physics settles the cable from here; a good start just keeps the first milliseconds calm.
The centre line is a cubic Hermite curve leaving the gripper clamp along its +x axis and entering
the fixture clamp against its +x axis, with the tangent length chosen so that the curve is as long
as the cable. Segment frames follow the curve by parallel transport, and whatever twist is needed
to meet the fixture clamp's orientation is spread evenly along the cable.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from cablefx.config.errors import SimulationError

# A cable stretched to more than this share of its length would be in tension, outside the
# paper's assumptions ("knotting and tensioning of the cable do not happen").
MAX_CHORD_RATIO = 0.97


def _hermite(p0, t0, p1, t1, alpha, s, bulge=0.0, side=None):
    s = s[:, None]
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    out = h00 * p0 + h10 * alpha * t0 + h01 * p1 + h11 * alpha * t1
    if bulge:
        # s^2 (1-s)^2 leaves both end positions and tangents untouched
        out = out + bulge * 16 * (s * (1 - s)) ** 2 * side
    return out


def _side(chord: np.ndarray, t0: np.ndarray) -> np.ndarray:
    """Direction to bulge out to: across the chord, preferably horizontal."""
    for cand in (
        np.cross(chord, [0.0, 0.0, 1.0]),
        np.cross(chord, t0),
        np.cross(chord, [1.0, 0, 0]),
    ):
        if np.linalg.norm(cand) > 1e-6 * max(1.0, np.linalg.norm(chord)):
            return cand / np.linalg.norm(cand)
    return np.array([1.0, 0.0, 0.0])


def _min_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotation (3, 3) taking unit vector a onto unit vector b."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if c < -1 + 1e-12:
        axis = np.cross(a, [1.0, 0, 0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0, 1.0, 0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


RY_PI = np.diag([-1.0, 1.0, -1.0])


def _transported(
    grip_pose: np.ndarray, fixture_pose: np.ndarray, length: float, n_segments: int
) -> tuple[np.ndarray, np.ndarray, float]:
    """The segment frames parallel-transported from the gripper clamp along the initial curve,
    the end stub's frame so transported, and the twist (rad, about the stub's x axis) between
    that stub and the fixture clamp's orientation."""
    p0, p1 = grip_pose[:3, 3], fixture_pose[:3, 3]
    t0, t1 = grip_pose[:3, 0], -fixture_pose[:3, 0]
    chord = float(np.linalg.norm(p1 - p0))
    if chord > MAX_CHORD_RATIO * length:
        raise SimulationError(
            f"the clamps are {chord:.3f} m apart but the cable is only {length:.3f} m long: "
            "it would be taut"
        )
    s = np.linspace(0.0, 1.0, 1601)
    seg_len = length / n_segments

    side = _side(p1 - p0, t0)
    alpha = chord

    def chord_walk(bulge: float) -> tuple[np.ndarray, float]:
        # Nodes on the curve exactly one segment apart (chords, not arcs); returns them and the
        # signed arc length left to the curve's end after n segments. The curve is continued
        # straight past its end so the walk always finishes.
        pts = _hermite(p0, t0, p1, t1, alpha, s, bulge, side)
        pts = np.concatenate([pts, p1 + np.outer(np.linspace(0, 1, 200)[1:], t1 * length)])
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        nodes = [p0]
        start, pos = 0, 0.0
        for _ in range(n_segments):
            dist = np.linalg.norm(pts[start:] - nodes[-1], axis=1)
            j = start + int(np.argmax(dist >= seg_len))
            a_, b_ = pts[j - 1], pts[j]
            da, db = np.linalg.norm(a_ - nodes[-1]), np.linalg.norm(b_ - nodes[-1])
            w = float(np.clip((seg_len - da) / max(db - da, 1e-12), 0.0, 1.0))
            nodes.append(a_ + w * (b_ - a_))
            pos = arc[j - 1] + w * (arc[j] - arc[j - 1])
            start = j - 1
        return np.array(nodes), float(arc[len(s) - 1] - pos)

    if chord_walk(0.0)[1] > 0:
        # even without a bulge the curve is longer than the cable: shorten the tangents
        def too_long(a_: float) -> float:
            nonlocal alpha
            alpha = a_
            return chord_walk(0.0)[1]

        brentq(too_long, 1e-6, chord, xtol=1e-10)
        bulge = 0.0
    else:
        hi = 0.1 * length
        while chord_walk(hi)[1] < 0:
            hi *= 2
            if hi > 10 * length:
                raise SimulationError("could not shape the initial cable between these clamps")
        bulge = brentq(lambda b: chord_walk(b)[1], 0.0, hi, xtol=1e-10)
    on_curve = chord_walk(bulge)[0]
    dirs = np.diff(on_curve, axis=0)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)

    rotations = np.empty((n_segments, 3, 3))
    prev_r, prev_d = grip_pose[:3, :3], t0
    for i in range(n_segments):
        prev_r = _min_rotation(prev_d, dirs[i]) @ prev_r
        prev_d = dirs[i]
        rotations[i] = prev_r
    stub = _min_rotation(prev_d, -fixture_pose[:3, 0]) @ prev_r
    return rotations, stub, stub_roll(stub, fixture_pose)


def stub_roll(stub: np.ndarray, fixture_pose: np.ndarray) -> float:
    """Roll (rad, about the stub's x axis) from an end-stub frame (3, 3) to the frame the
    fixture clamp ``fixture_pose`` (4, 4) asks for (its own turned half a turn about y)."""
    resid = stub.T @ (fixture_pose[:3, :3] @ RY_PI)
    return float(np.arctan2(resid[2, 1] - resid[1, 2], resid[1, 1] + resid[2, 2]))


def end_twist(
    grip_pose: np.ndarray, fixture_pose: np.ndarray, length: float, n_segments: int
) -> float:
    """The twist the initial shape must spread along the cable to meet the fixture clamp, rad.

    Parallel transport of the gripper clamp's frame along the initial centre line arrives at the
    fixture with some roll about the cable's end tangent; :func:`initial_frames` twists the
    segments evenly by this angle so that the last one meets the fixture's frame. 0 means the
    clamps hold the cable untwisted. It turns with the scene: rotating both clamp poses about
    the vertical leaves it unchanged (the initial shape's sideways bulge prefers the horizontal,
    so other axes are not promised; tests/sim/test_initial_twist.py).

    Parameters
    ----------
    grip_pose, fixture_pose, length, n_segments
        As for :func:`initial_frames`.

    Returns
    -------
    float
        The twist, rad, in (-pi, pi].
    """
    return _transported(grip_pose, fixture_pose, length, n_segments)[2]


def initial_frames(
    grip_pose: np.ndarray, fixture_pose: np.ndarray, length: float, n_segments: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segment frames of a cable clamped at both ends.

    Parameters
    ----------
    grip_pose, fixture_pose : ndarray (4, 4)
        World poses of the two clamps; the cable leaves each along its +x axis.
    length : float
        Cable length, m.
    n_segments : int
        Number of segments.

    Returns
    -------
    nodes : ndarray (n_segments + 1, 3)
        Node positions, m, consistent with rigid segments of length ``length / n_segments``
        (the last node may miss the fixture by a few mm; the weld closes the gap).
    rotations : ndarray (n_segments, 3, 3)
        World orientation of each segment (x along the segment).
    stub_rotation : ndarray (3, 3)
        Orientation of the end stub, that is the fixture clamp turned half a turn about its y axis.
    """
    rotations, stub, phi = _transported(grip_pose, fixture_pose, length, n_segments)
    p0, seg_len = grip_pose[:3, 3], length / n_segments
    for i in range(n_segments):
        rotations[i] = rotations[i] @ _rx(phi * (i + 1) / (n_segments + 1))
    stub = stub @ _rx(phi)
    nodes = np.concatenate([[p0], p0 + np.cumsum(seg_len * rotations[:, :, 0], axis=0)])
    return nodes, rotations, stub
