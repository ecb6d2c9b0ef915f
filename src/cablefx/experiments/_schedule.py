"""Which stage of ``cablefx reproduce`` starts next, and how long the rest will take.

One rule decides both what the pipeline starts and what the time-left display predicts, so the
prediction follows the real order. Up to ``slots`` stages run side by side, each in its own
process; a stage that must run *alone* (it measures its own speed, or uses every core itself,
or cannot be sent to another process) waits until nothing else runs and lets nothing start
beside it. The stages are taken in critical-path order (:func:`critical_path_order`: the
longest chain of expected seconds first): on an idle machine the first of them whose upstream
stages have finished starts (so the training, which most stages wait for, starts as soon as it
can); beside a running stage, the first such stage that can share the machine
(docs/experiments.md, "Wall time").

The load guard (:class:`HostLoad`) is measured once when a run starts: it cuts the torch
threads of a stage to the cores other processes leave free, and scales every estimate by the
expected slow-down, so that the time left still comes from this one rule.
"""

from __future__ import annotations

import os
import time
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass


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


def critical_path_order(
    order: Sequence[str], seconds: Mapping[str, float], deps: Mapping[str, Sequence[str]]
) -> list[str]:
    """``order`` sorted by each stage's critical path, longest first (ties keep ``order``).

    A stage's critical path is its own expected seconds plus the longest such path among the
    stages that wait on it. :func:`pick_next` starts the first ready stage of its list, so
    this order makes it start the longest chain first (list scheduling by critical path), so
    a short stage does not delay the stage a long chain waits for. In the time model with
    session-6 stage times, the quick reproduce takes 632 s in this order against 718 s in
    declaration order, with ``train`` alone (docs/experiments.md, "Wall time", part 8).
    An upstream stage's path is never shorter than its downstream stages', so the order stays
    topological.

    Parameters
    ----------
    order : sequence of str
        Stages in declaration (topological) order.
    seconds : mapping of str to float
        Expected wall seconds of each stage (missing: 0).
    deps : mapping of str to sequence of str
        Each stage's upstream stages.

    Returns
    -------
    list of str
    """
    waiting_on: dict[str, list[str]] = {n: [] for n in order}
    for n in order:
        for d in deps.get(n, ()):
            if d in waiting_on:
                waiting_on[d].append(n)
    path: dict[str, float] = {}
    for n in reversed(order):  # every stage that waits on n comes after it
        below = max((path[c] for c in waiting_on[n]), default=0.0)
        path[n] = max(float(seconds.get(n, 0.0)), 0.0) + below
    rank = {n: k for k, n in enumerate(order)}
    return sorted(order, key=lambda n: (-path[n], rank[n]))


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


