"""Benchmark: threading doors of 1.0-1.2 m, the planners side by side (measure, choose).

Two 5 m x 4 m rooms joined by one door in a 0.1 m wall; the wall is shifted across a whole cell
in 15 steps, so the door meets the grid at every alignment. The map is the ground truth
rasterized (every cell known) on the seed's 0.2 m grid and on the better stack's 0.1 m grid,
inflated by the robot radius (0.35 m: 2 and 4 cells) exactly as the stack does; one query per
map from the middle of one room to the middle of the other. Planners: the seed's PRM (50 nodes
plus its retries, and 200 nodes), the grid A* baseline (``plan_grid_astar``) and the better
stack's clearance-weighted A* with smoothing (``planner.kind = "astar"``). Baseline in the same
run: whether the door is open at all in the inflated map (no planner can do better).

Run: ``python bench/doors.py`` (``--out``); prints a table and writes
``bench/results/doors.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from youbot_logs.config import PlannerConfig, RobotConfig
from youbot_logs.frames import GridSpec
from youbot_logs.mapping import inflation_radius_cells, traversable
from youbot_logs.planning import PlanResult, plan_astar, plan_grid_astar, plan_prm
from youbot_logs.sim.groundtruth import ground_truth
from youbot_logs.sim.scenes import Scene

START, GOAL = (-2.5, 0.3), (2.5, -0.4)
WIDTHS = (1.0, 1.1, 1.2)
SHIFTS = tuple(k * 0.0137 for k in range(15))


def door_scene(door: float, shift: float) -> Scene:
    t, h = 0.1, 0.4
    y0 = -0.3 + shift
    boxes = (
        (0.0, -2.0, 10.1, t, h),
        (0.0, 2.0, 10.1, t, h),
        (-5.0, 0.0, t, 4.1, h),
        (5.0, 0.0, t, 4.1, h),
        (shift, (-2.05 + y0) / 2, t, y0 + 2.05, h),
        (shift, (y0 + door + 2.05) / 2, t, 2.05 - y0 - door, h),
    )
    return Scene("door", boxes, (), (-2.5, 0.3, 0.0), (-5.05, -2.05, 5.05, 2.05))


def nav(scene: Scene, cpm: int) -> tuple[np.ndarray, GridSpec]:
    spec = GridSpec((0.013, -0.027), 50.0, cpm)
    lo = np.where(ground_truth(scene, spec), 100, -100).astype(np.int16)
    return traversable(lo, inflation_radius_cells(RobotConfig().radius, cpm)), spec


Planner = Callable[[np.ndarray, GridSpec, int], PlanResult]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="bench/results/doors.json")
    args = ap.parse_args()
    planners: dict[str, Planner] = {
        "prm50": lambda f, s, k: plan_prm(
            f, s, START, GOAL, PlannerConfig(), np.random.default_rng([50, k])
        ),
        "prm200": lambda f, s, k: plan_prm(
            f, s, START, GOAL, PlannerConfig(nodes=200), np.random.default_rng([200, k])
        ),
        "grid_astar": lambda f, s, k: plan_grid_astar(f, s, START, GOAL),
        "astar_clear": lambda f, s, k: plan_astar(f, s, START, GOAL, PlannerConfig(kind="astar")),
    }
    rows: list[dict[str, Any]] = []
    for cpm in (5, 10):
        maps = [nav(door_scene(w, sh), cpm) for w in WIDTHS for sh in SHIFTS]
        open_ = [
            bool(
                (lab := ndimage.label(f)[0])[tuple(s.gps_to_cell(START)[::-1])]
                == lab[tuple(s.gps_to_cell(GOAL)[::-1])]
            )
            for f, s in maps
        ]
        for name, plan in planners.items():
            plan(*maps[0], 0)  # warm-up: compile
            ok, ms, lengths = [], [], []
            for k, (f, s) in enumerate(maps):
                t0 = time.perf_counter()
                res = plan(f, s, k)
                ms.append((time.perf_counter() - t0) * 1e3)
                ok.append(res.ok)
                if res.ok:
                    lengths.append(res.length)
            rows.append(
                {
                    "cells_per_m": cpm,
                    "planner": name,
                    "queries": len(maps),
                    "doors_open": int(sum(open_)),
                    "solved": int(sum(ok)),
                    "ms_median": statistics.median(ms),
                    "length_mean": statistics.fmean(lengths) if lengths else None,
                }
            )
    print(f"{'grid':>6} {'planner':<12} {'open':>5} {'solved':>7} {'ms':>7} {'length':>7}")
    for r in rows:
        length = "-" if r["length_mean"] is None else f"{r['length_mean']:.2f}"
        print(
            f"{r['cells_per_m']:>4}/m {r['planner']:<12} {r['doors_open']:>2}/{r['queries']} "
            f"{r['solved']:>3}/{r['queries']} {r['ms_median']:7.2f} {length:>7}"
        )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    doc = {
        "benchmark": "doors",
        "widths_m": WIDTHS,
        "shifts_m": SHIFTS,
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count()},
        "rows": rows,
    }
    out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
