"""Start-up: a command imports only what it uses (issue 15; bench/startup.py times it)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from conftest import REFERENCE_LOG

ROOT = Path(__file__).resolve().parents[1]

_PROBE = r"""
import contextlib, io, json, sys
from youbot_logs.cli import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    rc = main(sys.argv[1:])
heavy = ("rerun", "pandas", "pyarrow", "matplotlib", "ray", "pybullet")
heavy = [m for m in heavy if m in sys.modules]
print(json.dumps({"rc": rc, "heavy": heavy}))
"""


def _loaded(*argv: str) -> list[str]:
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, cwd=ROOT, check=True
    )
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["rc"] == 0, proc.stderr
    heavy: list[str] = result["heavy"]
    return heavy


def test_replay_json_loads_neither_rerun_nor_pandas() -> None:
    assert _loaded("replay", str(REFERENCE_LOG), "--json") == []


def test_info_loads_no_heavy_module() -> None:
    assert _loaded("info", str(REFERENCE_LOG), "--json") == []


def test_help_loads_no_heavy_module() -> None:
    assert _loaded("config") == []
