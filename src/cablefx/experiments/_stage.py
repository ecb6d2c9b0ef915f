"""The two types of the stage graph: a :class:`Stage` and the :class:`StageContext` it runs on.

Apart from ``pipeline`` so that a child process (``_parallel``) can rebuild a context without
importing the pipeline's machinery; ``cablefx.experiments.pipeline`` re-exports both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cablefx.experiments.budget import ReproduceBudget


@dataclass
class StageContext:
    """What a running stage gets.

    Attributes
    ----------
    name : str
        The stage's name.
    out_dir : Path
        Where to write (a temporary folder, renamed to ``results_dir / name`` on success).
    inputs : dict of str to Path
        Upstream stage -> its finished folder.
    config : dict
        The stage's own configuration (part of its input hash).
    budget : ReproduceBudget
    results_dir : Path
    seed : int
    workers : int or None
        Parallel processes (None: all cores).
    ray_address : str or None
        Ray cluster for the simulation (``'local'`` starts one).
    records : dict of str to dict
        Upstream stage -> its ``stage.json`` record (status, wall time, ...).
    progress : callable
        ``progress(fraction, note)`` refines the time-left display; optional to call.
    """

    name: str
    out_dir: Path
    inputs: dict[str, Path]
    config: dict[str, Any]
    budget: ReproduceBudget
    results_dir: Path
    seed: int = 0
    workers: int | None = None
    ray_address: str | None = None
    records: dict[str, dict[str, Any]] = field(default_factory=dict)
    progress: Callable[[float, str], None] = lambda fraction, note="": None

    @property
    def data_dir(self) -> Path:
        """The simulated data set (the ``simulate`` stage's folder)."""
        return self.inputs["simulate"]

    @property
    def feature_config(self) -> Path:
        """Algorithm 1's ``feature_config.json`` (m = budget.m) from the ``configure`` stage."""
        return self.inputs["configure"] / "feature_config.json"

    def run_dir(self, name: str) -> Path:
        """A trained run of the ``train`` stage, e.g. ``run_dir('rcen')``."""
        return self.inputs["train"] / name


@dataclass(frozen=True)
class Stage:
    """One node of the graph.

    Parameters
    ----------
    name : str
        Also the folder name under ``results/``.
    deps : tuple of str
        Upstream stages whose outputs this one reads.
    config : dict
        JSON-serialisable settings; part of the input hash.
    run : callable
        ``run(ctx) -> dict or None``; a returned dict is written as ``result.json`` unless the
        stage wrote one itself.
    requires : tuple of str
        Modules the stage calls; one that does not exist marks the stage ``unavailable``.
    resumable : bool
        Keep the temporary folder after an interruption and resume into it next time.
    alone : bool
        Run with no other stage beside it: it times itself (latency) or uses every core
        itself (simulation and rendering process pools). Other stages may run two at a time.
    pool : bool
        Its ``ctx.workers`` are the processes of a pool, not torch threads: independent
        processes lose nothing beside another program, so the load guard
        (``experiments._schedule.HostLoad``) leaves their number alone.
    """

    name: str
    deps: tuple[str, ...]
    config: dict[str, Any]
    run: Callable[[StageContext], dict[str, Any] | None]
    requires: tuple[str, ...] = ()
    resumable: bool = False
    alone: bool = False
    pool: bool = False
