"""Documented ranges of the numeric settings, enforced by the config dataclasses and the CLI.

A value outside its range is refused with a ``ConfigError`` naming the setting, the range and
the value: a range bounds what a run can cost (``--duration 1e300`` would plan an endless path)
and rules out values that are physically meaningless. The CLI shows each range in ``--help``.
See ``docs/ranges.md`` for the reasoning behind each bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from cablefx.config.errors import ConfigError


@dataclass(frozen=True)
class Range:
    """A closed (or left-open) interval of allowed values.

    Parameters
    ----------
    lo, hi : float
        Bounds, in ``unit``.
    unit : str
        Unit shown in messages and help ("" for counts).
    lo_open : bool
        True: ``lo`` itself is excluded (e.g. a duration must be > 0).
    integer : bool
        Only integers are allowed (bool is not an integer here).
    """

    lo: float
    hi: float
    unit: str = ""
    lo_open: bool = False
    integer: bool = False

    def __str__(self) -> str:
        lo = f"{self.lo:g}" if not self.integer else str(int(self.lo))
        hi = f"{self.hi:g}" if not self.integer else str(int(self.hi))
        text = f"{'(' if self.lo_open else '['}{lo}, {hi}]"
        return f"{text} {self.unit}".rstrip()

    def contains(self, value: float) -> bool:
        """True when ``value`` lies inside the range."""
        above = value > self.lo if self.lo_open else value >= self.lo
        return bool(above and value <= self.hi)

    def check(self, name: str, value: Any) -> Any:
        """``value`` unchanged when it is a number (an int for ``integer``) in the range.

        Raises
        ------
        ConfigError
            Not a number, not finite, not an integer where one is needed, or out of range.
        """
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            kind = "an integer" if self.integer else "a number"
            raise ConfigError(f"{name} must be {kind} in {self}, got {value!r}")
        if self.integer and not isinstance(value, int):
            raise ConfigError(f"{name} must be an integer in {self}, got {value!r}")
        if not math.isfinite(value) or not self.contains(value):
            raise ConfigError(f"{name} must be in {self}, got {value!r}")
        return value


#: Episodes per data set: 1e6 x 25 s is ~40x the paper's 1.2 M samples.
N_EPISODES = Range(1, 1_000_000, integer=True)
#: Recorded seconds per episode: 10 minutes bounds the planned path (speed x duration) and the
#: memory of one episode (~12,000 frames at 20 Hz); the paper records 25 s.
EPISODE_DURATION = Range(0.0, 600.0, "s", lo_open=True)
#: Fewest recorded frames of an episode: velocities and the speed window need two.
MIN_FRAMES = 2
#: Mean Cartesian clamp speed: the UR5e's tool speed limit is ~1 m/s in its default safety
#: configuration and its joints allow ~2-3 m/s at the tool; the paper goes up to 1 m/s.
SPEED = Range(0.0, 2.0, "m/s", lo_open=True)
#: Seeds: NumPy and torch take any non-negative integer; 2**32 - 1 keeps them portable.
SEED = Range(0, 2**32 - 1, integer=True)
#: Worker processes / torch threads.
WORKERS = Range(1, 1024, integer=True)
#: Settling time before recording, s.
SETTLE_TIME = Range(0.0, 60.0, "s")
#: Recording rate, Hz (it must also divide the physics rate, 1 kHz or faster).
RECORD_HZ = Range(1e-3, 1000.0, "Hz")
#: Solver iterations per physics step.
SOLVER_ITERATIONS = Range(1, 10_000, integer=True)
#: Measurement noise σ, mm: beyond 1 m the positions carry no information about a 1 m cable.
NOISE_MM = Range(0.0, 1000.0, "mm")
#: Probability of a missing point.
PROBABILITY = Range(0.0, 1.0)
#: Augmented samples per training sample.
AUGMENT = Range(0.0, 100.0)
#: Largest per-batch rotation about the vertical for training (train --yaw-augment), degrees.
YAW_AUGMENT_DEG = Range(0.0, 180.0, "deg")
#: Restarts of a network's training, best kept.
RUNS = Range(1, 1000, integer=True)
#: Maximum training epochs.
EPOCHS = Range(1, 1_000_000, integer=True)
#: Frames per sequential sample.
HISTORY = Range(1, 1000, integer=True)
#: Feature points of Algorithm 1 (at most the cable's node count, checked later).
FEATURE_POINTS = Range(2, 10_000, integer=True)
#: PLSR segments of Algorithm 1.
SEGMENTS = Range(1, 100_000, integer=True)
#: Calls of the latency measurement (0 skips it).
LATENCY_CALLS = Range(0, 10_000_000, integer=True)
#: Camera exposure time, s (and at most one frame period, 1 / fps: checked by CameraConfig).
EXPOSURE = Range(0.0, 1.0, "s", lo_open=True)
#: Renders averaged per camera frame.
SUBFRAMES = Range(1, 256, integer=True)
#: Largest age of an F/T or joint sample aligned onto a marker frame (``import --max-age``).
ALIGN_MAX_AGE = Range(0.0, 10.0, "s")
#: Camera frame rate: industrial cameras run 30-500 Hz; 1 kHz is the physics rate, and a frame
#: must end on a physics step to be rendered.
CAMERA_FPS = Range(0.0, 1000.0, "Hz", lo_open=True)
#: Largest allowed ONNX-vs-PyTorch difference, N / N·m.
ATOL = Range(0.0, 1e3, "N", lo_open=True)

# Cable and physics settings (config/cable.py, sim/config.py).
#: Cable length: the paper's cable is 1.1 m; Eq. 5 scaling goes to 10x.
CABLE_LENGTH = Range(0.0, 100.0, "m", lo_open=True)
#: Cable mass.
CABLE_MASS = Range(0.0, 1000.0, "kg", lo_open=True)
#: Cable radius.
CABLE_RADIUS = Range(0.0, 1.0, "m", lo_open=True)
#: Bending and torsional stiffness EI, GJ: a 20 mm steel bar has EI ~ 1,600 N·m²; 10⁴ is beyond
#: any cable a UR5e can hold, and the default bundle is 0.3 / 0.2 N·m².
BEND_STIFFNESS = Range(0.0, 1e4, "N·m²", lo_open=True)
TWIST_STIFFNESS = Range(0.0, 1e4, "N·m²", lo_open=True)
#: Axial stiffness EA (None: inextensible): a 10 mm² copper conductor has ~1e6 N.
AXIAL_STIFFNESS = Range(0.0, 1e9, "N", lo_open=True)
#: Rayleigh damping coefficient beta: 0.02 s is used; 10 s would damp every motion away.
CABLE_DAMPING = Range(0.0, 10.0, "s")
#: Rigid segments: every one is a body with 2-3 joints; 2000 is ~40x the default 50.
N_SEGMENTS = Range(2, 2000, integer=True)
#: Kinematic sub-chains and the twist-hinge stride.
N_SUBCHAINS = Range(1, 2000, integer=True)
TWIST_STRIDE = Range(1, 2000, integer=True)
#: Armature of every cable joint, kg·m².
CABLE_ARMATURE = Range(0.0, 1.0, "kg·m²")
#: Waypoint spacing along the chaotic orbit: the number of waypoints is path / spacing, so a
#: spacing below the 1 cm path grid would plan without end.
WAYPOINT_SPACING = Range(0.01, 10.0, "m")
#: Tool tilt away from straight down.
TILT = Range(0.0, 1.5707963267948966, "rad")
#: Cruise-speed factor over the mean speed.
CRUISE_RATIO = Range(1.0, 10.0)
#: Stated measurement noise of ``cablefx identify``, per component: the residual weights, so
#: zero is refused (it would divide by zero).
FORCE_SIGMA = Range(0.0, 1000.0, "N", lo_open=True)
TORQUE_SIGMA = Range(0.0, 100.0, "N·m", lo_open=True)
MARKER_SIGMA = Range(0.0, 1.0, "m", lo_open=True)
#: Physics step: 1 kHz or faster, and no faster than 100 kHz (100x the default's cost).
TIMESTEP = Range(1e-5, 1e-3, "s")
