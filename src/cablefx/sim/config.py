"""Simulation, trajectory and fixture settings, and the named presets."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from cablefx.config import ranges as R
from cablefx.config.cable import CableSpec
from cablefx.config.errors import ConfigError

INTEGRATORS = ("implicitfast", "implicit", "Euler")
SOLVERS = ("Newton", "CG", "PGS")
# Order of the two bending hinges per cable node (docs/cable_model.md, "Hinge order").
HINGE_ORDERS = ("alternating", "yz")
CHAOTIC_SYSTEMS = ("lorenz", "chen", "logistic")
ORIENTATIONS = ("independent", "orbit")
#: The default motion mix (docs/trajectories.md): the paper's chaotic family for half the
#: episodes, smooth closed curves and point-to-point moves with rests for the rest.
DEFAULT_MOTIONS = (("chaotic", 0.5), ("lissajous", 0.25), ("point_to_point", 0.25))
#: What a data set written before the motion families existed was made with (SimConfig.from_dict).
LEGACY_TRAJECTORY = {
    "motions": (("chaotic", 1.0),),
    "orientation": "orbit",
    "yaw": 0.0,
    # Written before the per-episode region and tilt window: the whole box, uniform knots.
    "region_scale": (1.0, 1.0),
    "tilt_edge": 0.0,
}


def _finite(name: str, *values: float) -> None:
    for v in values:
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ConfigError(f"{name} must be a finite number, got {v!r}")


def _vec3(name: str, value: Any) -> None:
    """ConfigError unless ``value`` is a sequence of 3 finite numbers (m)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 3:
        raise ConfigError(f"{name} must have 3 values (m), got {value!r}")
    _finite(name, *value)


def _from_dict(cls: type, d: dict[str, Any]) -> Any:
    known = {f.name for f in fields(cls)}
    unknown = set(d) - known
    if unknown:
        raise ConfigError(
            f"unknown {cls.__name__} fields {sorted(unknown)}; valid: {sorted(known)}"
        )
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


