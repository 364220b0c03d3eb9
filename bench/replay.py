"""Benchmark: replay throughput (scans re-mapped per second, decode included) and peak memory.

Records a 300 s and a 1,200 s session on the house (seed 0), then replays each in a fresh
process: with the logged configuration and no output (the ``--json`` path), with
``--set mapping.update=per_cell`` (every map and plan differs, so nothing takes the identical-map
shortcut), and with the logged configuration and a ``.rrd`` written. The named baseline is
reading and decoding the same topics without re-mapping (``LogReader.iter_messages``), so the
ratio shows what mapping, comparison and re-planning add.
Peak memory is the child process's maximum resident set size.

Run: ``python bench/replay.py`` (``--short S --long S``, ``--out PATH``). Prints a table and
writes JSON (default ``bench/results/replay.json``). Targets: >= 2,000 scans/s without ``.rrd``;
peak memory of the long log <= 1.5x the short one.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from rich.console import Console
from rich.table import Table

TARGET_SCANS_PER_S = 2000.0
TARGET_MEMORY_RATIO = 1.5

_CHILD = r"""
import json, resource, sys, time
from pathlib import Path
from youbot_logs.log.reader import LogReader
from youbot_logs.replay.run import open_inputs, replay_log, REPLAY_TOPICS
mode, log, rrd = sys.argv[1], Path(sys.argv[2]), sys.argv[3]
with LogReader(log) as reader:
    inputs = open_inputs(reader, log, None, ["mapping.update=per_cell"] if mode == "cell" else [])
    # Warm-up outside the timing: numba kernels load from their cache, imports settle.
    t0 = time.perf_counter()
    if mode == "read":
        n = sum(1 for _ in reader.iter_messages(REPLAY_TOPICS))
        scans = inputs.scans_in_log
    else:
        sink = None
        if mode == "rrd":
            from youbot_logs.replay import rerun_out as ro
            from youbot_logs.replay.rerun_replay import RerunReplaySink
            out = ro.RerunSink.to_file(rrd, ro.replay_blueprint())
            sink = RerunReplaySink(out)
        res = replay_log(reader, inputs, sink=sink)
        if sink is not None:
            out.close()
        same = res.summary.cells_changed_max == 0 and res.summary.plans_changed == 0
        assert same == (mode != "cell"), res.summary
        scans = res.scans
    wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"wall_s": wall, "scans": scans, "peak_bytes": peak}))
"""

_WARM = r"""
import numpy as np
from youbot_logs.config import Config
from youbot_logs.frames import GridSpec
from youbot_logs.mapping import OccupancyGrid
g = OccupancyGrid(Config().mapping, GridSpec((0.0, 0.0), 50.0, 5))
g.insert_scan(np.zeros(3), np.ones(4), np.linspace(-1, 1, 4), 5.0)
"""


def child(mode: str, log: Path, rrd: Path) -> dict[str, float]:
    out = subprocess.run(
        [sys.executable, "-c", _WARM + _CHILD, mode, str(log), str(rrd)],
        capture_output=True,
        text=True,
        check=True,
    )
    result: dict[str, float] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def record(path: Path, duration: float) -> None:
    subprocess.run(
        [
            sys.executable,
            "-m",
            "youbot_logs.cli",
            "record",
            "-o",
            str(path),
            "--duration",
            str(duration),
            "--quiet",
            "--force",
        ],
        check=True,
        capture_output=True,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--short", type=float, default=300.0)
    ap.add_argument("--long", type=float, default=1200.0)
    ap.add_argument("--out", default="bench/results/replay.json")
    args = ap.parse_args()
    rows: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as d:
        for duration in (args.short, args.long):
            log = Path(d) / f"s{duration:.0f}.mcap"
            record(log, duration)
            for mode in ("read", "replay", "cell", "rrd"):
                r = child(mode, log, Path(d) / f"s{duration:.0f}.rrd")
                rows.append(
                    {
                        "log_s": duration,
                        "mode": mode,
                        "log_bytes": log.stat().st_size,
                        **r,
                        "scans_per_s": r["scans"] / r["wall_s"],
                    }
                )
    by = {(r["log_s"], r["mode"]): r for r in rows}
    t = Table(title="replay (decode included)")
    for col in ("log", "mode", "scans", "wall s", "scans/s", "vs read-only", "peak MB"):
        t.add_column(col, justify="right")
    names = {
        "read": "read only (baseline)",
        "replay": "replay",
        "cell": "replay per_cell",
        "rrd": "replay + .rrd",
    }
    for r in rows:
        base = by[(r["log_s"], "read")]
        t.add_row(
            f"{r['log_s']:.0f} s",
            names[str(r["mode"])],
            f"{r['scans']:,}",
            f"{r['wall_s']:.2f}",
            f"{r['scans_per_s']:,.0f}",
            f"{float(r['wall_s']) / float(base['wall_s']):.2f}x",
            f"{float(r['peak_bytes']) / 1e6:.0f}",
        )
    console = Console()
    console.print(t)
    speed = float(by[(args.short, "replay")]["scans_per_s"])
    speed_cell = float(by[(args.short, "cell")]["scans_per_s"])
    mem_ratio = {
        mode: float(by[(args.long, mode)]["peak_bytes"])
        / float(by[(args.short, mode)]["peak_bytes"])
        for mode in ("replay", "rrd")
    }
    console.print(
        f"scans/s without .rrd: {speed:,.0f} (target >= {TARGET_SCANS_PER_S:,.0f}: "
        f"{'met' if speed >= TARGET_SCANS_PER_S else 'NOT met'}), with a changed parameter "
        f"(mapping.update=per_cell: every map and plan differs) {speed_cell:,.0f} "
        f"({'met' if speed_cell >= TARGET_SCANS_PER_S else 'NOT met'}); peak memory long/short: "
        f"{mem_ratio['replay']:.2f} without .rrd, {mem_ratio['rrd']:.2f} with "
        f"(target <= {TARGET_MEMORY_RATIO})"
    )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        json.dumps(
            {
                "rows": rows,
                "baseline": "read only: LogReader.iter_messages over the replay topics",
                "scans_per_s_without_rrd": speed,
                "scans_per_s_per_cell_override": speed_cell,
                "peak_memory_ratio_long_over_short": mem_ratio,
                "targets": {"scans_per_s": TARGET_SCANS_PER_S, "memory_ratio": TARGET_MEMORY_RATIO},
            },
            indent=2,
        )
        + "\n"
    )


if __name__ == "__main__":
    main()
