"""pandas tables of a foreign bag: one per topic of a known type; Parquet / CSV export.

Known types and their columns (``t``: seconds since the bag's first message, log time;
``stamp``: the header stamp in seconds since the epoch):

* ``sensor_msgs/LaserScan`` — ``t, stamp, frame, n, n_hits, n_no_return, n_invalid,
  min_range, mean_range, range_min, range_max`` (REP 117: hits are finite values in
  ``[range_min, range_max]``; invalid = NaN, -inf, below ``range_min``);
* ``tf2_msgs/TFMessage`` — one row per transform: ``t, stamp, parent, child, x, y, z, qx, qy,
  qz, qw, yaw``;
* ``nav_msgs/Odometry`` — ``t, stamp, frame, child, x, y, z, yaw, vx, vy, wz``;
* ``geometry_msgs/PoseStamped`` — ``t, stamp, frame, x, y, z, yaw``;
* ``geometry_msgs/TwistStamped`` — ``t, stamp, frame, vx, vy, wz``;
* ``nav_msgs/OccupancyGrid`` — ``t, stamp, frame, width, height, resolution, origin_x,
  origin_y, n_free, n_occupied, n_unknown`` (map_server thresholds 25 / 65);
* ``nav_msgs/Path`` — ``t, stamp, frame, poses, length``.

Other topics are skipped, and :func:`export_bag` says which and why.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from youbot_logs.bag.source import Bag, BagMessage
from youbot_logs.bag.tf import Transform
from youbot_logs.frames import polyline_length
from youbot_logs.log import messages as m
from youbot_logs.log.tables import check_format, write_tables
from youbot_logs.outputs import check_output_folder

Row = dict[str, Any]

COLUMNS: dict[str, tuple[str, ...]] = {
    "sensor_msgs/msg/LaserScan": (
        "t",
        "stamp",
        "frame",
        "n",
        "n_hits",
        "n_no_return",
        "n_invalid",
        "min_range",
        "mean_range",
        "range_min",
        "range_max",
    ),
    "tf2_msgs/msg/TFMessage": (
        "t",
        "stamp",
        "parent",
        "child",
        "x",
        "y",
        "z",
        "qx",
        "qy",
        "qz",
        "qw",
        "yaw",
    ),
    "nav_msgs/msg/Odometry": (
        "t",
        "stamp",
        "frame",
        "child",
        "x",
        "y",
        "z",
        "yaw",
        "vx",
        "vy",
        "wz",
    ),
    "geometry_msgs/msg/PoseStamped": ("t", "stamp", "frame", "x", "y", "z", "yaw"),
    "geometry_msgs/msg/TwistStamped": ("t", "stamp", "frame", "vx", "vy", "wz"),
    "nav_msgs/msg/OccupancyGrid": (
        "t",
        "stamp",
        "frame",
        "width",
        "height",
        "resolution",
        "origin_x",
        "origin_y",
        "n_free",
        "n_occupied",
        "n_unknown",
    ),
    "nav_msgs/msg/Path": ("t", "stamp", "frame", "poses", "length"),
}
"""Columns of the table of each known type."""


def _stamp(h: Any) -> float:
    if isinstance(h, dict):
        return int(h["stamp"]["sec"]) + int(h["stamp"]["nanosec"]) * 1e-9
    return float(h.stamp.sec) + float(h.stamp.nanosec) * 1e-9


def _frame(h: Any) -> str:
    return str(h["frame_id"] if isinstance(h, dict) else h.frame_id)


def _yaw(q: Any) -> float:
    q = (q["x"], q["y"], q["z"], q["w"]) if isinstance(q, dict) else (q.x, q.y, q.z, q.w)
    return Transform((0.0, 0.0, 0.0), q).yaw


def _scan(t: float, s: Any) -> list[Row]:
    r = np.asarray(s.ranges, dtype=np.float64)
    lo, hi = float(s.range_min), float(s.range_max)
    with np.errstate(invalid="ignore"):
        hits = np.isfinite(r) & (r >= lo) & (r <= hi)
        no_ret = (r == math.inf) | (np.isfinite(r) & (r > hi))
    h = r[hits]
    return [
        {
            "t": t,
            "stamp": _stamp(s.header),
            "frame": _frame(s.header),
            "n": int(r.size),
            "n_hits": int(h.size),
            "n_no_return": int(np.count_nonzero(no_ret)),
            "n_invalid": int(r.size - h.size - np.count_nonzero(no_ret)),
            "min_range": float(h.min()) if h.size else math.nan,
            "mean_range": float(h.mean()) if h.size else math.nan,
            "range_min": lo,
            "range_max": hi,
        }
    ]


def _tf(t: float, v: Any) -> list[Row]:
    rows = []
    for ts in v.transforms:
        tr, q = ts.transform.translation, ts.transform.rotation
        rows.append(
            {
                "t": t,
                "stamp": _stamp(ts.header),
                "parent": ts.header.frame_id,
                "child": ts.child_frame_id,
                "x": tr.x,
                "y": tr.y,
                "z": tr.z,
                "qx": q.x,
                "qy": q.y,
                "qz": q.z,
                "qw": q.w,
                "yaw": _yaw(q),
            }
        )
    return rows


def _odom(t: float, v: Any) -> list[Row]:
    p = v["pose"]["pose"]
    tw = v["twist"]["twist"]
    return [
        {
            "t": t,
            "stamp": _stamp(v["header"]),
            "frame": _frame(v["header"]),
            "child": str(v["child_frame_id"]),
            "x": p["position"]["x"],
            "y": p["position"]["y"],
            "z": p["position"]["z"],
            "yaw": _yaw(p["orientation"]),
            "vx": tw["linear"]["x"],
            "vy": tw["linear"]["y"],
            "wz": tw["angular"]["z"],
        }
    ]


def _pose(t: float, v: Any) -> list[Row]:
    p = v.pose.position
    return [
        {
            "t": t,
            "stamp": _stamp(v.header),
            "frame": _frame(v.header),
            "x": p.x,
            "y": p.y,
            "z": p.z,
            "yaw": _yaw(v.pose.orientation),
        }
    ]


def _twist(t: float, v: Any) -> list[Row]:
    tw = v.twist
    return [
        {
            "t": t,
            "stamp": _stamp(v.header),
            "frame": _frame(v.header),
            "vx": tw.linear.x,
            "vy": tw.linear.y,
            "wz": tw.angular.z,
        }
    ]


def _grid(t: float, v: Any) -> list[Row]:
    d = np.asarray(v.data, dtype=np.int16)
    o = v.info.origin.position
    return [
        {
            "t": t,
            "stamp": _stamp(v.header),
            "frame": _frame(v.header),
            "width": int(v.info.width),
            "height": int(v.info.height),
            "resolution": float(v.info.resolution),
            "origin_x": o.x,
            "origin_y": o.y,
            "n_free": int(np.count_nonzero((d >= 0) & (d <= 25))),
            "n_occupied": int(np.count_nonzero(d >= 65)),
            "n_unknown": int(np.count_nonzero(d < 0)),
        }
    ]


def _path(t: float, v: Any) -> list[Row]:
    xy = v.xy()
    return [
        {
            "t": t,
            "stamp": _stamp(v.header),
            "frame": _frame(v.header),
            "poses": int(xy.shape[0]),
            "length": polyline_length(xy),
        }
    ]


_ROWS: dict[str, tuple[Callable[[float, Any], list[Row]], type | None]] = {
    "sensor_msgs/msg/LaserScan": (_scan, m.LaserScan),
    "tf2_msgs/msg/TFMessage": (_tf, m.TFMessage),
    "nav_msgs/msg/Odometry": (_odom, None),
    "geometry_msgs/msg/PoseStamped": (_pose, m.PoseStamped),
    "geometry_msgs/msg/TwistStamped": (_twist, m.TwistStamped),
    "nav_msgs/msg/OccupancyGrid": (_grid, m.OccupancyGrid),
    "nav_msgs/msg/Path": (_path, m.Path),
}


def table_name(topic: str) -> str:
    """File stem of a topic's table: ``/scan`` -> ``scan``, ``/a/b`` -> ``a__b``."""
    stem = topic.strip("/").replace("/", "__")
    return stem or "root"


