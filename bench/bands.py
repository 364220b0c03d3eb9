"""Benchmark: one map in two row bands (``ScanBatch.run_band``), the kernel alone.

Records a 300 s house session (seed 0), takes its scans at their logged poses in batches of 128
and maps them: in one band (the baseline, ``run_band(0, rows)``, what one mapping thread does),
then in two bands split at the batch's mean laser row (``ScanBatch.split``) moved by an offset
of rows, each band timed alone on one thread (thread CPU seconds, summed over the batches): the
two bands' sum is the work a split costs (rays that cross the boundary are clipped in both
bands), their larger one the shortest a two-core mapping of that split can take. Last, the two
bands at the mean row on two threads at once (wall). Every map is compared with the baseline's
(byte for byte). Medians of ``--repeats`` rounds.

Run: ``python bench/bands.py`` (``--duration S``, ``--repeats N``, ``--out PATH``). Prints a
table, writes JSON (default ``bench/results/bands.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

OFFSETS = (-30, -15, -5, 0, 5, 15, 30)
"""Rows the split is moved from the batch's mean laser row (10 cells/m: 3 m at the most)."""
CAPACITY = 128


def _scans(log: Path) -> tuple[Any, list[tuple[tuple[float, float, float], Any, Any, float]]]:
    """The session's map (empty) and its scans, each at the ``/pose`` logged before it."""
    from youbot_logs import stack
    from youbot_logs.log.reader import LogReader
    from youbot_logs.replay.run import open_inputs

    out = []
    pose: tuple[float, float, float] | None = None
    grid = None
    angles: dict[tuple[float, float, int], Any] = {}
    with LogReader(log) as reader:
        cfg = open_inputs(reader, log, None, []).cfg
        for row in reader.iter_rows(["/pose", "/scan"]):
            if row[0] == "/pose":
                pose = reader.pose_values(row)
                if grid is None:
                    grid = stack.new_map(cfg, pose[:2])
            elif pose is not None:
                amin, inc, rmax, ranges = reader.scan_values(row)
                key = (amin, inc, ranges.shape[0])
                if key not in angles:
                    angles[key] = stack.scan_angles(amin, inc, ranges.shape[0])
                out.append((pose, np.asarray(ranges, np.float64), angles[key], float(rmax)))
    assert grid is not None
    return grid, out


def _map(grid: Any, scans: list[Any], offset: int | None, threads: bool) -> dict[str, Any]:
    """Map ``scans`` into a fresh copy of ``grid``: one band (``offset`` None) or two."""
    from youbot_logs.mapping.batch import ScanBatch

    g = grid.copy()
    cpu = [0.0, 0.0]
    wall = 0.0
    pool = ThreadPoolExecutor(1) if threads else None

    def band(batch: ScanBatch, k: int, r0: int, r1: int) -> Any:
        t = time.thread_time()
        out = batch.run_band(r0, r1)
        cpu[k] += time.thread_time() - t
        return out

    try:
        for i in range(0, len(scans), CAPACITY):
            batch = ScanBatch(g, CAPACITY)
            for pose, ranges, angles, rmax in scans[i : i + CAPACITY]:
                batch.add(pose, ranges, angles, rmax, None)
            batch.seal()
            rows = batch.rows
            t = time.perf_counter()
            if offset is None:
                res = band(batch, 0, 0, rows)
            else:
                mid = min(max(batch.split() + offset, 0), rows)
                if pool is not None:
                    other = pool.submit(band, batch, 1, mid, rows)
                    res = band(batch, 0, 0, mid)
                    other.result()
                else:
                    res = band(batch, 0, 0, mid)
                    band(batch, 1, mid, rows)
            wall += time.perf_counter() - t
            batch.finish(*res)
            batch.apply()
    finally:
        if pool is not None:
            pool.shutdown()
    return {"cpu_s": cpu, "wall_s": wall, "map": g.logodds.tobytes()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default="bench/results/bands.json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "house.mcap"
        subprocess.run(
            [sys.executable, "-m", "youbot_logs.cli", "record", "-o", str(log), "--duration",
             str(args.duration), "--quiet", "--force"],
            check=True, capture_output=True,
        )  # fmt: skip
        grid, scans = _scans(log)
    cases: list[tuple[str, int | None, bool]] = [("one band", None, False)]
    cases += [(f"two bands, split {o:+d} rows", o, False) for o in OFFSETS]
    cases.append(("two bands on two threads, split +0", 0, True))
    _map(grid, scans[:CAPACITY], None, False)  # compiled or loaded before the clock
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name, _, _ in cases}
    same = True
    for _ in range(args.repeats):
        want = None
        for name, offset, threads in cases:
            r = _map(grid, scans, offset, threads)
            want = r["map"] if want is None else want
            same = same and r["map"] == want
            runs[name].append({"cpu_s": r["cpu_s"], "wall_s": r["wall_s"]})
    base = statistics.median(sum(r["cpu_s"]) for r in runs["one band"])
    rows = []
    print(f"{len(scans):,} scans, batches of {CAPACITY}; thread CPU seconds, medians")
    print(f"{'case':38s} {'band 0':>8s} {'band 1':>8s} {'sum':>8s} {'sum/one':>8s} {'max/one':>8s}")
    for name, _, threads in cases:
        b0 = statistics.median(r["cpu_s"][0] for r in runs[name])
        b1 = statistics.median(r["cpu_s"][1] for r in runs[name])
        wall = statistics.median(r["wall_s"] for r in runs[name])
        row = {"case": name, "band0_s": b0, "band1_s": b1, "sum_over_one": (b0 + b1) / base,
               "max_over_one": max(b0, b1) / base, "wall_s": wall}  # fmt: skip
        rows.append(row)
        extra = f"  wall {wall:.3f} s" if threads else ""
        print(
            f"{name:38s} {b0:8.3f} {b1:8.3f} {b0 + b1:8.3f} {row['sum_over_one']:8.2f} "
            f"{row['max_over_one']:8.2f}{extra}"
        )
    one_wall = statistics.median(r["wall_s"] for r in runs["one band"])
    print(f"one band wall {one_wall:.3f} s; maps identical: {same}")
    result = {
        "benchmark": "bands",
        "scans": len(scans),
        "capacity": CAPACITY,
        "repeats": args.repeats,
        "rows": rows,
        "one_band_wall_s": one_wall,
        "maps_identical": same,
        "runs": runs,
        "load_at_end": os.getloadavg(),
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    if not same:
        raise SystemExit("the maps differ")


if __name__ == "__main__":
    main()
