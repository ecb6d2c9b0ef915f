"""The ``cablefx reproduce`` stage graph: cached, atomic, interruptible stages.

A :class:`Stage` declares its upstream stages and its own config dict and writes into
``results/<stage>/``. Its *input hash* is the SHA-256 of its name, config, the package version and
the *output hashes* of its upstream stages, so a change anywhere upstream reaches every dependent
while an unchanged stage whose outputs are all on disk is reused. Each stage runs in a temporary
folder that is renamed into place only when it finished: an exception or Ctrl-C leaves the
finished stages and no partial folder (a *resumable* stage, the simulation, keeps its temporary
folder so that the next run resumes it). Everything a stage needs arrives in a
:class:`StageContext`; see docs/design.md for the results-folder contract.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
import traceback
from collections.abc import Callable, Iterable
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any

from cablefx.config.errors import ConfigError
from cablefx.experiments._parallel import PRELOAD, Child, can_send, preload_torch, start_child
from cablefx.experiments._progress import StatusLine
from cablefx.experiments._schedule import (
    HostLoad,
    critical_path_order,
    pick_next,
    stage_slots,
    stage_workers,
)
from cablefx.experiments._stage import Stage, StageContext
from cablefx.experiments._stage_graph import _StageGraph
from cablefx.experiments._stage_records import PIPELINE_FILE, RESULT_FILE, _StageRecords
from cablefx.experiments._store import (
    _module_missing,
    _read_json,
    _write_json_atomic,
    outputs_hash,
    package_versions,
)
from cablefx.experiments.budget import PROBE_REFERENCE_S, STAGE_ORDER, ReproduceBudget, get_budget
from cablefx.experiments.host_speed import HostSpeed

BUDGET_FILE = "budget.json"

#: Stage statuses. ``done`` / ``reused``: outputs valid. ``unavailable``: the code it calls is not
#: delivered yet. ``blocked``: an upstream stage is not done. ``failed``: it raised.
STATUSES = ("done", "reused", "unavailable", "blocked", "failed", "interrupted")


class Pipeline(_StageGraph, _StageRecords):
    """Runs a list of stages into a results folder.

    Parameters
    ----------
    stages : iterable of Stage
        In a valid execution order (every dependency before its dependents).
    results_dir : path
    budget : ReproduceBudget
    workers, ray_address
        Passed to the stages through the context.
    stream : file, optional
        Where the status line goes (default stderr); None silences it.
    slots : int, optional
        Stages run side by side (default :func:`stage_slots` of ``workers``); each of them gets
        ``cores // slots`` as its ``ctx.workers`` (torch threads, processes), a stage that runs
        alone gets ``workers``.
    load : HostLoad, optional
        The other processes' load on the machine (default: measured when :meth:`run` starts).
        With ``workers=None`` it caps the torch stages' threads (:meth:`stage_workers`,
        :meth:`HostLoad.threads`); always, it scales the time-left estimates
        (:meth:`HostLoad.slowdown`).
    speed : HostSpeed, optional
        This host's speed probe (default: measured when :meth:`run` starts, after the load).
        It scales the time-left estimates by how much slower or faster this host is than the
        one they were measured on (:meth:`HostSpeed.factor`), and every stage record keeps it
        (``host_probe_s``) so that a later run can scale that stage's measured time alike.
    """

    def __init__(
        self,
        stages: Iterable[Stage],
        results_dir: str | os.PathLike[str],
        budget: ReproduceBudget,
        workers: int | None = None,
        ray_address: str | None = None,
        stream: Any = sys.stderr,
        slots: int | None = None,
        load: HostLoad | None = None,
        speed: HostSpeed | None = None,
    ) -> None:
        self.stages = {s.name: s for s in stages}
        seen: set[str] = set()
        for s in self.stages.values():
            missing = [d for d in s.deps if d not in seen]
            if missing:
                raise ConfigError(f"stage {s.name!r} depends on {missing}, not defined before it")
            seen.add(s.name)
        self.results_dir = Path(results_dir)
        self.budget = budget
        self.workers = workers
        self.ray_address = ray_address
        self.stream = stream
        self.slots = stage_slots(workers) if slots is None else int(slots)
        if self.slots < 1:
            raise ConfigError(f"slots must be >= 1, got {slots!r}")
        self.records: dict[str, dict[str, Any]] = {}
        self._alone: set[str] | None = None
        self.load = load
        self.speed = speed

    # -- running ----------------------------------------------------------------------------
    def run(
        self,
        force: Iterable[str] = (),
        only: Iterable[str] = (),
        targets: Iterable[str] = (),
    ) -> dict[str, dict[str, Any]]:
        """Run (or reuse) the selected stages.

        Parameters
        ----------
        force : iterable of str
            Redo these stages and everything downstream of them.
        only : iterable of str
            Run just these stages; their upstream stages must already be done.
        targets : iterable of str
            Run these stages and what they need (default: every stage).

        Returns
        -------
        dict
            Stage -> record of this run (``status``, ``wall_seconds``, ``reason``...).

        Raises
        ------
        KeyboardInterrupt
            After removing the running stage's temporary folder; finished stages are kept.
        """
        order, forced = self.plan(force, only, targets)
        self.results_dir.mkdir(parents=True, exist_ok=True)
        self._clean_temporaries()
        self.budget.save(self.results_dir / BUDGET_FILE)
        for n in self.stages:  # records of stages outside the selection come from disk
            if n not in order:
                rec = self._stored(n)
                if rec:
                    self.records[n] = rec
        if only:
            not_done = [
                d
                for n in order
                if n != "report"  # the report shows whatever exists
                for d in self.stages[n].deps
                if d not in order and (self.records.get(d) or {}).get("status") != "done"
            ]
            if not_done:
                raise ConfigError(
                    f"--only {order}: upstream stage(s) {sorted(set(not_done))} are not done; "
                    "run them first (drop --only)"
                )
        if self.load is None:
            self.load = HostLoad.measure()
        if self.speed is None:
            self.speed = HostSpeed.measure(self.load.cores, self.load.busy)
        slow = self.load.slowdown()
        if self.slots > 1:
            preload_torch()  # before the first child process: each then skips torch's import
        estimates = {n: self._estimate(n, n in forced) * slow for n in order}
        # The longest chain first, for what starts and for the time left alike.
        declared = order
        order = critical_path_order(order, estimates, {n: self.stages[n].deps for n in order})
        status = StatusLine(
            self.stream,
            [(n, estimates[n]) for n in order],
            deps={n: self.stages[n].deps for n in order},
            alone=self.alone(),
            slots=self.slots,
        )
        started = time.time()
        try:
            self._schedule(order, forced, status)
        except KeyboardInterrupt:
            self._write_log(declared, started, interrupted=True)
            status.close()
            raise
        self._write_log(declared, started)
        status.close()
        return {n: self.records[n] for n in declared}

    def _estimate(self, name: str, forced: bool = False) -> float:
        rec = self._stored(name)
        if not forced and rec and rec.get("status") == "done" and self.reusable(self.stages[name]):
            return 0.0  # reused: no time (a forced stage is redone)
        speed = self.speed or HostSpeed(PROBE_REFERENCE_S)
        if rec and isinstance(rec.get("wall_seconds"), (int, float)):
            # measured last time: better than the preset's, scaled by that run's probe
            return float(rec["wall_seconds"]) * speed.factor(rec.get("host_probe_s"))
        return self.budget.estimate(name) * speed.factor(PROBE_REFERENCE_S)

    def _context_fields(self, stage: Stage, out_dir: Path, workers: int | None) -> dict[str, Any]:
        return dict(
            name=stage.name,
            out_dir=out_dir,
            inputs={d: self.results_dir / d for d in stage.deps},
            config=stage.config,
            budget=self.budget,
            results_dir=self.results_dir,
            seed=self.budget.seed,
            workers=workers,
            ray_address=self.ray_address,
            records={
                d: self.records.get(d, {}) for d in self.ancestors([stage.name]) - {stage.name}
            },
        )

    # -- scheduling -------------------------------------------------------------------------
    def alone(self) -> set[str]:
        """Stages that run with nothing beside them: marked ``alone``, or whose function
        cannot be sent to another process (a closure), which then runs in this one."""
        if self._alone is None:
            self._alone = {n for n, s in self.stages.items() if s.alone or not can_send(s)}
        return self._alone

    def stage_workers(self, stage: Stage) -> int | None:
        """``ctx.workers`` of ``stage``: :func:`~cablefx.experiments._schedule.stage_workers`
        of this run's workers, slots and load."""
        alone = stage.name in self.alone()
        return stage_workers(self.workers, alone, stage.pool, self.slots, self.load)

    def _schedule(self, order: list[str], forced: set[str], status: StatusLine) -> None:
        """Run ``order`` (critical path first): :func:`pick_next` decides what starts; up to
        ``slots`` side by side."""
        todo, running = list(order), {}
        deps = {n: self.stages[n].deps for n in order}
        try:
            while todo or running:
                nxt = pick_next(todo, running, deps, self.alone(), self.slots)
                if nxt is None:
                    if not running:  # cannot happen in a topological order
                        raise ConfigError(f"no stage of {todo} can start: a dependency cycle")
                    self._wait(running, status)
                    continue
                name, inline = nxt
                todo.remove(name)
                i = order.index(name)
                status.begin(i, name)
                if inline:
                    rec = self._run_one(self.stages[name], name in forced, status, i)
                else:
                    rec = self._start(self.stages[name], name in forced, i, running)
                if rec is not None:
                    self.records[name] = rec
                    status.end(i, rec["status"], rec.get("wall_seconds", 0.0))
        except KeyboardInterrupt:
            for child in running.values():
                child.stop()
                if not self.stages[child.name].resumable:
                    shutil.rmtree(child.tmp, ignore_errors=True)
                self.records[child.name] = {"stage": child.name, "status": "interrupted"}
            raise

    def _prepare(self, stage: Stage, forced: bool) -> dict[str, Any] | tuple[str, Path]:
        """The stage's record when it need not run (blocked, reused, unavailable), else its
        input hash and a fresh temporary folder."""
        blocked = [
            d
            for d in stage.deps
            if (self.records.get(d) or {}).get("status") not in ("done", "reused")
        ]
        # The report reads whatever exists, so it never waits on a missing stage.
        if blocked and stage.name != "report":
            why = ", ".join(
                f"{d} {(self.records.get(d) or {}).get('status', 'missing')}" for d in blocked
            )
            return {"stage": stage.name, "status": "blocked", "reason": f"upstream: {why}"}
        hash_ = self.input_hash(stage)
        if not forced and self.reusable(stage):
            rec = dict(self._stored(stage.name) or {})
            rec["status"] = "reused"  # on disk it stays "done"
            return rec
        for mod in stage.requires:
            reason = _module_missing(mod)
            if reason:
                return self._unavailable(stage, hash_, reason)
        tmp = self.results_dir / (
            f".partial-{stage.name}" if stage.resumable else f".tmp-{stage.name}-{os.getpid()}"
        )
        if stage.resumable:
            marker = _read_json(tmp / ".stage-hash.json") or {}
            if tmp.exists() and (forced or marker.get("hash") != hash_):
                shutil.rmtree(tmp)
        tmp.mkdir(parents=True, exist_ok=True)
        if stage.resumable:
            _write_json_atomic(tmp / ".stage-hash.json", {"hash": hash_})
        return hash_, tmp

    def _run_one(
        self, stage: Stage, forced: bool, status: StatusLine, index: int = 0
    ) -> dict[str, Any]:
        """Run ``stage`` in this process and return its record."""
        prep = self._prepare(stage, forced)
        if isinstance(prep, dict):
            return prep
        hash_, tmp = prep
        ctx = StageContext(
            **self._context_fields(stage, tmp, self.stage_workers(stage)),
            progress=status.progress_of(index),
        )
        t0 = time.perf_counter()
        try:
            result = stage.run(ctx)
        except KeyboardInterrupt:
            if not stage.resumable:
                shutil.rmtree(tmp, ignore_errors=True)
            self.records[stage.name] = {"stage": stage.name, "status": "interrupted"}
            raise
        except Exception as exc:
            return self._failed(stage, tmp, f"{type(exc).__name__}: {exc}", traceback.format_exc())
        return self._finish(stage, hash_, tmp, result, time.perf_counter() - t0)

    def _start(
        self, stage: Stage, forced: bool, index: int, running: dict[str, Child]
    ) -> dict[str, Any] | None:
        """Start ``stage`` in a child process (None), or its record when it need not run."""
        prep = self._prepare(stage, forced)
        if isinstance(prep, dict):
            return prep
        hash_, tmp = prep
        fields = self._context_fields(stage, tmp, self.stage_workers(stage))
        from cablefx.data.executors import mp_context  # the one start method (never fork)

        proc, conn = start_child(mp_context(), stage, fields)
        running[stage.name] = Child(stage.name, index, proc, conn, hash_, tmp, time.perf_counter())
        return None

    def _wait(self, running: dict[str, Child], status: StatusLine) -> None:
        """Block until a child reports; record the stages that finished."""
        wait([c.conn for c in running.values()] + [c.proc.sentinel for c in running.values()], 1.0)
        for child in list(running.values()):
            while (msg := child.receive()) is not None:
                if msg[0] == "progress":
                    status.progress_of(child.index)(msg[1], msg[2])
                    continue
                child.stop()
                del running[child.name]
                stage = self.stages[child.name]
                if msg[0] == "done":
                    rec = self._finish(stage, child.hash, child.tmp, msg[1], msg[2])
                elif msg[0] == "interrupted":  # Ctrl-C reached the child first
                    running[child.name] = child  # cleaned up with the others
                    raise KeyboardInterrupt
                else:
                    rec = self._failed(stage, child.tmp, msg[1], msg[2])
                self.records[child.name] = rec
                status.end(child.index, rec["status"], rec.get("wall_seconds", 0.0))
                break


