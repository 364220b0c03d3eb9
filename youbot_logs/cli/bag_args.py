"""The foreign-bag options of ``view`` and ``replay``: argparse only, so building the
parser stays light; what they do is in :mod:`youbot_logs.cli.foreign`."""

from __future__ import annotations

import argparse

PLACE_OPTIONS = ("scan_topic", "fixed_frame", "base_frame", "pose_topic")
REPLAY_OPTIONS = ("map_topic", "truth", "base_set", "base_config", "save_map")


def add_bag_args(p: argparse.ArgumentParser, *, replay: bool) -> None:
    """The foreign-bag options of ``view`` (placing scans) and ``replay`` (also what to
    compare); names as slam_toolbox's parameters."""
    g = p.add_argument_group("foreign bags (a rosbag2 folder, or any .mcap with LaserScan + TF)")
    g.add_argument("--scan-topic", metavar="TOPIC", help="LaserScan topic (default: the only one)")
    g.add_argument(
        "--fixed-frame",
        metavar="FRAME",
        help="frame the map is made in (default: map if the TF tree has it, else odom)",
    )
    g.add_argument(
        "--base-frame",
        metavar="FRAME",
        help="robot base frame (default: the frame the laser hangs from by static transforms)",
    )
    g.add_argument(
        "--transform-timeout",
        type=float,
        default=0.1,
        metavar="S",
        help="a scan stamp may lie this far outside the TF samples, never extrapolated "
        "(default 0.1 s)",
    )
    g.add_argument(
        "--pose-topic",
        metavar="TOPIC",
        help="take the base pose from this Odometry / PoseStamped topic instead of /tf",
    )
    if not replay:
        return
    g.add_argument(
        "--map-topic",
        metavar="TOPIC",
        help="compare with this OccupancyGrid topic of the bag (e.g. /map) at each of its messages",
    )
    g.add_argument(
        "--truth",
        metavar="PLAN.yaml",
        help="a map_server ground truth: accuracy, false-free rate, coverage",
    )
    g.add_argument(
        "--base-config",
        metavar="FILE.toml",
        help="baseline configuration A (default: the defaults); B is A, then --config, --set",
    )
    g.add_argument(
        "--base-set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one key of the baseline A (repeatable)",
    )
    g.add_argument(
        "--save-map",
        metavar="OUT.yaml",
        help="write B's map as map_server YAML + PGM (loadable by Nav2 and record --scene)",
    )
    g.add_argument(
        "--map-extent",
        choices=("first", "trajectory"),
        default="first",
        help="first: mapping.size_m centred on the first pose (default); trajectory: sized to "
        "hold the whole trajectory and its rays (one more pass over the bag)",
    )
    g.add_argument(
        "--every",
        type=float,
        default=1.0,
        metavar="S",
        help="without --map-topic: compare A and B every S seconds of the bag (default 1)",
    )


__all__ = ["PLACE_OPTIONS", "REPLAY_OPTIONS", "add_bag_args"]
