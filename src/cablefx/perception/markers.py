"""Marker cubes on the cable's feature points: layout, IDs and ArUco images (OpenCV only).

Each cube is centred on a cable node and turns with the segment that starts there (its frame is
the segment frame: x along the cable). Markers sit on the lateral faces (±y, ±z of the segment)
by default: the cable leaves through the ±x faces, and its 15 mm bundle would cover the middle
of a marker there (a corrupted marker can decode to another valid ID, i.e. a wrong point).
Every face carries a distinct ID; ``ids_to_points`` maps them back to feature-point indices.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cablefx.perception.cable_prior import CablePrior

DICTIONARY = cv2.aruco.DICT_4X4_50
MARKER_BITS = 4  # inner bits per side of DICT_4X4_*


# Outward normal and in-plane axes of each face in the cube frame: columns (x, y, z) of the
# face frame, z = outward normal, x/y = the marker image's right/up. OpenCV's square-marker
# object points (SOLVEPNP_IPPE_SQUARE) use the same marker frame, so a detected marker's z axis
# is its face's outward normal.
def _face(right: tuple, up: tuple) -> np.ndarray:
    r, u = np.asarray(right, float), np.asarray(up, float)
    return np.stack([r, u, np.cross(r, u)], axis=1)


FACE_FRAMES: dict[str, np.ndarray] = {
    "+x": _face((0, 1, 0), (0, 0, 1)),
    "-x": _face((0, -1, 0), (0, 0, 1)),
    "+y": _face((0, 0, 1), (1, 0, 0)),
    "-y": _face((0, 0, -1), (1, 0, 0)),
    "+z": _face((1, 0, 0), (0, 1, 0)),
    "-z": _face((1, 0, 0), (0, -1, 0)),
}
LATERAL_FACES = ("+y", "-y", "+z", "-z")


@dataclass(frozen=True)
class MarkerCubes:
    """Marker cubes at cable nodes.

    Attributes
    ----------
    nodes : tuple of int
        Cable node index of each cube (interior nodes only: the end nodes sit in the clamps).
        Cube ``j`` is feature point ``j`` of the measurement.
    cube_size : float
        Cube edge, m.
    marker_size : float
        Side of the black ArUco square, m (the rest of the face is a white quiet zone); the
        default, 3/4 of the edge, aligns it with the texture's texels (see
        :func:`face_texture_png`).
    mass : float
        Mass of one cube, kg. It is *added* to the cable (the bare cable keeps its
        ``CableSpec.mass``, as the paper's 1.5 kg cable carries the cubes on top).
    faces : tuple of str
        Faces that carry a marker, from ``FACE_FRAMES``.
    first_id : int
        ArUco ID of cube 0's first face; IDs run consecutively, cube by cube, face by face.
    """

    nodes: tuple[int, ...]
    cube_size: float = 0.025
    marker_size: float = 0.01875
    mass: float = 0.005
    faces: tuple[str, ...] = LATERAL_FACES
    first_id: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", tuple(int(i) for i in self.nodes))
        if len(set(self.nodes)) != len(self.nodes):
            raise ValueError(f"duplicate marker nodes {self.nodes}")
        if not 0 < self.marker_size < self.cube_size:
            raise ValueError("need 0 < marker_size < cube_size (a white border is required)")
        if self.mass < 0:
            raise ValueError("mass must be >= 0")
        bad = [f for f in self.faces if f not in FACE_FRAMES] or len(set(self.faces)) != len(
            self.faces
        )
        if bad:
            raise ValueError(f"faces must be distinct names from {list(FACE_FRAMES)}")
        last = self.first_id + len(self.nodes) * len(self.faces)
        n_dict = cv2.aruco.getPredefinedDictionary(DICTIONARY).bytesList.shape[0]
        if self.first_id < 0 or last > n_dict:
            raise ValueError(
                f"{last - self.first_id} marker IDs from {self.first_id} exceed the "
                f"dictionary's {n_dict}"
            )

    def marker_id(self, cube: int, face: str) -> int:
        """ArUco ID on ``face`` of cube ``cube``."""
        return self.first_id + cube * len(self.faces) + self.faces.index(face)

    def cable_prior(self, sigma: float = 0.03) -> CablePrior:
        """The tangent prior of :func:`cablefx.perception.detect_markers` for these cubes:
        their nodes as positions along the cable, and each marker's cable axis (the cube's x
        axis in the marker frame). ``sigma``: trust in the tangent, rad."""
        axes = {
            self.marker_id(j, f): FACE_FRAMES[f][0, :].copy()
            for j in range(len(self.nodes))
            for f in self.faces
        }
        return CablePrior(tuple(float(n) for n in self.nodes), axes, sigma)

    def ids_to_points(self) -> dict[int, int]:
        """``{marker id: feature-point index}`` for :func:`cablefx.perception.detect_markers`."""
        return {self.marker_id(j, f): j for j in range(len(self.nodes)) for f in self.faces}


def marker_image(marker_id: int, marker_px: int, margin_px: int = 0) -> np.ndarray:
    """Grey ArUco image (uint8, ``marker_px + 2 margin_px`` square) with a white margin.

    ``marker_px`` should be a multiple of ``MARKER_BITS + 2`` so every bit cell has equal size.
    """
    dictionary = cv2.aruco.getPredefinedDictionary(DICTIONARY)
    img = cv2.aruco.generateImageMarker(dictionary, int(marker_id), int(marker_px))
    if margin_px:
        img = cv2.copyMakeBorder(
            img, margin_px, margin_px, margin_px, margin_px, cv2.BORDER_CONSTANT, value=255
        )
    return img


def face_texture_png(cubes: MarkerCubes, marker_id: int, texture_px: int = 512) -> bytes:
    """PNG bytes of one cube face: the marker centred on a white square of the cube's edge.

    The texture is a power of two wide and, with the default 0.75 marker-to-face ratio, the
    marker's outline falls on texel boundaries of every mipmap level down to 64 texels a
    side; otherwise the renderer's minified texture shifts the outline by up to half a coarse
    texel, i.e. a fraction of a screen pixel, enough to bias the estimated depth by ~1 %.
    """
    marker_px = round(texture_px * cubes.marker_size / cubes.cube_size)
    marker_px -= (texture_px - marker_px) % 2  # integral margin
    margin = (texture_px - marker_px) // 2
    ok, buf = cv2.imencode(".png", marker_image(marker_id, marker_px, margin))
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()
