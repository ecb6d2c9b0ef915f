"""Which stage of ``cablefx reproduce`` starts next, and how long the rest will take.

One rule decides both what the pipeline starts and what the time-left display predicts, so the
prediction follows the real order. Up to ``slots`` stages run side by side, each in its own
process; a stage that must run *alone* (it measures its own speed, or uses every core itself,
or cannot be sent to another process) waits until nothing else runs and lets nothing start
beside it. On an idle machine the first stage in declaration order whose upstream stages have
finished starts (so the training, which most stages wait for, starts as soon as it can); beside
a running stage, the first such stage that can share the machine (docs/experiments.md, "Wall
time").
"""

from __future__ import annotations

import os
from collections.abc import Collection, Mapping, Sequence


def pick_next(
    todo: Sequence[str],
    running: Collection[str],
    deps: Mapping[str, Sequence[str]],
    alone: Collection[str],
    slots: int,
) -> tuple[str, bool] | None:
    """The stage to start now and whether it runs in this process, or None (wait).

    Parameters
    ----------
    todo : sequence of str
        Stages not started yet, in declaration order.
    running : collection of str
        Stages running now.
    deps : mapping of str to sequence of str
        Each stage's upstream stages (those outside ``todo`` and ``running`` count as done).
    alone : collection of str
        Stages that must run with nothing beside them.
    slots : int
        Stages that may run at once.

    Returns
    -------
    (str, bool) or None
        The stage and ``inline``: True when it runs in this process (it runs alone, or it is
        the only stage that could run now, so a process of its own would only cost its start).
    """
    if len(running) >= slots or any(r in alone for r in running):
        return None
    waiting = set(todo) | set(running)
    ready = [n for n in todo if not any(d in waiting for d in deps.get(n, ()))]
    if not ready:
        return None
    if not running:
        first = ready[0]
        return first, first in alone or slots == 1 or len(ready) == 1
    shared = [n for n in ready if n not in alone]
    return (shared[0], False) if shared else None


def makespan(
    seconds: Mapping[str, float],
    todo: Sequence[str],
    deps: Mapping[str, Sequence[str]],
    alone: Collection[str],
    slots: int,
    running_left: Mapping[str, float] | None = None,
) -> float:
    """Seconds until every stage has finished when :func:`pick_next` schedules them.

    Parameters
    ----------
    seconds : mapping of str to float
        Expected wall seconds of each stage in ``todo`` (as it runs: beside another or alone).
    todo, deps, alone, slots
        As :func:`pick_next`.
    running_left : mapping of str to float, optional
        Stages running now -> their seconds left.

    Returns
    -------
    float
        Expected wall seconds, >= 0.
    """
    t = 0.0
    ends = {n: max(float(s), 0.0) for n, s in (running_left or {}).items()}
    left = list(todo)
    while left or ends:
        while True:
            nxt = pick_next(left, ends, deps, alone, slots)
            if nxt is None:
                break
            left.remove(nxt[0])
            ends[nxt[0]] = t + max(float(seconds.get(nxt[0], 0.0)), 0.0)
        if not ends:  # nothing can start: an upstream stage outside the plan (never here)
            break
        first = min(ends, key=ends.__getitem__)
        t = ends.pop(first)
    return t


def stage_slots(workers: int | None) -> int:
    """Stages that run side by side: two when the run has two cores or more, else one.

    On 2 cores two stages with one torch thread each beat one stage with two threads, the more
    so when another process competes for the cores (docs/experiments.md, "Wall time"); with
    ``--workers 1`` the stages run one after the other, as they always did.
    """
    cores = workers or os.cpu_count() or 1
    return 2 if cores >= 2 else 1
