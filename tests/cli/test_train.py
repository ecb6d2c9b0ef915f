"""``cablefx train`` end to end on a tiny fake data set, resume, --force, one-line errors."""

from __future__ import annotations

import json

import pytest

from cablefx.cli import main


def test_train_rcen_then_kept_then_forced(data, tmp_path, capsys):
    run = tmp_path / "run"
    argv = ["train", "--data", str(data), "--model", "rcen", "--repr", "efm", "--out", str(run),
            "--m", "6", "--epochs", "2", "--threads", "1", "--seed", "4", "--no-progress",
            "--param", "channels=4", "--param", "fc=8"]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "val mean |F err|" in out
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["model_params"]["channels"] == 4 and cfg["seed"] == 4 and cfg["m"] == 6
    assert main(argv) == 0
    assert "finished run kept" in capsys.readouterr().out
    assert main([*argv, "--force"]) == 0
    assert json.loads((run / "config.json").read_text())["created_unix"] > cfg["created_unix"]


def test_train_plsr_with_nodes_and_noise(data, tmp_path, capsys):
    run = tmp_path / "plsr"
    argv = ["train", "--data", str(data), "--model", "plsr", "--repr", "rf", "--out", str(run),
            "--nodes", "0,3,6,10", "--noise-mm", "1", "--param", "n_components=3"]  # fmt: skip
    assert main(argv) == 0
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["node_indices"] == [0, 3, 6, 10] and cfg["noise_mm"] == 1.0
    assert cfg["gripper_velocity"] == "twist"  # the default


def test_train_gripper_velocity_difference_is_recorded(data, tmp_path, capsys):
    run = tmp_path / "diff"
    argv = ["train", "--data", str(data), "--model", "plsr", "--repr", "rf", "--out", str(run),
            "--m", "4", "--gripper-velocity", "difference",
            "--param", "n_components=3"]  # fmt: skip
    assert main(argv) == 0
    assert "gripper velocity difference" in capsys.readouterr().out
    assert json.loads((run / "config.json").read_text())["gripper_velocity"] == "difference"


def test_train_tool_axis_is_recorded(data, tmp_path, capsys):
    base = ["train", "--data", str(data), "--model", "plsr", "--repr", "rf", "--m", "4",
            "--param", "n_components=3"]  # fmt: skip
    assert main([*base, "--out", str(tmp_path / "axis"), "--tool-axis"]) == 0
    assert "tool axis on" in capsys.readouterr().out
    on = json.loads((tmp_path / "axis" / "config.json").read_text())
    assert main([*base, "--out", str(tmp_path / "plain")]) == 0  # the default: off
    off = json.loads((tmp_path / "plain" / "config.json").read_text())
    assert on["tool_axis"] is True and on["tool_axis_length_m"] > 0 and off["tool_axis"] is False
    assert on["input_shape"] == [off["input_shape"][0] + 6]  # RF: one point more


def test_train_mirror_is_recorded(data, tmp_path, capsys):
    run = tmp_path / "mirror"
    argv = ["train", "--data", str(data), "--model", "plsr", "--repr", "rf", "--m", "4",
            "--param", "n_components=3", "--out", str(run), "--mirror"]  # fmt: skip
    assert main(argv) == 0
    assert "mirror images" in capsys.readouterr().out
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["mirror"] is True and cfg["n_mirrored_samples"] == cfg["n_train_samples"] > 0


def test_train_yaw_augment_is_recorded(data, tmp_path, capsys):
    run = tmp_path / "yaw"
    argv = ["train", "--data", str(data), "--model", "mlp", "--repr", "rf", "--m", "4",
            "--param", "hidden=[8]", "--epochs", "1", "--out", str(run), "--yaw-augment", "45",
            "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    assert "turned about the vertical by up to ±45°" in capsys.readouterr().out
    assert json.loads((run / "config.json").read_text())["yaw_augment_deg"] == 45.0


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--model", "nope"], "unknown"),
        (["--yaw-augment", "200"], "--yaw-augment"),
        (["--yaw-augment", "x"], "--yaw-augment"),
        (["--model", "plsr", "--yaw-augment", "10"], "mini-batches"),
        (["--repr", "nope"], "representation"),
        (["--nodes", "0,a"], "--nodes"),
        (["--noise-mm", "-1"], "--noise-mm"),
        (["--epochs", "0"], "--epochs"),
        (["--model", "plsr", "--param", "bogus=1"], "bogus"),
        (["--gripper-velocity", "simulator"], "--gripper-velocity"),
    ],
)
def test_one_line_errors(data, tmp_path, capsys, extra, needle):
    argv = ["train", "--data", str(data), "--out", str(tmp_path / "r"), *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cablefx train: error: ") and needle in err[0]
    assert not (tmp_path / "r").exists()
