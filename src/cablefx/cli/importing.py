"""``cablefx import {rosbag,csv,npz} SOURCE --out DIR``: a data set from one's own recordings.

A thin front of :mod:`cablefx.data.importers` (conventions in docs/recordings.md); every number
goes through :mod:`cablefx.cli.numbers`.
"""

from __future__ import annotations

import argparse
from typing import Any

from cablefx.cli.numbers import add_number, parse_float, parse_float_list
from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError

HELP = "Make a data set from recordings: a ROS 2 bag (SQLite/MCAP), a CSV or an .npz file."
FORMATS = ("rosbag", "csv", "npz")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx import``."""
    parser.add_argument("format", choices=FORMATS, help="what SOURCE is")
    parser.add_argument("source", metavar="SOURCE", help="the bag directory, CSV or .npz file")
    parser.add_argument("--out", metavar="DIR", help="the data set to create (absent or empty)")
    add_number(
        parser,
        "--arc",
        R.CABLE_LENGTH,
        "markers' arc lengths from the clamp, m, e.g. 0.3,0.6,0.9",
        "LIST",
    )
    add_number(parser, "--cable-length", R.CABLE_LENGTH, "m", "L")
    add_number(parser, "--cable-mass", R.CABLE_MASS, "kg", "KG")
    add_number(parser, "--fps", R.RECORD_HZ, "nominal rate (default: measured)", "HZ")
    parser.add_argument("--markers", metavar="LIST", help="csv: marker names, in order")
    parser.add_argument(
        "--payload",
        metavar="JSON",
        help="the gripper's identified payload (PayloadParams.save): wrist readings become the "
        "cable wrench at the clamp (the sensor frame taken as the TCP frame)",
    )
    ros = parser.add_argument_group("rosbag")
    ros.add_argument(
        "--marker-topics",
        metavar="LIST",
        help="a PoseArray topic, or one PoseStamped topic per marker (comma-separated)",
    )
    ros.add_argument("--wrench-topic", default="/wrench", metavar="T", help="WrenchStamped")
    ros.add_argument(
        "--wrench-kind",
        default="wrist",
        choices=("wrist", "cable"),
        help="raw wrist reading (sensor frame) or cable wrench at the clamp",
    )
    ros.add_argument(
        "--joints-topic",
        default="/joint_states",
        metavar="T",
        help="JointState ('none': not recorded)",
    )
    ros.add_argument("--tcp-topic", metavar="T", help="PoseStamped of the clamp, world frame")
    ros.add_argument("--method", default="linear", choices=("linear", "nearest"))
    add_number(
        ros, "--max-age", R.ALIGN_MAX_AGE, "largest age of an aligned sample", "S", default="0.02"
    )
    ros.add_argument("--stamps", default="header", choices=("header", "bag"))
    ros.add_argument("--unseen", default="nan", choices=("nan", "zero_quaternion"))


def _common(args: argparse.Namespace) -> dict[str, Any]:
    out: dict[str, Any] = {}
    arc = parse_float_list("--arc", args.arc, R.CABLE_LENGTH)
    if arc is not None:
        out["arc_lengths"] = arc
    for key, opt, rng in (
        ("cable_length", "--cable-length", R.CABLE_LENGTH),
        ("cable_mass", "--cable-mass", R.CABLE_MASS),
        ("fps", "--fps", R.RECORD_HZ),
    ):
        value = parse_float(opt, getattr(args, key), rng)
        if value is not None:
            out[key] = value
    if args.payload:
        from cablefx.robot.payload import PayloadParams

        out["payload"] = PayloadParams.load(args.payload)
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx import``; prints what was written."""
    if not args.out:
        raise ConfigError("--out DIR is required")
    kw = _common(args)
    if args.format != "npz" and not {"arc_lengths", "cable_length"} <= set(kw):
        raise ConfigError(f"import {args.format} needs --arc and --cable-length")
    from cablefx.data import importers, load_dataset

    if args.format == "csv":
        if not args.markers:
            raise ConfigError("import csv needs --markers NAME,NAME,...")
        root = importers.from_csv(args.source, args.out, markers=args.markers.split(","), **kw)
    elif args.format == "npz":
        root = importers.from_npz(args.source, args.out, **kw)
    else:
        root = _rosbag(args, kw)
    ds = load_dataset(root)
    rec = ds.recording
    print(
        f"{root}: {len(ds.episodes)} episodes, {ds.n_frames} frames at {ds.fps:g} Hz, "
        f"markers {list(rec.markers)}, columns {sorted(ds.info['features'])}"
    )
    return 0


def _rosbag(args: argparse.Namespace, kw: dict[str, Any]) -> Any:
    from cablefx.data.importers import BagAlignment, RosTopics, from_rosbag

    if not args.marker_topics:
        raise ConfigError("import rosbag needs --marker-topics")
    names = args.marker_topics.split(",")
    topics = RosTopics(
        markers=names[0] if len(names) == 1 else tuple(names),
        wrench=args.wrench_topic,
        joints=None if args.joints_topic == "none" else args.joints_topic,
        tcp=args.tcp_topic,
        wrench_kind=args.wrench_kind,
    )
    alignment = BagAlignment(
        method=args.method,
        max_age=parse_float("--max-age", args.max_age, R.ALIGN_MAX_AGE),
        stamps=args.stamps,
        unseen=args.unseen,
    )
    return from_rosbag(args.source, args.out, topics=topics, alignment=alignment, **kw)
