"""Reading the replay topics of a session log: ``LogReader.iter_raw`` (fast indexed path) vs mcap's
``SeekingReader.iter_messages(log_time_order=True)`` (the named baseline, CRCs validated).

The log is written with ``LogWriter`` at the recorder's rates for ``--duration`` s (default 300):
/pose, /tf, /cmd_vel at 20 Hz, /scan at 10 Hz (684 rays), /map + /map/state 250 x 250 every 2 s,
and at a plan every 3 s /events (2), /goal, /map/inflated, /prm, /plan; /tf_static and
/ground_truth/map once, a final session_end event: 13 topics, zstd chunks of <= 1 s (the
recorder's chunk policy). Two variants of the map content: ``structured`` (an explored disc that
grows, saturated log-odds and a few noisy cells: compresses like a real map) and ``random``
(every cell a random walk, as in ``youbot_logs.log.sample``: nearly incompressible, the worst case
for decompression). Read: the 4 topics of the replay (/pose, /scan, /map/state, /events); also
every topic. Rates are best of ``--repeats`` runs. The fast path is checked to yield exactly the
baseline's sequence first. Prints a table and writes ``bench/results/read.json``.

Run: ``/tmp/venv/bin/python bench/read.py [--duration 300] [--repeats 5]``
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import mcap
import numpy as np
from mcap.reader import SeekingReader
from rich.console import Console
from rich.table import Table

from youbot_logs.log import LogReader, LogWriter
from youbot_logs.log.messages import (
    Header,
    LaserScan,
    Log,
    MapMetaData,
    MapState,
    OccupancyGrid,
    Pose,
    PoseStamped,
    Record,
    TFMessage,
    Time,
    TransformStamped,
    TwistStamped,
    prm_markers,
)
from youbot_logs.log.messages import Path as PathMsg
from youbot_logs.log.sample import LOGODDS_SCALE

RESULTS = Path(__file__).resolve().parent / "results" / "read.json"
REPLAY_TOPICS = ["/pose", "/scan", "/map/state", "/events"]
TARGET_SCANS_PER_S = 2000.0
"""The end-to-end replay target: reading is one part of its budget."""
WIDTH = 250
CPM = 5  # cells per metre


def _info(stamp: int) -> MapMetaData:
    size = WIDTH / CPM
    return MapMetaData(
        Time.from_ns(stamp), 1.0 / CPM, WIDTH, WIDTH, Pose.planar(-size / 2, -size / 2, 0.0)
    )


def recorder_messages(
    duration_s: float, maps: str, seed: int = 0
) -> Iterator[tuple[str, int, Record]]:
    """``(topic, log_time_ns, record)`` at the recorder's rates, in log-time order."""
    rng = np.random.default_rng(seed)
    dt_ns = 50_000_000  # 20 Hz control step
    steps = round(duration_s * 1e9 / dt_ns)
    fov = math.radians(240.0)
    rays = 684
    walls = rng.random((WIDTH, WIDTH)) < 0.15
    yy, xx = np.mgrid[0:WIDTH, 0:WIDTH]
    levels = np.zeros((WIDTH, WIDTH), dtype=np.int16)
    yield (
        "/tf_static",
        0,
        TFMessage((TransformStamped.planar(0, "base_link", "laser", 0.0, 0.0, 0.0, 0.174),)),
    )
    truth = np.where(walls, 100, 0).astype(np.int8)
    yield "/ground_truth/map", 0, OccupancyGrid(Header.at(0, "world"), _info(0), truth)
    plans = 0
    for k in range(steps + 1):
        t = k * dt_ns
        a = 0.1 * k * dt_ns * 1e-9
        x, y, yaw = 2.0 * math.cos(a), 2.0 * math.sin(a), a + math.pi / 2
        yield "/tf", t, TFMessage((TransformStamped.planar(t, "world", "base_link", x, y, yaw),))
        yield "/pose", t, PoseStamped.planar(t, "world", x, y, yaw)
        if k % 2 == 0:  # 10 Hz
            ranges = rng.uniform(0.2, 6.0, rays).astype(np.float32)
            ranges[ranges > 5.0] = np.inf
            scan = LaserScan(
                Header.at(t, "laser"),
                -fov / 2,
                fov / 2,
                fov / (rays - 1),
                0.0,
                0.1,
                0.05,
                5.0,
                ranges,
            )
            yield "/scan", t, scan
        yield "/cmd_vel", t, TwistStamped.planar(t, "base_link", 0.2, 0.0, 0.1)
        map_now = k % 40 == 0  # every 2 s
        planning = k > 0 and k % 60 == 0  # every 3 s
        if maps == "random":
            levels = np.clip(levels + rng.integers(-300, 300, levels.shape), -32767, 32767).astype(
                np.int16
            )
        if map_now:
            if maps == "structured":
                radius = 10 + (WIDTH * 0.6) * k / max(steps, 1)
                cx, cy = WIDTH / 2 + x * CPM, WIDTH / 2 + y * CPM
                seen = (xx - cx) ** 2 + (yy - cy) ** 2 < radius**2
                levels = np.where(seen, np.where(walls, 3000, -3000), levels).astype(np.int16)
                noisy = seen & (rng.random(levels.shape) < 0.02)
                levels[noisy] += rng.integers(-200, 200, int(noisy.sum())).astype(np.int16)
            grid = np.where(levels == 0, -1, np.where(levels < 0, 20, 80)).astype(np.int8)
            yield "/map", t, OccupancyGrid(Header.at(t, "world"), _info(t), grid)
            state = MapState(
                Header.at(t, "world"),
                k,
                -2.125,
                -4.975,
                WIDTH / CPM,
                CPM,
                LOGODDS_SCALE,
                WIDTH,
                WIDTH,
                levels,
            )
            yield "/map/state", t, state
        if planning:
            plans += 1
            goal = (x + 3.0 * math.cos(yaw), y + 3.0 * math.sin(yaw))
            yield (
                "/events",
                t,
                Log.event(t, "target_chosen", {"target": list(goal), "candidates": 12}),
            )
            yield "/goal", t, PoseStamped.planar(t, "world", goal[0], goal[1], 0.0)
            inflated = np.where(levels > 0, 100, 0).astype(np.int8)
            yield "/map/inflated", t, OccupancyGrid(Header.at(t, "world"), _info(t), inflated)
            nodes = rng.uniform(-5, 5, (50, 2))
            yield "/prm", t, prm_markers(t, nodes, np.array([(i, i + 1) for i in range(49)]))
            yield "/plan", t, PathMsg.from_xy(t, "world", np.linspace((x, y), goal, 5))
            details = {
                "start": [x, y],
                "goal": list(goal),
                "nodes": 50,
                "attempts": 1,
                "length": 3.0,
            }
            yield "/events", t, Log.event(t, "plan_ok", details)
    end = steps * dt_ns
    yield "/events", end, Log.event(end, "session_end", {"result": "duration", "plans": plans})


