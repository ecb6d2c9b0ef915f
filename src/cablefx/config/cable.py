"""The cable's physical description.

Defaults describe a taped bundle of four industrial power cables, 1.1 m long and 1.5 kg, as in the
paper; the stiffness values and the reasoning behind them are in ``docs/cable_model.md``.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from . import ranges as R
from .errors import ConfigError


def _check_positive(name: str, value: float, allow_zero: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise ConfigError(f"{name} must be finite, got {value}")
    if value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name} must be {bound}, got {value}")


@dataclass(frozen=True)
class CableSpec:
    """A cable discretised into rigid segments joined by spring-dampers.

    Parameters
    ----------
    length : float
        Cable length between the two clamps, m.
    radius : float
        Outer radius of the bundle, m.
    mass : float
        Total mass, kg.
    n_segments : int
        Number of rigid segments (nodes = n_segments + 1).
    bend_stiffness : float
        Bending stiffness EI, N·m². Each joint gets ``EI / l`` N·m/rad, ``l`` the segment length,
        so that the static shape converges as ``n_segments`` grows.
    twist_stiffness : float
        Torsional stiffness GJ, N·m²; joint stiffness ``GJ / l``.
    axial_stiffness : float or None
        Axial stiffness EA, N. ``None`` (default) makes the cable inextensible, which is what a
        copper bundle is at these loads and saves one degree of freedom per joint.
    damping : float
        Stiffness-proportional (Rayleigh) damping coefficient beta, s: every joint's damping is
        ``beta * stiffness``, so it also converges with ``n_segments``.
    """

    length: float = 1.1
    radius: float = 0.00754
    mass: float = 1.5
    n_segments: int = 50
    bend_stiffness: float = 0.3
    twist_stiffness: float = 0.2
    axial_stiffness: float | None = None
    damping: float = 0.02

    def __post_init__(self) -> None:
        # Documented ranges (docs/ranges.md); the message names the field and its range.
        R.CABLE_LENGTH.check("length (m)", self.length)
        R.CABLE_RADIUS.check("radius (m)", self.radius)
        R.CABLE_MASS.check("mass (kg)", self.mass)
        R.N_SEGMENTS.check("n_segments", self.n_segments)
        R.BEND_STIFFNESS.check("bend_stiffness EI (N·m²)", self.bend_stiffness)
        R.TWIST_STIFFNESS.check("twist_stiffness GJ (N·m²)", self.twist_stiffness)
        if self.axial_stiffness is not None:
            R.AXIAL_STIFFNESS.check("axial_stiffness EA (N)", self.axial_stiffness)
        R.CABLE_DAMPING.check("damping (s)", self.damping)

    @property
    def segment_length(self) -> float:
        """Length of one segment, m."""
        return self.length / self.n_segments

    @property
    def segment_mass(self) -> float:
        """Mass of one segment, kg."""
        return self.mass / self.n_segments

    @property
    def n_nodes(self) -> int:
        """Number of nodes (segment ends), ``n_segments + 1``."""
        return self.n_segments + 1

    @property
    def linear_density(self) -> float:
        """Mass per length, kg/m."""
        return self.mass / self.length

    def joint_bend_stiffness(self) -> float:
        """Bending stiffness of one joint, N·m/rad."""
        return self.bend_stiffness / self.segment_length

    def joint_twist_stiffness(self) -> float:
        """Torsional stiffness of one joint, N·m/rad."""
        return self.twist_stiffness / self.segment_length

    def joint_axial_stiffness(self) -> float | None:
        """Axial stiffness of one joint, N/m (None when inextensible)."""
        if self.axial_stiffness is None:
            return None
        return self.axial_stiffness / self.segment_length

    def scaled(self, lam: float) -> CableSpec:
        """The same cross-section and material, ``lam`` times as long (mass scales with length)."""
        _check_positive("length scale lambda", lam)
        return CableSpec(**{**asdict(self), "length": self.length * lam, "mass": self.mass * lam})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CableSpec:
        """Inverse of :meth:`to_dict`; unknown keys are an error."""
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ConfigError(f"unknown CableSpec fields {sorted(unknown)}; valid: {sorted(known)}")
        return cls(**d)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the spec as a cable file (strict JSON, atomically); returns ``path``."""
        from .jsonio import write_json

        return write_json(path, self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> CableSpec:
        """Read a cable file (as written by :meth:`save` or ``cablefx identify``).

        Every field must be present (``axial_stiffness`` may be ``null``: inextensible), so
        that a misspelt or forgotten field never silently takes the default.

        Raises
        ------
        ConfigError
            The file is missing or not JSON, or a field is missing, unknown, of the wrong type
            or outside its range; the message names the file, the field and the range.
        """
        path = Path(path)
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"cable file {path} does not exist") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ConfigError(f"cable file {path} is not valid JSON ({exc})") from None
        if not isinstance(d, dict):
            raise ConfigError(f"cable file {path} must hold a JSON object of CableSpec fields")
        missing = [f.name for f in fields(cls) if f.name not in d]
        if missing:
            raise ConfigError(f"cable file {path} lacks the fields {missing}")
        try:
            return cls.from_dict(d)
        except (ConfigError, TypeError) as exc:
            raise ConfigError(f"cable file {path}: {exc}") from None
