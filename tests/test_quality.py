"""Shape of the code (docs/design.md §10): lint, types, and who may import pybullet and rerun."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("youbot_logs", "recorder", "replay")  # recorder, replay: youbot_logs.recorder, .replay


def _sources() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_pybullet_only_in_sim_and_rerun_only_in_replay() -> None:
    for path in _sources():
        rel = path.relative_to(ROOT).as_posix()
        mods = _imports(path)
        if "pybullet" in mods or "pybullet_data" in mods:
            assert rel.startswith("youbot_logs/sim/"), f"{rel} imports pybullet"
        if "rerun" in mods:
            assert rel.startswith("replay/"), f"{rel} imports rerun"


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
    subprocess.run([sys.executable, "-m", "mypy"], check=True, cwd=ROOT)
