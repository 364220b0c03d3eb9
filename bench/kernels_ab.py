"""Benchmark: the map kernels of this tree against those of another revision, whole processes.

For each tree (this one, and ``--baseline REV`` exported with ``git archive``) fresh processes
run, in alternation (A B A B ...: the machine's speed drifts), each with an empty numba cache
then again with the cache it filled:

- **cold**: import of the mapping package, then the first call of each entry point a command
  uses (``insert_scan``, ``ScanBatch.run``, ``PairBatch.run``): numba compiles them;
- **warm**: the same in a second process, which loads them from the cache (a command's start);
- **speed**: scans per second of the kernels, 684-ray scans of bench/mapping.py's house into the
  250 x 250 map: ``per_ray``, ``per_cell``, both with ``min_chord_m`` 0.05, ``per_ray`` at 20
  cells/m, a batch of the scans (``insert_batch``) and the A-vs-B pair (``insert_pair_batch``),
  each the median of its repeats; both trees' maps are compared (the same digest).

Prints medians over the rounds and each tree's ratios to the first baseline, writes JSON
(default ``bench/results/kernels_ab.json``). Run: ``python bench/kernels_ab.py --baseline
b39c024`` (more revisions after it are timed too; ``--rounds N``, ``--repeats N``).
"""

from __future__ import annotations

import argparse
import hashlib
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
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SPEEDS = ("per_ray", "per_cell", "per_ray_chord", "per_cell_chord", "per_ray_20", "batch", "pair")
STARTS = ("import", "insert_scan", "batch", "pair", "total")


def _kernels() -> Any:
    """The tree's module holding ``insert_scan``: ``mapping.kernels.single`` or the former
    ``mapping._kernel``."""
    try:
        from youbot_logs.mapping.kernels import single

        return single
    except ImportError:
        from youbot_logs.mapping import _kernel  # type: ignore[attr-defined]

        return _kernel