@dataclass(frozen=True)
class SimSettings:
    """Physics settings.

    Parameters
    ----------
    timestep : float
        Physics step, s (1 kHz or faster: at most 0.001).
    record_hz : float
        Recording rate, Hz; must divide the physics rate.
    n_subchains : int
        The cable is split into this many kinematic sub-chains joined by weld constraints;
        short chains keep the mass-matrix factorisation cheap (see docs/cable_model.md).
    twist_stride : int
        A twist hinge sits at every ``twist_stride``-th cable node (and at both clamps), holding
        the torsional compliance of the nodes around it; the other nodes bend only. The twisting
        moment of an isotropic cable is uniform along it, so this leaves the static wrench
        unchanged to second order (≤ 0.3 % measured) while removing 4 of every 5 twist degrees
        of freedom (1.23-1.33x faster per step at the default 5; 1 = a twist hinge at every
        node, as data sets made before this setting existed). See docs/cable_model.md.
    cable_armature : float
        Rotor-like inertia added to every cable joint, kg·m²: it bounds the highest, physically
        irrelevant, zig-zag mode so that 1 kHz is stable.
    hinge_order : {"alternating", "yz"}
        Order of a node's two bending hinges. Two stacked hinges Ry(a) Rz(b) realise a rotation
        whose twist part is a·b/2, which no spring sees; summed over the nodes of a 3-D (non-planar)
        cable that is a first-order error. "alternating" puts y first at even nodes and z first at
        odd ones, so the spurious twists cancel in pairs and the model converges at second order
        in 3-D too (the default since session 4); "yz" (y first everywhere) is the model of data
        sets made before, and old data sets load with it.
    settle_time : float
        Time the scene settles at the first waypoint before recording starts, s. 1 s is
        kept: after 0.3-0.5 s the first recorded wrenches still differ by 1-4 N (of 6-8 N)
        from a 2 s settle, after 1 s by 0.1-1 N (docs/trajectories.md).
    """

    timestep: float = 0.001
    record_hz: float = 20.0
    n_subchains: int = 10
    twist_stride: int = 5
    integrator: str = "implicitfast"
    solver: str = "Newton"
    solver_iterations: int = 20
    cable_armature: float = 1e-4
    hinge_order: str = "alternating"
    settle_time: float = 1.0
    max_qacc: float = 1e6

    def __post_init__(self) -> None:
        _finite("timestep", self.timestep)
        if not 0 < self.timestep <= 0.001:
            raise ConfigError(
                f"timestep must be in (0, 0.001] s (1 kHz or faster), got {self.timestep}"
            )
        # A denormal step made 1 / (timestep x record_hz) overflow (found by the fuzz test).
        R.TIMESTEP.check("timestep (s)", self.timestep)
        _finite("record_hz", self.record_hz)
        R.RECORD_HZ.check("record_hz (Hz)", self.record_hz)  # before dividing by it
        ratio = 1.0 / (self.timestep * self.record_hz) if self.record_hz > 0 else -1
        if self.record_hz <= 0 or abs(ratio - round(ratio)) > 1e-6:
            raise ConfigError(
                f"record_hz must be > 0 and divide the physics rate {1 / self.timestep:g} Hz, "
                f"got {self.record_hz}"
            )
        if not isinstance(self.n_subchains, int) or self.n_subchains < 1:
            raise ConfigError(f"n_subchains must be an integer >= 1, got {self.n_subchains!r}")
        if (
            isinstance(self.twist_stride, bool)
            or not isinstance(self.twist_stride, int)
            or self.twist_stride < 1
        ):
            raise ConfigError(f"twist_stride must be an integer >= 1, got {self.twist_stride!r}")
        if self.integrator not in INTEGRATORS:
            raise ConfigError(f"unknown integrator {self.integrator!r}; valid: {list(INTEGRATORS)}")
        if self.solver not in SOLVERS:
            raise ConfigError(f"unknown solver {self.solver!r}; valid: {list(SOLVERS)}")
        if self.hinge_order not in HINGE_ORDERS:
            raise ConfigError(
                f"unknown hinge_order {self.hinge_order!r}; valid: {list(HINGE_ORDERS)}"
            )
        _finite("cable_armature", self.cable_armature)
        _finite("settle_time", self.settle_time)
        if self.cable_armature < 0 or self.settle_time < 0:
            raise ConfigError("cable_armature and settle_time must be >= 0")
        # Documented ranges (docs/ranges.md): bound the cost of a run.
        R.SETTLE_TIME.check("settle_time (s)", self.settle_time)
        R.SOLVER_ITERATIONS.check("solver_iterations", self.solver_iterations)
        R.N_SUBCHAINS.check("n_subchains", self.n_subchains)
        R.TWIST_STRIDE.check("twist_stride", self.twist_stride)
        R.CABLE_ARMATURE.check("cable_armature (kg·m²)", self.cable_armature)

    @property
    def steps_per_record(self) -> int:
        """Physics steps between two recorded frames."""
        return round(1.0 / (self.timestep * self.record_hz))


def _fraction_range(cfg: Any, name: str) -> None:
    """Check ``cfg.<name>`` is (low, high) with 0 < low <= high <= 1; store it as a tuple."""
    v = getattr(cfg, name)
    if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 2:
        raise ConfigError(f"{name} must be (low, high) fractions, got {v!r}")
    _finite(name, *v)
    if not 0 < v[0] <= v[1] <= 1:
        raise ConfigError(f"{name} must satisfy 0 < low <= high <= 1, got {tuple(v)}")
    object.__setattr__(cfg, name, (float(v[0]), float(v[1])))


