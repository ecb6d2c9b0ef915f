"""Training on recordings: the round trip the issue asks for (a simulated episode set → a ROS 2
bag → import → train → evaluate → the estimator on marker positions), the markers as feature
points, Eq. 4 on the markers' arc lengths, and the refusal of a wrist-only recording."""

from __future__ import annotations

import json

import numpy as np
import pytest
from tests.data.bags import write_bag

from cablefx.config.cable import CableSpec
from cablefx.config.errors import DataError
from cablefx.data import load_dataset
from cablefx.data.generate import generate
from cablefx.data.recording import RecordingWriter, feature_points
from cablefx.estimator import CableEffectEstimator
from cablefx.estimator.evaluate import evaluate
from cablefx.estimator.feature_path import FeaturePath
from cablefx.estimator.training import train
from cablefx.sim.config import SimConfig

MARKER_NODES = [3, 6, 8, 10]  # of 11; 10 is the cable's far end, at the fixture


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """A short MuJoCo episode set: 4 episodes x 2 s at 20 Hz, 11 nodes."""
    out = tmp_path_factory.mktemp("rt") / "sim"
    config = SimConfig(cable=CableSpec(n_segments=10), n_episodes=4, episode_duration=2.0, seed=2)
    generate(config, out, workers=1, progress=False)
    return load_dataset(out, velocity_filter="simulator")


@pytest.fixture(scope="module")
def recorded(simulated, tmp_path_factory):
    """The simulated set as a bag (MCAP; markers a few nodes, 10 % of them unseen in episode 0,
    the true cable wrench, q/qd), imported back."""
    pytest.importorskip("rosbags")
    from cablefx.data.importers import RosTopics, from_rosbag

    tmp = tmp_path_factory.mktemp("rtbag")
    n0 = len(simulated.episode(0)["time"])
    unseen = np.random.default_rng(0).random((n0, len(MARKER_NODES))) < 0.1
    unseen[:, -1] = False  # the fixture end stays seen (a frame needs one end)
    bag = write_bag(tmp / "bag", simulated.episodes, MARKER_NODES, "mcap", unseen=unseen)
    length = simulated.cable_length
    root = from_rosbag(
        bag,
        tmp / "rec",
        topics=RosTopics(markers="/markers", wrench_kind="cable"),
        arc_lengths=[n / 10 * length for n in MARKER_NODES],
        cable_length=length,
    )
    return root, unseen


