"""Encode / decode rates of the numpy CDR codec vs mcap-ros2-support's (the named baseline).

Messages: LaserScan (684 rays), OccupancyGrid 250 x 250, MapState 250 x 250. For each, the rate
in messages/s and MB/s (of CDR bytes) of ``youbot_logs.log.cdr`` and of ``mcap_ros2``'s
``serialize_dynamic`` / ``generate_dynamic`` functions (what its Writer and DecoderFactory use),
and the ratio. ``decode+copy`` also copies the bulk array out of the message bytes (our decoder
returns zero-copy views). Prints a table and writes ``bench/results/codec.json``.

Run: ``/tmp/venv/bin/python bench/codec.py [--min-time 0.5]``
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mcap_ros2
import numpy as np
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
from rich.console import Console
from rich.table import Table

from youbot_logs.log import cdr
from youbot_logs.log.messages import (
    Header,
    LaserScan,
    MapMetaData,
    MapState,
    OccupancyGrid,
    Pose,
    Record,
    Time,
    to_dict,
)
from youbot_logs.log.schemas import SCHEMAS

RESULTS = Path(__file__).resolve().parent / "results" / "codec.json"
TARGET = 30.0


def messages() -> dict[str, Record]:
    rng = np.random.default_rng(0)
    ranges = rng.uniform(0.1, 6.0, 684).astype(np.float32)
    ranges[ranges > 5.0] = np.inf
    scan = LaserScan(
        Header.at(123_450_000_000, "laser"),
        -math.radians(120),
        math.radians(120),
        math.radians(240) / 683,
        0.0,
        0.05,
        0.05,
        5.0,
        ranges,
    )
    levels = rng.integers(-2000, 2000, (250, 250)).astype(np.int16)
    levels[rng.random((250, 250)) < 0.5] = 0
    ros = np.where(levels == 0, -1, np.where(levels < 0, 20, 80)).astype(np.int8)
    info = MapMetaData(Time(123, 0), 0.2, 250, 250, Pose.planar(-27.1, -30.0, 0.0))
    grid = OccupancyGrid(Header.at(123_450_000_000, "world"), info, ros)
    state = MapState(
        Header.at(123_450_000_000, "world"),
        2469,
        -2.125,
        -4.975,
        50.0,
        5,
        math.log(999) / 32767,
        250,
        250,
        levels,
    )
    return {"LaserScan 684": scan, "OccupancyGrid 250x250": grid, "MapState 250x250": state}


def rate(fn: Callable[[], Any], min_time: float) -> float:
    """Calls per second of ``fn`` (best of 5 runs of at least ``min_time / 5`` seconds each;
    the best run filters out interference from other processes)."""
    fn()
    best = math.inf
    for _ in range(5):
        n, t0 = 0, time.perf_counter()
        while True:
            fn()
            n += 1
            elapsed = time.perf_counter() - t0
            if elapsed >= min_time / 5:
                break
        best = min(best, elapsed / n)
    return 1.0 / best


_BULK = {"LaserScan": "ranges", "OccupancyGrid": "data", "MapState": "logodds"}


def bench_one(name: str, rec: Record, min_time: float) -> list[dict[str, Any]]:
    schema = SCHEMAS[rec.TYPE]
    ref_enc = serialize_dynamic(rec.TYPE, schema)[rec.TYPE]
    ref_dec = generate_dynamic(rec.TYPE, schema)[rec.TYPE]
    plain = to_dict(rec)
    data = cdr.encode(rec)
    assert ref_enc(plain) == data, f"{name}: not byte-identical"
    bulk = _BULK[type(rec).__name__]
    ops: list[tuple[str, Callable[[], Any], Callable[[], Any]]] = [
        ("encode", lambda: cdr.encode(rec), lambda: ref_enc(plain)),
        ("decode", lambda: cdr.decode(rec.TYPE, data), lambda: ref_dec(data)),
        (
            "decode+copy",
            lambda: np.array(getattr(cdr.decode(rec.TYPE, data), bulk)),
            lambda: ref_dec(data),
        ),
    ]
    rows = []
    mb = len(data) / 1e6
    for op, ours, base in ops:
        r_ours, r_base = rate(ours, min_time), rate(base, min_time)
        rows.append(
            {
                "message": name,
                "bytes": len(data),
                "op": op,
                "numpy_msgs_per_s": r_ours,
                "numpy_mb_per_s": r_ours * mb,
                "mcap_ros2_msgs_per_s": r_base,
                "mcap_ros2_mb_per_s": r_base * mb,
                "ratio": r_ours / r_base,
            }
        )
    return rows


def run(min_time: float) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for name, rec in messages().items():
        rows.extend(bench_one(name, rec, min_time))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--min-time", type=float, default=0.6, help="seconds per measurement")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    rows = run(args.min_time)
    table = Table(title=f"CDR codec: numpy vs mcap-ros2-support {mcap_ros2.__version__}")
    for col, just in [
        ("message", "left"),
        ("bytes", "right"),
        ("op", "left"),
        ("numpy msg/s", "right"),
        ("numpy MB/s", "right"),
        ("mcap_ros2 msg/s", "right"),
        ("mcap_ros2 MB/s", "right"),
        ("ratio", "right"),
    ]:
        table.add_column(col, justify=just)  # type: ignore[arg-type]
    for r in rows:
        table.add_row(
            r["message"],
            str(r["bytes"]),
            r["op"],
            f"{r['numpy_msgs_per_s']:,.0f}",
            f"{r['numpy_mb_per_s']:,.1f}",
            f"{r['mcap_ros2_msgs_per_s']:,.1f}",
            f"{r['mcap_ros2_mb_per_s']:,.2f}",
            f"{r['ratio']:,.0f}x",
        )
    worst = min(r["ratio"] for r in rows)
    table.caption = f"target >= {TARGET:.0f}x; worst ratio {worst:,.0f}x"
    Console(width=max(Console().width, 120)).print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        json.dumps(
            {
                "benchmark": "codec",
                "baseline": f"mcap-ros2-support {mcap_ros2.__version__}",
                "python": platform.python_version(),
                "numpy": np.__version__,
                "machine": platform.machine(),
                "target_ratio": TARGET,
                "worst_ratio": worst,
                "rows": rows,
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