def write_log(path: Path, duration_s: float, maps: str) -> dict[str, int]:
    counts: dict[str, int] = {}
    with LogWriter(path) as w:  # the recorder's chunk policy (LogConfig defaults)
        for topic, t, rec in recorder_messages(duration_s, maps):
            w.write(topic, t, rec)
            counts[topic] = counts.get(topic, 0) + 1
    return counts


def fast_count(path: Path, topics: list[str] | None) -> int:
    return sum(1 for _ in LogReader(path).iter_raw(topics))


def fast_decoded_count(path: Path, topics: list[str] | None) -> int:
    return sum(1 for _ in LogReader(path).iter_messages(topics))


def mcap_count(path: Path, topics: list[str] | None) -> int:
    with open(path, "rb") as f:
        reader = SeekingReader(f, validate_crcs=True)
        return sum(1 for _ in reader.iter_messages(topics=topics, log_time_order=True))


def best_time(
    fn: Callable[[Path, list[str] | None], int],
    path: Path,
    topics: list[str] | None,
    repeats: int,
) -> tuple[float, int]:
    """Best wall time of ``fn(path, topics)`` over ``repeats`` runs, and its message count."""
    n = fn(path, topics)  # warm (page cache, imports)
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        got = fn(path, topics)
        best = min(best, time.perf_counter() - t0)
        assert got == n
    return best, n


def same_sequence(path: Path, topics: list[str] | None) -> bool:
    with open(path, "rb") as f:
        ref = [
            (ch.topic, m.log_time, m.sequence, m.publish_time, bytes(m.data))
            for _, ch, m in SeekingReader(f, validate_crcs=True).iter_messages(
                topics=topics, log_time_order=True
            )
        ]
    got = [
        (r.topic, r.log_time_ns, r.sequence, r.publish_time_ns, r.data)
        for r in LogReader(path).iter_raw(topics)
    ]
    return got == ref


