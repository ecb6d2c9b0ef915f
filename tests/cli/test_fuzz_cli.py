"""Fuzz the eight commands in-process (``cablefx.cli.main``): every generated command line
exits non-zero with one line that starts ``cablefx`` and names the problem, never a traceback,
an internal error or a hang (hypothesis' deadline: 5 s a case).

Each case starts from a command line that would succeed and replaces one option's value with
a bad one (a wrong type, NaN, infinity, out of range, garbage text, a missing path, a file
where a directory is expected); garbage tokens make argparse's own errors.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from tests.fuzz_support import FAST_EXAMPLES, SLOW_EXAMPLES, count, fuzz_settings

from cablefx.cli import main
from cablefx.config import ranges as R

BAD_NUMBERS = ["nan", "NaN", "inf", "-inf", "1e309", "-1", "-4", "1e300", "", " ", "abc",
               "1,5", "0x1p3", "--", "None", "true", "[1]", "1e-400x"]  # fmt: skip


def _as_float(text: str) -> float | None:
    try:
        return float(text)
    except (ValueError, OverflowError):
        return None


def bad_int(rng: R.Range) -> st.SearchStrategy[str]:
    """Text that is not an integer inside ``rng``."""

    def bad(t: str) -> bool:
        try:
            return not rng.contains(int(t))
        except ValueError:
            return True

    outside = st.one_of(
        st.integers(max_value=int(rng.lo) - 1 if not rng.lo_open else int(rng.lo)),
        st.integers(min_value=int(rng.hi) + 1),
    ).map(str)
    return st.one_of(st.sampled_from(BAD_NUMBERS), outside, st.floats().map(repr),
                     st.text(max_size=8)).filter(bad)  # fmt: skip


def bad_float(rng: R.Range) -> st.SearchStrategy[str]:
    """Text that is not a finite number inside ``rng``."""

    def bad(t: str) -> bool:
        v = _as_float(t)
        return v is None or not math.isfinite(v) or not rng.contains(v)

    outside = st.floats(allow_nan=True, allow_infinity=True).filter(
        lambda v: not (math.isfinite(v) and rng.contains(v))
    )
    return st.one_of(st.sampled_from(BAD_NUMBERS), outside.map(repr), st.text(max_size=8)).filter(
        bad
    )


def bad_name(valid: tuple[str, ...]) -> st.SearchStrategy[str]:
    return st.text(max_size=12).filter(lambda t: t not in valid and not t.startswith("-"))


BAD_PATHS = ["/nonexistent/x", "FILE", "FILE/sub", "EMPTY", ""]


def options(command: str) -> dict[str, st.SearchStrategy[str]]:
    """Per command: option -> strategy of bad values (only options a bad value of which is
    found before any expensive work; the others have regression tests in test_errors.py)."""
    seed = bad_int(R.SEED)
    paths = st.sampled_from(BAD_PATHS)
    return {
        "simulate": {
            "--episodes": bad_int(R.N_EPISODES), "--duration": bad_float(R.EPISODE_DURATION),
            "--speed": bad_float(R.SPEED), "--workers": bad_int(R.WORKERS), "--seed": seed,
            "--preset": bad_name(("quick", "paper")), "--out": st.sampled_from(["FILE",
            "FILE/sub"]), "--exposure": bad_float(R.EXPOSURE),
        },
        "configure": {
            "--data": paths, "--m": bad_int(R.FEATURE_POINTS), "--seed": seed,
            "--segments": bad_int(R.SEGMENTS), "--out": st.sampled_from(["FILE/x", "EMPTY"]),
        },
        "train": {
            "--data": paths, "--m": bad_int(R.FEATURE_POINTS), "--history": bad_int(R.HISTORY),
            "--noise-mm": bad_float(R.NOISE_MM), "--missing": bad_float(R.PROBABILITY),
            "--augment": bad_float(R.AUGMENT), "--runs": bad_int(R.RUNS),
            "--epochs": bad_int(R.EPOCHS), "--threads": bad_int(R.WORKERS), "--seed": seed,
            "--model": bad_name(("rigid", "plsr", "mlp", "cnn", "bilstm", "rcen")),
            "--feature-config": paths, "--nodes": st.sampled_from(["0,99", "x", "3,1", "0,,2",
            "-1,2", "0"]), "--param": st.sampled_from(["n_components=nan", "n_components=-3",
            "bogus=1", "=2", "n_components", "n_components=1e999", "n_components=[1]"]),
        },
        "evaluate": {
            "--run": paths, "--data": paths, "--noise-mm": bad_float(R.NOISE_MM),
            "--missing": bad_float(R.PROBABILITY), "--seed": seed,
            "--latency-calls": bad_int(R.LATENCY_CALLS), "--split": bad_name(("val", "train",
            "all")),
        },
        "export": {"--run": paths, "--atol": bad_float(R.ATOL)},
        "experiment": {"--workers": bad_int(R.WORKERS), "--preset": bad_name(("quick", "paper")),
                       "--out": st.sampled_from(["FILE", "FILE/sub"])},
        "control": {
            "--seed": seed, "--run": paths, "--controller": bad_name(("pid", "drsmc",
            "drsmc-nomodel", "drsmc-oracle", "all")), "--estimator": bad_name(("static",)),
        },
        "reproduce": {"--workers": bad_int(R.WORKERS), "--preset": bad_name(("quick", "paper")),
                      "--out": st.sampled_from(["FILE", "FILE/sub"]), "--cable": paths},
        "import": {
            "--arc": st.sampled_from(["x", "0.3,,0.6", "nan", "-1", "0.3,1e999", ""]),
            "--cable-length": bad_float(R.CABLE_LENGTH), "--cable-mass": bad_float(R.CABLE_MASS),
            "--fps": bad_float(R.RECORD_HZ), "--payload": paths,
        },
        "identify": {
            "--sigma-force": bad_float(R.FORCE_SIGMA), "--sigma-torque": bad_float(R.TORQUE_SIGMA),
            "--sigma-marker": bad_float(R.MARKER_SIGMA), "--cable": paths,
        },
    }[command]  # fmt: skip


def base(command: str) -> list[str]:
    """A command line that would succeed (cheaply, with the fake physics)."""
    return {
        "simulate": ["--out", "ROOT/sim", "--episodes", "1", "--duration", "0.2", "--workers",
                     "1", "--no-progress"],
        "configure": ["--data", "DS", "--m", "4"],
        "train": ["--data", "DS", "--out", "ROOT/runs/r", "--model", "plsr", "--repr", "rf",
                  "--m", "4", "--no-progress", "--param", "n_components=2"],
        "evaluate": ["--run", "RUN", "--data", "DS", "--latency-calls", "0", "--out", "ROOT/ev"],
        "export": ["--run", "RUN", "--onnx"],
        "experiment": ["table1", "--out", "ROOT/results", "--quiet"],
        "control": ["--controller", "pid", "--no-cable", "--out", "ROOT/control"],
        "reproduce": ["--out", "ROOT/results", "--quiet"],
        # import / identify check these options before reading their input, so the input need
        # not be a real recording or poses file (one that identify could fit costs solves).
        "import": ["npz", "FILE", "--out", "ROOT/imported", "--arc", "0.3,0.6",
                   "--cable-length", "1"],
        "identify": ["FILE", "--out", "ROOT/identified"],
    }[command]  # fmt: skip


COMMANDS = ("simulate", "configure", "train", "evaluate", "export", "experiment", "control",
            "reproduce", "import", "identify")  # fmt: skip


@st.composite
def bad_command_line(draw, command: str) -> list[str]:
    argv = base(command)
    opts = options(command)
    name = draw(st.sampled_from(sorted(opts)))
    value = draw(opts[name])
    if name in argv:
        i = argv.index(name)
        argv = [*argv[: i + 1], value, *argv[i + 2 :]]
    else:
        argv = [*argv, name, value]
    if command == "experiment" and draw(st.booleans()):
        argv[0] = draw(bad_name(("table1", "table2", "table3", "fig8", "fig9", "timing",
                                 "control", "camera")))  # fmt: skip
    return [command, *argv]


def _substitute(tiny, argv: list[str]) -> list[str]:
    out = []
    for a in argv:
        for key in ("ROOT", "DS", "RUN", "FILE", "EMPTY"):
            if a == key or a.startswith(key + "/"):
                a = str(tiny[key.lower()]) + a[len(key) :]
                break
        out.append(a)
    return out


@pytest.fixture
def sandbox(tiny, monkeypatch, fake_physics):
    monkeypatch.chdir(tiny["root"])
    return tiny


def _check(tiny, capsys, argv, name):
    argv = _substitute(tiny, argv)
    with count(name):
        rc = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err, (argv, err)
    assert rc == 2, (argv, rc, err)
    assert len(lines) == 1 and lines[0].startswith("cablefx") and "error: " in lines[0], (
        argv,
        err,
    )


def _fuzz(n: int, name: str):
    @fuzz_settings(n)
    @given(data=st.data())
    def run(sandbox, capsys, data):
        command = data.draw(st.sampled_from(COMMANDS))
        _check(sandbox, capsys, data.draw(bad_command_line(command)), name)

    return run


@st.composite
def garbage_command_line(draw) -> list[str]:
    """A command (or not) followed by tokens that include an option no command has."""
    head = draw(st.one_of(st.sampled_from(COMMANDS), st.text(max_size=6)))
    junk = draw(st.lists(st.text(max_size=6), max_size=4))
    bogus = "--zz" + draw(st.text(alphabet="abcdefghij", max_size=5))
    return [head, *junk, bogus] if draw(st.booleans()) else [bogus, head, *junk]


def test_fuzz_cli_fast(sandbox, capsys):
    _fuzz(FAST_EXAMPLES * 4, "cli bad option values")(sandbox, capsys)


@fuzz_settings(FAST_EXAMPLES)
@given(argv=garbage_command_line())
def test_fuzz_cli_garbage_fast(sandbox, capsys, argv):
    _check(sandbox, capsys, argv, "cli garbage tokens")


@pytest.mark.slow
def test_fuzz_cli_slow(sandbox, capsys):
    _fuzz(SLOW_EXAMPLES * 3, "cli bad option values (slow)")(sandbox, capsys)


@pytest.mark.slow
@fuzz_settings(SLOW_EXAMPLES)
@given(argv=garbage_command_line())
def test_fuzz_cli_garbage_slow(sandbox, capsys, argv):
    _check(sandbox, capsys, argv, "cli garbage tokens (slow)")
