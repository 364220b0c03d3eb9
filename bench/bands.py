"""Benchmark: one map in two row bands (``ScanBatch.run_band``), the kernel alone.

Records a 300 s house session (seed 0), takes its scans at their logged poses in batches of 128
and maps them: in one band (the baseline, ``run_band(0, rows)``, what one mapping thread does),
then in two bands split at the batch's mean laser row (``ScanBatch.split``) moved by an offset
of rows, each band timed alone on one thread (thread CPU seconds, summed over the batches): the
two bands' sum is the work a split costs (rays that cross the boundary are clipped in both
bands), their larger one the shortest a two-core mapping of that split can take. Last, the two
bands at the mean row on two threads at once (wall). Every map is compared with the baseline's
(byte for byte). Medians of ``--repeats`` rounds.

With ``--replay S``: a session of S seconds is recorded too and replayed with its own
configuration and with ``mapping.cells_per_m=20`` in fresh processes, the map in one band on a
background thread (``bands=1``) and in the replay's two-band feed (``bands=2``), alternately,
``--repeats`` rounds: each process times reading the log (the baseline) and its replay after a
warm-up on the 10 s reference log; a row is the median of the rounds' replay over read-only.

Run: ``python bench/bands.py`` (``--duration S``, ``--repeats N``, ``--replay S``, ``--out
PATH``). Prints a table, writes JSON (default ``bench/results/bands.json``).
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
REFERENCE = Path(__file__).resolve().parent.parent / "tests" / "data" / "house_seed0_10s.mcap"

_CHILD = r"""
import json, sys, time
from pathlib import Path
from youbot_logs import stack
from youbot_logs.log.reader import LogReader
from youbot_logs.replay.run import REPLAY_TOPICS, open_inputs, replay_log
log, bands, overrides = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[4:]
stack.map_bands = lambda: bands  # the replay engine's feed


def run(path, read):
    with LogReader(path) as reader:
        inputs = open_inputs(reader, path, None, overrides)
        t0 = time.perf_counter()
        if read:
            sum(1 for _ in reader.iter_messages(REPLAY_TOPICS))
        else:
            replay_log(reader, inputs)
        return time.perf_counter() - t0


run(Path(sys.argv[3]), False)
read = run(log, True)
wall = run(log, False)
print(json.dumps({"read_s": read, "replay_s": wall}))
"""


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


def _record(log: Path, duration: float) -> None:
    subprocess.run(
        [sys.executable, "-m", "youbot_logs.cli", "record", "-o", str(log), "--duration",
         str(duration), "--quiet", "--force"],
        check=True, capture_output=True,
    )  # fmt: skip


def _replays(log: Path, repeats: int) -> list[dict[str, Any]]:
    """Replay over read-only with one band and two, alternately, in fresh processes."""
    rows = []
    for name, overrides in (
        ("logged configuration", []),
        ("20 cells/m", ["mapping.cells_per_m=20"]),
    ):
        runs: dict[int, list[dict[str, float]]] = {1: [], 2: []}
        for rnd in range(repeats):
            for bands in (1, 2) if rnd % 2 == 0 else (2, 1):
                out = subprocess.run(
                    [sys.executable, "-c", _CHILD, str(log), str(bands), str(REFERENCE),
                     *overrides],
                    capture_output=True, text=True, check=True,
                )  # fmt: skip
                runs[bands].append(json.loads(out.stdout.strip().splitlines()[-1]))
        row: dict[str, Any] = {"case": name, "runs": runs}
        for bands in (1, 2):
            ratios = [r["read_s"] / r["replay_s"] for r in runs[bands]]
            row[f"bands{bands}_rate_over_read"] = statistics.median(ratios)
            row[f"bands{bands}_replay_s"] = statistics.median(r["replay_s"] for r in runs[bands])
        rows.append(row)
        print(
            f"replay, {name}: replay over read-only, one band {row['bands1_rate_over_read']:.3f}"
            f" ({row['bands1_replay_s']:.2f} s), two {row['bands2_rate_over_read']:.3f}"
            f" ({row['bands2_replay_s']:.2f} s)"
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--replay", type=float, default=0.0, help="seconds of the log to replay")
    ap.add_argument("--out", default="bench/results/bands.json")
    args = ap.parse_args()
    replays: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "house.mcap"
        _record(log, args.duration)
        grid, scans = _scans(log)
        if args.replay > 0.0:
            long = Path(d) / "replay.mcap"
            _record(long, args.replay)
            replays = _replays(long, args.repeats)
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
        "replay_seconds": args.replay,
        "replays": replays,
        "load_at_end": os.getloadavg(),
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    if not same:
        raise SystemExit("the maps differ")


if __name__ == "__main__":
    main()
