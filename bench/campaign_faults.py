"""Benchmark: a replay campaign on a real two-node local Ray cluster, with one node killed.

The cluster: ``ray start --head`` plus a second ``ray start --address``, one CPU each, both on
this machine, on free ports of their own (see ``tests/ray_cluster.py``; ended by their process
groups, never by ``ray stop``, which would end every Ray process of the machine). The campaign:
``--logs`` house recordings (``--duration`` sim seconds each, recorded once into
``bench/results/campaign_faults_logs/``) x a 6-point grid of ``mapping.p_free``, as
``youbot-logs campaign replay --address ... --json`` in a fresh process, timed start to exit:

1. **baseline**: the campaign on the intact cluster, into its own folder.
2. **raylet killed**: the campaign into a new folder; once its first run finished and a worker
   of the second node is seen running a run (Ray titles it ``ray::replay_task``),
   ``--kill-after`` s later, SIGKILL to the second node's raylet. Then the same command again
   (it must finish whatever the first did not, and skip every run it finished).
3. **node killed**: a fresh second node joins; the same, but SIGKILL to the raylet and then to
   every other process of that node, its workers too (a machine that is gone). Again twice.

Every faulted campaign's ``replays.parquet`` must equal the baseline's and (unless
``--no-single``) the rows of single replays (:func:`replay_task` of each log and grid point in
this process, one after the other). Counted for each command: exit code, runs finished /
skipped / started again, nodes reported lost, the lines it printed (stdout and stderr; no
terminal, so no progress bar), and among them the lines of Ray's own output (``(raylet)``,
``[state-dump]``, ``Raylet is terminated``, ...; target 0: they go to ``DIR/ray.log``).
Prints a table and each faulted command's lines, writes JSON (default
``bench/results/campaign_faults.json``). Run: ``python bench/campaign_faults.py``
(``--logs N`` default 3, ``--duration S`` default 60, ``--kill-after S`` default 0,
``--out PATH``). A SIGKILLed raylet alone loses no run when its workers were mid-run: they
finish and hand their results to the driver directly, and die after; the node's loss is
noticed by the head only after its health checks fail (tens of seconds).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

# Run as a script, this folder is first on sys.path and its replay.py would shadow the
# project's replay package: take it off. The cluster helper lives with the tests.
HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.path.insert(0, str(ROOT / "tests"))

import pandas as pd  # noqa: E402
from ray_cluster import LocalRayCluster, Node  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from youbot_logs.replay import campaign as cmp  # noqa: E402

GRID = ("mapping.p_free", ("0.3", "0.32", "0.35", "0.38", "0.4", "0.45"))
RAY_NOISE = ("(raylet)", "[state-dump]", "Raylet is terminated", "(pid=", "rpc_client.h")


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


def _argv(logs: list[Path], out: Path, address: str) -> list[str]:
    return [
        sys.executable, "-m", "youbot_logs.cli", "campaign", "replay", *map(str, logs),
        "--grid", f"{GRID[0]}={','.join(GRID[1])}", "-o", str(out), "--address", address,
        "--json",
    ]  # fmt: skip


def _finished_runs(out: Path) -> int:
    return len(list((out / cmp.RUNS_DIR).glob("*/*.json")))


def _busy(node: Node) -> bool:
    """Whether a worker of ``node`` is running a run now (Ray titles it ``ray::replay_task``)."""
    return any(_title(pid).startswith("ray::replay_task") for pid in node.descendants())


def _title(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@dataclass(frozen=True)
class Run:
    """One command: wall seconds, exit code, the lines it printed, its ``--json`` outcome."""

    wall_s: float
    rc: int
    lines: list[str]
    summary: dict[str, Any]
    killed_at_s: float
    out: Path

    @property
    def ray_lines(self) -> list[str]:
        """The lines of Ray's own output among them (target: none)."""
        return [ln for ln in self.lines if any(m in ln for m in RAY_NOISE)]

    def row(self, name: str) -> tuple[str, ...]:
        s = self.summary
        return (
            name,
            f"{self.wall_s:.1f}",
            str(self.rc),
            f"{s['finished']}/{s['runs']} ({s['skipped']} skipped)",
            str(len(s["retried"])),
            str(len(s["lost_nodes"])),
            str(len(self.lines)),
            str(len(self.ray_lines)),
        )

    def json(self) -> dict[str, Any]:
        log = self.out / cmp.RAY_LOG
        return {
            "wall_s": self.wall_s,
            "exit": self.rc,
            "killed_at_s": None if math.isnan(self.killed_at_s) else self.killed_at_s,
            "finished": self.summary["finished"],
            "skipped": self.summary["skipped"],
            "retried": self.summary["retried"],
            "failed": self.summary["failed"],
            "lost_nodes": self.summary["lost_nodes"],
            "terminal_lines": len(self.lines),
            "ray_lines_on_terminal": len(self.ray_lines),
            "terminal": self.lines,
            "ray_log_bytes": log.stat().st_size if log.exists() else 0,
        }


def _run(argv: list[str], kill: tuple[Node, float, str] | None = None) -> Run:
    """The command as a process: wall seconds, exit code, its lines, its JSON. ``kill``:
    (node, delay, what): once the campaign's first run finished and a worker of ``node`` is
    seen running a run, ``delay`` s later, SIGKILL to that node's raylet (``what`` = raylet),
    or to the raylet and then every other process of the node, its workers too (``node``)."""
    out = Path(argv[argv.index("-o") + 1])
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    killed_at = math.nan
    if kill is not None:
        node, delay, what = kill
        raylet = node.raylet()
        while proc.poll() is None and (_finished_runs(out) < 1 or not _busy(node)):
            time.sleep(0.05)
        time.sleep(delay)
        if proc.poll() is None:
            victims = node.descendants() if what == "node" else []
            os.kill(raylet, signal.SIGKILL)
            for pid in victims:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            killed_at = time.perf_counter() - t0
    stdout, stderr = proc.communicate(timeout=1800)
    wall = time.perf_counter() - t0
    lines = stdout.decode().splitlines() + stderr.decode().splitlines()
    summary = json.loads(stdout.decode().strip().splitlines()[-1])
    return Run(wall, proc.returncode, lines, summary, killed_at, out)


