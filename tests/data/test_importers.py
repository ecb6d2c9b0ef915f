"""Importers: NumPy arrays and .npz, CSV, ROS 2 bags (SQLite and MCAP, written here with
rosbags' writer), and the alignment of the streams onto the marker frames."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from tests.data.bags import write_bag
from tests.data.conftest import tiny_config

from cablefx.config.errors import ConfigError, DataError
from cablefx.data import load_dataset
from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate
from cablefx.data.importers import align, from_arrays, from_csv, from_npz

NODES = [2, 4]  # of 5 nodes: the markers


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    out = tmp_path_factory.mktemp("imp") / "ds"
    generate(tiny_config(3), out, workers=1, progress=False, episode_fn=FakeEpisode())
    return load_dataset(out, velocity_filter="simulator")


def _arc(ds):
    return [n / (ds.n_nodes - 1) * ds.cable_length for n in NODES]


def _columns(ds):
    """Whole-recording arrays of ``ds``: t restarting per episode, labels, markers = NODES."""
    eps = ds.episodes
    return dict(
        t=np.concatenate([ep["time"] for ep in eps]),
        episode=np.concatenate([np.full(len(ep["time"]), i) for i, ep in enumerate(eps)]),
        markers=np.concatenate([ep["node_pos"][:, NODES] for ep in eps]),
        cable_wrench=np.concatenate([ep["wrench"] for ep in eps]),
        q=np.concatenate([ep["q"] for ep in eps]),
        tcp_pose=np.concatenate([_poses(ep) for ep in eps]),
    )


def _poses(ep):
    from cablefx.estimator.features import quat_to_matrix

    out = np.tile(np.eye(4), (len(ep["time"]), 1, 1))
    out[:, :3, :3] = quat_to_matrix(ep["clamp_quat"])
    out[:, :3, 3] = ep["clamp_pos"]
    return out


def _same(ds, rec, atol=1e-9):
    assert len(rec.episodes) == len(ds.episodes)
    for a, b in zip(ds.episodes, rec.episodes, strict=True):
        np.testing.assert_allclose(b["node_pos"], a["node_pos"][:, [0, *NODES]], atol=atol)
        np.testing.assert_allclose(b["wrench"], a["wrench"], atol=atol)
        np.testing.assert_allclose(b["time"], a["time"] - a["time"][0], atol=1e-6)


# Alignment -------------------------------------------------------------------------------------
def test_align_linear_nearest_and_max_age():
    t = np.array([0.0, 0.1, 0.2, 0.5])
    v = np.array([[0.0], [1.0], [2.0], [5.0]])
    out, ok = align(np.array([0.05, 0.1, 0.3, 0.6, -0.01]), t, v, max_age=0.15)
    np.testing.assert_allclose(out[:2, 0], [0.5, 1.0])
    assert ok.tolist() == [
        True,
        True,
        False,
        False,
        False,
    ]  # 0.3: 0.5 is 0.2 away; never extrapolated
    out, ok = align(np.array([0.04, 0.3, 0.6, -0.01]), t, v, method="nearest", max_age=0.1)
    assert ok.tolist() == [True, True, True, True] and out[:, 0].tolist() == [0.0, 2.0, 5.0, 0.0]
    out, ok = align(np.array([0.1]), np.array([0.1, 0.0, 0.1]), np.array([1.0, 0.0, 3.0]))
    assert ok[0] and out[0] == 3.0  # sorted; a repeated stamp keeps the later message
    with pytest.raises(ConfigError, match="method"):
        align(t, t, v, method="cubic")
    with pytest.raises(DataError, match="no messages"):
        align(t, np.empty(0), np.empty((0, 1)), name="ft")


# Arrays, npz, CSV ------------------------------------------------------------------------------
def test_from_arrays_and_npz_round_trip(sim, tmp_path):
    cols = _columns(sim)
    rec = load_dataset(
        from_arrays(tmp_path / "a", arc_lengths=_arc(sim), cable_length=sim.cable_length, **cols),
        velocity_filter="simulator",
    )
    _same(sim, rec)
    assert rec.fps == pytest.approx(sim.fps)
    np.savez(tmp_path / "r.npz", arc_lengths=_arc(sim), cable_length=sim.cable_length, **cols)
    rec2 = load_dataset(from_npz(tmp_path / "r.npz", tmp_path / "b"), velocity_filter="simulator")
    _same(sim, rec2)
    np.savez(tmp_path / "bad.npz", tcp_poses=cols["tcp_pose"], **cols)
    with pytest.raises(DataError, match="unknown arrays"):
        from_npz(tmp_path / "bad.npz", tmp_path / "c", arc_lengths=_arc(sim), cable_length=1.0)


def test_a_bad_frame_leaves_no_data_set(sim, tmp_path):
    cols = _columns(sim)
    cols["cable_wrench"][25, 2] = np.nan
    with pytest.raises(DataError, match="frame 25 .*finite"):
        from_arrays(tmp_path / "a", arc_lengths=_arc(sim), cable_length=sim.cable_length, **cols)
    assert list(tmp_path.iterdir()) == []


def _write_csv(path, cols, drop=(), extra=None):
    m = cols["markers"]
    table = {"t": cols["t"], "episode": cols["episode"]}
    for i, name in enumerate(["near", "far"]):
        for j, a in enumerate("xyz"):
            table[f"{name}_{a}"] = m[:, i, j]
    for j, c in enumerate(["fx", "fy", "fz", "tx", "ty", "tz"]):
        table[c] = cols["cable_wrench"][:, j]
    for j in range(6):
        table[f"q{j + 1}"] = cols["q"][:, j]
    from scipy.spatial.transform import Rotation

    p = cols["tcp_pose"]
    xyzw = Rotation.from_matrix(p[:, :3, :3]).as_quat()
    for j, a in enumerate("xyz"):
        table[f"tcp_{a}"] = p[:, j, 3]
    for c, k in zip(["qw", "qx", "qy", "qz"], [3, 0, 1, 2], strict=True):
        table[f"tcp_{c}"] = xyzw[:, k]
    table |= extra or {}
    names = [n for n in table if n not in drop]
    rows = [",".join(names)] + [
        ",".join("" if np.isnan(table[n][k]) else repr(float(table[n][k])) for n in names)
        for k in range(len(cols["t"]))
    ]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_from_csv_round_trip_and_refusals(sim, tmp_path):
    cols = _columns(sim)
    cols["markers"][3, 1] = np.nan  # an unseen marker: an empty cell
    f = _write_csv(tmp_path / "r.csv", cols)
    rec = load_dataset(
        from_csv(
            f,
            tmp_path / "a",
            markers=["near", "far"],
            arc_lengths=_arc(sim),
            cable_length=sim.cable_length,
        ),
        velocity_filter="simulator",
    )
    assert np.isnan(rec.episode(0)["node_pos"][3, 2]).all()
    np.testing.assert_allclose(
        rec.episode(1)["node_pos"], sim.episode(1)["node_pos"][:, [0, *NODES]]
    )
    kw = dict(markers=["near", "far"], arc_lengths=_arc(sim), cable_length=sim.cable_length)
    with pytest.raises(DataError, match="cable_wrench needs all"):
        from_csv(_write_csv(tmp_path / "p.csv", cols, drop=("tz",)), tmp_path / "b", **kw)
    with pytest.raises(DataError, match=r"unknown columns \['force'\]"):
        from_csv(
            _write_csv(tmp_path / "u.csv", cols, extra={"force": cols["t"]}), tmp_path / "c", **kw
        )
    with pytest.raises(DataError, match="missing columns"):
        from_csv(f, tmp_path / "d", **(kw | {"markers": ["near", "middle"]}))


# ROS 2 bags ------------------------------------------------------------------------------------
@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_rosbag_pose_array_round_trip(sim, tmp_path, storage):
    pytest.importorskip("rosbags")
    from cablefx.data.importers import RosTopics, from_rosbag

    unseen = np.zeros((len(sim.episode(0)["time"]), 2), dtype=bool)
    unseen[5, 1] = True
    bag = write_bag(
        tmp_path / "bag", sim.episodes, NODES, storage, unseen=unseen, shuffle_joints=True
    )
    topics = RosTopics(markers="/markers", wrench_kind="cable", tcp="/tcp_pose")
    root = from_rosbag(
        bag, tmp_path / "rec", topics=topics, arc_lengths=_arc(sim), cable_length=sim.cable_length
    )
    rec = load_dataset(root, velocity_filter="simulator")
    assert np.isnan(rec.episode(0)["node_pos"][5, 2]).all()
    rec.episode(0)["node_pos"][5, 2] = sim.episode(0)["node_pos"][5, NODES[1]]
    _same(sim, rec)
    np.testing.assert_allclose(rec.episode(2)["q"], sim.episode(2)["q"])  # joints by name
    assert rec.info["recording"]["source"] == "rosbag:bag"


def test_rosbag_per_marker_topics_and_wrist_reading(sim, tmp_path):
    pytest.importorskip("rosbags")
    from cablefx.data.importers import RosTopics, from_rosbag

    unseen = np.zeros((len(sim.episode(0)["time"]), 2), dtype=bool)
    unseen[7, 0] = True  # marker 0 publishes nothing at frame 7
    bag = write_bag(
        tmp_path / "bag",
        sim.episodes,
        NODES,
        "mcap",
        per_marker=True,
        wrench="wrist_wrench",
        unseen=unseen,
    )
    topics = RosTopics(markers=("/marker_0/pose", "/marker_1/pose"), tcp="/tcp_pose")
    rec = load_dataset(
        from_rosbag(
            bag,
            tmp_path / "rec",
            topics=topics,
            arc_lengths=_arc(sim),
            cable_length=sim.cable_length,
        ),
        velocity_filter="simulator",
    )
    ep = rec.episode(0)
    assert "wrench" not in ep and "wrench" not in rec.info["features"]
    np.testing.assert_allclose(ep["wrist_wrench"], sim.episode(0)["wrist_wrench"])
    assert np.isnan(ep["node_pos"][7, 1]).all() and np.isfinite(ep["node_pos"][7, 2]).all()
    assert rec.recording.markers == ("marker_0_pose", "marker_1_pose")


def test_rosbag_alignment_interpolates_and_drops_stale_frames(sim, tmp_path):
    pytest.importorskip("rosbags")
    from cablefx.data.importers import BagAlignment, RosTopics, from_rosbag

    bag = write_bag(tmp_path / "bag", sim.episodes[:2], NODES, "sqlite3", ft_offset_s=0.01)
    topics = RosTopics(markers="/markers", wrench_kind="cable", joints="/joint_states")
    kw = dict(topics=topics, arc_lengths=_arc(sim), cable_length=sim.cable_length)
    lin = BagAlignment(max_age=0.05)
    rec = load_dataset(
        from_rosbag(bag, tmp_path / "lin", alignment=lin, **kw), velocity_filter="simulator"
    )
    w, ws = rec.episode(0)["wrench"], sim.episode(0)["wrench"]
    # F/T stamped 10 ms late at 20 Hz: frame k lies 40 ms after sample k-1, 10 ms before k.
    assert len(w) == len(ws) - 1  # frame 0 has no F/T sample before it: dropped
    np.testing.assert_allclose(w, 0.2 * ws[:-1] + 0.8 * ws[1:], atol=1e-9)
    np.testing.assert_allclose(rec.episode(0)["time"], sim.episode(0)["time"][1:] - 0.05, atol=1e-6)
    with pytest.raises(DataError, match="max_age"):
        from_rosbag(bag, tmp_path / "old", alignment=BagAlignment(max_age=0.005), **kw)
    near = load_dataset(
        from_rosbag(bag, tmp_path / "near", alignment=BagAlignment(method="nearest"), **kw),
        velocity_filter="simulator",
    )
    np.testing.assert_allclose(near.episode(0)["wrench"], ws)


def test_rosbag_refusals(sim, tmp_path):
    pytest.importorskip("rosbags")
    from cablefx.data.importers import BagAlignment, RosTopics, from_rosbag

    bag = write_bag(tmp_path / "bag", sim.episodes[:1], NODES, "sqlite3")
    kw = dict(arc_lengths=_arc(sim), cable_length=sim.cable_length)
    with pytest.raises(DataError, match="no topic '/ft'"):
        from_rosbag(bag, tmp_path / "a", topics=RosTopics(markers="/markers", wrench="/ft"), **kw)
    with pytest.raises(DataError, match="PoseStamped"):
        from_rosbag(bag, tmp_path / "b", topics=RosTopics(markers=("/markers", "/wrench")), **kw)
    with pytest.raises(DataError, match="3 markers"):
        from_rosbag(
            bag,
            tmp_path / "c",
            topics=RosTopics(markers="/markers"),
            arc_lengths=[0.2, 0.4, 0.6],
            cable_length=sim.cable_length,
        )
    with pytest.raises(DataError, match="names"):
        from_rosbag(
            bag,
            tmp_path / "d",
            topics=RosTopics(markers="/markers"),
            joint_names=("a", "b", "c", "d", "e", "f"),
            **kw,
        )
    with pytest.raises(DataError, match="not a readable"):
        from_rosbag(tmp_path / "nothing", tmp_path / "e", topics=RosTopics(markers="/m"), **kw)
    with pytest.raises(ConfigError, match="starts with"):
        RosTopics(markers="markers")
    with pytest.raises(ConfigError, match="method"):
        BagAlignment(method="spline")
    assert not any(p.name in "abcde" for p in tmp_path.iterdir())


def test_zero_quaternion_marks_an_unseen_marker(tmp_path):
    pytest.importorskip("rosbags")
    from cablefx.data.importers.rosbag import _pose_array

    class P:  # the two fields _pose_array reads of a geometry_msgs Pose
        def __init__(self, xyz, wxyz):
            self.position = type("Pt", (), dict(zip("xyz", xyz, strict=True)))()
            self.orientation = type("Q", (), dict(zip("wxyz", wxyz, strict=True)))()

    msg = type("PA", (), {"poses": [P((1, 2, 3), (1, 0, 0, 0)), P((9, 9, 9), (0, 0, 0, 0))]})()
    _, pts = _pose_array([(0, msg)], 2, "zero_quaternion")
    assert pts[0, 0].tolist() == [1, 2, 3] and np.isnan(pts[0, 1]).all()
    _, pts = _pose_array([(0, msg)], 2, "nan")
    assert pts[0, 1].tolist() == [9, 9, 9]


def test_without_rosbags_the_error_names_the_extra(sim, tmp_path, monkeypatch):
    from cablefx.data.importers import RosTopics, from_rosbag

    monkeypatch.setitem(sys.modules, "rosbags", None)
    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)
    with pytest.raises(ConfigError, match=r"cablefx\[ros\]"):
        from_rosbag(
            tmp_path,
            tmp_path / "r",
            topics=RosTopics(markers="/m"),
            arc_lengths=[0.5],
            cable_length=1.0,
        )