def run(
    duration_s: float, repeats: int, variants: list[str]
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    logs: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for maps in variants:
            path = Path(tmp) / f"{maps}.mcap"
            counts = write_log(path, duration_s, maps)
            s = LogReader(path).summary
            logs[maps] = {
                "duration_s": s.duration_s,
                "bytes": s.file_bytes,
                "messages": s.message_count,
                "chunks": s.chunk_count,
                "topics": len(s.topics),
                "scans": counts.get("/scan", 0),
                "uncompressed_bytes": _uncompressed(path),
            }
            for label, topics in [("replay 4 topics", REPLAY_TOPICS), ("all topics", None)]:
                assert same_sequence(path, topics), f"{maps}/{label}: fast path differs from mcap"
                t_fast, n = best_time(fast_count, path, topics, repeats)
                t_mcap, n2 = best_time(mcap_count, path, topics, repeats)
                t_dec, n3 = best_time(fast_decoded_count, path, topics, repeats)
                assert n == n2 == n3
                scans = counts.get("/scan", 0)
                rows.append(
                    {
                        "maps": maps,
                        "read": label,
                        "messages": n,
                        "fast_s": t_fast,
                        "fast_msgs_per_s": n / t_fast,
                        "mcap_s": t_mcap,
                        "mcap_msgs_per_s": n / t_mcap,
                        "ratio": t_mcap / t_fast,
                        "fast_decoded_s": t_dec,
                        "budget_share": t_fast / (scans / TARGET_SCANS_PER_S) if scans else None,
                    }
                )
    return rows, logs


def _uncompressed(path: Path) -> int:
    with open(path, "rb") as f:
        summary = SeekingReader(f).get_summary()
    assert summary is not None
    return sum(ci.uncompressed_size for ci in summary.chunk_indexes)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--duration", type=float, default=300.0, help="log length, sim seconds")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--maps", nargs="+", default=["structured", "random"], choices=["structured", "random"]
    )
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    rows, logs = run(args.duration, args.repeats, args.maps)
    table = Table(
        title=f"Reading a {args.duration:.0f} s log: LogReader fast path vs "
        f"mcap {mcap.__version__} SeekingReader"
    )
    for col, just in [
        ("maps", "left"),
        ("read", "left"),
        ("messages", "right"),
        ("fast s", "right"),
        ("fast msg/s", "right"),
        ("mcap s", "right"),
        ("mcap msg/s", "right"),
        ("ratio", "right"),
        ("fast+decode s", "right"),
        ("of replay budget", "right"),
    ]:
        table.add_column(col, justify=just)  # type: ignore[arg-type]
    for r in rows:
        share = r["budget_share"]
        table.add_row(
            r["maps"],
            r["read"],
            f"{r['messages']:,}",
            f"{r['fast_s']:.3f}",
            f"{r['fast_msgs_per_s']:,.0f}",
            f"{r['mcap_s']:.3f}",
            f"{r['mcap_msgs_per_s']:,.0f}",
            f"{r['ratio']:.2f}x",
            f"{r['fast_decoded_s']:.3f}",
            "" if share is None else f"{100 * share:.0f}%",
        )
    table.caption = (
        "; ".join(
            f"{m}: {v['messages']:,} msgs, {v['chunks']} chunks, {v['bytes'] / 1e6:.1f} MB "
            f"({v['uncompressed_bytes'] / 1e6:.1f} MB uncompressed), {v['scans']:,} scans"
            for m, v in logs.items()
        )
        + f". Budget: {TARGET_SCANS_PER_S:,.0f} scans/s end to end. Best of {args.repeats}."
    )
    Console(width=max(Console().width, 140)).print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        json.dumps(
            {
                "benchmark": "read",
                "baseline": f"mcap {mcap.__version__} SeekingReader(validate_crcs=True)"
                ".iter_messages(log_time_order=True)",
                "python": platform.python_version(),
                "machine": platform.machine(),
                "duration_s": args.duration,
                "repeats": args.repeats,
                "topics": REPLAY_TOPICS,
                "target_scans_per_s": TARGET_SCANS_PER_S,
                "logs": logs,
                "rows": rows,
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