def _nowhere(log: Path, listening: bool) -> dict[str, Any]:
    """``--address`` to a port where nothing listens (``listening`` False), or where something
    accepts connections but is not Ray: seconds to the exit, exit code, lines printed."""
    with socket.socket() as s:
        s.bind(("0.0.0.0", 0))
        port = s.getsockname()[1]
        if listening:
            s.listen(64)
        else:
            s.close()
        with tempfile.TemporaryDirectory() as d:
            argv = [sys.executable, "-m", "youbot_logs.cli", "campaign", "replay", str(log)]
            argv += ["-o", str(Path(d) / "c"), "--address", f"127.0.0.1:{port}"]
            t0 = time.perf_counter()
            res = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, timeout=300)
            wall = time.perf_counter() - t0
            left = (Path(d) / "c").exists()
    lines = (res.stdout + res.stderr).splitlines()
    return {"wall_s": wall, "exit": res.returncode, "lines": lines, "dir_left": left}


def _single_rows(logs: list[Path]) -> pd.DataFrame:
    """Every run of the campaign as a single replay would do it, one after the other."""
    runs = cmp.ReplayCampaign(tuple(str(p) for p in logs), (GRID,)).runs()
    with tempfile.TemporaryDirectory() as d:
        rows = []
        for k, run in enumerate(runs):
            res = cmp.replay_task(k, run, d)
            assert res.row is not None, res.error
            rows.append(res.row)
        cmp.write_table(pd.DataFrame(rows), Path(d) / "single.parquet")  # as the campaign's
        return pd.read_parquet(Path(d) / "single.parquet")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=3)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--kill-after", type=float, default=0.0)
    ap.add_argument("--no-single", action="store_true", help="skip the single-replay check")
    ap.add_argument("--out", default="bench/results/campaign_faults.json")
    args = ap.parse_args()
    logs = _logs(args.logs, args.duration, ROOT / "bench" / "results" / "campaign_faults_logs")
    n_runs = len(logs) * len(GRID[1])
    work = Path(tempfile.mkdtemp(prefix="campaign-faults-"))
    (work / "cluster").mkdir()
    cluster = LocalRayCluster(temp=work / "cluster")
    runs: dict[str, Run] = {}
    try:
        t0 = time.perf_counter()
        cluster.start(workers=1)
        cluster_start = time.perf_counter() - t0
        runs["baseline (intact)"] = _run(_argv(logs, work / "baseline", cluster.address))
        for what in ("raylet", "node"):
            if what == "node":
                cluster.add_node()  # the raylet's node is gone: a fresh second node
            argv = _argv(logs, work / f"{what}-killed", cluster.address)
            runs[f"{what} killed"] = _run(argv, (cluster.nodes[-1], args.kill_after, what))
            runs[f"{what} killed, again"] = _run(argv)
    finally:
        cluster.stop()
    nowhere = {"refused": _nowhere(logs[0], False), "not Ray": _nowhere(logs[0], True)}
    base_rows = pd.read_parquet(work / "baseline" / cmp.REPLAYS_TABLE)
    single = None if args.no_single else _single_rows(logs)
    for what in ("raylet", "node"):
        rows = pd.read_parquet(work / f"{what}-killed" / cmp.REPLAYS_TABLE)
        pd.testing.assert_frame_equal(rows, base_rows)
        if single is not None:
            pd.testing.assert_frame_equal(rows, single)
    table = Table(title=f"replay campaign, {n_runs} runs, two-node local Ray cluster")
    cols = ("run", "wall s", "exit", "finished", "retried", "lost nodes", "lines", "Ray lines")
    for col in cols:
        table.add_column(col, justify="right")
    for name, r in runs.items():
        table.add_row(*r.row(name))
    console = Console(width=110)
    console.print(table)
    base = runs["baseline (intact)"]
    console.print(
        f"cluster start {cluster_start:.1f} s; every table equal to the baseline's"
        f"{' and to single replays' if single is not None else ''}"
    )
    for what in ("raylet", "node"):
        r = runs[f"{what} killed"]
        console.print(
            f"{what} killed {r.killed_at_s:.1f} s in: {r.wall_s:.1f} s, "
            f"{r.wall_s / base.wall_s:.2f}x the baseline; its terminal ({len(r.lines)} lines):"
        )
        for ln in r.lines:
            console.print(f"  {ln}", markup=False, highlight=False, soft_wrap=True)
    for name, nw in nowhere.items():
        where = "where nothing listens" if name == "refused" else "that is not Ray"
        console.print(
            f"--address to a port {where}: exit {nw['exit']} after {nw['wall_s']:.1f} s, "
            f"{len(nw['lines'])} line(s), folder {'left' if nw['dir_left'] else 'not left'}: "
            f"{' | '.join(nw['lines'])}"
        )
    result = {
        "address_to_nowhere": nowhere,
        "runs": n_runs,
        "logs": args.logs,
        "duration_s": args.duration,
        "grid": {GRID[0]: list(GRID[1])},
        "cluster_start_s": cluster_start,
        "commands": {name: r.json() for name, r in runs.items()},
        "rows_equal_baseline": True,
        "rows_equal_single_replays": single is not None,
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
