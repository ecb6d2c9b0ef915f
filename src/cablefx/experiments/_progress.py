"""The one progress display of ``cablefx reproduce``: stage i/N, elapsed and time left.

On a terminal a background thread rewrites one status line every second; elsewhere (CI logs) one
line is printed when each stage starts and ends. Time left = what remains of the running stage's
estimate (or of the fraction it reported) plus the estimates of the stages after it, each scaled
by how far the finished stages of this run were off their estimates.
"""

from __future__ import annotations

import threading
import time
from typing import Any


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
    """

    def __init__(self, stream: Any, plan: list[tuple[str, float]]) -> None:
        self.stream = stream
        self.plan = plan
        self.t0 = time.perf_counter()
        self.i = -1
        self.stage_t0 = self.t0
        self.frac: float | None = None
        self.note = ""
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

    def eta(self) -> float:
        """Estimated seconds left."""
        if self.i < 0:
            return sum(e for _, e in self.plan)
        scale = self._scale()
        est = self.plan[self.i][1] * scale
        ran = time.perf_counter() - self.stage_t0
        if self.frac and self.frac > 0.02:
            left_here = ran * (1 - self.frac) / self.frac
        else:
            left_here = max(est - ran, 0.0)
        return left_here + scale * sum(e for _, e in self.plan[self.i + 1 :])

    def line(self) -> str:
        """The current status text."""
        n = len(self.plan)
        name = self.plan[self.i][0] if 0 <= self.i < n else "-"
        pct = f" {100 * self.frac:3.0f}%" if self.frac is not None else ""
        note = f" {self.note}" if self.note else ""
        return (
            f"[{self.i + 1}/{n}] {name}{pct}{note} | elapsed "
            f"{fmt_duration(time.perf_counter() - self.t0)} | left ~{fmt_duration(self.eta())}"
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
            if self.i >= 0:
                self._write(self.line())

    def begin(self, i: int, name: str) -> None:
        """Stage ``i`` (0-based) starts."""
        self.i, self.stage_t0, self.frac, self.note = i, time.perf_counter(), None, ""
        if not self.tty:
            self._write(self.line() + " ...")

    def fraction(self, fraction: float, note: str = "") -> None:
        """The running stage reports how far it is (0..1) and what it does."""
        self.frac = min(max(float(fraction), 0.0), 1.0)
        self.note = note

    def end(self, i: int, status: str, wall: float) -> None:
        """Stage ``i`` finished with ``status`` after ``wall`` seconds."""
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
