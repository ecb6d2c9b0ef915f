"""Shared closed-loop runs on the NumPy plant (computed once per session)."""

from __future__ import annotations

import pytest
from control_cases import CABLE_WRENCH, run

from cablefx.control import SimulationResult


@pytest.fixture(scope="session")
def runs() -> dict[tuple[str, bool], SimulationResult]:
    out = {}
    for name in ("pid", "drsmc", "drsmc-nomodel", "drsmc-oracle"):
        for cable in (False, True):
            out[name, cable] = run(name, CABLE_WRENCH if cable else None)
    return out
