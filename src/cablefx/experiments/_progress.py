"""The one progress display of ``cablefx reproduce``: stage i/N, elapsed and time left.

On a terminal a background thread rewrites one status line every second; elsewhere (CI logs) one
line is printed when each stage starts and ends. Time left = how long the pipeline's own
schedule (``_schedule.makespan``: up to ``slots`` stages side by side) takes over what remains
of the running stages (of their estimate, or of the fraction they reported) and the estimates
of the stages not started, each scaled by how far the finished stages of this run were off
their estimates.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Any

from cablefx.experiments._schedule import makespan


def fmt_duration(seconds: float) -> str:
    """``m:ss`` or ``h:mm:ss``."""
    s = int(max(seconds, 0) + 0.5)
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class StatusLine:
    """Status display over a planned list of (stage, estimated seconds).

    Parameters
    ----------
    stream : file or None
        None: silent.
    plan : list of (str, float)
        Stages in order with their estimated wall seconds.
    deps : mapping of str to sequence of str, optional
        Upstream stages of each planned stage (default: none).
    alone : collection of str
        Stages that run with nothing beside them.
    slots : int
        Stages the pipeline runs side by side.
    """

    def __init__(
        self,
        stream: Any,
        plan: list[tuple[str, float]],
        deps: Mapping[str, Sequence[str]] | None = None,
        alone: Collection[str] = (),
        slots: int = 1,
    ) -> None:
        self.stream = stream
        self.plan = plan
        self.deps = dict(deps or {})
        self.alone = set(alone)
        self.slots = slots
        self.t0 = time.perf_counter()
        #: Running stage index -> [start time, fraction or None, note].
        self.running: dict[int, list[Any]] = {}
        self.started: set[int] = set()
        self.last = -1  # the stage begun last (the one ``fraction`` refines)
        self.spent_est = 0.0  # estimates of the finished stages that actually ran
        self.spent_real = 0.0
        self.tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        if self.tty:
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()

    def _scale(self) -> float:
        if self.spent_est < 1.0:
            return 1.0
        return min(max(self.spent_real / self.spent_est, 0.25), 4.0)

    def _left(self, i: int, scale: float, now: float) -> float:
        t0, frac, _ = self.running[i]
        ran = now - t0
        if frac and frac > 0.02:
            return ran * (1 - frac) / frac
        return max(self.plan[i][1] * scale - ran, 0.0)

    def eta(self) -> float:
        """Estimated seconds left."""
        scale, now = self._scale(), time.perf_counter()
        with self._lock:
            running = {self.plan[i][0]: self._left(i, scale, now) for i in self.running}
            todo = [n for k, (n, _) in enumerate(self.plan) if k not in self.started]
        seconds = {n: e * scale for n, e in self.plan}
        return makespan(seconds, todo, self.deps, self.alone, self.slots, running)

    def line(self) -> str:
        """The current status text."""
        n = len(self.plan)
        parts = []
        with self._lock:
            for i, (_, frac, note) in sorted(self.running.items()):
                pct = f" {100 * frac:3.0f}%" if frac is not None else ""
                parts.append(f"[{i + 1}/{n}] {self.plan[i][0]}{pct}{f' {note}' if note else ''}")
        shown = " + ".join(parts) or f"[{len(self.started)}/{n}] -"
        return (
            f"{shown} | elapsed {fmt_duration(time.perf_counter() - self.t0)} "
            f"| left ~{fmt_duration(self.eta())}"
        )

    def _write(self, text: str, final: bool = False) -> None:
        if self.stream is None:
            return
        with self._lock:
            if self.tty:
                self.stream.write("\r\033[K" + text + ("\n" if final else ""))
            else:
                self.stream.write(text + "\n")
            self.stream.flush()

    def _tick(self) -> None:
        while not self._stop.wait(1.0):
            if self.running:
                self._write(self.line())

    def begin(self, i: int, name: str) -> None:
        """Stage ``i`` (0-based) starts."""
        with self._lock:
            self.running[i] = [time.perf_counter(), None, ""]
            self.started.add(i)
            self.last = i
        if not self.tty:
            self._write(self.line() + " ...")

    def progress_of(self, i: int) -> Callable[..., None]:
        """``progress(fraction, note="")`` of stage ``i``: how far it is (0..1), what it does."""

        def progress(fraction: float, note: str = "") -> None:
            with self._lock:
                if i in self.running:
                    self.running[i][1:] = [min(max(float(fraction), 0.0), 1.0), note]

        return progress

    def fraction(self, fraction: float, note: str = "") -> None:
        """The stage begun last reports how far it is (0..1) and what it does."""
        self.progress_of(self.last)(fraction, note)

    def end(self, i: int, status: str, wall: float) -> None:
        """Stage ``i`` finished with ``status`` after ``wall`` seconds."""
        with self._lock:
            self.running.pop(i, None)
            if status == "done":
                self.spent_est += self.plan[i][1]
                self.spent_real += wall
        name = self.plan[i][0]
        self._write(
            f"[{i + 1}/{len(self.plan)}] {name}: {status}"
            + (f" in {fmt_duration(wall)}" if status == "done" else "")
            + f" | elapsed {fmt_duration(time.perf_counter() - self.t0)}",
            final=True,
        )

    def close(self) -> None:
        """Stop the ticker."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2)
