"""What a :class:`~cablefx.experiments.pipeline.Pipeline` writes into its results folder.

Each stage's record (``stage.json``) and result, the atomic swap of a finished stage folder
into place, the clean-up of temporaries and the run's log (``pipeline.json``). A base class
of ``Pipeline``, which sets up what it reads: ``results_dir``, ``budget``, ``records``,
``slots``, ``load`` and ``stage_workers``.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from cablefx.experiments._schedule import HostLoad, available_cores
from cablefx.experiments._stage import Stage
from cablefx.experiments._store import (
    STAGE_FILE,
    _outputs,
    _write_json_atomic,
    outputs_hash,
    package_versions,
)
from cablefx.experiments.budget import PROBE_REFERENCE_S

RESULT_FILE = "result.json"
PIPELINE_FILE = "pipeline.json"


class _StageRecords:
    """Records, results and the log of the pipeline's stages."""

    def _base_record(self, stage: Stage, hash_: str) -> dict[str, Any]:
        return {
            "stage": stage.name,
            "deps": list(stage.deps),
            "config": stage.config,
            "hash": hash_,
            "seed": self.budget.seed,
            "preset": self.budget.preset,
            # its ctx.workers (torch threads): the last bits of a training depend on them
            "workers": self.stage_workers(stage),
            "versions": package_versions(),
            # this run's host speed probe: a later run scales this stage's time by it
            "host_probe_s": self.speed.probe_s if self.speed else None,
        }

    def _failed(self, stage: Stage, tmp: Path, reason: str, tb: str) -> dict[str, Any]:
        if not stage.resumable:
            shutil.rmtree(tmp, ignore_errors=True)
        print(f"\nstage {stage.name} failed:\n{tb or reason}", file=sys.stderr)
        return {"stage": stage.name, "status": "failed", "reason": reason, "traceback": tb}

    def _finish(
        self, stage: Stage, hash_: str, tmp: Path, result: dict[str, Any] | None, wall: float
    ) -> dict[str, Any]:
        """Write the stage's record into ``tmp`` and rename it into place."""
        (tmp / ".stage-hash.json").unlink(missing_ok=True)
        if result is not None and not (tmp / RESULT_FILE).exists():
            _write_json_atomic(tmp / RESULT_FILE, result)
        rec = self._base_record(stage, hash_)
        rec.update(
            status="done",
            wall_seconds=round(wall, 3),
            finished_at=time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            outputs=_outputs(tmp),
            outputs_hash=outputs_hash(tmp),
        )
        _write_json_atomic(tmp / STAGE_FILE, rec)
        self._swap_in(tmp, self.results_dir / stage.name)
        return rec

    def _unavailable(self, stage: Stage, hash_: str, reason: str) -> dict[str, Any]:
        rec = self._base_record(stage, hash_)
        rec.update(status="unavailable", reason=reason, outputs={}, outputs_hash=None)
        tmp = self.results_dir / f".tmp-{stage.name}-{os.getpid()}"
        tmp.mkdir(parents=True, exist_ok=True)
        _write_json_atomic(tmp / STAGE_FILE, rec)
        self._swap_in(tmp, self.results_dir / stage.name)
        return rec

    def _swap_in(self, tmp: Path, final: Path) -> None:
        # Two renames: the old folder is complete until the instant the new one replaces it.
        old = final.with_name(f".old-{final.name}-{os.getpid()}")
        if final.exists():
            os.replace(final, old)
        os.replace(tmp, final)
        shutil.rmtree(old, ignore_errors=True)

    def _clean_temporaries(self) -> None:
        for p in self.results_dir.glob(".tmp-*"):
            shutil.rmtree(p, ignore_errors=True)
        for p in self.results_dir.glob(".old-*"):
            shutil.rmtree(p, ignore_errors=True)

    def _write_log(self, order: list[str], started: float, interrupted: bool = False) -> None:
        load = self.load or HostLoad(available_cores())
        log = {
            "preset": self.budget.preset,
            # the machine's other load when the run started, and what it did to the plan
            "host": {
                "cores": load.cores,
                "busy_cores": round(load.busy, 2),
                "slots": self.slots,
                "slowdown": round(load.slowdown(), 3),
                "probe_s": self.speed.probe_s if self.speed else None,
                "speed_factor": round(self.speed.factor(PROBE_REFERENCE_S), 3)
                if self.speed
                else None,
            },
            "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(started)),
            "wall_seconds": round(time.time() - started, 3),
            "interrupted": interrupted,
            "stages": {
                n: {k: self.records.get(n, {}).get(k) for k in ("status", "reason", "wall_seconds")}
                for n in order
            },
        }
        _write_json_atomic(self.results_dir / PIPELINE_FILE, log)
