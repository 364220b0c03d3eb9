"""Benchmark: ``youbot-logs branch`` near the end of a long log, as a whole process.

Issue 29: ``branch LOG --at 1100 --duration 10`` on the 1,200 s log takes <= 2 s, or <= 3x the
time of ``record --duration 10`` (the named baseline, timed in the same run, alternately). The
log is recorded first (house, seed stack, seed 0, ``--log-duration`` s) unless ``--log`` names
one. The branch has no change, so its messages from T on must be the parent's: the bench checks
that too (``identical``).

Both commands run as processes with Python's bytecode cache on (``PYTHONPYCACHEPREFIX`` a
temporary folder filled by unmeasured runs), as for an installed package. ``--repeats N`` times
each N times, alternately, and keeps the fastest (a busy machine's figures scatter).

Run: ``python bench/branch.py`` (``--log PATH``, ``--log-duration S``, ``--at T``, ``--after S``,
``--repeats N``, ``--out PATH``; default ``bench/results/branch.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from youbot_logs.config import Config
from youbot_logs.log.reader import LogReader
from youbot_logs.log.topics import CONFIG_TOPIC, SCENE_TOPIC
from youbot_logs.recorder.session import Session
from youbot_logs.sim import load_scene

TARGET_S = 2.0
TARGET_RATIO = 3.0


def cli(args: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "youbot_logs.cli", *args, "--quiet", "--force"],
        check=True,
        capture_output=True,
        env=env,
    )
    return time.perf_counter() - t0


def same_from(parent: Path, child: Path, t_ns: int, end_ns: int) -> bool:
    """Whether the messages of ``child`` in ``[t_ns, end_ns)`` (the branch ends at ``end_ns``)
    are ``parent``'s, byte for byte (but the configuration and scene)."""

    def tail(p: Path) -> list[tuple[str, int, bytes]]:
        with LogReader(p) as r:
            return [
                (m.topic, m.log_time_ns, bytes(m.data))
                for m in r.iter_raw(since_ns=t_ns)
                if t_ns <= m.log_time_ns < end_ns and m.topic not in (CONFIG_TOPIC, SCENE_TOPIC)
            ]

    return sorted(tail(parent)) == sorted(tail(child))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", default=None, help="a recording to branch (default: record one)")
    ap.add_argument("--log-duration", type=float, default=1200.0)
    ap.add_argument("--at", type=float, default=None, help="branch point (default: end - 100 s)")
    ap.add_argument("--after", type=float, default=10.0, help="sim seconds after T (10)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="bench/results/branch.json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if args.log:
            log = Path(args.log)
            with LogReader(log) as r:
                log_s = r.summary.duration_s
        else:
            log = tmp / "long.mcap"
            t0 = time.perf_counter()
            log_s = (
                Session(load_scene("house"), Config(), log, duration=args.log_duration)
                .run()
                .sim_time
            )
            Console().print(f"recorded {log_s:.0f} s in {time.perf_counter() - t0:.0f} s")
        at = args.at if args.at is not None else log_s - 100.0
        env = dict(os.environ)
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(tmp / "pyc")
        out = tmp / "branch.mcap"
        rec = tmp / "rec.mcap"
        branch_args = ["branch", str(log), "--at", repr(at), "--duration", repr(args.after)]
        record_args = ["record", "-o", str(rec), "--duration", repr(args.after)]
        cli([*branch_args, "-o", str(out)], env)  # fills the bytecode cache
        cli(record_args, env)
        b_walls: list[float] = []
        r_walls: list[float] = []
        for _ in range(max(1, args.repeats)):
            b_walls.append(cli([*branch_args, "-o", str(out)], env))
            r_walls.append(cli(record_args, env))
        dt = Config().sim.dt
        t_ns = round(at / dt) * round(dt * 1e9)
        identical = same_from(log, out, t_ns, t_ns + round(args.after * 1e9))
        size = log.stat().st_size
    b, r = min(b_walls), min(r_walls)
    met = b <= TARGET_S or b <= TARGET_RATIO * r
    result = {
        "log_s": log_s,
        "log_bytes": size,
        "at_s": at,
        "after_s": args.after,
        "branch_wall_s": b,
        "record_wall_s": r,
        "ratio_branch_over_record": b / r,
        "branch_walls_s": b_walls,
        "record_walls_s": r_walls,
        "identical_after_t": identical,
        "target": f"<= {TARGET_S} s or <= {TARGET_RATIO}x record --duration {args.after:g}",
        "meets_target": met,
        "load_average": list(os.getloadavg()),
    }
    t = Table(title=f"branch --at {at:g} --duration {args.after:g} on a {log_s:.0f} s log")
    for col in ("process", "wall s (fastest)", "vs record"):
        t.add_column(col, justify="right")
    t.add_row(f"youbot-logs branch --at {at:g}", f"{b:.2f}", f"{b / r:.2f}x")
    t.add_row(f"youbot-logs record --duration {args.after:g}", f"{r:.2f}", "1.00x")
    Console().print(t)
    Console().print(
        f"target {result['target']}: {'met' if met else 'NOT met'}; continuation identical to "
        f"the parent: {identical}"
    )
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
