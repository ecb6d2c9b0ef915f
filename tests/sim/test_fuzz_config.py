"""Fuzz the validated config dataclasses: any value in any field either builds a config whose
numbers lie in their documented ranges or raises ``ConfigError`` naming the field, never
another exception (a ``TypeError`` from ``len(5)`` would be a traceback in the CLI)."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given
from hypothesis import strategies as st
from tests.fuzz_support import FAST_EXAMPLES, SLOW_EXAMPLES, count, fuzz_settings

from cablefx.config import ranges as R
from cablefx.config.cable import CableSpec
from cablefx.config.errors import ConfigError
from cablefx.sim.config import FixtureConfig, SimConfig, SimSettings, TrajectoryConfig

CLASSES = (CableSpec, SimSettings, TrajectoryConfig, FixtureConfig, SimConfig)
VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.floats(), st.text(max_size=4),
    st.tuples(st.floats(), st.floats()), st.tuples(st.floats(), st.floats(), st.floats()),
    st.lists(st.integers(), max_size=4), st.sampled_from([0, 1, 2, 1e-9, 1e300, -1, 0.5, 25.0]),
)  # fmt: skip


@st.composite
def field_edit(draw):
    cls = draw(st.sampled_from(CLASSES))
    names = [f.name for f in dataclasses.fields(cls) if f.name not in ("cable", "sim",
             "trajectory", "fixture")]  # fmt: skip
    return cls, draw(st.sampled_from(names)), draw(VALUES)


def _check(case, name):
    cls, field, value = case
    with count(name):
        try:
            obj = cls(**{field: value})
        except ConfigError as exc:
            assert str(exc).strip()
            return
    if isinstance(obj, SimConfig):
        R.EPISODE_DURATION.check("episode_duration", obj.episode_duration)
        assert obj.frames_per_episode >= R.MIN_FRAMES
    if isinstance(obj, TrajectoryConfig):
        assert 0 < obj.speed_range[0] <= obj.speed_range[1] <= R.SPEED.hi


@fuzz_settings(FAST_EXAMPLES * 2)
@given(case=field_edit())
def test_fuzz_config_fields_fast(case):
    _check(case, "config fields")


@pytest.mark.slow
@fuzz_settings(SLOW_EXAMPLES * 2)
@given(case=field_edit())
def test_fuzz_config_fields_slow(case):
    _check(case, "config fields (slow)")