def reproduce(
    results_dir: str | os.PathLike[str],
    preset: str = "quick",
    force: Iterable[str] = (),
    only: Iterable[str] = (),
    targets: Iterable[str] = (),
    workers: int | None = None,
    ray_address: str | None = None,
    budget: ReproduceBudget | None = None,
    stream: Any = sys.stderr,
    finish: Iterable[Callable[[list[Stage], ReproduceBudget], Stage]] = (),
    cable: Any = None,
) -> dict[str, dict[str, Any]]:
    """Run the paper's pipeline (see :func:`cablefx.experiments._stages.default_stages`).

    ``finish`` adds stages after the experiments (``cablefx.report.reproduce`` adds the
    report this way). ``cable`` (a ``CableSpec``) replaces the budget's cable: the simulate
    stage's config, and so every stage's hash, includes it. Returns the per-stage records of
    this run.
    """
    from cablefx.config.lock import output_lock
    from cablefx.experiments._stages import default_stages

    budget = budget or get_budget(preset)
    if cable is not None:
        budget = budget.replace(cable=cable)
    stages = default_stages(budget, tuple(finish))
    pipe = Pipeline(stages, results_dir, budget, workers, ray_address, stream)
    # One pipeline per results folder: two would overwrite each other's stage records.
    with output_lock(results_dir, "cablefx reproduce"):
        return pipe.run(force=force, only=only, targets=targets)


__all__ = [
    "PIPELINE_FILE",
    "PRELOAD",
    "RESULT_FILE",
    "STAGE_ORDER",
    "Pipeline",
    "ReproduceBudget",
    "Stage",
    "StageContext",
    "get_budget",
    "outputs_hash",
    "package_versions",
    "reproduce",
    "stage_slots",
]
