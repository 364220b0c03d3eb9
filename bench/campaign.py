"""Benchmark: one replay campaign run sequentially, on Ray with 1 worker and with 2 workers.

The campaign: ``--logs`` recordings of the house (seeds 0, 1, ...; ``--duration`` sim seconds
each, default 1,200, recorded once into ``bench/results/campaign_logs/``) x a 6-point grid
(``mapping.p_free=0.3,0.32,0.35,0.38,0.4,0.45``; ``--points K`` takes the first K). Two kinds
of rows:

* **whole commands**, what a user waits for: ``youbot-logs campaign replay ... --backend local
  --jobs 1`` (the baseline: the runs one after the other in one fresh process, no Ray) against
  ``--backend ray --jobs 1`` and ``--jobs 2``, each a fresh process from start to exit. Ray's
  overhead is ray-1 over local-1 (the runtime's start and stop, scheduling, a worker process
  loading our code); the speed-up is ray-1 over ray-2.
* **in process** (with ``--in-process``): :func:`youbot_logs.replay.campaign.replay_task` in a
  loop after one warm-up run (nothing but the runs themselves), against
  :func:`~youbot_logs.replay.campaign.run_tasks` on Ray with 1 and 2 workers started from this
  process (which pays the runtime and a cold worker: the strictest view of Ray's cost).

The commands run in rounds (local, Ray 1, Ray 2, then again), so that the runs compared lie
minutes apart rather than a quarter of an hour: the figures are each row's best of
``--repeats`` rounds, and each round's own overhead and speed-up are printed too.
Run: ``python bench/campaign.py`` (``--logs N``, default 8, so the campaign is 48 runs;
``--duration S``; ``--points K``; ``--repeats K``, the best of K; ``--out PATH``). Ray's fixed
costs (starting and stopping its runtime, a worker loading our code: about 5 s on 2 quiet cores)
weigh less the longer the campaign; the table states them in seconds too. Each run maps on its
worker's own thread (``replay_task``'s default), so the workers' runs are the same work as the
baseline's. Prints a table, writes JSON (default ``bench/results/campaign.json``). Targets:
speed-up >= 1.8x on 2 cores, Ray's overhead <= 10 % of the sequential time.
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

GRID_KEY = "mapping.p_free"
GRID_VALUES = ("0.3", "0.32", "0.35", "0.38", "0.4", "0.45")
GRID = (GRID_KEY, GRID_VALUES)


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
            cmp.replay_task,
            [(k, r, d) for k, r in enumerate(runs)],
            jobs=jobs,
            backend="ray",
            costs=[float(Path(r.log).stat().st_size) for r in runs],  # largest first, as the CLI
        )
        wall = time.perf_counter() - t0
    assert not out.errors and len(out.finished) == len(runs), out.errors
    return wall


def _command(logs: list[Path], backend: str, jobs: int) -> float:
    """``youbot-logs campaign replay`` over ``logs`` as a whole process (seconds, start to exit)."""
    with tempfile.TemporaryDirectory() as d:
        argv = [sys.executable, "-m", "youbot_logs.cli", "campaign", "replay", *map(str, logs)]
        argv += ["--grid", f"{GRID[0]}={','.join(GRID[1])}", "-o", str(Path(d) / "c")]
        argv += ["--backend", backend, "--jobs", str(jobs), "--json"]
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=8)
    ap.add_argument("--duration", type=float, default=1200.0)
    ap.add_argument(
        "--points", type=int, default=len(GRID_VALUES), help="grid points (of p_free, <= 6)"
    )
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument(
        "--in-process",
        action="store_true",
        help="also the in-process rows (a warm loop against run_tasks on Ray; ~10 min more)",
    )
    ap.add_argument("--out", default="bench/results/campaign.json")
    args = ap.parse_args()
    global GRID
    GRID = (GRID_KEY, GRID_VALUES[: max(1, min(args.points, len(GRID_VALUES)))])
    logs = _logs(args.logs, args.duration, Path("bench/results/campaign_logs"))
    runs = len(_campaign(logs).runs())
    # Rounds of the three commands one after the other, so that each round compares runs made
    # minutes apart (this host's speed drifts by a third within half an hour): the figures are
    # each row's best, and each round's own ratios are listed too.
    rounds = []
    for _ in range(args.repeats):
        rounds.append(
            {
                "local_1": _command(logs, "local", 1),
                "ray_1": _command(logs, "ray", 1),
                "ray_2": _command(logs, "ray", 2),
            }
        )
    cmd_local = min(r["local_1"] for r in rounds)
    cmd_ray1 = min(r["ray_1"] for r in rounds)
    cmd_ray2 = min(r["ray_2"] for r in rounds)
    seq = ray1 = ray2 = float("nan")
    if args.in_process:
        seq = min(_sequential(logs) for _ in range(args.repeats))
        ray1 = min(_ray(logs, 1) for _ in range(args.repeats))
        ray2 = min(_ray(logs, 2) for _ in range(args.repeats))
    overhead = (cmd_ray1 - cmd_local) / cmd_local
    speedup = cmd_ray1 / cmd_ray2
    overhead_in_process = (ray1 - seq) / seq
    speedup_in_process = ray1 / ray2
    points = len(GRID[1])
    table = Table(title=f"replay campaign: {args.logs} logs x {points} grid points = {runs} runs")
    for col in ("run", "wall s", "runs/s", "vs baseline"):
        table.add_column(col, justify="right")
    rows = [
        ("command, local, 1 job (baseline)", cmd_local, cmd_local),
        ("command, Ray, 1 worker", cmd_ray1, cmd_local),
        ("command, Ray, 2 workers", cmd_ray2, cmd_local),
    ]
    if args.in_process:
        rows += [
            ("in process, warm loop (baseline)", seq, seq),
            ("in process, Ray, 1 worker", ray1, seq),
            ("in process, Ray, 2 workers", ray2, seq),
        ]
    for name, wall, base in rows:
        table.add_row(name, f"{wall:.2f}", f"{runs / wall:.2f}", f"{base / wall:.2f}x")
    console = Console(width=80)
    console.print(table)
    console.print(
        f"whole commands: Ray overhead (1 worker vs local) {100 * overhead:+.1f} % "
        f"({cmd_ray1 - cmd_local:+.1f} s; target <= 10 %); speed-up 2 workers vs 1: "
        f"{speedup:.2f}x (target >= 1.8x) on {os.cpu_count()} cores"
    )
    for k, r in enumerate(rounds):
        console.print(
            f"round {k + 1}: local {r['local_1']:.1f} s, Ray 1 {r['ray_1']:.1f} s, Ray 2 "
            f"{r['ray_2']:.1f} s: overhead {100 * (r['ray_1'] / r['local_1'] - 1):+.1f} %, "
            f"speed-up {r['ray_1'] / r['ray_2']:.2f}x"
        )
    if args.in_process:
        console.print(
            f"in process: Ray 1 worker vs a warm loop {100 * overhead_in_process:+.1f} %; 2 vs 1 "
            f"workers {speedup_in_process:.2f}x"
        )
    result = {
        "runs": runs,
        "logs": args.logs,
        "grid": {GRID[0]: list(GRID[1])},
        "ray_overhead_s": cmd_ray1 - cmd_local,
        "duration_s": args.duration,
        "command_local_1_s": cmd_local,
        "command_ray_1_s": cmd_ray1,
        "command_ray_2_s": cmd_ray2,
        "ray_overhead": overhead,
        "speedup_2_vs_1": speedup,
        "in_process_sequential_s": seq,
        "in_process_ray_1_worker_s": ray1,
        "in_process_ray_2_workers_s": ray2,
        "in_process_ray_overhead": overhead_in_process,
        "in_process_speedup_2_vs_1": speedup_in_process,
        "rounds": rounds,
        "cpus": os.cpu_count(),
        "machine": platform.machine(),
        "python": platform.python_version(),
    }
    if not args.in_process:
        for k in [k for k in result if k.startswith("in_process")]:
            result[k] = None
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    console.print(f"wrote {out}")


if __name__ == "__main__":
    main()
