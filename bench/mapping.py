"""Benchmark: scan insertion into the 250 x 250 seed map, compiled kernel vs pure-Python reference.

The world is the TRS house (youbot_logs/sim/scene.py: walls 0.1 m thick, round tables), ray cast
analytically in numpy against the wall rectangles' edges and the table circles — no pybullet.
Scans: 684 rays uniform over 240 deg, 5 m range, ``+inf`` where nothing is hit, from a few poses in
different rooms. The map is centred on the start pose, as in a session.

Run: ``python bench/mapping.py`` (``--repeats N``, ``--out PATH``). Prints a table, writes JSON
(default ``bench/results/mapping.json``).

``--baseline REV`` also times the compiled kernel of git revision ``REV`` (its
``youbot_logs/mapping/kernels/`` package, or the ``youbot_logs/mapping/_kernel.py`` it replaced,
loaded beside the current one) against the current kernel in
the same run, scan by scan in alternation, for both update modes at 5 and 20 cells/m, and checks
that both give the same maps and boxes: ``python bench/mapping.py --baseline 1f2727d``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numba
import numpy as np
from numpy.typing import NDArray
from run import cpu_model  # bench/run.py, beside this script

from youbot_logs.config import MappingConfig, SensorConfig
from youbot_logs.frames import GridSpec
from youbot_logs.mapping import OccupancyGrid, levels_for
from youbot_logs.mapping.kernels import single as current_kernel
from youbot_logs.mapping.reference import insert_scan_reference

F64 = NDArray[np.float64]

START = (-2.125, -4.975, -math.pi / 2)
POSES: list[tuple[float, float, float]] = [
    START,
    (-4.5, -1.0, 0.3),
    (2.0, -1.5, 1.2),
    (3.0, 2.0, -2.5),
    (4.0, 5.5, 3.0),
    (-4.5, 5.0, -1.0),
]
TABLES = [(-3.0, -6.0), (-1.0, -6.0), (-4.5, 2.0)]
TABLE_RADIUS = 0.4
WALL = 0.1


def house_rectangles() -> list[tuple[float, float, float, float]]:
    """Wall footprints ``(xmin, ymin, xmax, ymax)`` of the TRS house (centre lines +- 0.05 m)."""
    h = WALL / 2
    rects = [
        (-7.5, -7.5, -7.4, 7.5),
        (7.4, -7.5, 7.5, 7.5),
        (-7.5, -7.5, 7.5, -7.4),
        (-7.5, 7.4, 7.5, 7.5),
    ]
    for y, x0, x1 in [
        (-3.5, -7.5, -3.5),
        (-3.5, -1.5, 0.5),
        (-3.5, 2.5, 7.5),
        (0.5, -1.5, 5.5),
        (3.5, 0.5, 7.5),
    ]:
        rects.append((x0, y - h, x1, y + h))
    rects.append((-1.5 - h, -3.5, -1.5 + h, 5.5))
    return rects


def wall_segments() -> F64:
    """``(M, 4)`` segments ``x0, y0, x1, y1``: the four edges of every wall rectangle."""
    segs = []
    for x0, y0, x1, y1 in house_rectangles():
        segs += [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]
    return np.array(segs, dtype=np.float64)


def cast(pose: tuple[float, float, float], angles: F64, max_range: float) -> F64:
    """Ranges of rays from ``pose`` at ``yaw + angles``; ``+inf`` beyond ``max_range``."""
    x, y, yaw = pose
    th = yaw + angles
    d = np.stack([np.cos(th), np.sin(th)], axis=1)  # (N, 2)
    segs = wall_segments()
    p = segs[:, :2]
    e = segs[:, 2:] - p  # (M, 2)
    o = np.array([x, y])
    w = p - o  # (M, 2)

    def cross(a: F64, b: F64) -> F64:
        out: F64 = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
        return out

    denom = cross(d[:, None, :], e[None, :, :])  # (N, M)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = cross(w[None, :, :], e[None, :, :]) / denom
        u = cross(w[None, :, :], d[:, None, :]) / denom
    ok = (denom != 0) & (t >= 0) & (u >= 0) & (u <= 1)
    best = np.where(ok, t, np.inf).min(axis=1)
    for cx, cy in TABLES:
        oc = o - np.array([cx, cy])
        b = d @ oc
        disc = b * b - (oc @ oc - TABLE_RADIUS**2)
        with np.errstate(invalid="ignore"):
            tc = -b - np.sqrt(disc)
        tc = np.where((disc >= 0) & (tc >= 0), tc, np.inf)
        best = np.minimum(best, tc)
    return np.where(best <= max_range, best, np.inf)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--repeats", type=int, default=30, help="kernel repeats over all poses")
    ap.add_argument("--ref-repeats", type=int, default=3, help="reference repeats")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "mapping.json")
    ap.add_argument("--baseline", metavar="REV", help="also time the kernel of git revision REV")
    args = ap.parse_args(argv)

    sensor = SensorConfig()
    n = sensor.rays
    fov = math.radians(sensor.fov_deg)
    angles: F64 = -fov / 2 + np.arange(n, dtype=np.float64) * (fov / (n - 1))
    scans = [(pose, cast(pose, angles, sensor.range_m)) for pose in POSES]
    spec = GridSpec(START[:2], 50.0, 5)

    rows: list[dict[str, object]] = []
    for mode in ("per_ray", "per_cell"):
        cfg = MappingConfig(update=mode)
        # warm-up (compile or load the numba cache) and a cell-for-cell check against the reference
        g = OccupancyGrid(cfg, spec)
        ref = np.zeros(spec.shape, np.int16)
        for pose, r in scans:
            g.insert_scan(pose, r, angles, sensor.range_m)
            ref = insert_scan_reference(ref, cfg, spec, pose, r, angles, sensor.range_m)
        match = bool(np.array_equal(g.logodds, ref))

        kern: list[float] = []
        for _ in range(args.repeats):
            grid = OccupancyGrid(cfg, spec)
            for pose, r in scans:
                t0 = time.perf_counter()
                grid.insert_scan(pose, r, angles, sensor.range_m)
                kern.append(time.perf_counter() - t0)
        refs: list[float] = []
        for _ in range(args.ref_repeats):
            state = np.zeros(spec.shape, np.int16)
            for pose, r in scans:
                t0 = time.perf_counter()
                state = insert_scan_reference(state, cfg, spec, pose, r, angles, sensor.range_m)
                refs.append(time.perf_counter() - t0)
        k_ms = statistics.median(kern) * 1e3
        r_ms = statistics.median(refs) * 1e3
        rows.append(
            {
                "mode": mode,
                "kernel_ms": k_ms,
                "kernel_min_ms": min(kern) * 1e3,
                "reference_ms": r_ms,
                "ratio_reference_over_kernel": r_ms / k_ms,
                "kernel_samples": len(kern),
                "reference_samples": len(refs),
                "kernel_equals_reference": match,
            }
        )

    base_rows = (
        _baseline_rows(args.baseline, scans, angles, sensor.range_m, args.repeats)
        if args.baseline
        else []
    )
    hits = int(sum(np.isfinite(r).sum() for _, r in scans))
    result = {
        "benchmark": "mapping.insert_scan",
        "grid": list(spec.shape),
        "rays_per_scan": n,
        "fov_deg": sensor.fov_deg,
        "range_m": sensor.range_m,
        "poses": [list(p) for p in POSES],
        "hit_fraction": hits / (n * len(scans)),
        "baseline": "youbot_logs.mapping.reference.insert_scan_reference (pure Python)",
        "statistic": "median ms per scan (insert_scan incl. validation)",
        "results": rows,
        "baseline_kernel": {"revision": args.baseline, "results": base_rows},
        "machine": {
            "python": sys.version.split()[0],
            "numpy": np.__version__,
            "numba": numba.__version__,
            "platform": platform.platform(),
            "processor": cpu_model(),
            "cpus": os.cpu_count(),
        },
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    _print_table(rows, n, spec.shape)
    for r in base_rows:
        print(
            f"kernel of {args.baseline} vs current, {r['mode']}, {r['cells_per_m']} cells/m: "
            f"{r['baseline_us']:.1f} vs {r['current_us']:.1f} us per scan (median), "
            f"{r['ratio_baseline_over_current']:.2f}x, identical: {r['identical']}"
        )
    print(f"wrote {args.out}")
    ok = all(r["kernel_equals_reference"] for r in rows) and all(r["identical"] for r in base_rows)
    return 0 if ok else 1


def _kernel_at(rev: str) -> ModuleType:
    """The ``insert_scan`` kernel of git revision ``rev`` as a module (compiled afresh): its
    ``youbot_logs/mapping/kernels/`` package as a package of its own, or the single
    ``youbot_logs/mapping/_kernel.py`` of the revisions before it."""
    root = Path(__file__).resolve().parent.parent

    def show(path: str) -> str | None:
        proc = subprocess.run(
            ["git", "show", f"{rev}:{path}"], cwd=root, capture_output=True, text=True
        )
        return proc.stdout if proc.returncode == 0 else None

    tmp = Path(tempfile.mkdtemp(prefix="kernel_baseline_"))
    old = show("youbot_logs/mapping/_kernel.py")
    if old is not None:
        path = tmp / "baseline_kernel.py"
        path.write_text(old.replace("cache=True", "cache=False"), encoding="utf-8")
        name = "baseline_kernel"
    else:
        listing = show("youbot_logs/mapping/kernels/")
        if listing is None:
            raise SystemExit(f"{rev} has neither youbot_logs/mapping/_kernel.py nor kernels/")
        pkg = tmp / "baseline_kernels"
        pkg.mkdir()
        for line in listing.splitlines()[2:]:  # "tree REV:path", a blank line, then the names
            if line.endswith(".py"):
                text = show(f"youbot_logs/mapping/kernels/{line}") or ""
                text = text.replace("youbot_logs.mapping.kernels", "baseline_kernels")
                (pkg / line).write_text(text, encoding="utf-8")
        sys.path.insert(0, str(tmp))
        importlib.import_module("baseline_kernels")
        return importlib.import_module("baseline_kernels.single")
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _baseline_rows(
    rev: str,
    scans: list[tuple[tuple[float, float, float], F64]],
    angles: F64,
    max_range: float,
    repeats: int,
) -> list[dict[str, object]]:
    """Per mode and resolution: median µs per ``insert_scan`` call of the kernel at ``rev`` and
    of the current one, timed in alternation on the same scans, and whether the maps and boxes
    are the same."""
    base = _kernel_at(rev)
    rows: list[dict[str, object]] = []
    for cpm in (5, 20):
        for mode in ("per_ray", "per_cell"):
            cfg = MappingConfig(update=mode, cells_per_m=cpm)
            spec = GridSpec(START[:2], 50.0, cpm)
            lv = levels_for(cfg)
            ox, oy = spec.origin_pos
            half = spec.size_m / 2.0
            state = {"base": np.zeros(spec.shape, np.int16), "cur": np.zeros(spec.shape, np.int16)}
            times: dict[str, list[float]] = {"base": [], "cur": []}
            same = True
            box = {"base": np.empty(4, np.int64), "cur": np.empty(4, np.int64)}
            for rep in range(repeats + 1):  # the first round compiles
                for k, (pose, r) in enumerate(scans):
                    order = ("base", "cur") if (rep + k) % 2 == 0 else ("cur", "base")
                    for name in order:
                        kern = base if name == "base" else current_kernel
                        t0 = time.perf_counter()
                        status = kern.insert_scan(
                            state[name], pose[0], pose[1], pose[2], ox, oy, half, float(cpm),
                            r, angles, max_range, 1, 0.0, lv.free, lv.end, lv.occ, lv.lo,
                            lv.hi, mode == "per_cell", 0.0, box[name],
                        )  # fmt: skip
                        if rep:
                            times[name].append(time.perf_counter() - t0)
                        same &= status == 0
                    same &= bool(np.array_equal(box["base"], box["cur"]))
                same &= bool(np.array_equal(state["base"], state["cur"]))
            b_us = statistics.median(times["base"]) * 1e6
            c_us = statistics.median(times["cur"]) * 1e6
            rows.append(
                {
                    "mode": mode,
                    "cells_per_m": cpm,
                    "baseline_us": b_us,
                    "current_us": c_us,
                    "ratio_baseline_over_current": b_us / c_us,
                    "samples": len(times["cur"]),
                    "identical": same,
                }
            )
    return rows


def _print_table(rows: list[dict[str, object]], n: int, shape: tuple[int, int]) -> None:
    title = f"insert_scan, {n} rays, {shape[0]}x{shape[1]} grid (median ms per scan)"
    header = ("mode", "kernel ms", "reference ms", "reference/kernel", "equal")
    cells = [
        (
            str(r["mode"]),
            f"{r['kernel_ms']:.3f}",
            f"{r['reference_ms']:.1f}",
            f"{r['ratio_reference_over_kernel']:.0f}x",
            "yes" if r["kernel_equals_reference"] else "NO",
        )
        for r in rows
    ]
    try:
        from rich.console import Console
        from rich.table import Table
    except ImportError:  # pragma: no cover - rich is a dependency
        print(title)
        for line in (header, *cells):
            print("  ".join(f"{c:>16}" for c in line))
        return
    table = Table(title=title)
    for h in header:
        table.add_column(h, justify="right")
    for c in cells:
        table.add_row(*c)
    Console().print(table)


if __name__ == "__main__":
    raise SystemExit(main())
