"""cli/options.py: one declaration and one parser per shared option, the same refusal everywhere."""

from __future__ import annotations

import argparse

import pytest

from cablefx.cli import main
from cablefx.cli.options import add_corruption, corruption, ray_arg, workers_arg
from cablefx.config.errors import ConfigError


@pytest.mark.parametrize(
    "argv",
    [
        ["reproduce", "--ray", ""],
        ["experiment", "table1", "--ray", " "],
        ["reproduce", "--workers", "0"],
        ["experiment", "table1", "--workers", "two"],
    ],
)
def test_reproduce_and_experiment_refuse_bad_shared_options(capsys, tmp_path, argv):
    # Refused before any stage runs: the results folder is never created.
    out = tmp_path / "results"
    rc = main([*argv, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and argv[-2] in err[0], err
    assert not out.exists()


def test_parsers_pass_good_values_and_absence_through():
    assert workers_arg(None) is None and workers_arg("3") == 3
    assert ray_arg(None) is None and ray_arg("auto") == "auto"
    with pytest.raises(ConfigError, match="--ray"):
        ray_arg("")


def test_corruption_reads_both_options():
    parser = argparse.ArgumentParser()
    add_corruption(parser)
    assert corruption(parser.parse_args([])) == {"noise_mm": 0.0, "missing": 0.0}
    got = corruption(parser.parse_args(["--noise-mm", "0.5", "--missing", "0.25"]))
    assert got == {"noise_mm": 0.5, "missing": 0.25}
    with pytest.raises(ConfigError, match="--missing"):
        corruption(parser.parse_args(["--missing", "1.5"]))
