"""Shared pieces of the fuzz tests: hypothesis settings, case counters, outcome checks.

Every generated case must end in one of the documented outcomes: a result, or a cablefx error
whose message names the problem. A traceback, an internal error (exit 70) or a case slower
than ``CASE_DEADLINE_MS`` fails the test. The counts are printed at the end of the run
(``tests/conftest.py``), so that a run says how many cases it covered.
"""

from __future__ import annotations

import collections
import time

from hypothesis import HealthCheck, settings

#: A case slower than this is a hang (the issue's bound: 5 s).
CASE_DEADLINE_MS = 5000
#: Per test: examples of the default (fast) run and of the slow run.
FAST_EXAMPLES = 25
SLOW_EXAMPLES = 400

#: name -> [cases, tracebacks, slowest case s]; filled by :func:`count`.
COUNTS: dict[str, list[float]] = collections.defaultdict(lambda: [0, 0, 0.0])


def fuzz_settings(n: int) -> settings:
    """Hypothesis settings: ``n`` examples, no example database (nothing written to the
    repository), the 5 s deadline, no shrinking-time health checks for slow fixtures."""
    return settings(
        max_examples=n,
        deadline=CASE_DEADLINE_MS,
        database=None,
        derandomize=False,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )


class count:
    """Context manager that counts one case under ``name`` and times it."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __enter__(self) -> count:
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        c = COUNTS[self.name]
        c[0] += 1
        c[2] = max(c[2], time.perf_counter() - self.t0)
        if exc_type is not None and exc_type.__name__ != "CablefxError":
            from cablefx.config.errors import CablefxError

            if not issubclass(exc_type, CablefxError | AssertionError):
                c[1] += 1


def summary() -> list[str]:
    """One line per fuzz test, for the terminal summary."""
    lines = []
    for name, (n, tb, slow) in sorted(COUNTS.items()):
        lines.append(f"{name}: {int(n)} cases, {int(tb)} tracebacks, slowest {slow:.2f} s")
    total = sum(int(v[0]) for v in COUNTS.values())
    if lines:
        lines.append(f"fuzz total: {total} cases")
    return lines
