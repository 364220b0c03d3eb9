"""Benchmark: one replay campaign run sequentially, on Ray with 1 worker and with 2 workers.

The campaign: ``--logs`` recordings of the house (seeds 0, 1, ...; ``--duration`` sim seconds
each, recorded once into ``bench/results/campaign_logs/``) × a 3-point grid
(``mapping.p_free=0.3,0.35,0.4``). Baseline: the same runs one after the other in this process
(:func:`youbot_logs.replay.campaign.replay_task` in a loop, no Ray), after one warm-up run so that
neither side pays numba's cache loading in this process. Reported: Ray's own overhead (1 worker
vs sequential, start-up of the runtime and its workers included), and the speed-up of 2 workers
over 1.

Run: ``python bench/campaign.py`` (``--logs N``, ``--duration S``, ``--out PATH``). Prints a
table, writes JSON (default ``bench/results/campaign.json``). Targets: speed-up >= 1.8x on 2
cores, Ray's overhead <= 10 % of the sequential time.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# Run as a script, this folder is first on sys.path and its replay.py would shadow the
# project's replay package (which the campaign's runs import): take it off.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from youbot_logs.replay import campaign as cmp  # noqa: E402

GRID = ("mapping.p_free", ("0.3", "0.35", "0.4"))


def _logs(n: int, duration: float, folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for seed in range(n):
        p = folder / f"house_s{seed}_{int(duration)}s.mcap"
        if not p.exists():
            subprocess.run(
                [sys.executable, "-m", "youbot_logs.cli", "record", "-o", str(p), "--seed",
                 str(seed), "--duration", str(duration), "--quiet"],
                check=True,
                stdout=subprocess.DEVNULL,
            )  # fmt: skip
        out.append(p)
    return out


def _campaign(logs: list[Path]) -> cmp.ReplayCampaign:
    return cmp.ReplayCampaign(tuple(str(p) for p in logs), (GRID,))


def _sequential(logs: list[Path]) -> float:
    runs = _campaign(logs).runs()
    with tempfile.TemporaryDirectory() as warm:
        cmp.replay_task(0, runs[0], warm)  # this process loads its kernels once, as a worker does
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        for k, run in enumerate(runs):
            res = cmp.replay_task(k, run, d)
            assert res.row is not None, res.error
        return time.perf_counter() - t0


def _ray(logs: list[Path], jobs: int) -> float:
    runs = _campaign(logs).runs()
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        out = cmp.run_tasks(
            cmp.replay_task, [(k, r, d) for k, r in enumerate(runs)], jobs=jobs, backend="ray"
        )
        wall = time.perf_counter() - t0
    assert not out.errors and len(out.finished) == len(runs), out.errors
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=4)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default="bench/results/campaign.json")
    args = ap.parse_args()
    logs = _logs(args.logs, args.duration, Path("bench/results/campaign_logs"))
    runs = len(_campaign(logs).runs())
    seq = min(_sequential(logs) for _ in range(args.repeats))
    ray1 = min(_ray(logs, 1) for _ in range(args.repeats))
    ray2 = min(_ray(logs, 2) for _ in range(args.repeats))
    overhead = (ray1 - seq) / seq
    speedup = ray1 / ray2
    table = Table(title=f"replay campaign: {args.logs} logs x 3 grid points = {runs} runs")
    for col in ("run", "wall s", "runs/s", "vs sequential"):
        table.add_column(col, justify="right")
    for name, wall in (
        ("sequential (baseline)", seq),
        ("Ray, 1 worker", ray1),
        ("Ray, 2 workers", ray2),
    ):
        table.add_row(name, f"{wall:.2f}", f"{runs / wall:.2f}", f"{seq / wall:.2f}x")
    console = Console(width=80)
    console.print(table)
    console.print(
        f"Ray overhead (1 worker vs sequential): {100 * overhead:+.1f} % (target <= 10 %); "
        f"speed-up 2 workers vs 1: {speedup:.2f}x (target >= 1.8x) on {os.cpu_count()} cores"
    )
    result = {
        "runs": runs,
        "logs": args.logs,
        "duration_s": args.duration,
        "sequential_s": seq,
        "ray_1_worker_s": ray1,
        "ray_2_workers_s": ray2,
        "ray_overhead": overhead,
        "speedup_2_vs_1": speedup,
        "cpus": os.cpu_count(),
        "machine": platform.machine(),
        "python": platform.python_version(),
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    console.print(f"wrote {out}")


if __name__ == "__main__":
    main()