def available_cores() -> int:
    """Cores this process may run on: its CPU affinity (``taskset``, a container's cpuset)
    where the OS tells it, else ``os.cpu_count()``."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def stage_slots(workers: int | None) -> int:
    """Stages that run side by side: two when the run has two cores or more, else one.

    On 2 cores two stages with one torch thread each beat one stage with two threads, the more
    so when another process competes for the cores (docs/experiments.md, "Wall time"); with
    ``--workers 1`` the stages run one after the other, as they always did.
    """
    cores = workers or available_cores()
    return 2 if cores >= 2 else 1


def stage_workers(
    workers: int | None, alone: bool, pool: bool, slots: int, load: HostLoad | None
) -> int | None:
    """``ctx.workers`` of a stage: every worker for a lone stage, else its share (cores //
    slots), also when it happens to run by itself, so that its torch thread count, and with it
    the last bits of its numbers, never depends on the schedule.

    Without ``--workers`` (``workers`` None), a stage whose workers are torch threads gets them
    cut to what the other processes left free when the run started (:meth:`HostLoad.threads`):
    on a quiet machine nothing changes; on 4 cores with one other busy process a shared stage
    gets 1 thread instead of 2 (its last digits then move, <= 5e-6 relative:
    docs/experiments.md, "Wall time"); on 2 cores the shared stages keep their 1. A lone
    torch stage (timing) is cut the same way. A process-pool stage
    (``pool``: simulate) keeps every worker (None: the pool's default, every core):
    independent processes lose nothing beside another program.

    Parameters
    ----------
    workers : int or None
        ``--workers`` (None: every core, with the guard).
    alone, pool : bool
        The stage runs alone; its workers are pool processes.
    slots : int
        Stages side by side.
    load : HostLoad or None
        The measured load (None: not measured, no cut).

    Returns
    -------
    int or None
    """
    if workers is not None:
        return workers if alone else max(1, workers // slots)
    if alone and pool:
        return None
    cores = available_cores()
    share = cores if alone else max(1, cores // slots)
    return share if load is None else load.threads(share, 1 if alone else slots)


@dataclass(frozen=True)
class HostLoad:
    """How busy the machine is with *other* work when a reproduce starts.

    Attributes
    ----------
    cores : int
        Cores this process may use (:func:`available_cores`).
    busy : float
        Cores kept busy by other processes, 0..cores.
    """

    cores: int
    busy: float = 0.0

    @classmethod
    def measure(cls, window: float = 0.5) -> HostLoad:
        """Sample the machine now, before any stage of ours runs.

        The busy cores are read from ``/proc/stat`` over ``window`` seconds (Linux: what runs
        *now*, so a process started a moment ago counts fully), else the 1-minute load
        average (``os.getloadavg``, which needs about a minute to see a new process), else 0.
        """
        cores = available_cores()
        busy = _busy_cores(window)
        if busy is None:
            try:
                busy = os.getloadavg()[0]
            except (AttributeError, OSError):
                busy = 0.0
        return cls(cores, min(max(float(busy), 0.0), float(cores)))

    def threads(self, share: int, slots: int) -> int:
        """Torch threads for a stage: its ``share`` (every core for a lone stage, cores //
        slots beside others) cut to its part of the cores the other processes leave, at
        least 1. A core counts as taken when it is >= 75 % busy. More threads than free
        cores make every torch operation wait at its barrier for a thread that has no core:
        a 2-thread training beside one more busy thread ran 2.7x slower (docs/experiments.md,
        "Wall time").

        Parameters
        ----------
        share : int
            Threads the stage gets on an idle machine, >= 1.
        slots : int
            Stages that share the free cores (1 for a lone stage).

        Returns
        -------
        int
            Threads, 1..share.
        """
        free = self.cores - int(self.busy + 0.25)
        return max(1, min(int(share), free // max(int(slots), 1)))

    def slowdown(self) -> float:
        """Expected wall-time factor against a quiet machine: our stages keep every core
        busy, the other processes ``busy`` more, and the OS shares the cores fairly, so ours
        get cores / (cores + busy) of them."""
        return 1.0 + self.busy / self.cores


def _busy_cores(window: float) -> float | None:
    """Cores busy over ``window`` seconds from ``/proc/stat``, counting only the CPUs this
    process may run on (a container's cpuset is not charged for the rest of the machine);
    None without it."""
    try:
        mine = {f"cpu{i}" for i in os.sched_getaffinity(0)}
    except (AttributeError, OSError):
        mine = None

    def sample() -> dict[str, tuple[float, float]]:
        out = {}
        with open("/proc/stat") as fh:
            for line in fh:
                name, *vals = line.split()
                if not name.startswith("cpu") or name == "cpu":
                    continue
                if mine is not None and name not in mine:
                    continue
                f = [float(x) for x in vals[:8]]
                idle = f[3] + (f[4] if len(f) > 4 else 0.0)  # idle + iowait
                out[name] = (sum(f) - idle, sum(f))
        return out

    try:
        s0 = sample()
        time.sleep(window)
        s1 = sample()
    except (OSError, ValueError, IndexError):
        return None
    busy = 0.0
    for name, (b1, t1) in s1.items():
        b0, t0 = s0.get(name, (b1, t1))
        if t1 > t0:
            busy += (b1 - b0) / (t1 - t0)
    return busy if s1 else None
