"""Benchmark: what a user waits for on short commands, whole processes from exec to exit.

Times ``youbot-logs --help``, ``info`` and ``replay --json`` on the 10 s reference log
(tests/data), and ``record --duration 1``, each as a fresh process, against two baselines in
the same run: ``python -c pass`` and ``python -c "import numpy"``. Also reports each command's
peak memory. Median of ``--repeats`` runs (after one unmeasured run that fills numba's cache).

Python's bytecode cache is on for the measured processes (``PYTHONDONTWRITEBYTECODE`` unset,
``PYTHONPYCACHEPREFIX`` a temporary folder filled by the unmeasured run), as for an installed
package whose ``.pyc`` files pip wrote: without it every start re-compiles some 50 modules of
the package (about 0.2 s). ``--no-bytecode`` measures that case instead.

Run: ``python bench/startup.py`` (``--repeats N``, ``--out PATH``). Prints a table, writes JSON
(default ``bench/results/startup.json``). Targets: ``replay --json`` on a 10 s log
<= 1.0 s and <= 15x ``import numpy``; ``info`` <= 0.5 s.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "house_seed0_10s.mcap"

_WRAP = r"""
import resource, sys
argv = sys.argv[1:]
code = 0
try:
    if argv[0] == "-c":
        exec(compile(argv[1], "<bench>", "exec"), {})
    else:
        from youbot_logs.cli import main
        code = main(argv[1:])
except SystemExit as exc:
    code = exc.code or 0
sys.stderr.write("\nBENCH %d\n" % (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024))
sys.exit(code)
"""


def _commands(tmp: Path) -> list[tuple[str, list[str], bool]]:
    """(name, argv after the interpreter, is_baseline)."""
    rec = tmp / "one.mcap"
    cli = ["-m", "youbot_logs.cli"]
    record = [*cli, "record", "-o", str(rec), "--duration", "1", "--quiet", "--force"]
    return [
        ("python -c pass", ["-c", "pass"], True),
        ("import numpy", ["-c", "import numpy"], True),
        ("youbot-logs --help", [*cli, "--help"], False),
        ("info (10 s log)", [*cli, "info", str(REFERENCE)], False),
        ("replay --json (10 s log)", [*cli, "replay", str(REFERENCE), "--json"], False),
        ("record --duration 1", record, False),
    ]


_ENV: dict[str, str] = dict(os.environ)


def _time(argv: list[str]) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, *argv], capture_output=True, text=True, cwd=ROOT, env=_ENV
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed: {proc.stderr[-500:]}")
    return wall


def _peak(argv: list[str]) -> int:
    """Peak resident memory (bytes) of the same command, run under a small wrapper."""
    spec = argv if argv[0] == "-c" else ["cli", *argv[2:]]
    proc = subprocess.run(
        [sys.executable, "-c", _WRAP, *spec], capture_output=True, text=True, cwd=ROOT, env=_ENV
    )
    for line in proc.stderr.splitlines():
        if line.startswith("BENCH "):
            return int(line.split()[1])
    return 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default="bench/results/startup.json")
    ap.add_argument(
        "--no-bytecode", action="store_true", help="no .pyc cache (PYTHONDONTWRITEBYTECODE=1)"
    )
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as d, tempfile.TemporaryDirectory() as pyc:
        if args.no_bytecode:
            _ENV["PYTHONDONTWRITEBYTECODE"] = "1"
        else:
            _ENV.pop("PYTHONDONTWRITEBYTECODE", None)
            _ENV["PYTHONPYCACHEPREFIX"] = pyc
        for name, argv, baseline in _commands(Path(d)):
            _time(argv)  # unmeasured: fills caches (numba, the OS's file cache)
            walls = [_time(argv) for _ in range(args.repeats)]
            rows.append(
                {
                    "command": name,
                    "baseline": baseline,
                    "median_s": statistics.median(walls),
                    "min_s": min(walls),
                    "peak_mb": _peak(argv) / 1e6,
                }
            )
    numpy_s = rows[1]["median_s"]
    pyc_note = "no .pyc cache" if args.no_bytecode else ".pyc cache on"
    table = Table(title=f"start-up: whole processes, median of {args.repeats} ({pyc_note})")
    for col in ("command", "median s", "min s", "vs import numpy", "peak MB"):
        table.add_column(col, justify="left" if col == "command" else "right")
    for r in rows:
        name = r["command"] + (" (baseline)" if r["baseline"] else "")
        table.add_row(
            name,
            f"{r['median_s']:.2f}",
            f"{r['min_s']:.2f}",
            f"{r['median_s'] / numpy_s:.1f}x",
            f"{r['peak_mb']:.0f}",
        )
    console = Console(width=80)
    console.print(table)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        json.dumps(
            {
                "rows": rows,
                "bytecode_cache": not args.no_bytecode,
                "python": platform.python_version(),
                "cpus": os.cpu_count(),
            },
            indent=2,
        )
        + "\n"
    )
    console.print(f"wrote {out}")


if __name__ == "__main__":
    main()