def test_round_trip_bag_import_train_evaluate(simulated, recorded, tmp_path):
    root, unseen = recorded
    rec = load_dataset(root, velocity_filter="simulator")
    assert rec.recording is not None and len(rec.episodes) == len(simulated.episodes)
    for a, b in zip(simulated.episodes, rec.episodes, strict=True):
        np.testing.assert_array_equal(b["wrench"], a["wrench"])
        seen = np.isfinite(b["node_pos"][:, 1:, 0])
        np.testing.assert_array_equal(
            b["node_pos"][:, 1:][seen], a["node_pos"][:, MARKER_NODES][seen]
        )
        # node 0 from the joints by cablefx's FK: the simulated clamp, off by its soft weld
        np.testing.assert_allclose(b["node_pos"][:, 0], a["node_pos"][:, 0], atol=1e-3)
        # ω of J(q) qd is the simulator's; v is not compared: the simulator's clamp_twist[:3]
        # is mj_objectVelocity's, at the clamp body's centre of mass, not at the clamp origin.
        np.testing.assert_allclose(b["clamp_twist"][:, 3:], a["clamp_twist"][:, 3:], atol=0.02)
    assert np.isnan(rec.episode(0)["node_pos"][:, 1:, 0]).sum() == unseen.sum() > 0

    run = train(root, tmp_path / "run", model="plsr", representation="efm", progress=False)
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["node_indices"] == [0, 1, 2, 3, 4] and cfg["n_nodes"] == 5
    assert cfg["feature_points"] == ["clamp", "m1", "m2", "m3", "m4"]
    assert "Algorithm 1" in cfg["feature_point_source"]
    np.testing.assert_allclose(
        cfg["arc_lengths"], [0, *(n / 10 * rec.cable_length for n in MARKER_NODES)]
    )

    result = evaluate(run, root, split="train", latency_calls=0)
    y = np.concatenate([rec.episode(i)["wrench"] for i in cfg["data"]["train_index"]])
    spread = np.linalg.norm(y[:, :3] - y[:, :3].mean(axis=0), axis=1).mean()
    assert result["overall"]["n_samples"] == len(y)
    assert result["overall"]["force_mae_N"] < 0.5 * spread  # it learned more than the mean
    val = evaluate(run, root, split="val", latency_calls=0)
    assert np.isfinite(val["overall"]["force_mae_N"])

    # The run's estimator takes the clamp and the markers, frame by frame or as a sequence.
    est = CableEffectEstimator.load(run)
    ep = rec.episode(0)
    pts = feature_points(ep["node_pos"][:, 0], ep["node_pos"][:, 1:])
    seq = est.predict(pts, times=ep["time"], twist=ep["clamp_twist"])
    est.reset()
    steps = np.array(
        [
            est.step(float(t), p, twist=w)
            for t, p, w in zip(ep["time"], pts, ep["clamp_twist"], strict=True)
        ]
    )
    np.testing.assert_allclose(steps, seq, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(est.path.arc, cfg["arc_lengths"])


def test_eq4_fills_on_the_markers_arc_lengths():
    """A straight cable, markers unevenly spaced: the missing marker is recovered only when the
    fill uses the arc lengths (by index spacing it lands elsewhere)."""
    arc = np.array([0.0, 0.1, 0.2, 0.7, 1.0])
    p = arc[:, None] * np.array([1.0, 0.0, 0.0]) + np.array([0.0, 0.0, 0.5])
    frame = p.copy()
    frame[2] = np.nan
    by_arc = FeaturePath("efm", range(5), 0.05, gripper_velocity="difference", arc=arc)
    by_index = FeaturePath("efm", range(5), 0.05, gripper_velocity="difference")
    filled, _ = by_arc.states(frame[None], np.array([0.0]))
    np.testing.assert_allclose(filled[0, 2], p[2], atol=1e-12)
    wrong, _ = by_index.states(frame[None], np.array([0.0]))
    assert np.linalg.norm(wrong[0, 2] - p[2]) > 0.05


def test_a_wrist_only_recording_is_refused_with_the_way_out(tmp_path):
    w = RecordingWriter.create(
        tmp_path / "r", markers=3, arc_lengths=[0.3, 0.6, 0.9], cable_length=1.0, fps=20
    )
    rng = np.random.default_rng(1)
    for _ in range(3):
        for k in range(10):
            m = np.array([[0.3, 0.0, 0.0], [0.6, 0.0, -0.1], [0.9, 0.0, -0.2]]) + 0.01 * rng.random(
                (3, 3)
            )
            pose = np.eye(4)
            pose[:3, 3] = [0.0, 0.0, 0.01 * k]
            w.add_frame(t=k / 20, markers=m, wrist_wrench=rng.normal(size=6), tcp_pose=pose)
        w.save_episode()
    root = w.finalize()
    with pytest.raises(DataError, match=r"cablefx\.robot\.payload"):
        train(root, tmp_path / "run", model="plsr", progress=False, gripper_velocity="difference")
    assert not (tmp_path / "run").exists()


def test_a_recording_can_train_on_a_subset_of_its_markers(recorded, tmp_path):
    root, _ = recorded
    run = train(
        root, tmp_path / "sub", model="plsr", representation="efm", nodes=[0, 2, 4], progress=False
    )
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["feature_points"] == ["clamp", "m2", "m4"]
    assert cfg["arc_lengths"][1:] == pytest.approx(
        [0.6 * load_dataset(root).cable_length, 1.0 * load_dataset(root).cable_length]
    )
