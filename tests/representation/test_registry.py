"""The registry: names, output shapes for every m, errors, and no heavy imports."""

import subprocess
import sys

import numpy as np
import pytest

from cablefx.config.errors import ConfigError
from cablefx.representation import get, map_shape, names

M_RANGE = range(6, 52)


@pytest.mark.parametrize("name", ["of", "rf", "rf_seq", "fm", "efm"])
def test_transform_shape_matches_output_shape_for_every_m(name):
    rep = get(name)
    assert rep.name == name and not rep.needs_history
    rng = np.random.default_rng(1)
    for m in M_RANGE:
        p, v = rng.normal(size=(2, 4, m, 3))
        out = rep.transform(p, v)
        assert out.shape == (4, *rep.output_shape(m)), (name, m)


def test_documented_shapes():
    # The table of docs/representations.md.
    assert get("of").output_shape(10) == (60,)
    assert get("rf").output_shape(10) == (54,)
    assert get("rf_seq").output_shape(10) == (9, 6)
    assert get("fm").output_shape(10) == (6, 3, 3)
    assert get("fm").output_shape(6) == (6, 2, 3)
    assert get("fm").output_shape(51) == (6, 7, 8)
    assert get("efm").output_shape(10) == (6, 9, 9)
    assert get("efm").output_shape(10, tiles=5) == (6, 15, 15)
    assert get("efm_seq").output_shape(10, history=9) == (6, 9, 9)
    assert get("efm_seq").output_shape(10, history=4, stacking="channels") == (24, 3, 3)
    assert get("efm_stack").output_shape(10, history=2) == (12, 9, 9)
    assert get("efm_stack").output_shape(11, history=2) == (12, 9, 12)
    assert [map_shape(m)[1:] for m in (6, 7, 10, 13, 17, 21, 26)] == [
        (2, 3), (2, 3), (3, 3), (3, 4), (4, 4), (4, 5), (5, 5)
    ]  # fmt: skip


@pytest.mark.parametrize("history", [1, 3, 9])
def test_efm_seq_shape_for_every_m(history):
    rep = get("efm_seq")
    assert rep.needs_history
    rng = np.random.default_rng(2)
    for m in M_RANGE:
        p, v = rng.normal(size=(2, 2, history, m, 3))
        for stacking in ("helix", "channels"):
            out = rep.transform(p, v, stacking=stacking)
            assert out.shape == (2, *rep.output_shape(m, history=history, stacking=stacking))


@pytest.mark.parametrize("history", [1, 2, 5])
def test_efm_stack_shape_for_every_m(history):
    rep = get("efm_stack")
    assert rep.needs_history and rep.vector_axis == 0
    rng = np.random.default_rng(3)
    for m in M_RANGE:
        p, v = rng.normal(size=(2, 2, history, m, 3))
        assert rep.transform(p, v).shape == (2, *rep.output_shape(m, history=history))


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(ConfigError) as err:
        get("helix")
    for n in names():
        assert n in str(err.value)
    assert "'helix'" in str(err.value)
    assert get("EFM") is get("efm")
    with pytest.raises(ConfigError, match="history"):
        get("efm_seq").output_shape(10)
    with pytest.raises(ConfigError, match="efm_stack.*history"):
        get("efm_stack").output_shape(10)
    with pytest.raises(ConfigError, match=">= 2"):
        get("fm").output_shape(1)


def test_importing_representation_pulls_in_neither_torch_nor_mujoco():
    code = (
        "import sys, cablefx.representation as r; r.get('efm');"
        "bad = [m for m in sys.modules if m.split('.')[0] in ('torch', 'mujoco')];"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
