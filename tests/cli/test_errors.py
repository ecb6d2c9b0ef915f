"""Regression tests of issue 17 classes 5 and 6: one error path for every expected failure of
the command line, and documented ranges for every numeric option."""

from __future__ import annotations

import pytest
from tests.cli.cli_fixtures import one_line_error

from cablefx.cli import main
from cablefx.config import ranges as R


@pytest.fixture(autouse=True)
def _cwd(tmp_path, monkeypatch, fake_physics):
    # Commands that default their output to the working directory must not touch the repo.
    monkeypatch.chdir(tmp_path)


def _argv(tiny, argv):
    subs = {k.upper(): str(v) for k, v in tiny.items()}
    return [subs.get(a, a.replace("FILE/", f"{tiny['file']}/")) for a in argv]


CASES = [
    # class 5: OS errors -- a file where a directory is expected, at every writer
    ("configure", ["--data", "DS", "--m", "4", "--out", "FILE/fc.json"], "is a file where"),
    (
        "train",
        [
            "--data",
            "DS",
            "--out",
            "FILE/run",
            "--model",
            "plsr",
            "--repr",
            "rf",
            "--m",
            "4",
            "--no-progress",
            "--param",
            "n_components=2",
        ],
        "is a file where",
    ),
    (
        "evaluate",
        ["--run", "RUN", "--data", "DS", "--latency-calls", "0", "--out", "FILE/x"],
        "is a file where",
    ),
    ("experiment", ["table1", "--out", "FILE/results", "--quiet"], "is a file where"),
    ("reproduce", ["--out", "FILE/results", "--quiet"], "is a file where"),
    ("simulate", ["--out", "FILE/ds", "--episodes", "1", "--duration", "0.2"], "FILE"),
    # class 5: missing / garbage feature configuration, missing data
    (
        "train",
        ["--data", "DS", "--out", "EMPTY/r", "--feature-config", "/nonexistent.json"],
        "not found",
    ),
    ("train", ["--data", "DS", "--out", "EMPTY/r", "--feature-config", "FILE"], "not valid JSON"),
    ("simulate", ["--out", "EMPTY/s", "--camera", "--feature-config", "FILE"], ""),
    ("evaluate", ["--run", "RUN", "--data", "nope"], "nope"),
    ("evaluate", ["--run", "nope", "--data", "DS"], "nope"),
    ("export", ["--run", "nope", "--onnx"], "nope"),
    ("control", ["--run", "nope"], "nope"),
    # class 5: bad hyperparameters and seeds
    (
        "train",
        [
            "--data",
            "DS",
            "--out",
            "EMPTY/r",
            "--model",
            "rcen",
            "--m",
            "4",
            "--epochs",
            "1",
            "--no-progress",
            "--param",
            "channels=-4",
        ],
        "channels must be a positive int, got -4",
    ),
    (
        "train",
        ["--data", "DS", "--out", "EMPTY/r", "--model", "rcen", "--param", "channels=nan"],
        "channels must be finite",
    ),
    ("train", ["--data", "DS", "--out", "EMPTY/r", "--param", "channels=NaN"], "finite"),
    ("train", ["--data", "DS", "--out", "EMPTY/r", "--param", "channels=1e999"], "finite"),
    ("control", ["--seed", "-1"], "--seed must be in [0, 4294967295]"),
    # class 6: the ranges
    ("simulate", ["--out", "EMPTY/s", "--duration", "1e300"], "--duration must be"),
    ("simulate", ["--out", "EMPTY/s", "--speed", "1e9"], "--speed must be"),
    ("simulate", ["--out", "EMPTY/s", "--speed", "0.1", "1e9"], "(0, 2] m/s"),
    ("simulate", ["--out", "EMPTY/s", "--duration", "1e-9"], "at least 2"),
    ("simulate", ["--out", "EMPTY/s", "--episodes", "10000000"], "[1, 1000000]"),
    ("simulate", ["--out", "EMPTY/s", "--workers", "100000"], "--workers"),
    ("evaluate", ["--run", "RUN", "--data", "DS", "--missing", "1.5"], "--missing"),
    ("evaluate", ["--run", "RUN", "--data", "DS", "--noise-mm", "inf"], "--noise-mm"),
    ("train", ["--data", "DS", "--out", "EMPTY/r", "--history", "0"], "--history"),
    ("export", ["--run", "RUN", "--onnx", "--atol", "nan"], "--atol"),
    # argparse's own errors are one line too
    ("simulate", ["--bogus"], "unrecognized arguments"),
    ("reproduce", ["--only", "nothing"], "invalid choice"),
]


@pytest.mark.parametrize("command, argv, needle", CASES, ids=[f"{c[0]}-{i}" for i, c in
                                                               enumerate(CASES)])  # fmt: skip
def test_expected_failure_is_one_line(tiny, capsys, command, argv, needle):
    rc = main([command, *_argv(tiny, argv)])
    usage = needle in ("unrecognized arguments", "invalid choice")
    line = one_line_error(capsys, rc, None if usage else command)
    assert _argv(tiny, [needle])[0] in line


def test_internal_error_is_one_line_with_exit_70(capsys, monkeypatch):
    import cablefx.cli.configure as configure

    def boom(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(configure, "run", boom)
    rc = main(["configure", "--data", "x"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 70 and len(err) == 1 and "internal error (ZeroDivisionError: a bug)" in err[0]


def test_help_shows_every_numeric_range(capsys):
    from cablefx.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices
    text = sub["simulate"].format_help()
    for rng in (R.EPISODE_DURATION, R.SPEED, R.N_EPISODES, R.SEED, R.WORKERS):
        assert f"range {rng}" in " ".join(text.split()), rng
    for name, opts in {
        "train": ["--history", "--noise-mm", "--missing", "--runs", "--epochs", "--seed"],
        "evaluate": ["--noise-mm", "--missing", "--seed", "--latency-calls"],
        "configure": ["--m", "--seed", "--segments"],
        "control": ["--seed"],
        "export": ["--atol"],
        "reproduce": ["--workers"],
    }.items():
        for action in sub[name]._actions:
            if set(action.option_strings) & set(opts):
                assert "range " in action.help, (name, action.option_strings)


def test_help_and_version_return_zero(capsys):
    assert main(["--version"]) == 0
    assert main(["train", "--help"]) == 0