def _child(scans_path: Path, repeats: int) -> dict[str, Any]:
    """One process's figures (see the module docstring); run with the tree on PYTHONPATH."""
    t0 = time.perf_counter()
    from youbot_logs.config import MappingConfig
    from youbot_logs.frames import GridSpec
    from youbot_logs.mapping import OccupancyGrid, levels_for
    from youbot_logs.mapping.batch import ScanBatch
    from youbot_logs.mapping.pair import MapPair, PairBatch

    kern = _kernels()
    start: dict[str, float] = {"import": time.perf_counter() - t0}
    data = np.load(scans_path)
    poses = [tuple(float(v) for v in p) for p in data["poses"]]
    ranges = [np.ascontiguousarray(r) for r in data["ranges"]]
    angles = np.ascontiguousarray(data["angles"])
    max_range = float(data["max_range"])
    centre = (poses[0][0], poses[0][1])
    digest = hashlib.sha256()

    def scan_fn(cfg: Any) -> tuple[Any, Any]:
        spec = GridSpec(centre, cfg.size_m, cfg.cells_per_m)
        lv = levels_for(cfg)
        ox, oy = spec.origin_pos
        half = spec.size_m / 2.0
        cpm = float(cfg.cells_per_m)
        chord = cfg.min_chord_m * cpm
        grid = np.zeros(spec.shape, np.int16)
        box = np.empty(4, np.int64)

        def one(k: int) -> None:
            p = poses[k]
            kern.insert_scan(
                grid, p[0], p[1], p[2], ox, oy, half, cpm, ranges[k], angles, max_range, 1,
                0.0, lv.free, lv.end, lv.occ, lv.lo, lv.hi, cfg.update == "per_cell", chord,
                box,
            )  # fmt: skip

        return one, grid

    def batch_fn(pair: bool) -> tuple[Any, Any]:
        cfg_a = MappingConfig()
        cfg_b = MappingConfig(p_free=0.4, p_occ=0.8)
        spec = GridSpec(centre, cfg_a.size_m, cfg_a.cells_per_m)
        a = OccupancyGrid(cfg_a, spec)
        maps = MapPair(a, OccupancyGrid(cfg_b, spec)) if pair else None

        def run() -> None:
            b: ScanBatch = PairBatch(maps, len(poses)) if maps else ScanBatch(a, len(poses))
            for k, p in enumerate(poses):
                b.add(p, ranges[k], angles, max_range, k)
            b.run()
            b.apply()

        return run, (maps.cells if maps else a.logodds)

    # first calls: compiled (empty cache) or loaded
    one, _ = scan_fn(MappingConfig())
    t = time.perf_counter()
    one(0)
    start["insert_scan"] = time.perf_counter() - t
    run, _ = batch_fn(False)
    t = time.perf_counter()
    run()
    start["batch"] = time.perf_counter() - t
    run, _ = batch_fn(True)
    t = time.perf_counter()
    run()
    start["pair"] = time.perf_counter() - t
    start["total"] = sum(start.values())

    speed: dict[str, float] = {}
    configs = {
        "per_ray": MappingConfig(),
        "per_cell": MappingConfig(update="per_cell"),
        "per_ray_chord": MappingConfig(min_chord_m=0.05),
        "per_cell_chord": MappingConfig(update="per_cell", min_chord_m=0.05),
        "per_ray_20": MappingConfig(cells_per_m=20),
    }
    for name in SPEEDS:
        if name in configs:
            fn, grid = scan_fn(configs[name])
            times = []
            for _ in range(repeats):
                for k in range(len(poses)):
                    t = time.perf_counter()
                    fn(k)
                    times.append(time.perf_counter() - t)
            speed[name] = 1.0 / statistics.median(times)
        else:
            times = []
            for _ in range(repeats):
                run, grid = batch_fn(name == "pair")
                t = time.perf_counter()
                run()
                times.append(time.perf_counter() - t)
            speed[name] = len(poses) / statistics.median(times)
        digest.update(name.encode() + np.ascontiguousarray(grid).tobytes())
    return {"start": start, "speed": speed, "digest": digest.hexdigest()}


def _export(rev: str, into: Path) -> Path:
    """``rev``'s ``youbot_logs`` package under ``into``."""
    tar = subprocess.run(
        ["git", "archive", rev, "youbot_logs"], cwd=ROOT, capture_output=True, check=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=tar, check=True)
    return into


def _scans(path: Path) -> None:
    """bench/mapping.py's six house scans into ``path`` (npz)."""
    sys.path.insert(0, str(ROOT / "bench"))
    import mapping as scene

    from youbot_logs.config import SensorConfig

    sensor = SensorConfig()
    n = sensor.rays
    fov = math.radians(sensor.fov_deg)
    angles = -fov / 2 + np.arange(n, dtype=np.float64) * (fov / (n - 1))
    ranges = [scene.cast(p, angles, sensor.range_m) for p in scene.POSES]
    np.savez(
        path, poses=np.array(scene.POSES), ranges=np.array(ranges), angles=angles,
        max_range=sensor.range_m,
    )  # fmt: skip


