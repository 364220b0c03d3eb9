"""Localization benchmark: what a correlative scan match costs per scan, against inserting the
same scan into the map (the named baseline, measured in the same run), on the reference
recording (tests/data/house_seed0_10s.mcap).

For each map resolution: a map made of the recording's first 40 scans at their logged poses;
then every later scan, from a prior displaced by up to 15 cm and 0.08 rad (a fixed generator),
is matched back (``localization.match``), and the same scan is inserted into a copy of the map
(``OccupancyGrid.insert_scan``). The look-up table is rebuilt once per match, as a matcher that
follows a growing map would. Reported: median milliseconds of each, their ratio, and the error
of the matched pose against the logged one.

Run: ``python bench/localization.py [--repeats N]``; writes ``bench/results/localization.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_scan_match import ANGLES, MAPPED, POSES, RANGE_MAX, RANGES, _hits  # noqa: E402

from youbot_logs.config import MappingConfig  # noqa: E402
from youbot_logs.frames import GridSpec, wrap_angle  # noqa: E402
from youbot_logs.localization import MatchWindow, lookup_table, match  # noqa: E402
from youbot_logs.mapping import OccupancyGrid  # noqa: E402


def run(cells_per_m: int, repeats: int) -> dict[str, Any]:
    x0, y0, _ = POSES[0]
    spec = GridSpec((x0, y0), 30.0, cells_per_m)
    cfg = MappingConfig(size_m=30.0, cells_per_m=cells_per_m, p_free=0.4, p_occ=0.9)
    grid = OccupancyGrid(cfg, spec)
    for pose, r in zip(POSES[:MAPPED], RANGES[:MAPPED], strict=True):
        grid.insert_scan(pose, r, ANGLES, RANGE_MAX)
    window = MatchWindow(xy_m=0.2, yaw_rad=0.1, step_m=0.05, step_rad=0.02, levels=3)
    rng = np.random.default_rng(2)
    t_match, t_table, t_insert, err_xy, err_yaw = [], [], [], [], []
    match(lookup_table(grid.classes(), spec), _hits(RANGES[MAPPED]), POSES[MAPPED], window)
    for pose, r in zip(POSES[MAPPED:], RANGES[MAPPED:], strict=True):
        x, y, yaw = pose
        prior = (
            x + rng.uniform(-0.15, 0.15),
            y + rng.uniform(-0.15, 0.15),
            yaw + rng.uniform(-0.08, 0.08),
        )
        pts = _hits(r)
        for _ in range(repeats):
            t0 = time.perf_counter()
            table = lookup_table(grid.classes(), spec)
            t1 = time.perf_counter()
            m = match(table, pts, prior, window)
            t2 = time.perf_counter()
            g = grid.copy()
            t3 = time.perf_counter()
            g.insert_scan(pose, r, ANGLES, RANGE_MAX)
            t4 = time.perf_counter()
            t_table.append(t1 - t0)
            t_match.append(t2 - t1)
            t_insert.append(t4 - t3)
        err_xy.append(float(np.hypot(m.x - x, m.y - y)))
        err_yaw.append(abs(wrap_angle(m.yaw - yaw)))
    ms = {
        k: 1e3 * statistics.median(v)
        for k, v in (("table", t_table), ("match", t_match), ("insert", t_insert))
    }
    return {
        "cells_per_m": cells_per_m,
        "scans": len(err_xy),
        "table_ms": ms["table"],
        "match_ms": ms["match"],
        "insert_ms": ms["insert"],
        "match_over_insert": (ms["table"] + ms["match"]) / ms["insert"],
        "err_xy_max_m": max(err_xy),
        "err_xy_mean_m": statistics.fmean(err_xy),
        "err_yaw_max_rad": max(err_yaw),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="timings per scan (the median is kept)")
    ap.add_argument(
        "--out", type=Path, default=Path(__file__).parent / "results" / "localization.json"
    )
    args = ap.parse_args(argv)
    rows = [run(c, args.repeats) for c in (10, 20)]
    report = {"rows": rows, "repeats": args.repeats, "platform": platform.platform()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    head = (
        f"{'cells/m':>7} {'scans':>5} {'table ms':>8} {'match ms':>8} {'insert ms':>9} "
        f"{'ratio':>6} {'err max cm':>10} {'yaw max mrad':>12}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        print(
            f"{r['cells_per_m']:>7} {r['scans']:>5} {r['table_ms']:>8.2f} {r['match_ms']:>8.2f} "
            f"{r['insert_ms']:>9.3f} {r['match_over_insert']:>6.1f} "
            f"{100 * r['err_xy_max_m']:>10.2f} {1e3 * r['err_yaw_max_rad']:>12.2f}"
        )
    print("ratio = (table + match) / insert, the same scans in the same run")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
