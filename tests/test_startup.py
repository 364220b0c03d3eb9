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
compiled = [m for m in ("numba", "scipy", "scipy.ndimage", "scipy.linalg") if m in sys.modules]
print(json.dumps({"rc": rc, "heavy": heavy, "compiled": compiled}))
"""


def _loaded(*argv: str) -> list[str]:
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, cwd=ROOT, check=True
    )
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["rc"] == 0, proc.stderr
    heavy: list[str] = result["heavy"]
    return heavy


def _compiled(*argv: str) -> list[str]:
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, cwd=ROOT, check=True
    )
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["rc"] == 0, proc.stderr
    compiled: list[str] = result["compiled"]
    return compiled


def test_info_and_config_load_neither_numba_nor_scipy() -> None:
    assert _compiled("info", str(REFERENCE_LOG), "--json") == []
    assert _compiled("config") == []


def test_replay_json_loads_numba_but_no_scipy_module() -> None:
    # The mapping kernel needs numba (whose import checks scipy's version: the bare package);
    # neither scipy.ndimage nor scipy.linalg (numba's BLAS probe, youbot_logs._numba_init).
    loaded = _compiled("replay", str(REFERENCE_LOG), "--json")
    assert "numba" in loaded
    assert "scipy.ndimage" not in loaded and "scipy.linalg" not in loaded


def test_replay_json_loads_neither_rerun_nor_pandas() -> None:
    assert _loaded("replay", str(REFERENCE_LOG), "--json") == []


def test_info_loads_no_heavy_module() -> None:
    assert _loaded("info", str(REFERENCE_LOG), "--json") == []


def test_help_loads_no_heavy_module() -> None:
    assert _loaded("config") == []