def _run_child(tree: Path, scans: Path, cache: Path, repeats: int) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache))
    proc = subprocess.run(
        [sys.executable, __file__, "--child", str(scans), "--repeats", str(repeats)],
        env=env, capture_output=True, text=True, cwd=tempfile.gettempdir(),
    )  # fmt: skip
    if proc.returncode != 0:
        raise SystemExit(f"child in {tree} failed:\n{proc.stderr}")
    out: dict[str, Any] = json.loads(proc.stdout.splitlines()[-1])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument(
        "--baseline", metavar="REV", nargs="+", help="the revision(s) to compare with (the first"
        " is the ratios' baseline)",
    )  # fmt: skip
    ap.add_argument("--rounds", type=int, default=6, help="A B rounds (each: cold, then warm)")
    ap.add_argument("--repeats", type=int, default=60, help="speed repeats over the scans")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "kernels_ab.json")
    ap.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(_child(args.child, args.repeats)))
        return 0
    if not args.baseline:
        ap.error("--baseline REV is required")
    with tempfile.TemporaryDirectory(prefix="kernels_ab_") as tmp_s:
        tmp = Path(tmp_s)
        trees: dict[str, Path] = {}
        for i, rev in enumerate(args.baseline):
            (tmp / f"base{i}").mkdir()
            trees[rev] = _export(rev, tmp / f"base{i}")
        trees["current"] = ROOT
        names = list(trees)
        scans = tmp / "scans.npz"
        _scans(scans)
        runs: dict[str, dict[str, list[dict[str, Any]]]] = {
            t: {"cold": [], "warm": []} for t in trees
        }
        for rnd in range(args.rounds):
            # in turn: A B, B A, ... (three trees: A B C, B C A, C A B)
            k = rnd % len(names)
            order = names[k:] + names[:k] if len(names) > 2 else names[:: 1 if k == 0 else -1]
            for name in order:
                cache = Path(tempfile.mkdtemp(prefix="numba_", dir=tmp))
                for phase in ("cold", "warm"):
                    r = _run_child(trees[name], scans, cache, args.repeats)
                    runs[name][phase].append(r)
                    print(
                        f"round {rnd} {name:10s} {phase}: start {r['start']['total']:.2f} s, "
                        f"per_ray {r['speed']['per_ray']:.0f} scans/s",
                        flush=True,
                    )
    digests = {r["digest"] for t in runs.values() for p in t.values() for r in p}
    med: dict[str, dict[str, dict[str, float]]] = {}
    for name, phases in runs.items():
        every = phases["cold"] + phases["warm"]
        med[name] = {
            "cold_s": {k: statistics.median(r["start"][k] for r in phases["cold"]) for k in STARTS},
            "warm_s": {k: statistics.median(r["start"][k] for r in phases["warm"]) for k in STARTS},
            "scans_per_s": {k: statistics.median(r["speed"][k] for r in every) for k in SPEEDS},
        }
    b = med[names[0]]
    ratios = {
        name: {
            "cold_over_baseline": m["cold_s"]["total"] / b["cold_s"]["total"],
            "warm_over_baseline": m["warm_s"]["total"] / b["warm_s"]["total"],
            "speed_over_baseline": {k: m["scans_per_s"][k] / b["scans_per_s"][k] for k in SPEEDS},
        }
        for name, m in med.items()
    }
    result = {
        "benchmark": "kernels_ab",
        "baseline_revisions": args.baseline,
        "rounds": args.rounds,
        "repeats": args.repeats,
        "statistic": "median over rounds: start seconds (cold: empty numba cache; warm: its "
        "cache), scans/s (median per process over repeats, then over all processes)",
        "medians": med,
        "ratios": ratios,
        "maps_identical": len(digests) == 1,
        "runs": runs,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "load_at_end": os.getloadavg(),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    head = "".join(f" {n[:10]:>10s}" for n in names)
    print(f"{'':16s}{head}  (ratios to {names[0]})")
    for ph in ("cold_s", "warm_s"):
        for k in STARTS:
            vals = [med[n][ph][k] for n in names]
            cells = "".join(f" {v:10.3f}" for v in vals)
            rel = " ".join(f"{v / vals[0]:.2f}" for v in vals[1:])
            print(f"{ph[:4]} {k:11s}{cells}  {rel}  s")
    for k in SPEEDS:
        vals = [med[n]["scans_per_s"][k] for n in names]
        cells = "".join(f" {v:10.0f}" for v in vals)
        rel = " ".join(f"{v / vals[0]:.3f}" for v in vals[1:])
        print(f"{k:16s}{cells}  {rel}  scans/s")
    print(f"maps identical: {len(digests) == 1}; wrote {args.out}")
    return 0 if len(digests) == 1 else 1


if __name__ == "__main__":
    raise SystemExit(main())
