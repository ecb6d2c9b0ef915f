"""The test session writes nothing into the repository (see tests/conftest.py)."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_tests_run_in_a_scratch_working_directory():
    # MuJoCo's MUJOCO_LOG.TXT and any other relative-path write land there.
    assert not Path.cwd().resolve().is_relative_to(ROOT)


def test_hypothesis_stores_nothing_in_the_repository():
    configuration = pytest.importorskip("hypothesis.configuration")
    from hypothesis import settings
    from hypothesis.database import InMemoryExampleDatabase

    where = configuration.storage_directory("constants", intent_to_write=False).path
    assert not where.resolve().is_relative_to(ROOT)
    assert isinstance(settings().database, InMemoryExampleDatabase)
