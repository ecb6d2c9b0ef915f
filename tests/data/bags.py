"""Test support: write ROS 2 bags (SQLite or MCAP) from a loaded data set with rosbags' writer.

Markers are a few cable nodes, published as one PoseArray (or one PoseStamped topic per
marker); the cable wrench (or the simulator's wrist reading), the joints and the clamp pose
come from the episode's columns. Episodes follow one another with a 5 s gap in the stamps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cablefx.data.importers.rosbag import UR_JOINTS as UR

EPISODE_GAP_S = 5.0
T0_S = 1_700_000_000  # a wall-clock epoch, as a real bag has


def write_bag(
    path: Path,
    episodes,
    nodes,
    storage: str = "sqlite3",
    *,
    per_marker=False,
    wrench="wrench",
    ft_offset_s=0.0,
    unseen=None,
    shuffle_joints=False,
) -> Path:
    """Write ``episodes`` (dicts of a loaded data set) to a bag at ``path``.

    ``nodes``: the cable nodes published as markers. ``wrench``: the column published on
    /wrench. ``ft_offset_s``: the F/T and joint stamps lag the markers by this much.
    ``unseen``: (T, M) bool per episode 0 marking markers published as unseen (NaN).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    ty = ts.types
    Time, Header = ty["builtin_interfaces/msg/Time"], ty["std_msgs/msg/Header"]
    Point, Quat = ty["geometry_msgs/msg/Point"], ty["geometry_msgs/msg/Quaternion"]
    Pose, PoseArray = ty["geometry_msgs/msg/Pose"], ty["geometry_msgs/msg/PoseArray"]
    PoseStamped, Vec = ty["geometry_msgs/msg/PoseStamped"], ty["geometry_msgs/msg/Vector3"]
    Wrench, WrenchStamped = ty["geometry_msgs/msg/Wrench"], ty["geometry_msgs/msg/WrenchStamped"]
    JointState = ty["sensor_msgs/msg/JointState"]
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP

    def header(ns):
        return Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="world")

    def pose(p, q=(1.0, 0.0, 0.0, 0.0)):
        return Pose(
            position=Point(x=p[0], y=p[1], z=p[2]), orientation=Quat(w=q[0], x=q[1], y=q[2], z=q[3])
        )

    with Writer(path, version=9, storage_plugin=plugin) as w:

        def conn(topic, cls):
            return w.add_connection(topic, cls.__msgtype__, typestore=ts)

        def put(c, ns, msg):
            w.write(c, ns, ts.serialize_cdr(msg, msg.__msgtype__))

        if per_marker:
            c_mk = [conn(f"/marker_{i}/pose", PoseStamped) for i in range(len(nodes))]
        else:
            c_mk = conn("/markers", PoseArray)
        c_w, c_j, c_tcp = (
            conn("/wrench", WrenchStamped),
            conn("/joint_states", JointState),
            conn("/tcp_pose", PoseStamped),
        )
        start = T0_S * 10**9  # integer ns: a float of 1.7e9 s resolves only 0.24 µs
        for e, ep in enumerate(episodes):
            for k, tk in enumerate(ep["time"]):
                t = start + int(round(float(tk) * 1e9))
                pts = ep["node_pos"][k, nodes].copy()
                if unseen is not None and e == 0:
                    pts[unseen[k]] = np.nan
                if per_marker:
                    for i, c in enumerate(c_mk):
                        if np.isfinite(pts[i]).all():
                            put(c, t, PoseStamped(header=header(t), pose=pose(pts[i])))
                else:
                    put(c_mk, t, PoseArray(header=header(t), poses=[pose(p) for p in pts]))
                tf = t + int(round(ft_offset_s * 1e9))
                f = ep[wrench][k]
                put(
                    c_w,
                    tf,
                    WrenchStamped(
                        header=header(tf),
                        wrench=Wrench(
                            force=Vec(x=f[0], y=f[1], z=f[2]), torque=Vec(x=f[3], y=f[4], z=f[5])
                        ),
                    ),
                )
                order = [5, 4, 3, 2, 1, 0] if shuffle_joints else list(range(6))
                put(
                    c_j,
                    tf,
                    JointState(
                        header=header(tf),
                        name=[UR[i] for i in order],
                        position=ep["q"][k][order],
                        velocity=ep["qd"][k][order],
                        effort=np.zeros(6),
                    ),
                )
                put(
                    c_tcp,
                    tf,
                    PoseStamped(
                        header=header(tf), pose=pose(ep["clamp_pos"][k], ep["clamp_quat"][k])
                    ),
                )
            start += int(round((float(ep["time"][-1]) + EPISODE_GAP_S) * 1e9))
    return path