@dataclass(frozen=True)
class TrajectoryConfig:
    """Gripper trajectories inside a workspace box (robot base frame, m).

    Parameters
    ----------
    motions : tuple of (str, float)
        Motion families and their weights; each episode draws one family with these
        probabilities (names of ``cablefx.sim.motions`` registry: 'chaotic', 'lissajous',
        'point_to_point', or one registered with ``register_trajectory``).
    system : str
        Chaotic system that generates the waypoints of the 'chaotic' family: 'lorenz', 'chen'
        or 'logistic'.
    center, half_size : tuple of 3 floats
        Workspace box for the clamp origin, m.
    region_scale : (float, float)
        Per episode, the motion runs in a sub-box of the workspace box: its half-size is the
        box's times a factor drawn uniformly in this range, placed uniformly inside the box
        (smaller regions: tighter turns, higher accelerations at a given speed, and clamp
        positions near the box's faces). ``(1, 1)``: the whole box, nothing drawn.
    orientation : str
        'independent' (default): the tool tilts about world x and about world y, and spins
        about its own axis, each drawn independently of the others and of the path.
        'orbit': the legacy coupling of the tilt to the chaotic orbit (chaotic family only;
        how data sets made before the motion families were generated).
    tilt : float
        'independent': largest tilt about world x and about world y (each), rad.
        'orbit': largest tilt of the tool axis away from straight down, rad.
    yaw : float
        Largest spin of the tool about its own axis ('independent'), rad.
    tilt_edge : float
        'independent': per episode and tilt axis, the probability that the axis keeps to the
        edge of its range for the whole episode (knots in [0.6, 1] x ``tilt`` on one side,
        ``cablefx.sim.orientation.EDGE_BAND``); otherwise its knots are uniform over the range.
        0: always uniform, nothing drawn.
    tilt_floor : float
        In [0, 1): with > 0 every orientation knot tilts by at least ``tilt_floor * tilt`` about
        each axis (a fixed sign per episode): the edge of the range, for held-out tests.
    orientation_spacing : float
        Path length between two independent orientation knots, m.
    speed_range : (float, float)
        Mean Cartesian clamp speed, m/s; each episode draws one (log-uniform).
    waypoint_spacing : float
        Distance along the chaotic orbit between two waypoints (B-spline control points), m.
    max_joint_velocity : float
        rad/s; the reference respects it (UR5e: pi rad/s; the servo overshoots the reference by up
        to ~6 %, so it is kept 11 % below).
    max_joint_acceleration, max_wrist_acceleration : float
        rad/s², joints 1-3 and joints 4-6; chosen so that the servo stays within the UR5e
        torque limits (docs/trajectories.md).
    max_clamp_acceleration : float
        Cartesian clamp acceleration bound, m/s².
    max_cruise_ratio : float
        The clamp may cruise up to this factor faster than the requested mean speed on
        straight stretches, to make up for the slow-downs in curves.
    """

    motions: tuple[tuple[str, float], ...] = DEFAULT_MOTIONS
    system: str = "lorenz"
    center: tuple[float, float, float] = (0.45, 0.0, 0.33)
    half_size: tuple[float, float, float] = (0.25, 0.45, 0.2)
    region_scale: tuple[float, float] = (0.5, 1.0)
    orientation: str = "independent"
    tilt: float = 0.42
    yaw: float = 0.35
    tilt_edge: float = 0.4
    tilt_floor: float = 0.0
    orientation_spacing: float = 0.5
    speed_range: tuple[float, float] = (0.1, 1.0)
    waypoint_spacing: float = 0.3
    max_joint_velocity: float = 2.8
    max_joint_acceleration: float = 50.0
    max_wrist_acceleration: float = 80.0
    max_clamp_acceleration: float = 16.0
    max_cruise_ratio: float = 1.8

    def __post_init__(self) -> None:
        self._check_motions()
        if self.system not in CHAOTIC_SYSTEMS:
            raise ConfigError(
                f"unknown chaotic system {self.system!r}; valid: {list(CHAOTIC_SYSTEMS)}"
            )
        _vec3("center", self.center)
        _vec3("half_size", self.half_size)
        if min(self.half_size) < 0:
            raise ConfigError(f"half_size must be >= 0, got {self.half_size}")
        sr = self.speed_range
        if isinstance(sr, (str, bytes)) or not hasattr(sr, "__len__") or len(sr) != 2:
            raise ConfigError(f"speed_range must be (low, high) in m/s, got {sr!r}")
        lo, hi = sr
        _finite("speed_range", lo, hi)
        if not 0 < lo <= hi:
            raise ConfigError(
                f"speed_range must satisfy 0 < low <= high (m/s), got {self.speed_range}"
            )
        # The planned path is speed x duration long: an upper bound keeps it finite.
        R.SPEED.check("speed_range high (m/s)", hi)
        R.WAYPOINT_SPACING.check("waypoint_spacing (m)", self.waypoint_spacing)
        R.TILT.check("tilt (rad)", self.tilt)
        R.CRUISE_RATIO.check("max_cruise_ratio", self.max_cruise_ratio)
        positive = (
            "waypoint_spacing",
            "max_joint_velocity",
            "max_joint_acceleration",
            "max_wrist_acceleration",
            "max_clamp_acceleration",
        )
        for name in ("tilt", "max_cruise_ratio", *positive):
            _finite(name, getattr(self, name))
            if name in positive and getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.max_cruise_ratio < 1:
            raise ConfigError(f"max_cruise_ratio must be >= 1, got {self.max_cruise_ratio}")
        self._check_orientation()

    def _check_motions(self) -> None:
        # JSON gives lists: store tuples so the config stays hashable and compares equal.
        try:
            pairs = tuple((str(n), w) for n, w in self.motions)
        except (TypeError, ValueError):
            raise ConfigError(
                f"motions must be (name, weight) pairs, got {self.motions!r}"
            ) from None
        object.__setattr__(self, "motions", pairs)
        if not pairs:
            raise ConfigError("motions must name at least one motion family")
        names = [n for n, _ in pairs]
        if len(set(names)) != len(names):
            raise ConfigError(f"motions name a family twice: {names}")
        for name, w in pairs:
            _finite(f"motion weight of {name!r}", w)
            if w <= 0:
                raise ConfigError(f"motion weight of {name!r} must be > 0, got {w}")
        from cablefx.sim.motions import check_names  # lazy: the registry imports this module

        check_names(names)

    def _check_orientation(self) -> None:
        if self.orientation not in ORIENTATIONS:
            raise ConfigError(
                f"unknown orientation {self.orientation!r}; valid: {list(ORIENTATIONS)}"
            )
        if self.orientation == "orbit" and [n for n, _ in self.motions] != ["chaotic"]:
            raise ConfigError("orientation 'orbit' exists only for motions (('chaotic', 1.0),)")
        for name in ("yaw", "tilt_edge", "tilt_floor", "orientation_spacing"):
            _finite(name, getattr(self, name))
        if not 0 <= self.tilt < math.pi / 2 or not 0 <= self.yaw <= math.pi:
            raise ConfigError(
                f"tilt must be in [0, pi/2) and yaw in [0, pi] rad, got {self.tilt}, {self.yaw}"
            )
        _fraction_range(self, "region_scale")
        if not 0 <= self.tilt_edge <= 1:
            raise ConfigError(f"tilt_edge must be a probability in [0, 1], got {self.tilt_edge}")
        if not 0 <= self.tilt_floor < 1:
            raise ConfigError(f"tilt_floor must be in [0, 1), got {self.tilt_floor}")
        if self.orientation_spacing <= 0:
            raise ConfigError(f"orientation_spacing must be > 0 m, got {self.orientation_spacing}")


