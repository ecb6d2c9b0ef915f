"""The stage graph of a :class:`~cablefx.experiments.pipeline.Pipeline` and its cache.

Which stages lie upstream and downstream of others, which a run selects and forces, a stage's
input hash and whether its folder can be reused. A base class of ``Pipeline``, which sets up
what it reads: ``stages`` (name -> Stage, in declaration order, which is topological),
``records`` (this run's stage records) and ``results_dir``.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from typing import Any

from cablefx import __version__
from cablefx.config.errors import ConfigError
from cablefx.experiments._stage import Stage
from cablefx.experiments._store import STAGE_FILE, _canonical, _read_json


class _StageGraph:
    """Graph, selection, hashing and reuse of the pipeline's stages."""

    # -- graph ------------------------------------------------------------------------------
    def descendants(self, names: Iterable[str]) -> set[str]:
        """``names`` and every stage downstream of them."""
        out = set(names)
        for s in self.stages.values():  # declaration order is topological
            if any(d in out for d in s.deps):
                out.add(s.name)
        return out

    def ancestors(self, names: Iterable[str]) -> set[str]:
        """``names`` and every stage upstream of them."""
        out, todo = set(), list(names)
        while todo:
            n = todo.pop()
            if n not in out:
                out.add(n)
                todo.extend(self.stages[n].deps)
        return out

    def _check_names(self, names: Iterable[str], what: str) -> None:
        bad = [n for n in names if n not in self.stages]
        if bad:
            raise ConfigError(f"{what}: unknown stage(s) {bad}; valid: {list(self.stages)}")

    def plan(
        self, force: Iterable[str] = (), only: Iterable[str] = (), targets: Iterable[str] = ()
    ):
        """Stages to consider, in order, and the set that must be redone regardless of cache."""
        force, only, targets = list(force), list(only), list(targets)
        self._check_names(force, "--force")
        self._check_names(only, "--only")
        self._check_names(targets, "target")
        if only:
            selected = set(only)
            forced = set(force) & selected
        else:
            selected = self.ancestors(targets) if targets else set(self.stages)
            forced = self.descendants(force) & selected
        return [n for n in self.stages if n in selected], forced

    # -- hashing and reuse -----------------------------------------------------------------
    def input_hash(self, stage: Stage) -> str:
        """SHA-256 of the stage's name, config, cablefx version and upstream output hashes."""
        ups = {}
        for d in stage.deps:
            rec = self.records.get(d) or self._stored(d) or {}
            # An upstream that is not done contributes its status and reason, so that a
            # dependent (the report) is redone once it becomes available.
            ups[d] = rec.get("outputs_hash") or [rec.get("status"), rec.get("reason")]
        payload = {"stage": stage.name, "config": stage.config, "cablefx": __version__, "in": ups}
        return hashlib.sha256(_canonical(payload).encode()).hexdigest()

    def _stored(self, name: str) -> dict[str, Any] | None:
        return _read_json(self.results_dir / name / STAGE_FILE)

    def reusable(self, stage: Stage) -> bool:
        """True when ``results/<stage>`` is done with the same input hash and all its outputs."""
        rec = self._stored(stage.name)
        if not rec or rec.get("status") != "done" or rec.get("hash") != self.input_hash(stage):
            return False
        folder = self.results_dir / stage.name
        for rel, size in (rec.get("outputs") or {}).items():
            p = folder / rel
            if not p.is_file() or p.stat().st_size != size:
                return False
        return True
