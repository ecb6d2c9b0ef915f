"""examples/robot_loop.py on the simulator backend, with a tiny trained RCEN run (ONNX)."""

from __future__ import annotations

import re
import runpy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from tests.experiments.stage_fixtures import make_dataset

from cablefx.estimator import CableEffectEstimator
from cablefx.estimator.export import export_run_onnx
from cablefx.estimator.training import train

TINY_RCEN = dict(channels=4, fc=16, max_epochs=2, patience=1, batch_size=64, device="cpu")
EXAMPLE = Path(__file__).parents[2] / "examples" / "robot_loop.py"


def load_example() -> SimpleNamespace:
    """examples/robot_loop.py's names, run as a module (not __main__), by attribute."""
    return SimpleNamespace(**runpy.run_path(str(EXAMPLE), run_name="robot_loop_example"))


@pytest.fixture(scope="module")
def onnx_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("robot_loop")
    data = make_dataset(root / "ds", n_episodes=6)
    run = train(data, root / "rcen", model="rcen", representation="efm", m=6, progress=False,
                threads=1, **TINY_RCEN)  # fmt: skip
    export_run_onnx(run)
    return run


def test_the_loop_runs_on_the_simulator_and_compensates_the_payload(onnx_run):
    ex = load_example()
    est = CableEffectEstimator.load(onnx_run, onnx=True, on_insufficient="nan")
    robot, payload, fit = ex.simulated_cell(est, hz=500.0)
    assert fit.params.mass == pytest.approx(0.9, abs=0.01)
    markers = ex.SimMarkers(robot, est.node_indices, rate_hz=30.0)
    log = ex.run_loop(robot, est, payload, markers, seconds=0.2)
    assert len(log.t) == 100
    np.testing.assert_allclose(np.diff(log.t), robot.period, rtol=1e-6)
    assert np.isfinite(log.estimate).all() and np.isfinite(log.other).all()
    # at rest the wrist, less the payload, is the cable's true wrench (σ 0.2 N noise per tick)
    err = log.at_clamp.mean(axis=0) - robot.true_cable_wrench()
    assert np.linalg.norm(err[:3]) < 0.15
    np.testing.assert_allclose(log.other, log.at_clamp - log.estimate)
    assert (log.tick_seconds > 0).all()
    # commanding: "hold" keeps the arm where it was (the servo target is the start pose)
    q0 = robot.read().q
    held = ex.run_loop(robot, est, payload, markers, seconds=0.1, command="hold")
    assert np.isfinite(held.other).all()
    np.testing.assert_allclose(robot.read().q, q0, atol=1e-3)


def test_the_example_script_runs_end_to_end(onnx_run, capsys):
    assert load_example().main([str(onnx_run), "--seconds", "0.1", "--command", "sway"]) == 0
    out = capsys.readouterr().out
    mass = float(re.search(r"payload: ([0-9.]+) ±", out).group(1))
    assert mass == pytest.approx(0.9, abs=0.01) and "50 ticks at 500 Hz" in out


def test_an_unknown_command_is_refused(onnx_run):
    ex = load_example()
    with pytest.raises(ValueError, match="command"):
        ex.run_loop(None, None, None, None, 0.1, command="dance")


def test_a_real_robot_needs_the_payload_and_a_marker_source(onnx_run, capsys):
    with pytest.raises(SystemExit):
        load_example().main([str(onnx_run), "--backend", "ur_rtde", "--host", "10.0.0.2"])
    assert "--payload" in capsys.readouterr().err
