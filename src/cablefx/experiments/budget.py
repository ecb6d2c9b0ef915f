"""Per-preset budgets of ``cablefx reproduce``: data size, training budgets, sweep sizes, estimates.

One frozen dataclass holds every number that decides how much work a reproduce run does, so that
the report can state each budget and ``results/budget.json`` records exactly what ran.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from cablefx.config.cable import CableSpec
from cablefx.config.errors import ConfigError
from cablefx.config.jsonio import write_json

#: The experiment stages (what ``cablefx experiment NAME`` runs), in execution order: each reads
#: the simulate / configure / train stages and writes one paper table or figure.
EXPERIMENT_STAGES: tuple[str, ...] = (
    "table1",
    "table2",
    "table3",
    "fig8",
    "fig9",
    "timing",
    "control",
    "camera",
    "generalization",
)

#: Stage names in execution order (the report is always last).
STAGE_ORDER: tuple[str, ...] = (
    "simulate",
    "configure",
    "train",
    "train_noisy",
    *EXPERIMENT_STAGES,
    "report",
)

#: The models of Table 3 / Fig. 6 trained by the ``train`` stage: run name -> (model, repr, m).
#: Representations follow the paper: RF for MLP and bi-LSTM, EFM for CNN and RCEN; PLSR0 is the
#: preliminary study's 32-point model, PLSR1 the same with the 10 configured points.
DEFAULT_RUNS: dict[str, tuple[str, str, int]] = {
    "rigid": ("rigid", "rf", 10),
    "plsr0": ("plsr", "rf", 32),
    "plsr1": ("plsr", "rf", 10),
    "mlp": ("mlp", "rf", 10),
    "cnn": ("cnn", "efm", 10),
    "bilstm": ("bilstm", "rf_seq", 10),
    "rcen": ("rcen", "efm", 10),
}

#: The methods in the paper's order (Table 3, the timing table): simple to learned.
METHOD_ORDER: tuple[str, ...] = tuple(DEFAULT_RUNS)


def in_method_order(names: Any) -> list[str]:
    """``names`` (run names) with the paper's methods first, in :data:`METHOD_ORDER`, then the
    others in their given order."""
    names = list(names)
    return [n for n in METHOD_ORDER if n in names] + [n for n in names if n not in METHOD_ORDER]


TABLE2_NOISE_MM: tuple[float, ...] = (0.0, 0.1, 0.2, 0.333, 0.5, 1.0, 2.0, 5.0, 10.0)


def _pos_int(name: str, value: Any, minimum: int = 1) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"budget {name} must be an integer >= {minimum}, got {value!r}")


@dataclass(frozen=True)
class ReproduceBudget:
    """Everything a ``cablefx reproduce`` preset decides.

    Parameters
    ----------
    preset : str
        'quick' or 'paper' (or a custom name).
    seed : int
        Base seed of every stage (data, splits, noise, initialisation).
    n_episodes, episode_duration : int, float
        Simulated data: episodes × seconds (20 Hz recording).
    m : int
        Configured feature points (the paper: 10).
    configure_max_samples : int
        Frames given to Algorithm 1 (evenly subsampled), to bound its memory at paper scale.
    headline_max_epochs, headline_runs : int
        The headline RCEN: epoch cap (early stopping decides) and best-of-N runs.
    model_max_epochs, model_runs : int
        The other Table 3 models in the ``train`` stage.
    sweep_max_epochs, sweep_runs : int
        Every training inside the Table 1 and Table 2 sweeps and the noisy half of Table 3.
    noisy_mm : float
        σ of the "noisy measurement" training of Table 3 / Fig. 6, mm.
    table2_noise_mm : tuple of float
        The noise levels of Table 2, mm.
    runs : dict
        Run name -> (model, representation, m) trained by the ``train`` stage.
    run_params : dict
        Run name -> model hyperparameters (``channels``, ``batch_size``, ``patience``, ...) of
        the ``train`` stage and of the noisy half of Table 3.
    sweep_params : dict
        Model name -> hyperparameters of the Table 1 / Table 2 sweep trainings.
    sweep_max_samples : int
        Training frames per sweep training (evenly drawn at random; 0 = all).
    estimates : dict
        Stage -> expected wall seconds on 2 cores, for the time-left display before a stage has
        been measured once.
    table1_headline_budget : bool
        Train Table 1's rows with the headline RCEN's budget (its hyperparameters, epoch cap
        and every training frame) instead of the sweep budget: at the quick sweep's 8 epochs on
        10k frames the 9×9 EFM, whose first dense layer is 9× wider than the 3×3 FM's, is still
        under-fitted (training loss above FM's), so the table would rank convergence speed,
        not the encodings.
    gripper_velocity : {"twist", "difference"}
        Node 0's velocity in the ``train`` stage's runs (``train(..., gripper_velocity=)``,
        recorded in each run's config.json); "twist" by default, as ``cablefx train``.
    camera_seconds : float
        Seconds recorded per requested speed by the camera experiment (rendered frames cost
        ~0.3 s each on 2 cores, 20 per simulated second).
    cable : CableSpec or None
        The simulated cable (``reproduce --cable``); None: the simulator's default. It enters
        the simulate stage's configuration, so a different cable never reuses cached stages.
    headline_mirror : bool
        Train every headline-budget RCEN (the train, train_noisy and control stages', Table 1's
        rows at the headline budget) with the training episodes' mirror images too
        (``train(..., mirror=True)``, ``cablefx.data.mirror``): twice the samples per epoch
        from the same simulation (the quick preset runs 18 headline epochs with it, not 30).
    headline_yaw_deg : float
        Turn every headline-budget RCEN's training samples about the vertical by a random
        angle in ± this many degrees, drawn afresh per mini-batch
        (``train(..., yaw_augment_deg=)``, ``cablefx.models.augment``): the same training
        steps. 0 = off.
    tool_axis : bool
        Give every feature-point run (every run of the train, train_noisy and control stages
        but the rigid baseline, and every Table 1 row) the clamp's axis as one more input
        point (``train(..., tool_axis=True)``, docs/estimator.md, "The tool axis"): the robot
        knows its orientation from its encoders, and the axis sets the cable's bending
        moment at the clamp. The quick preset turns it on, the paper preset keeps the paper's
        inputs.
    heldout_episodes : int
        Episodes per held-out family of the generalization stage (of at most 10 s each). Its
        × figures are ratios of error ratios, and two episodes moved them by several tenths
        with the draw; eight give 90 % episode-bootstrap intervals of about ±0.15-0.3
        (docs/experiments.md, "Generalization").
    """

    preset: str
    seed: int = 0
    n_episodes: int = 40
    episode_duration: float = 25.0
    m: int = 10
    configure_max_samples: int = 50_000
    headline_max_epochs: int = 200
    headline_runs: int = 1
    model_max_epochs: int = 30
    model_runs: int = 1
    sweep_max_epochs: int = 5
    sweep_runs: int = 1
    noisy_mm: float = 2.0
    table2_noise_mm: tuple[float, ...] = TABLE2_NOISE_MM
    runs: dict[str, tuple[str, str, int]] = field(default_factory=lambda: dict(DEFAULT_RUNS))
    run_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    sweep_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    sweep_max_samples: int = 0
    estimates: dict[str, float] = field(default_factory=dict)
    camera_seconds: float = 2.5
    table1_headline_budget: bool = False
    gripper_velocity: str = "twist"
    cable: CableSpec | None = None
    headline_mirror: bool = False
    headline_yaw_deg: float = 0.0
    tool_axis: bool = False
    heldout_episodes: int = 8

    def __post_init__(self) -> None:
        if isinstance(self.cable, dict):  # from budget.json
            object.__setattr__(self, "cable", CableSpec.from_dict(self.cable))
        if self.cable is not None and not isinstance(self.cable, CableSpec):
            raise ConfigError(f"budget cable must be a CableSpec or None, got {self.cable!r}")
        if not isinstance(self.preset, str) or not self.preset:
            raise ConfigError(f"budget preset must be a non-empty string, got {self.preset!r}")
        _pos_int("seed", self.seed, 0)
        for name in (
            "n_episodes",
            "configure_max_samples",
            "headline_max_epochs",
            "headline_runs",
            "model_max_epochs",
            "model_runs",
            "heldout_episodes",
            "sweep_max_epochs",
            "sweep_runs",
        ):
            _pos_int(name, getattr(self, name))
        _pos_int("m", self.m, 2)
        _pos_int("sweep_max_samples", self.sweep_max_samples, 0)
        if not isinstance(self.tool_axis, bool):
            raise ConfigError(f"budget tool_axis must be true or false, got {self.tool_axis!r}")
        if not isinstance(self.headline_mirror, bool):
            raise ConfigError(
                f"budget headline_mirror must be true or false, got {self.headline_mirror!r}"
            )
        yaw = self.headline_yaw_deg
        if isinstance(yaw, bool) or not isinstance(yaw, int | float) or not 0 <= yaw <= 180:
            raise ConfigError(f"budget headline_yaw_deg must be in [0, 180] degrees, got {yaw!r}")
        if not isinstance(self.table1_headline_budget, bool):
            raise ConfigError(
                f"budget table1_headline_budget must be true or false, "
                f"got {self.table1_headline_budget!r}"
            )
        if self.gripper_velocity not in ("twist", "difference"):
            raise ConfigError(
                f"budget gripper_velocity must be 'twist' or 'difference', "
                f"got {self.gripper_velocity!r}"
            )
        for name in ("run_params", "sweep_params"):
            v = getattr(self, name)
            if not isinstance(v, dict) or not all(isinstance(x, dict) for x in v.values()):
                raise ConfigError(f"budget {name} must map names to dicts, got {v!r}")
        for name in ("episode_duration", "noisy_mm", "camera_seconds"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ConfigError(f"budget {name} must be a positive finite number, got {v!r}")
        noise = tuple(self.table2_noise_mm)
        if not noise or any(not math.isfinite(s) or s < 0 for s in noise):
            raise ConfigError(f"table2_noise_mm must be non-empty and >= 0, got {noise}")
        object.__setattr__(self, "table2_noise_mm", tuple(float(s) for s in noise))
        if "rcen" not in self.runs:
            raise ConfigError("budget runs must include the headline 'rcen'")
        for name, spec in self.runs.items():
            if len(spec) != 3:
                raise ConfigError(f"run {name!r} must be (model, representation, m), got {spec}")
            _pos_int(f"runs[{name!r}].m", spec[2], 2)
        object.__setattr__(self, "runs", {k: tuple(v) for k, v in self.runs.items()})
        unknown = set(self.estimates) - set(STAGE_ORDER)
        if unknown:
            raise ConfigError(f"estimates for unknown stages {sorted(unknown)}")
        if any(not math.isfinite(v) or v < 0 for v in self.estimates.values()):
            raise ConfigError("stage estimates must be finite seconds >= 0")

    @property
    def n_samples(self) -> int:
        """Recorded frames of the simulated data set (20 Hz)."""
        return int(round(self.n_episodes * self.episode_duration * 20.0))

    def estimate(self, stage: str) -> float:
        """Expected wall seconds of ``stage`` (60 s when the preset gives none)."""
        return float(self.estimates.get(stage, 60.0))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (tuples become lists)."""
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ReproduceBudget:
        """Inverse of :meth:`to_dict`; unknown keys are a ConfigError."""
        known = {f.name for f in fields(cls)}
        if set(d) - known:
            raise ConfigError(f"unknown budget fields {sorted(set(d) - known)}")
        return cls(**d)

    def replace(self, **changes: Any) -> ReproduceBudget:
        """A validated copy with some fields changed."""
        return ReproduceBudget(
            **{**{f.name: getattr(self, f.name) for f in fields(self)}, **changes}
        )

    def save(self, path: str | Path) -> Path:
        """Write as JSON (``results/budget.json``)."""
        path = Path(path)
        return write_json(path, self.to_dict())

    def rows(self) -> list[tuple[str, str]]:
        """(budget, value) rows for the report, every field that decides the amount of work."""
        out = [
            (
                "simulated data",
                f"{self.n_episodes} episodes × {self.episode_duration:g} s "
                f"= {self.n_samples:,} samples at 20 Hz",
            ),
            ("feature points m", str(self.m)),
            ("Algorithm 1 samples (max)", f"{self.configure_max_samples:,}"),
            (
                "headline RCEN",
                f"early stopping, ≤ {self.headline_max_epochs} epochs, "
                f"best of {self.headline_runs} run(s)"
                + (", with the training episodes' mirror images" if self.headline_mirror else "")
                + (
                    f", turned about the vertical by up to ±{self.headline_yaw_deg:g}° per batch"
                    if self.headline_yaw_deg
                    else ""
                ),
            ),
            (
                "other Table 3 models",
                f"≤ {self.model_max_epochs} epochs, best of {self.model_runs} run(s)",
            ),
            (
                "Table 1 / Table 2 / noisy Table 3 sweeps",
                f"≤ {self.sweep_max_epochs} epochs, best of {self.sweep_runs} run(s)",
            ),
            (
                "Table 1 trainings",
                "the headline RCEN's budget (all frames)"
                if self.table1_headline_budget
                else "the sweep budget",
            ),
            (
                "sweep training frames",
                "all" if not self.sweep_max_samples else f"≤ {self.sweep_max_samples:,}",
            ),
            ("noisy training σ (Table 3)", f"{self.noisy_mm:g} mm"),
            ("Table 2 σ levels", ", ".join(f"{s:g}" for s in self.table2_noise_mm) + " mm"),
            ("camera experiment", f"{self.camera_seconds:g} s per speed"),
            ("held-out episodes per generalization family", str(self.heldout_episodes)),
            ("gripper (node 0) velocity of the trained runs", self.gripper_velocity),
            ("tool axis as an input point", "yes" if self.tool_axis else "no"),
            ("seed", str(self.seed)),
        ]
        if self.cable is not None:
            c = self.cable
            out.append(("cable", f"{c.mass:g} kg, EI {c.bend_stiffness:g} N·m², GJ "
                        f"{c.twist_stiffness:g} N·m², {c.length:g} m (--cable)"))  # fmt: skip
        for name, params in self.run_params.items():
            out.append((f"{name} hyperparameters", json.dumps(params)))
        for name, params in self.sweep_params.items():
            out.append((f"sweep {name} hyperparameters", json.dumps(params)))
        return out


#: experiments.host_speed.probe_seconds (s) at the start of the reproduce whose stage times
#: are the estimates below (session 8, 285294d, pipeline.json's host.probe_s). A run scales
#: every preset estimate by its own probe over this one (HostSpeed.factor): the first time
#: left of session 7 showed 47 % of the wall time on a host 2.6x slower than the estimates'.
PROBE_REFERENCE_S = 0.142137

_QUICK_ESTIMATES = {
    # Wall seconds of each stage in session 8's fresh quick reproduce (285294d, 1238 s), on
    # the project's 2-core host with nothing else running, as the stages run now: up to two
    # side by side with 1 thread each, simulate and timing alone. They hold for that host's
    # speed on that day; HostSpeed scales them to this one's, HostLoad.slowdown to its load,
    # the measured times of the last run replace them, and the time left is the schedule's
    # length (experiments._schedule.makespan), not their sum.
    "simulate": 120.0,
    "configure": 3.0,
    # train, train_noisy: session 13's run with the tool axis (571 and 575 s at 18 headline
    # epochs; before it 404 and 412 s beside it), plus the two epochs of the 20-epoch cap
    "train": 600.0,
    "train_noisy": 600.0,
    "table1": 400.0,
    "table2": 459.0,
    # table3 now only reads both halves and draws Fig. 6: its process start, mostly
    "table3": 5.0,
    # tiny stages: mostly the start of their own process (imports, ~2-5 s)
    "fig8": 4.0,
    "fig9": 4.0,
    "timing": 15.0,
    # control: the benchmark alone; its cable model is train_noisy's RCEN
    "control": 82.0,
    "camera": 73.0,
    "generalization": 63.0,  # 8 episodes per family since session 13 (2 before: 26 s)
    "report": 1.0,
}

#: Quick-preset hyperparameters, sized so the whole quick reproduce fits ~25 min on 2 cores:
#: RCEN on the 9×9 EFM costs ~10× a 3×3 map per sample, so the headline uses 16 channels
#: (conv cost ∝ channels²). With a constant rate and patience 3 it stopped at ~25 epochs while
#: the validation loss still fell (bs 512, lr 2e-3); a cosine decay of lr 2e-3 over the whole
#: 30-epoch cap (headline_max_epochs) at batch 256 cut the held-out mean force error from
#: 0.485 to 0.337 N (docs/models.md, "Headline training budget"; the cap is 20 epochs of twice
#: the samples since the mirror images, headline_mirror). Patience 6 is a guard only:
#: under the decaying rate the validation loss never went > 3 epochs without a new best.
#: The paper preset keeps the models' defaults, plus the same schedule for the headline.
_QUICK_RUN_PARAMS: dict[str, dict[str, Any]] = {
    "rcen": {
        "channels": 16,
        "batch_size": 256,
        "lr": 2e-3,
        "lr_schedule": "cosine",
        "patience": 6,
    },
    "cnn": {"channels": [16, 16, 32, 32, 32, 32], "batch_size": 512, "lr": 2e-3, "patience": 3},
    "mlp": {"batch_size": 512, "patience": 4},
    "bilstm": {"hidden_size": 32, "batch_size": 512, "lr": 2e-3, "patience": 3},
}
#: The sweeps' RCEN: the headline's net on ≤ sweep_max_samples frames, a few epochs.
_QUICK_SWEEP_PARAMS: dict[str, dict[str, Any]] = {
    "rcen": {"channels": 16, "batch_size": 256, "lr": 2e-3, "patience": 2},
    **{k: v for k, v in _QUICK_RUN_PARAMS.items() if k != "rcen"},
}

#: The presets side by side, field: (quick, paper); a field not named keeps its default.
_PRESET_FIELDS: dict[str, tuple[Any, Any]] = {
    # the simulator's presets (sim.config.PRESETS); quick: 20,000 frames in 80 episodes
    "n_episodes": (80, 2400),
    "episode_duration": (12.5, 25.0),
    "configure_max_samples": (50_000, 200_000),
    # The cosine schedule spans the cap, so the cap sets the length of the decay; the paper's
    # headline patience is 20 % of its cap. The quick headline trains on the mirror images too
    # (twice the samples per epoch, ~1.9x the epoch's wall time): 18 epochs beat 30 without
    # them everywhere for ~1.1x the headline trainings (docs/trajectories.md, "Mirror images
    # as training data"). With the tool axis, 20 epochs take RCEN below a PLSR1 given the same
    # inputs by 68 % (18: 66.9 %, under the 67 % target) and the whole split to 6.4 %
    # ("The tool axis with the rotations"). The paper preset keeps the paper's data.
    "headline_max_epochs": (20, 200),
    "headline_mirror": (True, False),
    "headline_yaw_deg": (180.0, 0.0),
    "headline_runs": (1, 5),
    "heldout_episodes": (8, 24),
    # The robot's own orientation as an input (measured: docs/trajectories.md, "The tool axis
    # with the rotations"); the paper preset keeps the paper's inputs.
    "tool_axis": (True, False),
    "model_max_epochs": (15, 500),
    "model_runs": (1, 5),
    "sweep_max_epochs": (8, 500),
    "sweep_runs": (1, 5),
    "run_params": (_QUICK_RUN_PARAMS, {"rcen": {"lr_schedule": "cosine", "patience": 40}}),
    "sweep_params": (_QUICK_SWEEP_PARAMS, {}),
    "sweep_max_samples": (10_000, 0),
    "table1_headline_budget": (True, False),
    "estimates": (_QUICK_ESTIMATES, {k: v * 60.0 for k, v in _QUICK_ESTIMATES.items()}),
}

PRESETS: dict[str, ReproduceBudget] = {
    name: ReproduceBudget(preset=name, **{k: v[i] for k, v in _PRESET_FIELDS.items()})
    for i, name in enumerate(("quick", "paper"))
}


def get_budget(preset: str) -> ReproduceBudget:
    """The budget of a named preset; unknown names list the valid ones."""
    if preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; valid: {sorted(PRESETS)}")
    return PRESETS[preset]