def plan(bag: Bag) -> tuple[dict[str, str], list[tuple[str, str]]]:
    """``({topic: type}, [(skipped topic, why)])`` of an export."""
    keep: dict[str, str] = {}
    skipped: list[tuple[str, str]] = []
    for t in bag.topics.values():
        if t.count == 0:
            skipped.append((t.name, "no messages"))
        elif t.type_name not in _ROWS:
            skipped.append((t.name, f"{t.type_name} has no table"))
        else:
            keep[t.name] = t.type_name
    return keep, skipped


def tables(bag: Bag, topics: dict[str, str] | None = None) -> dict[str, pd.DataFrame]:
    """One table per topic of a known type (``topics``: the ones to make, default all), in one
    pass over the bag."""
    keep = plan(bag)[0] if topics is None else topics
    rows: dict[str, list[Row]] = {t: [] for t in keep}
    t0 = bag.start_ns or 0
    msg: BagMessage
    for msg in bag.messages(list(keep)):
        fn, cls = _ROWS[keep[msg.topic]]
        v = msg.value
        if cls is not None and not isinstance(v, cls):
            continue
        if cls is None and not isinstance(v, dict):
            continue
        rows[msg.topic].extend(fn((msg.log_time_ns - t0) / 1e9, v))
    return {t: pd.DataFrame(r, columns=list(COLUMNS[keep[t]])) for t, r in rows.items()}


def export_bag(
    bag: Bag, out_dir: str | os.PathLike[str], fmt: str = "parquet", *, force: bool = False
) -> tuple[list[Path], list[tuple[str, str]]]:
    """Write a table per known topic to ``out_dir/<topic>.<fmt>``; returns the files and the
    skipped topics with the reason. The rules of the one table writer
    (:func:`youbot_logs.log.tables.write_tables`); the tables are made in one pass."""
    check_format(fmt)
    keep, skipped = plan(bag)
    out = Path(out_dir)
    check_output_folder(out, [out / f"{table_name(t)}.{fmt}" for t in keep], force=force)
    if not keep:
        return [], skipped
    made: dict[str, pd.DataFrame] = {}

    def maker(topic: str) -> Callable[[], pd.DataFrame]:
        def make() -> pd.DataFrame:
            if not made:
                made.update(tables(bag, keep))
            return made[topic]

        return make

    written = write_tables({table_name(t): maker(t) for t in keep}, out, fmt, force)
    return written, skipped


__all__ = ["COLUMNS", "export_bag", "plan", "table_name", "tables"]
