"""Planning benchmark: the seed's PRM (50 and 200 nodes) against grid A* in a house-like map.

The free mask is the TRS house (youbot_logs/sim/scene.py) (outer walls, inner walls with 2 m gaps,
three tables) rasterized on the seed's 50 m x 50 m, 5 cells/m grid centred at the start pose,
inflated by the robot radius (disk of ceil(0.35 * 5) = 2 cells, as the mapping package does),
restricted to the free space reachable from the start. ``prm50_1try`` is the seed's PRM without
its retry loop (MATLAB's bare ``findpath``). Two query sets, drawn once from a fixed seed:
*short* (start and goal 3-4 m apart in a straight line, like the seed's exploration targets,
often through a doorway) and *any* (two uniform reachable cells). Each PRM query gets its own
generator. Times are wall-clock per plan after a warm-up (numba kernels compiled and cached).

Run: ``python bench/planning.py [--pairs N] [--seed S]``; writes ``bench/results/planning.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from youbot_logs.config import PlannerConfig, RobotConfig
from youbot_logs.frames import GridSpec
from youbot_logs.planning import PlanResult, plan_grid_astar, plan_prm

START = (-2.125, -4.975)
T = 0.05  # half wall thickness
WALLS = [  # (x0, x1, y0, y1) boxes, the TRS house
    (-7.5, 7.5, -7.5, -7.4),
    (-7.5, 7.5, 7.4, 7.5),
    (-7.5, -7.4, -7.5, 7.5),
    (7.4, 7.5, -7.5, 7.5),
    (-7.5, -3.5, -3.5 - T, -3.5 + T),
    (-1.5, 0.5, -3.5 - T, -3.5 + T),
    (2.5, 7.5, -3.5 - T, -3.5 + T),
    (-1.5, 5.5, 0.5 - T, 0.5 + T),
    (0.5, 7.5, 3.5 - T, 3.5 + T),
    (-1.5 - T, -1.5 + T, -3.5, 5.5),
]
TABLES = [(-3.0, -6.0), (-1.0, -6.0), (-4.5, 2.0)]
TABLE_R = 0.4


def house(spec: GridSpec) -> np.ndarray:
    """Occupied cells: any cell whose square overlaps a wall box or a table disk."""
    n = spec.cells
    lo = spec.cell_to_gps(np.stack([np.arange(n), np.arange(n)], axis=1)) - spec.resolution / 2
    x0, y0 = lo[:, 0], lo[:, 1]  # lower-left corners per column / row
    x1, y1 = x0 + spec.resolution, y0 + spec.resolution
    occ = np.zeros(spec.shape, dtype=bool)
    for bx0, bx1, by0, by1 in WALLS:
        cols = (x1 > bx0) & (x0 < bx1)
        rows = (y1 > by0) & (y0 < by1)
        occ |= rows[:, None] & cols[None, :]
    for cx, cy in TABLES:
        nx = np.clip(cx, x0, x1)  # closest point of each cell to the disk centre
        ny = np.clip(cy, y0, y1)
        occ |= (nx[None, :] - cx) ** 2 + (ny[:, None] - cy) ** 2 <= TABLE_R**2
    return occ


def free_mask(spec: GridSpec, radius_m: float) -> np.ndarray:
    occ = house(spec)
    r = math.ceil(radius_m * spec.cells_per_m)
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    inflated = ndimage.binary_dilation(occ, structure=xx**2 + yy**2 <= r * r)
    labels, _ = ndimage.label(~inflated)
    sx, sy = spec.gps_to_cell(START)
    return np.asarray(labels == labels[sy, sx])


def queries(
    free: np.ndarray, spec: GridSpec, n: int, rng: np.random.Generator, short: bool
) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    cells = np.flatnonzero(free)
    w = spec.cells
    out: list[tuple[tuple[float, float], tuple[float, float]]] = []
    while len(out) < n:
        a, b = cells[rng.integers(0, cells.size, size=2)]
        pa = spec.cell_to_gps((a % w, a // w))
        pb = spec.cell_to_gps((b % w, b // w))
        d = float(np.hypot(*(pb - pa)))
        if (short and not 3.0 < d < 4.0) or d < 1.0:
            continue
        out.append(((float(pa[0]), float(pa[1])), (float(pb[0]), float(pb[1]))))
    return out


Planner = Callable[[tuple[float, float], tuple[float, float], int], PlanResult]


def run(
    name: str, plan: Planner, qs: list[tuple[tuple[float, float], tuple[float, float]]]
) -> dict[str, Any]:
    times, results = [], []
    for k, (s, g) in enumerate(qs):
        t0 = time.perf_counter()
        res = plan(s, g, k)
        times.append((time.perf_counter() - t0) * 1e3)
        results.append(res)
    ok = [r.ok for r in results]
    return {
        "planner": name,
        "queries": len(qs),
        "solved": int(sum(ok)),
        "success_rate": sum(ok) / len(qs),
        "ms_median": statistics.median(times),
        "ms_mean": statistics.fmean(times),
        "ms_max": max(times),
        "attempts_mean": statistics.fmean(r.attempts for r in results),
        "lengths": [r.length if r.ok else None for r in results],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", type=int, default=40, help="queries per set (default 40)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "planning.json")
    args = ap.parse_args(argv)

    spec = GridSpec(START, 50.0, 5)
    free = free_mask(spec, RobotConfig().radius)
    base = PlannerConfig()
    planners: dict[str, Planner] = {
        "prm50": lambda s, g, k: plan_prm(
            free, spec, s, g, base, np.random.default_rng([args.seed, 50, k])
        ),
        "prm50_1try": lambda s, g, k: plan_prm(
            free,
            spec,
            s,
            g,
            PlannerConfig(max_retries=0),
            np.random.default_rng([args.seed, 50, k]),
        ),
        "prm200": lambda s, g, k: plan_prm(
            free,
            spec,
            s,
            g,
            PlannerConfig(nodes=200),
            np.random.default_rng([args.seed, 200, k]),
        ),
        "grid_astar": lambda s, g, k: plan_grid_astar(free, spec, s, g),
    }
    warm = ((START[0], START[1]), (START[0] + 1.0, START[1]))
    for p in planners.values():
        p(*warm, 0)

    rng = np.random.default_rng(args.seed)
    sets = {
        "short": queries(free, spec, args.pairs, rng, short=True),
        "any": queries(free, spec, args.pairs, rng, short=False),
    }
    report: dict[str, Any] = {
        "grid": {
            "cells": spec.cells,
            "cells_per_m": spec.cells_per_m,
            "free_cells": int(free.sum()),
        },
        "planner_config": {
            "connection_distance": base.connection_distance,
            "extra_nodes": base.extra_nodes,
            "max_retries": base.max_retries,
        },
        "machine": {
            "python": sys.version.split()[0],
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
        },
        "sets": {},
    }
    rows = []
    for set_name, qs in sets.items():
        runs = {name: run(name, p, qs) for name, p in planners.items()}
        ref = runs["grid_astar"]["lengths"]
        for r in runs.values():
            ratios = [a / b for a, b in zip(r["lengths"], ref, strict=True) if a is not None and b]
            r["length_ratio_vs_astar_mean"] = statistics.fmean(ratios) if ratios else None
            r["length_ratio_vs_astar_max"] = max(ratios) if ratios else None
            rows.append((set_name, r))
        report["sets"][set_name] = {
            "queries": [{"start": s, "goal": g} for s, g in qs],
            "runs": runs,
        }

    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n", encoding="utf-8")

    head = f"{'set':6} {'planner':11} {'solved':>8} {'ms med':>7} {'ms mean':>8} {'ms max':>7}"
    head += f" {'attempts':>8} {'len/A*':>7} {'max':>5}"
    print(f"house {spec.cells}x{spec.cells}, {int(free.sum())} free cells (inflated 0.35 m)")
    print(head)
    print("-" * len(head))
    for set_name, r in rows:
        ratio = r["length_ratio_vs_astar_mean"]
        rmax = r["length_ratio_vs_astar_max"]
        print(
            f"{set_name:6} {r['planner']:11} {r['solved']:>3}/{r['queries']:<4}"
            f" {r['ms_median']:7.2f} {r['ms_mean']:8.2f} {r['ms_max']:7.2f}"
            f" {r['attempts_mean']:8.2f} {ratio if ratio else float('nan'):7.2f}"
            f" {rmax if rmax else float('nan'):5.2f}"
        )
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
