"""Benchmark: replay throughput (scans re-mapped per second, decode included) and peak memory.

Records a 300 s and a 1,200 s session on the house (seed 0), then replays each in a fresh
process: with the logged configuration and no output (the ``--json`` path), with
``--set mapping.update=per_cell`` (every map and plan differs, so nothing takes the identical-map
shortcut), with the logged configuration and a ``.rrd`` written, and on a 4x finer grid
(``--set mapping.cells_per_m=20``: 16x the cells, every logged map resampled and compared).
The named baseline is reading and decoding the same topics without re-mapping
(``LogReader.iter_messages``), so the ratio (rate over the read-only rate) shows what mapping,
comparison and re-planning add. Each child first runs its mode once, unmeasured, on the 10 s
reference log (tests/data): imports (rerun for ``.rrd``), numba kernels loaded from their cache
and Rerun's first stream are start-up, timed by bench/startup.py and by the last two rows,
``youbot-logs replay LOG --json`` and ``... --rrd OUT --json`` as whole processes (start-up
included), run as the console script runs (``python -m youbot_logs.cli``). Peak memory is the
child process's maximum resident set size. The long log is 4x the short one: time should grow
4x (linear in scans), memory stay flat. Every mode runs once per round, ``--repeats`` rounds
(default 3) one after the other; a row is the median of its mode's rounds (each round's time is
in the JSON), its memory the largest, and its rate over the read-only rate the median of each
round's ratio to that round's read-only run (``rate_over_read_runs`` in the JSON).

Run: ``python bench/replay.py`` (``--short S --long S``, ``--repeats N``, ``--out PATH``).
Prints a table and
writes JSON (default ``bench/results/replay.json``). Targets: >= 2,000 scans/s without ``.rrd``;
peak memory of the long log <= 1.5x the short one; target: replay >= 0.4 of the read-only
rate (per_cell >= 0.3, with ``.rrd`` >= 0.25), ``replay --json`` on the long log >= 5,000 scans/s
end to end, with ``--rrd`` >= 3,000.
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
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

TARGET_SCANS_PER_S = 2000.0
TARGET_MEMORY_RATIO = 1.5
TARGET_RATE_RATIO = {"replay": 0.4, "cell": 0.3, "rrd": 0.25}
"""Replay rate over the read-only rate in the same run."""
TARGET_CLI_SCANS_PER_S = 5000.0
TARGET_CLI_RRD_SCANS_PER_S = 3000.0
MODES = ("read", "replay", "cell", "rrd", "fine", "cli", "cli_rrd")
OVERRIDES = {"cell": ["mapping.update=per_cell"], "fine": ["mapping.cells_per_m=20"]}

_CHILD = r"""
import json, resource, sys, time
from pathlib import Path
from youbot_logs.log.reader import LogReader
from youbot_logs.replay.run import open_inputs, replay_log, REPLAY_TOPICS
mode, log, rrd, warm_log, overrides = (
    sys.argv[1], Path(sys.argv[2]), sys.argv[3], Path(sys.argv[4]), sys.argv[5:]
)


def run(path, rrd_path):
    with LogReader(path) as reader:
        inputs = open_inputs(reader, path, None, overrides)
        t0 = time.perf_counter()
        if mode == "read":
            n = sum(1 for _ in reader.iter_messages(REPLAY_TOPICS))
            scans = inputs.scans_in_log
        else:
            sink = None
            if mode == "rrd":
                from youbot_logs.replay.display import rerun_out as ro
                from youbot_logs.replay.display.rerun_replay import RerunReplaySink
                out = ro.RerunSink.to_file(rrd_path, ro.replay_blueprint())
                sink = RerunReplaySink(out)
            res = replay_log(reader, inputs, sink=sink)
            if sink is not None:
                out.close()
            same = res.summary.cells_changed_max == 0 and res.summary.plans_changed == 0
            assert same == (mode not in ("cell", "fine")) or path == warm_log, res.summary
            scans = res.scans
        return time.perf_counter() - t0, scans


