"""How well a scan's walls give the yaw: ``python bench/heading.py LOG [LOG ...]``.

For every ``--every``-th scan of each log (own logs with ``/ground_truth/pose``), the structure
heading (``youbot_logs.localization.heading``) against the true yaw at that scan, modulo a
right angle (the scenes' walls run along the map's axes): the RMS, median, 90th and 99th
percentile of the error, and the share of scans that show no wall long enough. Then its cost
per scan against the baseline of the same run, inserting that scan into the best preset's map
(``stack.insert`` at 15 cells/m, per cell, smoothed). Writes ``bench/results/heading.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich import box
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from run import cpu_model  # noqa: E402  (bench/run.py, beside this script)

from youbot_logs import pmath, stack  # noqa: E402
from youbot_logs.config import Config  # noqa: E402
from youbot_logs.frames import quaternion_to_yaw  # noqa: E402
from youbot_logs.localization.heading import structure_heading  # noqa: E402
from youbot_logs.log import cdr  # noqa: E402
from youbot_logs.log.reader import LogReader  # noqa: E402
from youbot_logs.presets import preset_config  # noqa: E402
from youbot_logs.sources import open_source  # noqa: E402

TRUTH_TOPIC = "/ground_truth/pose"


def _truth(path: Path) -> dict[int, float]:
    out: dict[int, float] = {}
    with LogReader(path) as reader:
        for raw in reader.iter_raw(topics=[TRUTH_TOPIC], on_damage="raise"):
            _x, _y, qx, qy, qz, qw = cdr.pose_stamped_values(raw.data)
            out[raw.log_time_ns] = quaternion_to_yaw(qx, qy, qz, qw)
    return out


def _one(path: Path, every: int) -> dict[str, Any]:
    truth = _truth(path)
    if not truth:
        raise SystemExit(f"{path}: no {TRUTH_TOPIC}: the error needs the true pose")
    errs: list[float] = []
    none = 0
    scans: list[np.ndarray] = []
    angles: np.ndarray | None = None
    for i, scan in enumerate(open_source(path).scans()):
        if i % every:
            continue
        ranges = np.asarray(scan.ranges, dtype=np.float64)
        if angles is None:
            angles = scan.angle_min + scan.angle_increment * np.arange(ranges.size)
            sin_a, cos_a = pmath.sincos_array(angles)
        h = structure_heading(ranges, cos_a, sin_a)
        scans.append(ranges)
        if h is None:
            none += 1
            continue
        yaw = truth.get(scan.log_time_ns)
        if yaw is not None:
            errs.append(math.remainder(h.phi + yaw, 0.5 * math.pi))
    if angles is None or not errs:
        raise SystemExit(f"{path}: no scan with a heading and a true pose to measure")
    e = np.abs(np.array(errs))
    # the cost: the heading of each kept scan, against inserting it into best's map
    t0 = time.perf_counter()
    for r in scans:
        structure_heading(r, cos_a, sin_a)
    t_heading = (time.perf_counter() - t0) / len(scans)
    cfg = preset_config("best", Config().with_overrides(["world.profile=realistic"]))
    grid = stack.new_map(cfg, (0.0, 0.0))
    t0 = time.perf_counter()
    for r in scans:
        stack.insert(grid, (0.0, 0.0, 0.0), r, angles, cfg.sensor.range_m)
    t_insert = (time.perf_counter() - t0) / len(scans)
    return {
        "log": path.name,
        "scans": len(scans),
        "no_heading": none,
        "rms_mrad": 1000.0 * float(np.sqrt(np.mean(e * e))),
        "median_mrad": 1000.0 * float(np.median(e)),
        "p90_mrad": 1000.0 * float(np.percentile(e, 90)),
        "p99_mrad": 1000.0 * float(np.percentile(e, 99)),
        "heading_ms": 1000.0 * t_heading,
        "insert_ms": 1000.0 * t_insert,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="+", type=Path)
    ap.add_argument("--every", type=int, default=10, help="use every n-th scan (default 10)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "heading.json")
    args = ap.parse_args(argv)
    if args.every < 1:
        print("heading: --every must be at least 1", file=sys.stderr)
        return 1
    # compile both kernels before any timing
    warm = sorted(args.logs)[0]
    _one(warm, 10 * args.every)
    rows = [_one(p, args.every) for p in sorted(args.logs)]
    table = Table(title="structure heading against the true yaw", box=box.SIMPLE, pad_edge=False)
    cols = ("log", "scans", "none", "RMS", "median", "p90", "p99", "ms", "insert ms")
    for c in cols:
        table.add_column(c, justify="left" if c == "log" else "right", no_wrap=True)
    for r in rows:
        table.add_row(
            r["log"],
            str(r["scans"]),
            str(r["no_heading"]),
            *(f"{r[k]:.2f}" for k in ("rms_mrad", "median_mrad", "p90_mrad", "p99_mrad")),
            f"{r['heading_ms']:.3f}",
            f"{r['insert_ms']:.3f}",
        )
    Console(width=100).print(table)
    result = {
        "benchmark": "heading",
        "every": args.every,
        "machine": {"cpu": cpu_model(), "python": sys.version.split()[0]},
        "units": "errors in mrad, modulo a right angle; times per scan in ms",
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
