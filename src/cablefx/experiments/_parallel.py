"""A pipeline stage in a process of its own, so that two stages can share the cores.

The parent (``Pipeline``) prepares the stage's temporary folder and its context, starts
:func:`child_main` in a fresh process (forkserver or spawn, never fork: the parent holds torch's
and the status line's threads) and reads what the child sends on a pipe: ``("progress",
fraction, note)`` while it runs, then one of ``("done", result, wall_s)``, ``("failed", reason,
traceback)`` or ``("interrupted",)``. The parent alone writes the stage record and renames the
folder into place, as for a stage run in its own process.
"""

from __future__ import annotations

import inspect
import time
import traceback
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any


def can_send(stage: Any) -> bool:
    """True when a child process can rebuild ``stage.run`` by name: a module-level function or
    an instance of a module-level class (``ExperimentRunner``); a closure, a lambda or a bound
    method cannot go there (the stage then runs in the pipeline's own process)."""
    fn = stage.run
    if inspect.ismethod(fn):
        return False
    target = fn if inspect.isfunction(fn) or inspect.isbuiltin(fn) else type(fn)
    module = getattr(target, "__module__", None)
    return bool(module) and module != "__main__" and "<" not in target.__qualname__


def child_main(stage: Any, fields: dict[str, Any], conn: Connection) -> None:
    """Run ``stage.run`` on a :class:`StageContext` rebuilt from ``fields``; report on ``conn``."""
    from cablefx.experiments._stage import StageContext

    def progress(fraction: float, note: str = "") -> None:
        conn.send(("progress", float(fraction), str(note)))

    ctx = StageContext(**fields, progress=progress)
    t0 = time.perf_counter()
    try:
        result = stage.run(ctx)
        msg: tuple = ("done", result, time.perf_counter() - t0)
    except KeyboardInterrupt:
        msg = ("interrupted",)
    except Exception as exc:  # noqa: BLE001 - every failure goes back to the parent as text
        msg = ("failed", f"{type(exc).__name__}: {exc}", traceback.format_exc())
    try:
        conn.send(msg)
    except Exception as exc:  # noqa: BLE001 - a result that does not pickle, in any way
        conn.send(("failed", f"the stage's result cannot be sent back: {exc}", ""))
    conn.close()


@dataclass
class Child:
    """A stage running in a child process.

    Attributes
    ----------
    name : str
    index : int
        Its position in the status display.
    proc : multiprocessing.Process
    conn : Connection
        The parent's end of the pipe.
    hash : str
        The stage's input hash (for its record).
    tmp : Path
        Its temporary folder.
    started : float
        ``time.perf_counter()`` at its start, s.
    """

    name: str
    index: int
    proc: Any
    conn: Connection
    hash: str
    tmp: Path
    started: float

    def receive(self) -> tuple | None:
        """The next message, or None when the pipe holds none; a child that died without
        saying why reads as failed."""
        try:
            if not self.conn.poll():
                return None
            return self.conn.recv()
        except (EOFError, OSError):
            self.proc.join(timeout=5)
            return ("failed", f"its process ended with exit code {self.proc.exitcode}", "")

    def stop(self) -> None:
        """End the child (after Ctrl-C, which it normally received too), at most ~5 s."""
        self.proc.join(timeout=5)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(timeout=5)
        self.conn.close()


#: Imported once by the forkserver, so that every stage process forked from it starts with
#: them: torch (~2 s on a quiet core), ``torch._dynamo``, which every ``torch.optim``
#: optimizer imports on its first use (``Optimizer.add_param_group`` and ``step`` are wrapped
#: by ``torch._disable_dynamo``, whatever ``foreach``/``fused``/``capturable`` say: ~2 s
#: more, up to a minute on a loaded host), and the training path every torch stage imports
#: (benchmarks/bench_stage_start.py). ``__main__`` is the forkserver's default preload.
PRELOAD = (
    "__main__",
    "torch",
    "torch._dynamo",
    "cablefx.models",
    "cablefx.estimator.training",
    "cablefx.experiments._common",
)


def preload_torch() -> bool:
    """Have the forkserver import :data:`PRELOAD` before it forks its first process.

    Python's documented ``multiprocessing`` option (``set_forkserver_preload``); it takes
    effect only if the forkserver has not started yet in this process (else nothing changes:
    the children import torch themselves, as before). Safe to fork after these imports: they
    run no torch operation, so no OpenMP thread pool exists yet, and each child sets its own
    thread count. Nothing numerical changes: the same modules, imported earlier.

    Returns
    -------
    bool
        True when the start method is forkserver (the preload was requested).
    """
    from cablefx.data.executors import mp_context  # the one start method (never fork)

    ctx = mp_context()
    if ctx.get_start_method() != "forkserver":
        return False
    ctx.set_forkserver_preload(list(PRELOAD))
    return True


def start_child(ctx_mp: Any, stage: Any, fields: dict[str, Any]) -> tuple[Any, Connection]:
    """Start :func:`child_main` for ``stage``; (process, the parent's end of its pipe)."""
    parent, child = ctx_mp.Pipe(duplex=False)
    proc = ctx_mp.Process(target=child_main, args=(stage, fields, child), name=stage.name)
    proc.start()
    child.close()  # the parent keeps only its own end: a dead child then reads as EOF
    return proc, parent
