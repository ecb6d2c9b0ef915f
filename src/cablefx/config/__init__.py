"""Configuration dataclasses, validated on construction and saved as JSON beside their outputs."""

from .cable import CableSpec
from .errors import CablefxError, ConfigError, DataError, SimulationError
from .robot import UR5E, GripperSpec, RobotSpec

__all__ = [
    "UR5E",
    "CableSpec",
    "CablefxError",
    "ConfigError",
    "DataError",
    "GripperSpec",
    "RobotSpec",
    "SimulationError",
]