#: How the fixture's roll is chosen (``FixtureConfig.initial_twist``).
INITIAL_TWISTS = ("fixed", "untwisted")


@dataclass(frozen=True)
class FixtureConfig:
    """The ground fixture holding the far end (the paper's positioning robot).

    The fixture's clamp +x axis points straight up (the cable leaves it upwards); before each
    episode its position is drawn uniformly in the box ``center ± half_size`` (robot base frame,
    m; the robot stands on a table, the fixture is on the floor below it), as the paper's
    positioning robot moves the fixed end before each trajectory (docs/trajectories.md). Its
    roll about the vertical is a random twist in ``±twist_range`` rad.

    ``initial_twist`` says how that roll is found. ``"fixed"`` (default): the fixture keeps its
    world orientation and rolls by the random twist only, as a fixture whose positioning robot
    translates it does; the initial cable then holds the twist its geometry implies (parallel
    transport of the gripper's frame along the initial shape against the fixture's frame), a
    function of where the clamps are, not of any earlier installation. This is what every
    data set so far was generated with, bit for bit (the docstring said "untwisted", which it
    is not: docs/cable_model.md, "The initial twist"). ``"untwisted"``: the roll cancels that
    transported twist (``sim.initial_shape.end_twist``), so each episode starts as if the cable
    had been installed untwisted at its first pose; measured, it makes every model worse.
    The default is left out of ``SimConfig.to_dict`` so that data sets written before the
    option existed keep their configuration and can be resumed.
    """

    center: tuple[float, float, float] = (0.4, 0.0, -0.3)
    half_size: tuple[float, float, float] = (0.12, 0.15, 0.0)
    twist_range: float = 0.3
    initial_twist: str = "fixed"

    def __post_init__(self) -> None:
        _vec3("fixture center", self.center)
        _vec3("fixture half_size", self.half_size)
        _finite("twist_range", self.twist_range)
        if self.initial_twist not in INITIAL_TWISTS:
            raise ConfigError(
                f"fixture initial_twist must be one of {list(INITIAL_TWISTS)}, "
                f"got {self.initial_twist!r}"
            )


