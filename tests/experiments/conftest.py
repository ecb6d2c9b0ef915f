"""Fixtures of the experiment-stage tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from .stage_fixtures import trained_results


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    """A results folder whose configure and train stages ran on a tiny fake data set."""
    return trained_results(tmp_path_factory.mktemp("results"))
