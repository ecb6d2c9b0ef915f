"""Names, construction errors, and the promise that importing the package is cheap."""

from __future__ import annotations

import subprocess
import sys

import pytest

import cablefx.models as M
from cablefx.config.errors import ConfigError


def test_available():
    assert M.available() == ("rigid", "plsr", "mlp", "cnn", "bilstm", "rcen")


def test_unknown_name_lists_valid_ones():
    with pytest.raises(ConfigError, match="unknown model 'resnet'; valid names: rigid, plsr"):
        M.make("resnet")


def test_unknown_parameter():
    with pytest.raises(ConfigError, match="no parameter.*layers.*valid: channels"):
        M.make("rcen", layers=3)


def test_make_sets_hyperparameters():
    m = M.make("rcen", channels=16, k=0.1)
    assert m.get_params()["channels"] == 16 and m.k == 0.1 and m.name == "rcen"
    assert isinstance(m, M.CableEffectModel)


def test_import_does_not_pull_torch():
    code = (
        "import sys, cablefx.models as M; M.make('plsr'); "
        "assert 'torch' not in sys.modules, 'torch imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
