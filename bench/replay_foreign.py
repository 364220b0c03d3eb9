"""Benchmark: replaying foreign ROS 2 bags: throughput on a large map, flat memory.

Writes rosbag2 MCAP bags with ``rosbags`` (an independent writer) of a 96 m x 96 m hall with a
pillar every 6 m: ``/scan`` 360 rays over 270 deg, 12 m, at ``--rate`` Hz (default 40), ``/tf``
``odom -> base_footprint`` at 30 Hz, ``/tf_static`` ``base_footprint -> base_scan``; the robot
mows the hall at 1 m/s. Then, each in a fresh process:

* ``remap``: one configuration, 100 m x 100 m at 20 cells/m (the library's ``remap``);
* ``a_vs_b``: the foreign replay, A = that configuration, B = ``mapping.p_free=0.35``, both
  re-mapped in one walk (split in two row bands over two threads) and compared at an instant
  every ``--every`` seconds (only the box the scans touched since the last instant is compared);
* ``read``: reading and decoding the scans and transforms only (the floor).

Peak memory is the child's maximum resident set size; "flat" means the long bag's peak is within
1.5x of the short one's. Run: ``python bench/replay_foreign.py`` (``--short S --long S --rate
HZ --out PATH``; ``--keep DIR`` writes the bags there once and reuses them). Prints a table and
writes JSON (default ``bench/results/replay_foreign.json``).
Target: >= 2,000 scans/s for ``remap`` and ``a_vs_b``.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

TARGET_SCANS_PER_S = 2000.0
TARGET_MEMORY_RATIO = 1.5
T0_NS = 1_700_000_000_000_000_000
HALL = 96.0
RAYS = 360
FOV = math.radians(270.0)
RANGE = 12.0
PILLAR_R = 0.3
PILLAR_STEP = 6.0

_CHILD = r"""
import json, resource, sys, time
from youbot_logs.bag import open_bag, remap
from youbot_logs.bag.remap import load_transforms
from youbot_logs.bag.session import replay_bag
from youbot_logs.config import Config
from youbot_logs.stack import warm_up
mode, path, every = sys.argv[1], sys.argv[2], float(sys.argv[3])
cfg = Config().with_values({"mapping.size_m": 100.0, "mapping.cells_per_m": 20})
warm_up(cfg)
bag = open_bag(path)
t0 = time.perf_counter()
if mode == "read":
    n = 0
    for m in bag.messages(["/scan", "/tf", "/tf_static"]):
        n += m.topic == "/scan"
    scans = n
elif mode == "remap":
    scans = remap(bag, [cfg]).scans
else:
    b = cfg.with_values({"mapping.p_free": 0.35})
    r = replay_bag(bag, cfg, b, every_s=every)
    assert r.differs
    scans = r.scans
wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"wall_s": wall, "scans": scans, "peak_bytes": peak}))
"""


def _path_pose(s: float) -> tuple[float, float, float]:
    """Base pose after ``s`` metres of a lawnmower path over the hall (lanes 4 m apart)."""
    lane_len = HALL - 8.0
    lanes = int((HALL - 8.0) / 4.0)
    step = lane_len + 4.0
    s %= step * lanes
    k = int(s // step)
    u = s - k * step
    y0 = -HALL / 2 + 4.0 + 4.0 * k
    direction = 1.0 if k % 2 == 0 else -1.0
    x_start = -lane_len / 2 if direction > 0 else lane_len / 2
    if u < lane_len:
        return (x_start + direction * u, y0 + 1.0, 0.0 if direction > 0 else math.pi)
    return (x_start + direction * lane_len, y0 + 1.0 + (u - lane_len), math.pi / 2)


def _cast(x: float, y: float, yaw: float, ang: np.ndarray) -> np.ndarray:
    a = yaw + ang
    dx, dy = np.cos(a), np.sin(a)
    h = HALL / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(dx > 0, (h - x) / dx, np.where(dx < 0, (-h - x) / dx, np.inf))
        ty = np.where(dy > 0, (h - y) / dy, np.where(dy < 0, (-h - y) / dy, np.inf))
    best = np.minimum(tx, ty)
    gx = np.arange(-h + PILLAR_STEP, h, PILLAR_STEP)
    cx, cy = np.meshgrid(gx, gx)
    near = (np.abs(cx - x) < RANGE + 1) & (np.abs(cy - y) < RANGE + 1)
    for px, py in zip(cx[near], cy[near], strict=True):
        ox, oy = x - px, y - py
        b = ox * dx + oy * dy
        c = ox * ox + oy * oy - PILLAR_R * PILLAR_R
        disc = b * b - c
        t = -b - np.sqrt(np.maximum(disc, 0.0))
        best = np.where((disc >= 0) & (t > 0) & (t < best), t, best)
    best[best > RANGE] = np.inf
    return best


def write(path: Path, duration: float, rate: float) -> None:
    """A rosbag2 folder of ``duration`` seconds (see the module docstring)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types

    def header(ns: int, frame: str) -> object:
        return T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
            frame_id=frame,
        )

    def tf(ns: int, parent: str, child: str, x: float, y: float, yaw: float) -> bytes:
        t = T["geometry_msgs/msg/TransformStamped"](
            header=header(ns, parent),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
                rotation=T["geometry_msgs/msg/Quaternion"](
                    x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
                ),
            ),
        )
        m = T["tf2_msgs/msg/TFMessage"](transforms=[t])
        return bytes(ts.serialize_cdr(m, "tf2_msgs/msg/TFMessage"))

    ang = -FOV / 2 + np.arange(RAYS) * (FOV / (RAYS - 1))
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c_static = w.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=ts)
        c_tf = w.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=ts)
        c_scan = w.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=ts)
        w.write(c_static, T0_NS, tf(T0_NS, "base_footprint", "base_scan", 0.1, 0.0, 0.0))
        n_tf = int(duration * 30)
        n_scan = int((duration - 0.05) * rate)
        events = [(T0_NS + round(k / 30 * 1e9), 0, k) for k in range(n_tf + 1)]
        events += [(T0_NS + round((0.011 + j / rate) * 1e9), 1, j) for j in range(n_scan)]
        events.sort()
        for ns, kind, _k in events:
            x, y, yaw = _path_pose((ns - T0_NS) / 1e9)
            if kind == 0:
                w.write(c_tf, ns + 1_000_000, tf(ns, "odom", "base_footprint", x, y, yaw))
                continue
            lx, ly = x + 0.1 * math.cos(yaw), y + 0.1 * math.sin(yaw)
            r = _cast(lx, ly, yaw, ang).astype(np.float32)
            m = T["sensor_msgs/msg/LaserScan"](
                header=header(ns, "base_scan"),
                angle_min=-FOV / 2,
                angle_max=FOV / 2,
                angle_increment=FOV / (RAYS - 1),
                time_increment=0.0,
                scan_time=1 / rate,
                range_min=0.1,
                range_max=RANGE,
                ranges=r,
                intensities=np.zeros(0, dtype=np.float32),
            )
            w.write(c_scan, ns + 3_000_000, ts.serialize_cdr(m, "sensor_msgs/msg/LaserScan"))


def child(mode: str, path: Path, every: float) -> dict[str, float]:
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, mode, str(path), str(every)],
        check=True,
        capture_output=True,
        text=True,
    )
    result: dict[str, float] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--short", type=float, default=300.0)
    ap.add_argument("--long", type=float, default=3600.0)
    ap.add_argument("--rate", type=float, default=40.0)
    ap.add_argument("--every", type=float, default=10.0, help="A vs B instant period (s)")
    ap.add_argument("--modes", default="read,remap,a_vs_b")
    ap.add_argument("--out", default="bench/results/replay_foreign.json")
    ap.add_argument(
        "--keep",
        metavar="DIR",
        help="write the bags into DIR and reuse them on the next run (default: a temporary "
        "folder, written again every run: the one-hour bag takes minutes)",
    )
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="foreign_bench") as tmp:
        folder = Path(args.keep) if args.keep else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for name, dur in (("short", args.short), ("long", args.long)):
            path = folder / f"{name}_{dur:g}s_{args.rate:g}hz"
            if not (path / "metadata.yaml").exists():
                if path.exists():
                    shutil.rmtree(path)
                write(path, dur, args.rate)
            size = sum(f.stat().st_size for f in path.iterdir())
            for mode in args.modes.split(","):
                r = child(mode, path, args.every)
                row = {
                    "bag": name,
                    "duration_s": dur,
                    "bag_mb": size / 1e6,
                    "mode": mode,
                    "scans": r["scans"],
                    "wall_s": r["wall_s"],
                    "scans_per_s": r["scans"] / r["wall_s"],
                    "peak_mb": r["peak_bytes"] / 1e6,
                }
                rows.append(row)
                print(
                    f"{name:5s} {dur:7.0f} s {mode:7s} {int(r['scans']):7d} scans "
                    f"{row['scans_per_s']:8.0f} scans/s  peak {row['peak_mb']:7.1f} MB",
                    flush=True,
                )
    peaks = {(r["bag"], r["mode"]): r["peak_mb"] for r in rows}
    for mode in args.modes.split(","):
        ratio = peaks[("long", mode)] / peaks[("short", mode)]
        print(f"memory long/short {mode}: {ratio:.2f} (target <= {TARGET_MEMORY_RATIO})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rows": rows, "target_scans_per_s": TARGET_SCANS_PER_S}, indent=1))


if __name__ == "__main__":
    main()
