"""``cablefx import``: an .npz and a ROS 2 bag through the command line, one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from cablefx.cli import main
from cablefx.data import load_dataset


def _npz(path, n=12):
    t = np.arange(n) / 10.0
    markers = np.tile([[0.3, 0.0, 0.1], [0.6, 0.0, 0.0]], (n, 1, 1)) + 0.01 * t[:, None, None]
    pose = np.tile(np.eye(4), (n, 1, 1))
    pose[:, 2, 3] = 0.3 + 0.01 * t
    episode = np.repeat([0, 1], n // 2)
    np.savez(
        path, t=t, markers=markers, cable_wrench=np.zeros((n, 6)), tcp_pose=pose, episode=episode
    )
    return path


def test_import_npz(tmp_path, capsys):
    f = _npz(tmp_path / "r.npz")
    argv = ["import", "npz", str(f), "--out", str(tmp_path / "ds"),
            *"--arc 0.3,0.6 --cable-length 1 --cable-mass 0.4".split()]  # fmt: skip
    assert main(argv) == 0
    assert "2 episodes, 12 frames at 10 Hz" in capsys.readouterr().out
    ds = load_dataset(tmp_path / "ds")
    assert ds.recording.arc_lengths == (0.3, 0.6) and ds.recording.cable_mass == 0.4


def test_import_rosbag(tmp_path, capsys):
    pytest.importorskip("rosbags")
    from tests.data.bags import write_bag

    from cablefx.config.cable import CableSpec
    from cablefx.data.fake import FakeEpisode
    from cablefx.data.generate import generate
    from cablefx.sim.config import SimConfig

    config = SimConfig(cable=CableSpec(n_segments=4), n_episodes=2, episode_duration=1.0, seed=1)
    generate(config, tmp_path / "sim", workers=1, progress=False, episode_fn=FakeEpisode())
    sim = load_dataset(tmp_path / "sim", velocity_filter="simulator")
    bag = write_bag(tmp_path / "bag", sim.episodes, [2, 4], "mcap")
    argv = ["import", "rosbag", str(bag), "--out", str(tmp_path / "ds"),
            *"--marker-topics /markers --wrench-kind cable --tcp-topic /tcp_pose".split(),
            "--arc", f"{sim.cable_length / 2},{sim.cable_length}",
            "--cable-length", str(sim.cable_length),
            *"--method nearest --max-age 0.01".split()]  # fmt: skip
    assert main(argv) == 0
    assert "2 episodes, 40 frames at 20 Hz" in capsys.readouterr().out
    rec = load_dataset(tmp_path / "ds", velocity_filter="simulator")
    np.testing.assert_allclose(rec.episode(1)["wrench"], sim.episode(1)["wrench"])


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["npz", "F"], "--out DIR is required"),
        (["csv", "F", "--out", "O", "--arc", "0.5"], "needs --arc and --cable-length"),
        (["csv", "F", "--out", "O", "--arc", "0.5", "--cable-length", "1"], "--markers"),
        (["rosbag", "F", "--out", "O", "--arc", "0.5,", "--cable-length", "1"], "comma-separated"),
        (["rosbag", "F", "--out", "O", "--arc", "0.5", "--cable-length", "1"], "--marker-topics"),
        (["npz", "F", "--out", "O", "--max-age", "-1", "--fps", "0"], "--fps must be"),
        (
            [
                "rosbag",
                "F",
                "--out",
                "O",
                "--arc",
                "0.5",
                "--cable-length",
                "1",
                "--marker-topics",
                "/m",
                "--max-age",
                "99",
            ],
            "--max-age must be",
        ),
        (["npz", "missing.npz", "--out", "O"], "cannot read"),
    ],
)
def test_import_errors_are_one_line(argv, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["import", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "O").exists()


def test_import_with_a_payload_turns_wrist_readings_into_the_cable_wrench(tmp_path, capsys):
    """A wrist-only recording imported with --payload trains: its cable wrench is the reading
    less the payload, at the clamp in world axes (the TCP pose here is the identity rotation)."""
    from cablefx.robot.payload import PayloadParams

    n = 12
    payload = PayloadParams(mass=0.5, com=(0.0, 0.0, 0.04), force_bias=(0.2, 0.0, -0.1))
    payload.save(tmp_path / "payload.json")
    cable = np.tile([1.0, -0.5, -8.0, 0.1, 0.2, 0.0], (n, 1))
    wrist = cable + payload.reading(np.eye(3))
    t = np.arange(n) / 10.0
    markers = np.tile([[0.3, 0.0, 0.1], [0.6, 0.0, 0.0]], (n, 1, 1))
    pose = np.tile(np.eye(4), (n, 1, 1))
    np.savez(tmp_path / "w.npz", t=t, markers=markers, wrist_wrench=wrist, tcp_pose=pose)
    argv = ["import", "npz", str(tmp_path / "w.npz"), "--out", str(tmp_path / "ds"),
            "--arc", "0.3,0.6", "--cable-length", "1",
            "--payload", str(tmp_path / "payload.json")]  # fmt: skip
    assert main(argv) == 0
    ep = load_dataset(tmp_path / "ds", val_fraction=0.0).episode(0)
    np.testing.assert_allclose(ep["wrench"], cable, atol=1e-12)
    np.testing.assert_allclose(ep["wrist_wrench"], wrist, atol=1e-12)
