"""train() takes a model instance as well as a name: the same run either way."""

from __future__ import annotations

import json

import numpy as np
import pytest

import cablefx.models as M
from cablefx.config.errors import ConfigError
from cablefx.estimator.training import train


def _params(run):
    return json.loads((run / "config.json").read_text())["model_params"]


def test_an_instance_trains_like_its_name(data_dir, tmp_path):
    kw = dict(representation="rf", m=6, progress=False)
    by_name = train(data_dir, tmp_path / "name", model="plsr", n_components=3, **kw)
    by_instance = train(data_dir, tmp_path / "inst", model=M.make("plsr", n_components=3), **kw)
    a, b = M.load(by_name / "model"), M.load(by_instance / "model")
    assert a.get_params() == b.get_params()
    np.testing.assert_array_equal(a.coef_, b.coef_)
    assert _params(by_instance)["n_components"] == 3  # the instance's, recorded in full


def test_keywords_override_the_instance(data_dir, tmp_path):
    run = train(
        data_dir,
        tmp_path / "r",
        model=M.make("plsr", n_components=3),
        n_components=2,
        representation="rf",
        m=6,
        progress=False,
    )
    assert _params(run)["n_components"] == 2


def test_an_unregistered_instance_is_refused(tmp_path):
    class Stray(M.CableEffectModel):
        name = "stray"

    with pytest.raises(ConfigError, match="unknown model 'stray'"):
        train(tmp_path / "none", tmp_path / "run", model=Stray())