# Warm-up outside the timing: the same mode on the 10 s reference log first, so that every
# import (rerun for .rrd), numba kernel (mapping, planning, comparison: loaded from their
# cache) and Rerun's first stream start before the clock does; start-up is bench/startup.py's
# and the "process" rows' business.
run(warm_log, rrd + ".warm.rrd")
wall, scans = run(log, rrd)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"wall_s": wall, "scans": scans, "peak_bytes": peak}))
"""

REFERENCE = Path(__file__).resolve().parent.parent / "tests" / "data" / "house_seed0_10s.mcap"
"""The 10 s log each child replays first, unmeasured, in the same mode (the warm-up)."""


def child(mode: str, log: Path, rrd: Path) -> dict[str, float]:
    if mode == "cli":
        return whole_process(log)
    if mode == "cli_rrd":
        return whole_process(log, rrd)
    argv = [mode, str(log), str(rrd), str(REFERENCE), *OVERRIDES.get(mode, [])]
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, *argv],
        capture_output=True,
        text=True,
        check=True,
    )
    result: dict[str, float] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def whole_process(log: Path, rrd: Path | None = None) -> dict[str, float]:
    """``youbot-logs replay LOG --json`` (with ``rrd``: ``--rrd RRD`` too) from exec to exit
    (wall), as the console script runs it (``python -m youbot_logs.cli``: the collector paused
    for the start-up, the fast exit), and that process's own peak memory (``os.wait4``)."""
    extra = [] if rrd is None else ["--rrd", str(rrd), "--force"]
    argv = [sys.executable, "-m", "youbot_logs.cli", "replay", str(log), "--json", *extra]
    with tempfile.TemporaryFile("w+") as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=err, text=True)
        assert proc.stdout is not None
        stdout = proc.stdout.read()
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        assert proc.returncode == 0, err.read()
    summary = json.loads(stdout)
    assert summary["cells_changed_max"] == 0, summary
    return {"wall_s": wall, "scans": float(summary["scans"]), "peak_bytes": usage.ru_maxrss * 1024}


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
    ap.add_argument("--repeats", type=int, default=3, help="rounds of every mode (median)")
    args = ap.parse_args()
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as d:
        for duration in (args.short, args.long):
            log = Path(d) / f"s{duration:.0f}.mcap"
            record(log, duration)
            # Every mode once per round, the rounds one after the other: a drift of the host's
            # speed reaches every mode alike, and each row is a mode's median round.
            runs: dict[str, list[dict[str, float]]] = {mode: [] for mode in MODES}
            for _ in range(args.repeats):
                for mode in MODES:
                    runs[mode].append(child(mode, log, Path(d) / f"s{duration:.0f}.rrd"))
            for mode in MODES:
                walls = [r["wall_s"] for r in runs[mode]]
                r = dict(runs[mode][0])
                r["wall_s"] = statistics.median(walls)
                r["peak_bytes"] = max(x["peak_bytes"] for x in runs[mode])
                rows.append(
                    {
                        "log_s": duration,
                        "mode": mode,
                        "log_bytes": log.stat().st_size,
                        **r,
                        "wall_s_runs": walls,
                        "scans_per_s": r["scans"] / r["wall_s"],
                    }
                )
    by = {(r["log_s"], r["mode"]): r for r in rows}
    t = Table(title="replay (decode included)")
    for col in ("log", "mode", "scans", "wall s", "scans/s", "rate / read-only", "peak MB"):
        t.add_column(col, justify="right")
    names = {
        "read": "read only (baseline)",
        "replay": "replay",
        "cell": "replay per_cell",
        "rrd": "replay + .rrd",
        "fine": "replay 20 cells/m",
        "cli": "replay --json (process)",
        "cli_rrd": "replay --rrd (process)",
    }
    for row in rows:
        # Each round's rate over the same round's read-only rate (measured a few seconds
        # apart, so a slow spell of the host meets both), the row's figure their median.
        base = by[(row["log_s"], "read")]
        rates = [row["scans"] / w for w in row["wall_s_runs"]]
        base_rates = [base["scans"] / w for w in base["wall_s_runs"]]
        row["rate_over_read_runs"] = [a / b for a, b in zip(rates, base_rates, strict=True)]
        row["rate_over_read"] = statistics.median(row["rate_over_read_runs"])
        t.add_row(
            f"{row['log_s']:.0f} s",
            names[str(row["mode"])],
            f"{row['scans']:,.0f}",
            f"{row['wall_s']:.2f}",
            f"{row['scans_per_s']:,.0f}",
            f"{row['rate_over_read']:.2f}",
            f"{float(row['peak_bytes']) / 1e6:.0f}",
        )
    console = Console(width=100)
    console.print(t)
    speed = float(by[(args.short, "replay")]["scans_per_s"])
    speed_cell = float(by[(args.short, "cell")]["scans_per_s"])
    modes = ("replay", "cell", "rrd", "fine")
    mem_ratio = {
        mode: float(by[(args.long, mode)]["peak_bytes"])
        / float(by[(args.short, mode)]["peak_bytes"])
        for mode in modes
    }
    time_ratio = {
        mode: float(by[(args.long, mode)]["wall_s"]) / float(by[(args.short, mode)]["wall_s"])
        for mode in modes
    }
    scans_ratio = float(by[(args.long, "replay")]["scans"]) / float(
        by[(args.short, "replay")]["scans"]
    )
    rate_ratio = {
        mode: min(float(by[(d, mode)]["rate_over_read"]) for d in (args.short, args.long))
        for mode in TARGET_RATE_RATIO
    }
    cli_speed = float(by[(args.long, "cli")]["scans_per_s"])
    cli_rrd_speed = float(by[(args.long, "cli_rrd")]["scans_per_s"])

    def verdict(ok: bool) -> str:
        return "met" if ok else "NOT met"

    console.print(
        f"scans/s without .rrd: {speed:,.0f} (target >= {TARGET_SCANS_PER_S:,.0f}: "
        f"{verdict(speed >= TARGET_SCANS_PER_S)}), with a changed parameter "
        f"(mapping.update=per_cell: every map and plan differs) {speed_cell:,.0f} "
        f"({verdict(speed_cell >= TARGET_SCANS_PER_S)})"
    )
    console.print(
        "rate / read-only (the lower of the two logs): "
        + ", ".join(
            f"{m} {rate_ratio[m]:.2f} (>= {TARGET_RATE_RATIO[m]}: "
            f"{verdict(rate_ratio[m] >= TARGET_RATE_RATIO[m])})"
            for m in TARGET_RATE_RATIO
        )
    )
    console.print(
        f"replay --json whole process, {args.long:.0f} s log: {cli_speed:,.0f} scans/s "
        f"(>= {TARGET_CLI_SCANS_PER_S:,.0f}: {verdict(cli_speed >= TARGET_CLI_SCANS_PER_S)}); "
        f"with --rrd {cli_rrd_speed:,.0f} (>= {TARGET_CLI_RRD_SCANS_PER_S:,.0f}: "
        f"{verdict(cli_rrd_speed >= TARGET_CLI_RRD_SCANS_PER_S)})"
    )
    console.print(
        f"long/short ({scans_ratio:.2f}x the scans): time "
        + ", ".join(f"{m} {time_ratio[m]:.2f}x" for m in modes)
        + "; peak memory "
        + ", ".join(f"{m} {mem_ratio[m]:.2f}" for m in modes)
        + f" (target <= {TARGET_MEMORY_RATIO})"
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
                "rate_over_read_only": rate_ratio,
                "cli_scans_per_s_long": cli_speed,
                "cli_rrd_scans_per_s_long": cli_rrd_speed,
                "time_ratio_long_over_short": time_ratio,
                "scans_ratio_long_over_short": scans_ratio,
                "peak_memory_ratio_long_over_short": mem_ratio,
                "targets": {
                    "scans_per_s": TARGET_SCANS_PER_S,
                    "memory_ratio": TARGET_MEMORY_RATIO,
                    "rate_over_read_only": TARGET_RATE_RATIO,
                    "cli_scans_per_s": TARGET_CLI_SCANS_PER_S,
                    "cli_rrd_scans_per_s": TARGET_CLI_RRD_SCANS_PER_S,
                },
            },
            indent=2,
        )
        + "\n"
    )


if __name__ == "__main__":
    main()
