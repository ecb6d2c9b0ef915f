"""``cablefx simulate``: one-line errors for bad arguments, cost estimate, a full fake run."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from tests.cli.cli_fixtures import fails_with

from cablefx.cli import main


@pytest.mark.parametrize(
    "args, needles",
    [
        (["--preset", "huge"], ["unknown preset 'huge'", "quick"]),
        (["--episodes", "-3"], ["--episodes", "-3"]),
        (["--episodes", "0"], ["--episodes"]),
        (["--episodes", "ten"], ["--episodes must be an integer", "'ten'"]),
        (["--duration", "0"], ["--duration"]),
        (["--duration", "nan"], ["--duration"]),
        (["--workers", "0"], ["--workers"]),
        (["--seed", "-1"], ["--seed"]),
        (["--speed", "0"], ["--speed", "m/s"]),
        (["--speed", "fast"], ["--speed must be a number"]),
        (["--speed", "0.1", "0.5", "1"], ["--speed takes one value or LOW HIGH"]),
        (["--speed", "1.0", "0.2"], ["speed_range"]),
        (["--ray", ""], ["--ray"]),
        (["--exposure", "0.01"], ["--exposure need --camera"]),
        (["--camera", "--subframes", "0"], ["--subframes"]),
        (["--camera", "--exposure", "0.5"], ["camera exposure"]),
        (["--camera", "--feature-config", "nope.json"], ["nope.json"]),
    ],
)
def test_bad_arguments_give_one_line(capsys, tmp_path, args, needles):
    fails_with(capsys, ["simulate", "--out", str(tmp_path / "ds"), *args], *needles)
    assert not (tmp_path / "ds").exists()


def test_speed_sets_the_trajectory_speed_range():
    import argparse

    from cablefx.cli.simulate import add_arguments, build_config

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    one = build_config(parser.parse_args(["--speed", "1.0"]))
    assert one.trajectory.speed_range == (1.0, 1.0)
    two = build_config(parser.parse_args(["--speed", "0.2", "0.6"]))
    assert two.trajectory.speed_range == (0.2, 0.6)
    assert build_config(parser.parse_args([])).trajectory.speed_range == (0.1, 1.0)


def test_missing_out(capsys):
    fails_with(capsys, ["simulate", "--preset", "quick"], "--out")


def test_unwritable_directory(capsys, tmp_path, fake_physics):
    blocker = tmp_path / "file"
    blocker.write_text("")
    fails_with(capsys, ["simulate", "--out", str(blocker / "ds")], "cannot write", str(blocker))


def test_config_mismatch_on_resume(capsys, tmp_path, fake_physics):
    out = str(tmp_path / "ds")
    base = ["simulate", "--out", out, "--episodes", "2", "--duration", "0.5", "--no-progress"]
    assert main([*base, "--workers", "1"]) == 0
    capsys.readouterr()
    fails_with(capsys, [*base, "--seed", "7"], "different settings", "seed")


def test_run_with_fake_physics(capsys, tmp_path, fake_physics):
    out = tmp_path / "ds"
    argv = ["simulate", "--out", str(out),
            *"--episodes 3 --duration 1 --workers 1 --seed 5 --no-progress".split()]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "estimated cost: 3 episodes" in text
    assert "samples: 60" in text and "mean |F| =" in text and "mean |T| =" in text
    info = json.loads((out / "meta/info.json").read_text())
    assert info["seed"] == 5 and info["config"]["preset"] == "quick"
    assert info["config"]["n_episodes"] == 3 and len(list((out / "data").iterdir())) == 3
    assert main(argv) == 0  # resumes: nothing left to do
    assert "0 new, 3 skipped" in capsys.readouterr().out


def test_paper_preset_prints_its_cost_first(capsys, tmp_path, fake_physics):
    argv = ["simulate", "--preset", "paper", "--out", str(tmp_path / "ds"),
            *"--episodes 2 --duration 0.5 --workers 1 --no-progress".split()]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    assert first.startswith("estimated cost: 2 episodes") and "wall" in first


def test_paper_cost_estimate_numbers():
    from cablefx.cli.simulate import ASSUMED_SECONDS_PER_SIM_SECOND, estimate_cost
    from cablefx.sim.config import get_preset

    cfg = get_preset("paper")
    line = estimate_cost(cfg, 16)
    core_h = cfg.n_episodes * (cfg.episode_duration + cfg.sim.settle_time)
    core_h *= ASSUMED_SECONDS_PER_SIM_SECOND / 3600
    assert f"{core_h:.2f} core-hours" in line and "/ 16 workers" in line
    assert "1200000 samples" in line


def test_subprocess_bad_argument_is_one_line(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "cablefx", "simulate", "--out", str(tmp_path), "--episodes", "-5"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "cablefx simulate: error: --episodes must be in [1, 1000000], got -5"
    ]


def test_cable_file_is_simulated_and_saved_in_info(capsys, tmp_path, fake_physics):
    from cablefx.config import CableSpec

    spec = CableSpec(mass=1.2, bend_stiffness=0.6, twist_stiffness=0.3, n_segments=10)
    cable = spec.save(tmp_path / "cable.json")
    out = tmp_path / "ds"
    base = ["simulate", "--out", str(out), "--episodes", "2", "--duration", "0.5",
            "--workers", "1", "--no-progress"]  # fmt: skip
    assert main([*base, "--cable", str(cable)]) == 0
    info = json.loads((out / "meta/info.json").read_text())
    assert CableSpec.from_dict(info["config"]["cable"]) == spec
    capsys.readouterr()
    # the same folder with another cable is another data set: refused, never mixed
    other = CableSpec(n_segments=10).save(tmp_path / "other.json")
    fails_with(capsys, [*base, "--cable", str(other)], "different settings", "cable")


@pytest.mark.parametrize(
    "content, needles",
    [
        ("{", ["is not valid JSON"]),
        ("[1, 2]", ["must hold a JSON object"]),
        ('{"mass": 1.2}', ["lacks the fields", "bend_stiffness"]),
        (None, ["twist_stiffness GJ", "(0, 10000] N·m²", "-0.3"]),
        ("colour", ["unknown CableSpec fields ['colour']"]),
    ],
)
def test_bad_cable_files_give_one_line_naming_the_field(capsys, tmp_path, content, needles):
    from cablefx.config import CableSpec

    path = tmp_path / "cable.json"
    full = CableSpec().to_dict()
    if content is None:
        content = json.dumps({**full, "twist_stiffness": -0.3})
    elif content == "colour":
        content = json.dumps({**full, "colour": "black"})
    path.write_text(content)
    line = fails_with(
        capsys, ["simulate", "--out", str(tmp_path / "ds"), "--cable", str(path)], *needles
    )
    assert str(path) in line
    assert not (tmp_path / "ds").exists()
