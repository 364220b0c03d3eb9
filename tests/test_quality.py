"""Shape of the code (docs/design.md §10): lint and types (who may import what:
tests/test_layers.py)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from installed import ROOT, build_installed


def test_core_import_pulls_no_simulator_or_viewer() -> None:
    code = (
        "import sys, youbot_logs, youbot_logs.config, youbot_logs.frames, youbot_logs.mapping, "
        "youbot_logs.planning, youbot_logs.explore, youbot_logs.control, youbot_logs.log, "
        "youbot_logs.metrics, youbot_logs.sim.scenes, youbot_logs.cli; "
        "bad = [m for m in ('pybullet', 'rerun') if m in sys.modules]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def _tool(name: str) -> list[str]:
    exe = Path(sys.executable).with_name(name)
    if exe.exists():
        return [str(exe)]
    found = shutil.which(name)
    if found is None:
        pytest.skip(f"{name} is not installed (pip install -e '.[test]')")
    return [found]


def test_ruff_check() -> None:
    subprocess.run([*_tool("ruff"), "check", "--no-cache", "."], check=True, cwd=ROOT)


def test_ruff_format() -> None:
    subprocess.run([*_tool("ruff"), "format", "--check", "--no-cache", "."], check=True, cwd=ROOT)


def test_mypy() -> None:
    """mypy strict over the installed layout (it reads packages from folders, as a wheel lays
    them out; see tests/installed.py)."""
    tree = build_installed()
    cmd = [
        sys.executable,
        "-m",
        "mypy",
        "--config-file",
        str(ROOT / "pyproject.toml"),
        "youbot_logs",
    ]
    done = subprocess.run(cmd, cwd=tree, capture_output=True, text=True, check=False)
    # Name the source files, not their copies.
    report = done.stdout.replace("youbot_logs/recorder/", "recorder/").replace(
        "youbot_logs/replay/", "replay/"
    )
    assert done.returncode == 0, report + done.stderr
