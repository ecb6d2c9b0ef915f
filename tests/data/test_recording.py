"""RecordingWriter: what it stores, what it refuses (leaving no state), and how a recorded
set loads next to a simulated one."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cablefx.config.errors import ConfigError, DataError
from cablefx.data import load_dataset
from cablefx.data.recording import RecordingWriter, feature_points
from cablefx.data.recording_info import RecordingInfo
from cablefx.robot import clamp_pose, jacobian

Q0 = np.array([0.1, -1.2, 1.5, -1.9, -1.57, 0.0])
ARC = [0.3, 0.6, 0.9]


def _markers(k: int) -> np.ndarray:
    return np.array([[0.3, 0.0, 0.1], [0.5, 0.1, 0.0], [0.7, 0.0, -0.1]]) + 0.001 * k


def _write(root, n_eps=2, n_frames=10, fps=30.0, unseen=(), **kw):
    w = RecordingWriter.create(
        root, markers=3, arc_lengths=ARC, cable_length=1.0, fps=fps, cable_mass=1.0, **kw
    )
    for e in range(n_eps):
        for k in range(n_frames):
            m = _markers(k)
            if (e, k) in unseen:
                m[1] = np.nan
            w.add_frame(
                t=50.0 + k / fps,
                markers=m,
                cable_wrench=[0, 0, -9.8, 0, 0.1, 0],
                q=Q0 + 0.01 * k,
                qd=np.full(6, 0.3),
            )
        w.save_episode({"take": e})
    return w.finalize()


def test_written_set_loads_with_clamp_markers_and_twist(tmp_path):
    root = _write(tmp_path / "rec", unseen={(0, 4)})
    ds = load_dataset(root, velocity_filter="simulator")
    assert ds.recording is not None and ds.config is None
    assert ds.n_nodes == 4 and ds.cable_length == 1.0
    np.testing.assert_allclose(ds.point_arc, [0.0, *ARC])
    ep = ds.episode(0)
    assert set(ep) == {
        "time",
        "node_pos",
        "wrench",
        "clamp_pos",
        "clamp_quat",
        "clamp_twist",
        "q",
        "qd",
    }
    np.testing.assert_allclose(ep["time"], np.arange(10) / 30.0, atol=1e-12)
    np.testing.assert_allclose(ep["node_pos"][3, 0], clamp_pose(Q0 + 0.03)[:3, 3])
    np.testing.assert_array_equal(ep["node_pos"][3, 1:], _markers(3))
    assert np.isnan(ep["node_pos"][4, 2]).all() and np.isfinite(ep["node_pos"][4, [0, 1, 3]]).all()
    np.testing.assert_allclose(ep["clamp_twist"][2], jacobian(Q0 + 0.02) @ np.full(6, 0.3))
    assert ds.episode_meta[0]["take"] == 0 and ds.episode_meta[0]["t0_s"] == 50.0


def test_tcp_pose_and_base_pose(tmp_path):
    base = np.eye(4)
    base[:3, 3] = [1.0, 2.0, 0.5]
    pose = np.eye(4)
    pose[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # 90° about z
    pose[:3, 3] = [0.2, 0.1, 0.4]
    w = RecordingWriter.create(
        tmp_path / "r",
        markers=["a", "b"],
        arc_lengths=[0.4, 0.8],
        cable_length=1.0,
        fps=10,
        base_pose=base,
    )
    for k in range(3):
        p = pose.copy()
        p[0, 3] += 0.01 * k
        w.add_frame(t=k * 0.1, markers=np.ones((2, 3)), wrist_wrench=np.arange(6.0), tcp_pose=p)
    w.save_episode()
    ds = load_dataset(w.finalize())
    ep = ds.episode(0)
    np.testing.assert_allclose(ep["clamp_pos"][1], [0.21, 0.1, 0.4])
    np.testing.assert_allclose(ep["clamp_quat"][0], [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    assert "wrench" not in ep and "clamp_twist" not in ep
    np.testing.assert_array_equal(ep["wrist_wrench"][2], np.arange(6.0))
    assert ds.recording.markers == ("a", "b")


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(markers=np.zeros((2, 3))), "shape"),
        (dict(markers=np.array([[0, np.nan, 0], [0, 0, 0], [0, 0, 0]])), "seen"),
        (dict(markers=np.full((3, 3), np.inf)), "seen"),
        (dict(cable_wrench=[0, 0, np.nan, 0, 0, 0]), "finite"),
        (dict(cable_wrench=[0, 0, 1]), "shape"),
        (dict(q=np.zeros(5)), "shape"),
        (dict(t=0.0), "does not increase"),
        (dict(t=float("nan")), "finite"),
        (dict(cable_wrench=None), "leave out"),
        (dict(extra=1), "unknown"),
    ],
)
def test_bad_frame_is_refused_and_leaves_no_state(tmp_path, change, match):
    w = RecordingWriter.create(tmp_path / "r", markers=3, arc_lengths=ARC, cable_length=1.0, fps=10)
    good = dict(t=0.0, markers=_markers(0), cable_wrench=np.zeros(6), q=Q0, qd=np.zeros(6))
    w.add_frame(**good)
    with pytest.raises((DataError, ConfigError), match=match):
        w.add_frame(**{**good, "t": 0.1, **change})
    w.add_frame(**{**good, "t": 0.1})  # the refused frame changed nothing
    w.save_episode()
    assert len(load_dataset(w.finalize()).episode(0)["time"]) == 2


def test_inputs_must_match_the_first_frame(tmp_path):
    w = RecordingWriter.create(tmp_path / "r", markers=3, arc_lengths=ARC, cable_length=1.0, fps=10)
    w.add_frame(t=0.0, markers=_markers(0), cable_wrench=np.zeros(6), q=Q0)
    with pytest.raises(DataError, match="same inputs"):
        w.add_frame(t=0.1, markers=_markers(0), wrist_wrench=np.zeros(6), q=Q0)
    with pytest.raises(ConfigError, match="q or the clamp"):
        w.add_frame(t=0.1, markers=_markers(0), cable_wrench=np.zeros(6))


def test_episode_and_finalize_refusals(tmp_path):
    w = RecordingWriter.create(tmp_path / "r", markers=3, arc_lengths=ARC, cable_length=1.0, fps=10)
    with pytest.raises(DataError, match="at least"):
        w.save_episode()
    with pytest.raises(DataError, match="no episode"):
        w.finalize()
    for k in range(4):  # at 20 Hz, not the 10 Hz given
        w.add_frame(t=k * 0.05, markers=_markers(k), cable_wrench=np.zeros(6), q=Q0)
    with pytest.raises(DataError, match="1/fps"):
        w.save_episode()
    with pytest.raises(DataError, match="not saved"):
        w.finalize()
    w.clear_episode()
    assert not (tmp_path / "r" / "meta" / "info.json").exists()


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(arc_lengths=[0.6, 0.3, 0.9]), "increase"),
        (dict(arc_lengths=[0.0, 0.3, 0.9]), "clamp"),
        (dict(arc_lengths=[0.3, 0.6]), "one each"),
        (dict(cable_length=-1.0), "cable_length"),
        (dict(fps=0), "fps"),
        (dict(markers=["a", "a", "b"]), "unique"),
        (dict(base_pose=np.ones((4, 4))), "rigid"),
    ],
)
def test_bad_create_arguments(tmp_path, kw, match):
    args = dict(markers=3, arc_lengths=ARC, cable_length=1.0, fps=10) | kw
    with pytest.raises(ConfigError, match=match):
        RecordingWriter.create(tmp_path / "r", **args)
    assert not (tmp_path / "r").exists()


def test_create_refuses_a_non_empty_root(tmp_path):
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "x").write_text("keep")
    with pytest.raises(ConfigError, match="not an empty directory"):
        RecordingWriter.create(tmp_path / "r", markers=3, arc_lengths=ARC, cable_length=1.0, fps=10)


def test_tampered_recording_is_refused(tmp_path):
    root = _write(tmp_path / "rec")
    info_path = root / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    bad = json.loads(json.dumps(info))
    bad["recording"]["arc_lengths"] = [0.9, 0.6, 0.3]
    info_path.write_text(json.dumps(bad))
    with pytest.raises(DataError, match="arc_lengths"):
        load_dataset(root)
    bad = json.loads(json.dumps(info))
    bad["features"]["tau"] = bad["features"]["q"]
    info_path.write_text(json.dumps(bad))
    with pytest.raises(DataError, match="unknown"):
        load_dataset(root)
    info_path.write_text(json.dumps(info))
    f = root / "data" / "episode_000001.parquet"
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0xFF
    f.write_bytes(bytes(data))
    with pytest.raises(DataError, match="SHA-256"):
        load_dataset(root)


def test_an_absurd_wrench_is_refused_at_load(tmp_path):
    w = RecordingWriter.create(
        tmp_path / "r", markers=3, arc_lengths=ARC, cable_length=1.0, fps=10, cable_mass=0.5
    )
    for k in range(3):
        w.add_frame(t=k * 0.1, markers=_markers(k), cable_wrench=[0, 0, -5e3, 0, 0, 0], q=Q0)
    w.save_episode()
    with pytest.raises(DataError, match="not physical"):
        load_dataset(w.finalize())


def test_simulator_columns_are_not_loaded_from_a_recording(tmp_path):
    ds = load_dataset(_write(tmp_path / "rec"), features=["node_vel", "wrench", "tau"])
    assert set(ds.episode(0)) == {"time", "wrench"}
    with pytest.raises(DataError, match="camera"):
        load_dataset(tmp_path / "rec", measurement="camera")


def test_recording_info_round_trips_and_feature_points():
    info = RecordingInfo(markers=("a",), arc_lengths=(0.5,), cable_length=1.0, fps=30.0)
    assert RecordingInfo.from_dict(info.to_dict()) == info
    with pytest.raises(ConfigError, match="unknown"):
        RecordingInfo.from_dict({**info.to_dict(), "colour": "red"})
    pts = feature_points(np.zeros((5, 3)), np.ones((5, 2, 3)))
    assert pts.shape == (5, 3, 3) and (pts[:, 0] == 0).all() and (pts[:, 1:] == 1).all()


def _wrist_reading(cable, sensor, clamp, payload):
    """The reading a wrist sensor gives when the cable pulls with ``cable`` at ``clamp``:
    written out here from the physics (not from cable_wrench_from_wrist)."""
    r, o = sensor[:3, :3], sensor[:3, 3]
    f_world, t_clamp = np.asarray(cable[:3]), np.asarray(cable[3:])
    t_sensor_origin = t_clamp + np.cross(clamp - o, f_world)
    return payload.reading(r) + np.concatenate([r.T @ f_world, r.T @ t_sensor_origin])


def test_a_payload_turns_wrist_readings_into_the_cable_wrench(tmp_path):
    from cablefx.robot.payload import PayloadParams

    payload = PayloadParams(
        mass=0.9, com=(0.01, -0.02, 0.05), force_bias=(0.3, -0.2, 1.1), torque_bias=(0.01, 0, -0.02)
    )
    offset = np.eye(4)
    offset[:3, 3] = [0.0, 0.0, -0.04]  # the sensor 4 cm behind the clamp
    w = RecordingWriter.create(
        tmp_path / "r", markers=3, arc_lengths=ARC, cable_length=1.0, fps=10,
        payload=payload, sensor_in_clamp=offset,
    )  # fmt: skip
    truth = []
    for k in range(12):
        q = Q0 + 0.05 * k
        clamp = clamp_pose(q)
        cable = np.array([1.0 - 0.1 * k, 0.5, -9.0, 0.2, -0.1 * k, 0.05])
        truth.append(cable)
        reading = _wrist_reading(cable, clamp @ offset, clamp[:3, 3], payload)
        w.add_frame(t=k / 10, markers=_markers(k), wrist_wrench=reading, q=q)
    w.save_episode()
    root = w.finalize()
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["payload"]["mass"] == pytest.approx(0.9)
    ds = load_dataset(root, val_fraction=0.0)
    np.testing.assert_allclose(ds.episode(0)["wrench"], np.array(truth), atol=1e-9)


def test_a_payload_must_be_payload_params_and_the_sensor_pose_a_pose(tmp_path):
    from cablefx.robot.payload import PayloadParams

    with pytest.raises(ConfigError, match="PayloadParams"):
        RecordingWriter.create(
            tmp_path / "a", markers=3, arc_lengths=ARC, cable_length=1.0, fps=10, payload={"m": 1}
        )
    with pytest.raises(ConfigError, match="sensor_in_clamp"):
        RecordingWriter.create(
            tmp_path / "b", markers=3, arc_lengths=ARC, cable_length=1.0, fps=10,
            payload=PayloadParams(mass=1.0), sensor_in_clamp=np.zeros((4, 4)),
        )  # fmt: skip
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
