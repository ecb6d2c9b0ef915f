"""``cablefx identify``: simulated poses in, a cable file and a report out; one-line errors."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
from tests.cli.cli_fixtures import one_line_error

from cablefx.cli import main
from cablefx.config import CableSpec

# Ten segments keep the fit to a few seconds.
SMALL = CableSpec(n_segments=10)


def test_simulate_poses_then_identify(tmp_path, capsys):
    truth = replace(SMALL, mass=1.2, bend_stiffness=0.6, twist_stiffness=0.3).save(
        tmp_path / "true.json"
    )
    start = replace(SMALL, twist_stiffness=0.3).save(tmp_path / "start.json")
    poses = tmp_path / "poses.npz"
    sim = ["identify", "--simulate-poses", str(poses), "--cable", str(truth),
           "--sigma-force", "0.01", "--sigma-torque", "0.001", "--seed", "2"]  # fmt: skip
    assert main(sim) == 0
    assert "wrote 8 poses" in capsys.readouterr().out
    out = tmp_path / "fit"
    assert main(["identify", str(poses), "--out", str(out), "--cable", str(start),
                 "--fit", "mass,bend_stiffness", "--sigma-force", "0.01",
                 "--sigma-torque", "0.001"]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert "mass" in text and "static solves" in text
    spec = CableSpec.load(out / "cable.json")
    assert spec.mass == pytest.approx(1.2, rel=0.01)
    assert spec.bend_stiffness == pytest.approx(0.6, rel=0.01)
    assert spec.twist_stiffness == 0.3 and spec.n_segments == 10
    report = json.loads((out / "identify_report.json").read_text())
    assert report["noise_stated"] == {"force_N": 0.01, "torque_Nm": 0.001, "marker_m": 0.002}
    assert set(report["std"]) == {"mass", "bend_stiffness"}
    assert report["n_poses"] == 8 and report["wall_seconds"] > 0
    assert len(report["residuals_wrench"]) == 8


@pytest.mark.parametrize(
    "args, needles",
    [
        ([], ["give POSES and --out DIR"]),
        (["POSES"], ["give POSES and --out DIR"]),
        (["POSES", "--out", "OUT", "--sigma-force", "0"], ["--sigma-force", "(0, 1000] N"]),
        (["POSES", "--out", "OUT", "--seed", "3"], ["--seed needs --simulate-poses"]),
        (["--simulate-poses", "P.npz", "--out", "OUT"], ["--simulate-poses writes poses only"]),
        (["--simulate-poses", "P.csv"], ["must end in .json or .npz"]),
        (["--simulate-poses", "P.npz", "--seed", "-1"], ["--seed"]),
        (["POSES", "--out", "OUT"], ["poses file", "does not exist"]),
        (["POSES", "--out", "OUT", "--cable", "NONE"], ["cable file", "does not exist"]),
    ],
)
def test_bad_arguments_give_one_line(tmp_path, capsys, args, needles):
    subst = {"POSES": str(tmp_path / "poses.json"), "OUT": str(tmp_path / "out"),
             "P.npz": str(tmp_path / "p.npz"), "P.csv": str(tmp_path / "p.csv"),
             "NONE": str(tmp_path / "none.json")}  # fmt: skip
    line = one_line_error(capsys, main(["identify", *[subst.get(a, a) for a in args]]),
                          "identify")  # fmt: skip
    for n in needles:
        assert n in line
    assert not (tmp_path / "out").exists() and not (tmp_path / "p.npz").exists()


def test_bad_fit_names_and_too_few_poses(tmp_path, capsys):
    from cablefx.sim.identify_poses import StaticPoses, save_poses, simulate_poses

    poses = simulate_poses(SMALL, sigma_force=0.0, sigma_torque=0.0)
    path = save_poses(tmp_path / "p.json", poses)
    line = one_line_error(capsys, main(["identify", str(path), "--out", str(tmp_path / "o"),
                                        "--fit", "mass,colour"]), "identify")  # fmt: skip
    assert "params must be distinct names" in line and "colour" in line
    two = StaticPoses(poses.gripper_pose[:2], poses.fixture_pose[:2], poses.wrench[:2])
    path = save_poses(tmp_path / "two.json", two)
    line = one_line_error(capsys, main(["identify", str(path), "--out", str(tmp_path / "o")]),
                          "identify")  # fmt: skip
    assert "2 poses cannot determine 3 parameters" in line
    assert not (tmp_path / "o").exists()
