"""Run one benchmark and keep its result in the history: ``python bench/run.py NAME [ARGS...]``.

Runs ``bench/NAME.py ARGS...`` as it runs alone (it prints its table and writes
``bench/results/NAME.json``), then copies that JSON into
``bench/results/history/<date>_<commit>_NAME.json`` with what makes a figure comparable: the
command, the UTC date, the commit (and whether the tree had uncommitted changes), the CPU model,
the number of CPUs and the load average when the run started. ``docs/benchmarks.md`` quotes the
latest figure of each benchmark; the history files are every run kept.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"


def _git(*args: str) -> str:
    out = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=False)
    return out.stdout.strip()


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what ``platform`` knows of it."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def main(argv: list[str]) -> int:
    if not argv or not (ROOT / "bench" / f"{argv[0]}.py").is_file():
        names = sorted(p.stem for p in (ROOT / "bench").glob("*.py") if p.stem != "run")
        print(f"usage: python bench/run.py NAME [ARGS...]; NAME one of {', '.join(names)}")
        return 2
    name, args = argv[0], argv[1:]
    started = dt.datetime.now(dt.UTC)
    meta = {
        "benchmark": name,
        "command": " ".join(["python", f"bench/{name}.py", *args]),
        "date": started.strftime("%Y-%m-%dT%H:%M:%SZ"),
        "commit": _git("rev-parse", "--short=12", "HEAD"),
        "dirty": bool(_git("status", "--porcelain", "--untracked-files=no")),
        "machine": {
            "cpu": cpu_model(),
            "cpus": os.cpu_count(),
            "arch": platform.machine(),
            "python": platform.python_version(),
            "load_at_start": list(os.getloadavg()),
        },
    }
    rc = subprocess.call([sys.executable, str(ROOT / "bench" / f"{name}.py"), *args], cwd=ROOT)
    if rc != 0:
        return rc
    latest = RESULTS / f"{name}.json"
    if not latest.is_file():
        print(f"bench/{name}.py wrote no {latest.relative_to(ROOT)}", file=sys.stderr)
        return 1
    meta["result"] = json.loads(latest.read_text(encoding="utf-8"))
    history = RESULTS / "history"
    history.mkdir(parents=True, exist_ok=True)
    out = history / f"{started:%Y-%m-%d}_{meta['commit']}_{name}.json"
    out.write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"kept {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
