"""Benchmark: one control step of the simulator (drive + collision check + scan) vs the scan alone.

For each scene the youBot is driven by the reactive wanderer of the golden-hash test
(tests/test_sim_world.py: ahead at 0.8 m/s with a little sideways drift, turning when the scan
shows an obstacle ahead) for ``--steps`` control periods; every step times ``World.drive``
(limits, integration, pybullet collision check) and ``World.scan`` (one ``rayTestBatch`` of 684
rays plus the Scan record) separately. The named baseline is the scan alone. A second table
times the bare ``rayTestBatch`` with 1 and 2 threads at the same poses (the choice of
``RAY_THREADS``).

Run: ``python bench/sim.py`` (``--steps N``, ``--scenes a,b``, ``--out PATH``). Prints a table,
writes JSON (default ``bench/results/sim.json``). Target: <= 2 ms per step.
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
from pathlib import Path

import numpy as np

from youbot_logs.config import Config
from youbot_logs.sim import Scan, World, load_scene, pybullet_version
from youbot_logs.sim import world as world_mod

TARGET_MS = 2.0


def _command(k: int, dt: float, scan: Scan) -> tuple[float, float, float]:
    """The golden-hash wanderer: ahead at 0.8 m/s, turn on the spot when blocked."""
    t = k * dt
    blocked = float(np.min(scan.ranges[np.abs(scan.angles) < 0.6])) < 1.0
    lateral = 0.15 * math.sin(0.13 * t) if float(np.min(scan.ranges)) > 0.6 else 0.0
    return (0.0 if blocked else 0.8, lateral, 0.8 if blocked else 0.5 * math.sin(0.21 * t))


def _stats(samples: list[float]) -> dict[str, float]:
    s = sorted(samples)
    return {
        "median_ms": statistics.median(s) * 1e3,
        "min_ms": s[0] * 1e3,
        "p95_ms": s[int(0.95 * (len(s) - 1))] * 1e3,
        "mean_ms": statistics.fmean(s) * 1e3,
    }


def bench_scene(spec: str, steps: int) -> tuple[dict[str, object], dict[str, object]]:
    scene = load_scene(spec)
    cfg = Config()
    drive_t: list[float] = []
    scan_t: list[float] = []
    step_t: list[float] = []
    poses: list[tuple[float, float, float]] = []
    collisions = 0
    hits = 0
    clock = time.perf_counter
    with World(scene, cfg) as w:
        for _ in range(50):  # warm-up
            scan = w.scan()
        for k in range(steps):
            cmd = _command(k, w.dt, scan)
            t0 = clock()
            res = w.drive(*cmd)
            t1 = clock()
            scan = w.scan()
            t2 = clock()
            drive_t.append(t1 - t0)
            scan_t.append(t2 - t1)
            step_t.append(t2 - t0)
            collisions += res.collided
            hits += int(scan.contacts.sum())
            poses.append(w.pose())
        rays = _bare_rays(w, poses[:: max(1, steps // 200)])
    step = _stats(step_t)
    scan_s = _stats(scan_t)
    row: dict[str, object] = {
        "scene": spec,
        "steps": steps,
        "obstacles": len(scene.boxes) + len(scene.cylinders),
        "collisions": collisions,
        "hit_fraction": hits / (steps * cfg.sensor.rays),
        "step": step,
        "scan_baseline": scan_s,
        "drive": _stats(drive_t),
        "step_over_scan": step["median_ms"] / scan_s["median_ms"],
        "meets_target": step["median_ms"] <= TARGET_MS,
    }
    return row, {"scene": spec, **rays}


def _bare_rays(w: World, poses: list[tuple[float, float, float]]) -> dict[str, object]:
    """Median ms of the bare ``rayTestBatch`` per thread count, at the given poses."""
    cfg = w.cfg.sensor
    angles = np.asarray(w.scan().angles)
    out: dict[str, object] = {"poses": len(poses)}
    for threads in (1, 2):
        samples = []
        for x, y, yaw in poses:
            a = angles + yaw
            starts = np.tile([x, y, cfg.height_m], (a.size, 1))
            ends = starts.copy()
            ends[:, 0] += cfg.range_m * np.cos(a)
            ends[:, 1] += cfg.range_m * np.sin(a)
            best = math.inf
            for _ in range(5):
                t0 = time.perf_counter()
                w.cast_rays(starts, ends, threads=threads)
                best = min(best, time.perf_counter() - t0)
            samples.append(best)
        out[f"threads_{threads}_median_ms"] = statistics.median(samples) * 1e3
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--scenes", default="house,random:0,random:9")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "sim.json")
    args = ap.parse_args(argv)
    rows = []
    ray_rows = []
    for spec in args.scenes.split(","):
        row, rays = bench_scene(spec.strip(), args.steps)
        rows.append(row)
        ray_rows.append(rays)
    result = {
        "benchmark": "sim.control_step",
        "statistic": "ms per control step (World.drive + World.scan), median / min / p95",
        "baseline": "World.scan alone (one rayTestBatch of 684 rays + Scan record)",
        "target_ms": TARGET_MS,
        "ray_threads": world_mod.RAY_THREADS,
        "rays_per_scan": Config().sensor.rays,
        "results": rows,
        "bare_ray_test": ray_rows,
        "machine": {
            "cpus": os.cpu_count(),
            "python": sys.version.split()[0],
            "numpy": np.__version__,
            "pybullet": pybullet_version(),
            "platform": platform.platform(),
        },
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    _print(rows, ray_rows)
    print(f"wrote {args.out}")
    return 0


def _print(rows: list[dict[str, object]], ray_rows: list[dict[str, object]]) -> None:
    head = ("scene", "steps", "step med", "step p95", "scan med", "drive med", "step/scan", "<=2ms")
    print(f"control step vs scan alone (ms; RAY_THREADS={world_mod.RAY_THREADS})")
    print("  ".join(f"{h:>10}" for h in head))
    for r in rows:
        step, scan, drive = r["step"], r["scan_baseline"], r["drive"]
        assert isinstance(step, dict) and isinstance(scan, dict) and isinstance(drive, dict)
        cells = (
            str(r["scene"]),
            str(r["steps"]),
            f"{step['median_ms']:.3f}",
            f"{step['p95_ms']:.3f}",
            f"{scan['median_ms']:.3f}",
            f"{drive['median_ms']:.4f}",
            f"{r['step_over_scan']:.3f}",
            "yes" if r["meets_target"] else "NO",
        )
        print("  ".join(f"{c:>10}" for c in cells))
    print()
    print("bare rayTestBatch (ms, median over poses of the best of 5)")
    print("  ".join(f"{h:>10}" for h in ("scene", "1 thread", "2 threads")))
    for r in ray_rows:
        print(
            "  ".join(
                f"{c:>10}"
                for c in (
                    str(r["scene"]),
                    f"{r['threads_1_median_ms']:.3f}",
                    f"{r['threads_2_median_ms']:.3f}",
                )
            )
        )


if __name__ == "__main__":
    raise SystemExit(main())
