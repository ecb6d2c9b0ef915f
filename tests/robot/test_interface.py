"""The robot interface's registry and conversions (no simulator needed)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cablefx.robot.interface as interface
from cablefx.config.errors import ConfigError, DataError
from cablefx.robot.interface import (
    RobotError,
    available_robots,
    joint_vector,
    make_robot,
    pose_from_rotvec,
    register_robot,
)


def test_registry_is_open_and_refuses_duplicates_and_unknown_names(monkeypatch):
    monkeypatch.setattr(interface, "_BACKENDS", dict(interface._BACKENDS))
    assert {"mujoco", "ur_rtde"} <= set(available_robots())
    register_robot("mine", lambda **kw: ("made", kw))
    assert make_robot("mine", a=1) == ("made", {"a": 1})
    with pytest.raises(ConfigError, match="already registered"):
        register_robot("mine", lambda **kw: None)
    with pytest.raises(ConfigError, match="module:attr"):
        register_robot("other", "not an entry point")
    with pytest.raises(ConfigError, match=r"unknown robot backend 'kuka'; valid: \[.*'mine'"):
        make_robot("kuka")


def test_importing_the_robot_layer_loads_neither_sim_nor_mujoco():
    code = "import sys, cablefx.robot; print('cablefx.sim' in sys.modules, 'mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_pose_from_rotvec_matches_scipy():
    rv = np.array([0.3, -1.2, 2.0])
    t = pose_from_rotvec([0.1, 0.2, 0.3, *rv])
    np.testing.assert_allclose(t[:3, :3], Rotation.from_rotvec(rv).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(t[:3, 3], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(pose_from_rotvec(np.zeros(6)), np.eye(4))
    with pytest.raises(RobotError, match="TCP pose"):
        pose_from_rotvec([0, 0, np.nan, 0, 0, 0])


def test_joint_vector_checks():
    np.testing.assert_array_equal(joint_vector("q", [1, 2, 3, 4, 5, 6]), np.arange(1, 7))
    for bad, match in [([0] * 5, r"\(6,\)"), ([np.inf] * 6, "NaN or inf"), ("abcdef", r"\(6,\)")]:
        with pytest.raises(DataError, match=match):
            joint_vector("q", bad)
    with pytest.raises(DataError, match="limits"):
        joint_vector("q", [7.0] * 6, limit=2 * np.pi)