@dataclass(frozen=True)
class SimConfig:
    """Everything that determines a generated data set (with the package version)."""

    cable: CableSpec = field(default_factory=CableSpec)
    sim: SimSettings = field(default_factory=SimSettings)
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    fixture: FixtureConfig = field(default_factory=FixtureConfig)
    n_episodes: int = 40
    episode_duration: float = 25.0
    seed: int = 0
    preset: str = "custom"

    def __post_init__(self) -> None:
        R.N_EPISODES.check("n_episodes", self.n_episodes)
        R.EPISODE_DURATION.check("episode_duration (s)", self.episode_duration)
        R.SEED.check("seed", self.seed)
        if self.frames_per_episode < R.MIN_FRAMES:
            # A 0- or 1-frame episode has no velocity and no speed window: refuse it here
            # rather than write episodes that every consumer would have to special-case.
            raise ConfigError(
                f"episode_duration {self.episode_duration:g} s records "
                f"{self.frames_per_episode} frames at {self.sim.record_hz:g} Hz; at least "
                f"{R.MIN_FRAMES} are needed (>= {R.MIN_FRAMES / self.sim.record_hz:g} s)"
            )

    @property
    def frames_per_episode(self) -> int:
        """Recorded frames per episode."""
        return int(round(self.episode_duration * self.sim.record_hz))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the fixture's default ``initial_twist`` left out: see there)."""
        d = asdict(self)
        if d["fixture"]["initial_twist"] == "fixed":
            del d["fixture"]["initial_twist"]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SimConfig:
        """Inverse of :meth:`to_dict`."""
        d = dict(d)
        # Data sets written before twist_stride / hinge_order existed had a twist hinge at every
        # node and the y bending hinge first everywhere.
        sim = {"twist_stride": 1, "hinge_order": "yz", **d.pop("sim", {})}
        parts = {
            "cable": CableSpec.from_dict(d.pop("cable", {})),
            "sim": _from_dict(SimSettings, sim),
            # Written before the motion families: chaotic only, tilt coupled to the orbit.
            "trajectory": _from_dict(
                TrajectoryConfig, {**LEGACY_TRAJECTORY, **d.pop("trajectory", {})}
            ),
            # Without initial_twist: "fixed", the default (to_dict leaves it out).
            "fixture": _from_dict(FixtureConfig, d.pop("fixture", {})),
        }
        return _from_dict(cls, {**d, **parts})

    def replace(self, **changes: Any) -> SimConfig:
        """A copy with some top-level fields changed (validated again)."""
        return SimConfig(**{**{f.name: getattr(self, f.name) for f in fields(self)}, **changes})


PRESETS: dict[str, dict[str, Any]] = {
    # 80 x 12.5 s at 20 Hz = 20,000 samples: the small built-in default. As many frames as
    # 40 x 25 s, twice the per-episode draws (fixture, region, edge-held tilts, family, speed)
    # for +4 % simulated time (settling); docs/trajectories.md, section 12.
    "quick": {"n_episodes": 80, "episode_duration": 12.5},
    # ~1.2 M samples as in the paper: 2,400 x 25 s at 20 Hz.
    "paper": {"n_episodes": 2400, "episode_duration": 25.0},
}


def get_preset(name: str) -> SimConfig:
    """The named preset's configuration; unknown names list the valid ones."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; valid: {sorted(PRESETS)}")
    return SimConfig(preset=name, **PRESETS[name])
