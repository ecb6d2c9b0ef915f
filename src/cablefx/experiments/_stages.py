"""The real stages of ``cablefx reproduce`` and the small API through which they call the parts.

Each function takes a :class:`~cablefx.experiments.pipeline.StageContext` and writes into
``ctx.out_dir``. The parts are reached only through these calls (see docs/design.md):

- ``cablefx.data.generate.generate(config, out_dir, workers, ray_address, progress)``
- ``cablefx.representation.configure_feature_points(positions, velocities, wrench, m, ...)``
- ``cablefx.estimator.training.train(data_dir, out_dir, model=, representation=, m=, ...)``
- ``cablefx.estimator.evaluate.evaluate(run_dir, data_dir, noise_mm=0, missing=0) -> dict``
- ``cablefx.experiments.<name>.run(ctx) -> dict`` for table1 table2 table3 fig8 fig9 timing,
  and ``cablefx.experiments.camera.run(ctx) -> dict`` for the camera measurement (issue 7),
  ``cablefx.experiments.generalization.run(ctx) -> dict`` for held-out motions (issue 12);
- ``cablefx.experiments.control_report.run_benchmark`` / ``write_all`` for the control
  benchmark (Fig. 11).

Arguments are passed as they are: a call that does not fit the function fails loudly.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.experiments.budget import ReproduceBudget
from cablefx.experiments.pipeline import RESULT_FILE, Stage, StageContext

#: Builds a stage that follows the graph so far: ``factory(stages, budget) -> Stage``.
StageFactory = Callable[[list[Stage], ReproduceBudget], Stage]

EXPERIMENTS = ("table1", "table2", "table3", "fig8", "fig9", "timing")
TRAINING = "cablefx.estimator.training"


def _train(
    ctx: StageContext,
    name: str,
    out_dir: Path,
    *,
    model: str,
    representation: str,
    m: int,
    noise_mm: float,
    headline: bool,
    feature_config: Path | None,
) -> tuple[Path, dict[str, Any]]:
    """One ``estimator.training.train`` call with the budget of run ``name``.

    Every keyword is passed as is: a renamed or removed ``train`` parameter fails here with a
    TypeError, or with train's own ConfigError when it falls into the model's hyperparameters
    (``make`` refuses unknown ones), never silently.

    Returns
    -------
    (Path, dict)
        The run directory and the pipeline's own keyword arguments (for the result table).
    """
    from cablefx.config.errors import ConfigError
    from cablefx.estimator.training import train

    b = ctx.budget
    kwargs: dict[str, Any] = dict(
        model=model,
        representation=representation,
        m=m,
        noise_mm=noise_mm,
        n_runs=b.headline_runs if headline else b.model_runs,
        seed=ctx.seed,
        max_epochs=b.headline_max_epochs if headline else b.model_max_epochs,
        feature_config=feature_config,
        threads=ctx.workers,
        progress=False,
        gripper_velocity=b.gripper_velocity,
        tool_axis=b.tool_axis,
        mirror=b.headline_mirror and headline,
        yaw_augment_deg=b.headline_yaw_deg if headline else 0.0,
    )
    # Model hyperparameters go to train's **model_params (they are the model's own names).
    params = b.run_params.get(name, {})
    clash = sorted(set(params) & set(kwargs))
    if clash:
        raise ConfigError(
            f"run_params[{name!r}] sets {', '.join(clash)}, which the budget sets already"
        )
    return Path(train(ctx.data_dir, out_dir, **kwargs, **params)), kwargs


def _write_result(ctx: StageContext, result: dict[str, Any]) -> dict[str, Any]:
    from cablefx.config.jsonio import write_json

    # The one JSON writer: strict JSON (NaN -> null), atomic.
    write_json(ctx.out_dir / RESULT_FILE, result, sort_keys=False)
    return result


# -- simulate ---------------------------------------------------------------------------------
def sim_config(budget: ReproduceBudget) -> Any:
    """The SimConfig of a budget: the simulator's preset with the budget's size and seed."""
    from cablefx.sim.config import PRESETS, get_preset

    base = get_preset(budget.preset if budget.preset in PRESETS else "quick")
    # The budget's cable (reproduce --cable) becomes part of the simulate stage's config and
    # so of every downstream hash.
    cable = {"cable": budget.cable} if budget.cable is not None else {}
    return base.replace(
        n_episodes=budget.n_episodes,
        episode_duration=budget.episode_duration,
        seed=budget.seed,
        **cable,
    )


def run_simulate(ctx: StageContext) -> dict[str, Any]:
    """Generate the data set into the stage folder (resumable: see ``Stage.resumable``)."""
    from cablefx.data import generate as gen

    summary = gen.generate(
        sim_config(ctx.budget),
        ctx.out_dir,
        workers=ctx.workers,
        ray_address=ctx.ray_address,
        progress=False,
    )
    if summary.n_finished == 0:
        raise RuntimeError("no episode could be simulated")
    fields = (
        "n_requested",
        "n_finished",
        "n_discarded",
        "n_frames",
        "sim_seconds",
        "mean_force",
        "mean_torque",
        "seconds_per_sim_second",
        "backend",
        "workers",
    )
    metrics = {k: getattr(summary, k) for k in fields}
    return _write_result(
        ctx,
        {
            "experiment": "simulate",
            "title": "Simulated data set",
            "metrics": metrics,
            "columns": ["quantity", "value"],
            "rows": [[k, v] for k, v in metrics.items()],
        },
    )


# -- configure (Algorithm 1) ------------------------------------------------------------------
def run_configure(ctx: StageContext) -> dict[str, Any]:
    """Algorithm 1 on the training split: ``feature_config.json`` (and one per other m)."""
    from cablefx.data import load_dataset
    from cablefx.representation import configure_feature_points

    ds = load_dataset(ctx.data_dir, seed=ctx.seed, features=["node_pos", "node_vel", "wrench"])
    fr = ds.frames("train", ["node_pos", "node_vel", "wrench"])
    n = len(fr["wrench"])
    step = max(1, -(-n // ctx.budget.configure_max_samples))  # even subsampling, ceil
    sl = slice(None, None, step)
    ms = sorted({ctx.budget.m, *(spec[2] for spec in ctx.budget.runs.values())})
    rows = []
    for k, m in enumerate(ms):
        ctx.progress(k / len(ms), f"m={m}")
        fc = configure_feature_points(
            fr["node_pos"][sl],
            fr["node_vel"][sl],
            fr["wrench"][sl],
            m=m,
            length=ds.config.cable.length,
            segments=np.asarray(fr["episode_index"][sl]),
        )
        name = "feature_config.json" if m == ctx.budget.m else f"feature_config_m{m}.json"
        fc.save(ctx.out_dir / name)
        rows.append([m, name, " ".join(map(str, fc.node_indices)), round(fc.m0, 3)])
    return _write_result(
        ctx,
        {
            "experiment": "configure",
            "title": "Algorithm 1: configured feature points",
            "metrics": {"samples": len(fr["wrench"][sl]), "m": ctx.budget.m},
            "columns": ["m", "file", "node indices (0 = gripper)", "m0"],
            "rows": rows,
        },
    )


# -- train ------------------------------------------------------------------------------------
def run_train(ctx: StageContext) -> dict[str, Any]:
    """Train every model of Table 3 into ``train/<run>/``; the headline RCEN to early stopping."""
    from cablefx.estimator.evaluate import evaluate

    b = ctx.budget
    rows, metrics = [], {}
    for k, (name, (model, rep, m)) in enumerate(b.runs.items()):
        ctx.progress(k / len(b.runs), name)
        fc = ctx.inputs["configure"] / (
            "feature_config.json" if m == b.m else f"feature_config_m{m}.json"
        )
        run_path, kwargs = _train(
            ctx,
            name,
            ctx.out_dir / name,
            model=model,
            representation=rep,
            m=m,
            noise_mm=0.0,
            headline=name == "rcen",
            feature_config=fc if fc.exists() and model != "rigid" else None,
        )
        row: dict[str, Any] = {
            "run": name,
            "model": model,
            "representation": rep,
            "m": m,
            "max_epochs": kwargs.get("max_epochs"),
            "n_runs": kwargs.get("n_runs"),
            "gripper_velocity": kwargs.get("gripper_velocity"),
        }
        timing = json.loads((run_path / "config.json").read_text()).get("timing", {})
        if isinstance(timing.get("wall_s"), (int, float)):
            row["train_wall_s"] = timing["wall_s"]
            metrics[f"{name}_train_wall_s"] = timing["wall_s"]
        ev = evaluate(run_path, ctx.data_dir, latency_calls=0)
        overall = ev.get("overall", ev)
        for key in (
            "loss",
            "force_mae_N",
            "torque_mae_Nm",
            "force_error_ratio",
            "torque_error_ratio",
        ):
            if isinstance(overall.get(key), (int, float)):
                row[key] = overall[key]
                metrics[f"{name}_{key}"] = overall[key]
        rows.append(row)
    columns = list(dict.fromkeys(k for r in rows for k in r))
    return _write_result(
        ctx,
        {
            "experiment": "train",
            "title": "Trained models (held-out episodes)",
            "metrics": metrics,
            "columns": columns,
            "rows": [[r.get(c) for c in columns] for r in rows],
        },
    )


# -- experiments and the control benchmark ----------------------------------------------------
class ExperimentRunner:
    """A stage function that calls ``<modname>.run(ctx)``; a class (not a closure) so that
    the stage can run in a process of its own (``Pipeline`` pickles it)."""

    def __init__(self, modname: str) -> None:
        self.modname = modname
        self.__name__ = f"run_{modname.rsplit('.', 1)[-1]}"

    def __call__(self, ctx: StageContext) -> dict[str, Any] | None:
        return importlib.import_module(self.modname).run(ctx)


def experiment_runner(modname: str) -> ExperimentRunner:
    """A stage function that calls ``<modname>.run(ctx)``."""
    return ExperimentRunner(modname)


def run_control(ctx: StageContext) -> dict[str, Any] | None:
    """The positioning benchmark (Fig. 11): ``control_report.run_benchmark`` + ``write_all``
    with the headline RCEN (or, with ``noise_mm`` > 0, one trained for that noise) as estimator."""
    from cablefx.estimator import CableEffectEstimator
    from cablefx.experiments import control_report as report

    run_dir, source = _control_run(ctx)
    estimator = CableEffectEstimator.load(run_dir)
    wanted = ctx.config["controllers"]
    controllers = report.CONTROLLERS if wanted == "all" else tuple(wanted)
    # The robot handles the data set's cable (reproduce --cable), not always the default one.
    result = report.run_benchmark(
        controllers,
        (False, True),
        estimator,
        ctx.seed,
        log=lambda s: None,
        spec=ctx.budget.cable,
        source=ctx.config.get("source", "model"),
        source_params=ctx.config.get("source_params") or None,
    )
    files = report.write_all(result, ctx.out_dir)
    columns = list(report.COLUMNS)
    return {
        "experiment": "control",
        "title": "Positioning benchmark: hold and transients per target",
        "metrics": {**report.headline_metrics(result.rows), "wall_seconds": result.wall_s},
        "columns": columns,
        "rows": [[r.get(c) for c in columns] for r in result.rows],
        "figures": [f.name for f in files if f.suffix == ".png"],
        "notes": report.NOTES
        + f" Feature points: {result.config['measurement']}. Cable model: {source}.",
        "estimator_run": source,
    }


def _control_run(ctx: StageContext) -> tuple[Path, str]:
    """The control benchmark's trained run and where it came from (for the result).

    With ``noise_mm`` > 0 the controller's camera is noisy: like the paper, the benchmark uses
    a cable model trained for those measurement conditions, the headline RCEN's network and
    budget at σ = ``noise_mm``. The train_noisy stage (Table 3's noisy half) trains exactly
    that run when its σ is the same (``budget.noisy_mm``); it is reused when its recorded
    settings equal the headline's with only the noise changed
    (``run_files.training_differences``), else trained here.
    """
    from cablefx.estimator.run_files import training_differences
    from cablefx.estimator.training import augment_noise_mm
    from cablefx.experiments.train_noisy import run_label

    name = ctx.config["run"]
    noise = float(ctx.config.get("noise_mm", 0.0))
    if noise <= 0:
        return ctx.run_dir(name), f"train/{name}"
    label = run_label(name, noise)
    if "train_noisy" in ctx.inputs:
        candidate = Path(ctx.inputs["train_noisy"]) / "runs" / label
        same = dict(noise_mm=noise, augment_noise_mm=augment_noise_mm(noise))
        if not training_differences(candidate, ctx.run_dir(name), **same):
            where = f"train_noisy/runs/{label}"
            return candidate, f"{where} (the headline {name} at σ = {noise:g} mm)"
    model, representation, m = ctx.budget.runs[name]
    run_dir, _ = _train(
        ctx,
        name,
        ctx.out_dir / f"{name}_{noise:g}mm",
        model=model,
        representation=representation,
        m=m,
        noise_mm=noise,
        headline=True,
        feature_config=ctx.inputs["configure"] / "feature_config.json",
    )
    return run_dir, f"control/{run_dir.name} (the headline {name} at σ = {noise:g} mm)"


def training_config(b: ReproduceBudget) -> dict[str, Any]:
    """The train stage's config (part of its input hash): the runs and their budget; the
    train_noisy stage's is the same plus its noise."""
    return {
        "runs": {k: list(v) for k, v in b.runs.items()},
        "headline": [b.headline_max_epochs, b.headline_runs],
        "others": [b.model_max_epochs, b.model_runs],
        "run_params": b.run_params,
        # only when set, so that the stages of a budget without it keep their input hashes
        **({"headline_mirror": True} if b.headline_mirror else {}),
        **({"headline_yaw_deg": b.headline_yaw_deg} if b.headline_yaw_deg else {}),
        **({"tool_axis": True} if b.tool_axis else {}),
    }


def experiment_config(name: str, b: ReproduceBudget) -> dict[str, Any]:
    """The config dict each experiment gets as ``ctx.config`` (part of its input hash)."""
    sweep = {
        "max_epochs": b.sweep_max_epochs,
        "n_runs": b.sweep_runs,
        "m": b.m,
        "max_samples": b.sweep_max_samples,
        "model_params": b.sweep_params,
    }
    table1 = dict(sweep, **({"tool_axis": True} if b.tool_axis else {}))
    if b.table1_headline_budget:
        # Its EFM-configured row is then the headline training itself: table1 reuses the
        # train stage's run when its recorded settings match (table1._same_run checks).
        table1.update(
            max_epochs=b.headline_max_epochs,
            max_samples=0,
            model_params={"rcen": dict(b.run_params.get("rcen", {}))},
            reuse_run="rcen",
            **({"mirror": True} if b.headline_mirror else {}),
            **({"yaw_augment_deg": b.headline_yaw_deg} if b.headline_yaw_deg else {}),
        )
    return {
        # (representation, points): "all" = every node, "configured" = Algorithm 1's m points.
        "table1": {
            **table1,
            "model": "rcen",
            "rows": [
                ["of", "all"],
                ["rf", "all"],
                ["rf", "configured"],
                ["fm", "configured"],
                ["efm", "configured"],
            ],
        },
        "table2": {
            **sweep,
            "model": "rcen",
            "representation": "efm",
            "noise_mm": list(b.table2_noise_mm),
        },
        "table3": {
            **sweep,
            "runs": {k: list(v) for k, v in b.runs.items()},
            "run_params": b.run_params,
            "noisy_mm": b.noisy_mm,
        },
        # the train stage's budget at Table 3's noise
        "train_noisy": {**training_config(b), "noisy_mm": b.noisy_mm},
        "fig8": {"run": "rcen", "speed_threshold": 0.25},
        "fig9": {"run": "rcen"},
        "timing": {"runs": sorted(b.runs), "repeats": 200},
        "generalization": generalization_config(b),
        "camera": {
            "speeds": [0.1, 0.25, 0.5, 1.0],
            "seconds": b.camera_seconds,
            # Speed is the experiment's one axis: the chaotic family with its orbit-coupled
            # tilt (within ~9 deg), as before the training mix; the mix's independent tilts
            # and yaw cost the markers much more (docs/experiments.md, "Camera ... speed").
            "trajectory": camera_trajectory(),
            "camera": camera_settings(),
            "run": "rcen",
        },
    }[name]


def generalization_config(b: ReproduceBudget) -> dict[str, Any]:
    """The generalization stage's config: every held-out family, ``b.heldout_episodes``
    episodes of at most 10 s each, every trained run."""
    from cablefx.experiments.generalization import FAMILIES

    seconds = min(10.0, b.episode_duration)
    episodes = b.heldout_episodes
    return {"families": list(FAMILIES), "episodes": episodes, "seconds": seconds, "runs": "all"}


def camera_trajectory() -> dict[str, Any]:
    """TrajectoryConfig overrides of the camera experiment (JSON): the legacy chaotic motion."""
    from cablefx.sim.config import LEGACY_TRAJECTORY

    return {k: [list(m) for m in v] if k == "motions" else v for k, v in LEGACY_TRAJECTORY.items()}


def camera_settings() -> dict[str, Any]:
    """The default ``CameraConfig`` as a dict without ``nodes`` (the cubes go on the configured
    points); empty when OpenCV is missing (the camera stage is then unavailable)."""
    try:
        from cablefx.sim.camera import CameraConfig
    except ImportError:
        return {}
    d = CameraConfig().to_dict()
    d.pop("nodes")
    return d


def default_stages(b: ReproduceBudget, finish: Sequence[StageFactory] = ()) -> list[Stage]:
    """The reproduce graph: simulate → configure → train → experiments → control → camera →
    generalization, then each of ``finish`` (e.g. ``cablefx.report.stage.report_stage``: the
    report lives above the experiments and adds itself, so this package never imports it)."""
    data = {"sim": sim_config_dict(b)}
    stages = [
        # alone: the simulation's process pool uses every core itself
        Stage(
            "simulate",
            (),
            data,
            run_simulate,
            ("cablefx.data.generate",),
            resumable=True,
            alone=True,
            pool=True,
        ),
        Stage(
            "configure",
            ("simulate",),
            {
                "m": b.m,
                "extra_m": sorted({s[2] for s in b.runs.values()}),
                "max_samples": b.configure_max_samples,
            },
            run_configure,
            ("cablefx.representation.feature_config",),
        ),
        Stage(
            "train",
            ("simulate", "configure"),
            training_config(b),
            run_train,
            (TRAINING,),
            # Beside table2, one torch thread each like every other stage: one thread costs
            # the training ~1.5x, two threads on the two cores waste a quarter of them, and
            # two threads collapse when anything else runs (docs/experiments.md, "Wall time",
            # part 8). Torch's sums depend on the thread count, so the models' last digits
            # moved once with this (<= 6.3e-6 relative).
        ),
    ]
    stages.append(
        Stage(
            "train_noisy",
            # Only the data and the feature points: it starts beside train, off the longest
            # chain (experiments.train_noisy; docs/experiments.md, "Wall time", part 9).
            ("simulate", "configure"),
            experiment_config("train_noisy", b),
            experiment_runner("cablefx.experiments.train_noisy"),
            ("cablefx.experiments.train_noisy", TRAINING),
        )
    )
    # Table 1 reads the train stage only to reuse its headline run (table1_headline_budget).
    deps = {
        "table1": ("simulate", "configure", *(("train",) if b.table1_headline_budget else ())),
        "table2": ("simulate", "configure"),
        "table3": ("simulate", "configure", "train", "train_noisy"),
    }
    for name in EXPERIMENTS:
        mod = f"cablefx.experiments.{name}"
        stages.append(
            Stage(
                name,
                deps.get(name, ("simulate", "configure", "train")),
                experiment_config(name, b),
                experiment_runner(mod),
                (mod,),
                # timing measures latency: another stage beside it would slow every call
                alone=name == "timing",
            )
        )
    stages.append(
        Stage(
            "control",
            # train_noisy: its RCEN is the one the benchmark needs (run_control); train: the
            # headline run that one is checked against
            ("simulate", "configure", "train", "train_noisy"),
            # source: the modelled camera (experiments.feature_sources), cheap to run, at the
            # project camera's 60 Hz / 3 ms (CameraConfig's defaults; docs/drsmc.md). Its cable
            # model is trained at Table 3's noise (docs/drsmc.md, "The benchmark's cable
            # model"), so Table 3's noisy headline RCEN (train_noisy's) serves, not a training
            # of its own.
            {
                "controllers": "all",
                "run": "rcen",
                "noise_mm": b.noisy_mm,
                "source": "model",
                "source_params": {"rate": 60.0, "exposure": 0.003},
            },
            run_control,
            (
                "cablefx.experiments.positioning",
                "cablefx.experiments.control_report",
                "cablefx.experiments.feature_sources",
            ),
        )
    )
    stages.append(
        Stage(
            "camera",
            ("simulate", "configure", "train"),
            experiment_config("camera", b),
            experiment_runner("cablefx.experiments.camera"),
            ("cablefx.experiments.camera", "cv2"),
        )
    )
    # -- generalization (issue 12): held-out motions through the real-time path --------------
    stages.append(
        Stage(
            "generalization",
            ("simulate", "configure", "train"),
            experiment_config("generalization", b),
            experiment_runner("cablefx.experiments.generalization"),
            ("cablefx.experiments.generalization",),
        )
    )
    for make_stage in finish:
        stages.append(make_stage(list(stages), b))
    return stages


def sim_config_dict(b: ReproduceBudget) -> dict[str, Any]:
    """The simulation config as JSON (without importing MuJoCo)."""
    return sim_config(b).to_dict()
