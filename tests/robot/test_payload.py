"""Payload identification and the cable's wrench from the wrist (synthetic readings, NumPy).

The check against the simulator's true cable wrench is tests/sim/test_robot_backend.py.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cablefx.config.errors import ConfigError, DataError
from cablefx.robot.payload import (
    PayloadParams,
    cable_wrench_from_wrist,
    check_rotations,
    identify_payload,
)

TRUE = PayloadParams(0.9, (0.01, -0.02, 0.06), (0.4, -0.3, 1.2), (0.02, 0.01, -0.03))


def _poses(n: int, seed: int = 0) -> np.ndarray:
    return Rotation.random(n, random_state=seed).as_matrix()


def test_noise_free_identification_is_exact():
    r = _poses(6)
    fit = identify_payload(r, TRUE.reading(r))
    p = fit.params
    assert p.mass == pytest.approx(TRUE.mass, abs=1e-12)
    np.testing.assert_allclose(p.com, TRUE.com, atol=1e-12)
    np.testing.assert_allclose(p.force_bias, TRUE.force_bias, atol=1e-12)
    np.testing.assert_allclose(p.torque_bias, TRUE.torque_bias, atol=1e-12)
    assert fit.force_rms < 1e-12 and fit.torque_rms < 1e-12 and fit.n_poses == 6


def test_noisy_identification_reports_honest_uncertainty():
    # 200 repetitions of 6 poses with sigma 0.2 N / 0.01 N·m: the reported standard error of
    # the mass matches the spread of the estimates within 25 %, the residual rms the noise.
    rng = np.random.default_rng(1)
    r = _poses(6, seed=2)
    masses, stds, rms = [], [], []
    for _ in range(200):
        noise = np.concatenate([rng.normal(0, 0.2, (6, 3)), rng.normal(0, 0.01, (6, 3))], 1)
        fit = identify_payload(r, TRUE.reading(r) + noise)
        masses.append(fit.params.mass)
        stds.append(fit.mass_std)
        rms.append(fit.force_rms)
    assert np.std(masses) == pytest.approx(np.mean(stds), rel=0.25)
    assert np.mean(masses) == pytest.approx(TRUE.mass, abs=3 * np.std(masses) / np.sqrt(200))
    # rms over 18 equations with 4 unknowns: sigma * sqrt(14 / 18) on average
    assert np.mean(rms) == pytest.approx(0.2 * np.sqrt(14 / 18), rel=0.1)


def test_degenerate_poses_are_refused():
    same = np.repeat(np.eye(3)[None], 6, axis=0)
    with pytest.raises(ConfigError, match="degenerate"):
        identify_payload(same, TRUE.reading(same))
    # rotations about gravity only leave the gravity direction in the sensor frame unchanged
    about_z = Rotation.from_euler("z", np.linspace(0, 3, 6)[:, None]).as_matrix()
    with pytest.raises(ConfigError, match="degenerate"):
        identify_payload(about_z, TRUE.reading(about_z))


@pytest.mark.parametrize(
    ("rot", "wr", "err", "match"),
    [
        (_poses(2), np.zeros((2, 6)), ConfigError, "at least 3"),
        (_poses(6), np.zeros((6, 5)), DataError, r"\(N, 6\)"),
        (_poses(5), np.zeros((6, 6)), DataError, r"\(6, 3, 3\)"),
        (_poses(6) * 2, np.zeros((6, 6)), DataError, "rotation"),
        (_poses(6), np.full((6, 6), np.nan), DataError, "NaN"),
        ("abc", np.zeros((6, 6)), DataError, "shape"),
    ],
)
def test_bad_inputs_are_refused(rot, wr, err, match):
    with pytest.raises(err, match=match):
        identify_payload(rot, wr)


def test_upside_down_sign_gives_a_clear_error():
    r = _poses(6)
    with pytest.raises(ConfigError, match="not positive"):
        identify_payload(r, -TRUE.reading(r))


def test_cable_wrench_from_wrist_recovers_an_applied_wrench():
    # A known wrench at the clamp, world axes, plus the payload: the function gets it back,
    # single and batched, and the torque is moved to the clamp point.
    rng = np.random.default_rng(4)
    r = _poses(5, seed=5)
    poses = np.repeat(np.eye(4)[None], 5, axis=0)
    poses[:, :3, :3], poses[:, :3, 3] = r, rng.normal(0, 0.5, (5, 3))
    clamp = poses[:, :3, 3] + np.einsum("nij,j->ni", r, [0.0, 0.0, 0.15])
    cable = rng.normal(0, 5, (5, 6))
    # the same wrench about the sensor origin, in the sensor frame
    f_o = cable[:, :3]
    t_o = cable[:, 3:] + np.cross(clamp - poses[:, :3, 3], f_o)
    reading = np.concatenate([np.einsum("nji,nj->ni", r, f_o), np.einsum("nji,nj->ni", r, t_o)], 1)
    reading += TRUE.reading(r)
    out = cable_wrench_from_wrist(reading, poses, clamp, TRUE)
    np.testing.assert_allclose(out, cable, atol=1e-10)
    np.testing.assert_allclose(cable_wrench_from_wrist(reading[2], poses[2], clamp[2], TRUE),
                               cable[2], atol=1e-10)  # fmt: skip


def test_cable_wrench_from_wrist_refuses_bad_input():
    with pytest.raises(DataError, match="wrist_wrench"):
        cable_wrench_from_wrist(np.zeros(5), np.eye(4), np.zeros(3), TRUE)
    with pytest.raises(DataError, match="NaN"):
        cable_wrench_from_wrist(np.full(6, np.nan), np.eye(4), np.zeros(3), TRUE)
    with pytest.raises(DataError, match="rows"):
        cable_wrench_from_wrist(np.zeros((3, 6)), np.stack([np.eye(4)] * 2), np.zeros(3), TRUE)
    with pytest.raises(ConfigError, match="PayloadParams"):
        cable_wrench_from_wrist(np.zeros(6), np.eye(4), np.zeros(3), {"mass": 1})
    bad = np.eye(4)
    bad[0, 0] = 2
    with pytest.raises(DataError, match="rotation"):
        cable_wrench_from_wrist(np.zeros(6), bad, np.zeros(3), TRUE)


def test_payload_json_round_trip_and_refusals(tmp_path):
    path = TRUE.save(tmp_path / "payload.json")
    assert PayloadParams.load(path) == TRUE
    d = json.loads(path.read_text())
    for edit, match in [
        ({"mass": -1.0}, "mass"),
        ({"com": [0, 0]}, "com"),
        ({"format": "x"}, "format"),
        ({"extra": 1}, "unknown keys"),
        ({"mass": None}, "mass"),
        ({"gravity": [0, 0, 0]}, "gravity"),
    ]:
        (tmp_path / "bad.json").write_text(json.dumps({**d, **edit}))
        with pytest.raises(ConfigError, match=match):
            PayloadParams.load(tmp_path / "bad.json")
    (tmp_path / "trunc.json").write_text(path.read_text()[:20])
    with pytest.raises(ConfigError, match="cannot read"):
        PayloadParams.load(tmp_path / "trunc.json")


def test_check_rotations_refuses_a_reflection():
    with pytest.raises(DataError, match="proper"):
        check_rotations("r", np.diag([1.0, 1.0, -1.0]))
