"""The import contracts: the layers, who may import pybullet, rerun, matplotlib, rich and
argparse, and no cycles. They are written for import-linter in ``pyproject.toml``
(``[tool.importlinter]``, read there first) and checked here by ``lint-imports`` on the installed
layout; a scratch copy with deliberately wrong imports shows that each contract can fail.

Also here: importing the core, the replay engine or the compare engine loads no CLI, viewer,
simulator or table library, and the package list in ``pyproject.toml`` is the tree's.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from installed import INSTALLED, ROOT, build_installed, package_dirs

CONTRACTS = (
    "Layers: imports only point down",
    "Replay: the display draws the engine's results; the engine never imports the display",
    "pybullet only in youbot_logs.sim",
    "rerun and matplotlib only in the display package",
    "rich and argparse only in youbot_logs.cli",
    "No import cycles, at any depth",
)


def _lint_imports(tree: Path) -> subprocess.CompletedProcess[str]:
    exe = Path(sys.executable).with_name("lint-imports")
    cmd = [str(exe)] if exe.exists() else [shutil.which("lint-imports") or "lint-imports"]
    env = {**os.environ, "PYTHONPATH": str(tree), "COLUMNS": "200"}
    return subprocess.run(
        [*cmd, str(ROOT / "pyproject.toml"), "--no-cache"],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )


def _verdicts(out: str) -> dict[str, str]:
    """Each contract's KEPT or BROKEN, from lint-imports' report."""
    flat = " ".join(out.split())
    found = {}
    for name in CONTRACTS:
        for verdict in ("KEPT", "BROKEN"):
            if f"{name} {verdict}" in flat:
                found[name] = verdict
    return found


def test_the_contracts_hold() -> None:
    done = _lint_imports(build_installed())
    assert done.returncode == 0, done.stdout + done.stderr
    assert _verdicts(done.stdout) == dict.fromkeys(CONTRACTS, "KEPT"), done.stdout


def test_a_wrong_import_breaks_its_contract(tmp_path: Path) -> None:
    tree = tmp_path / "tree"
    shutil.copytree(build_installed() / "youbot_logs", tree / "youbot_logs")
    wrong = {
        "youbot_logs/mapping/regions.py": "import youbot_logs.cli.common",  # points up
        "youbot_logs/replay/engine.py": "from youbot_logs.replay.display import palette",
        "youbot_logs/planning/grid.py": "import pybullet",
        "youbot_logs/log/topics.py": "import matplotlib",
        "youbot_logs/metrics.py": "import rich",
        "youbot_logs/log/cdr.py": "import youbot_logs.log.writer",  # writer imports cdr
    }
    for rel, line in wrong.items():
        with (tree / rel).open("a", encoding="utf-8") as f:
            f.write(f"\n{line}  # deliberately wrong\n")
    done = _lint_imports(tree)
    assert done.returncode != 0
    assert _verdicts(done.stdout) == dict.fromkeys(CONTRACTS, "BROKEN"), done.stdout


def test_the_package_list_is_the_tree() -> None:
    """Every folder with an ``__init__.py`` under the three source folders is a listed package
    (a package left out would be missing from the wheel), and no symbolic link stands in for one."""
    listed = {path.resolve() for path in package_dirs().values()}
    found = {
        init.parent.resolve()
        for top in ("youbot_logs", "recorder", "replay")
        for init in (ROOT / top).rglob("__init__.py")
    }
    assert listed == found
    links = [p for top in ("youbot_logs", "recorder", "replay") for p in (ROOT / top).rglob("*")]
    assert not [p for p in links if p.is_symlink()]


def test_the_installed_copy_is_the_layout_python_sees() -> None:
    import youbot_logs.recorder.session as session
    import youbot_logs.replay.display.rerun_out as rerun_out

    assert Path(session.__file__).resolve() == ROOT / "recorder" / "session.py"
    assert Path(rerun_out.__file__).resolve() == ROOT / "replay" / "display" / "rerun_out.py"
    build_installed()
    assert (INSTALLED / "youbot_logs" / "replay" / "display" / "rerun_out.py").exists()


ENGINES = (
    "youbot_logs",
    "youbot_logs.replay",
    "youbot_logs.replay.run",
    "youbot_logs.replay.campaign",
    "youbot_logs.compare",
    "youbot_logs.sources",
    "youbot_logs.bag.remap",
    "youbot_logs.bag.session",
    "youbot_logs.recorder",
    "youbot_logs.recorder.branch",
)
"""The engines: the core, replay, campaign, compare, the sources, a bag's re-mapping, the
recorder and branching."""


@pytest.mark.parametrize("module", ENGINES)
def test_an_engine_loads_no_display_cli_or_table_library(module: str) -> None:
    heavy = ("rerun", "matplotlib", "pandas", "argparse", "rich", "pybullet")
    code = f"import sys, {module}; bad = [m for m in {heavy!r} if m in sys.modules]; print(bad)"
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, cwd=ROOT / "tests", capture_output=True, text=True
    )
    assert out.stdout.strip() == "[]", f"import {module} loads {out.stdout.strip()}"


def _top_level_imports(path: Path) -> set[str]:
    """The first name of every absolute import in ``path``."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_no_top_level_recorder_or_replay_imports() -> None:
    """Only youbot_logs.recorder / youbot_logs.replay exist once installed (from the root of a
    checkout a bare ``import replay`` would still find the folder)."""
    offenders = [
        path.relative_to(ROOT).as_posix()
        for folder in ("youbot_logs", "recorder", "replay", "tests", "bench", "tools")
        for path in sorted((ROOT / folder).rglob("*.py"))
        if _top_level_imports(path) & {"recorder", "replay"}
    ]
    assert not offenders, offenders


def test_message_records_are_used_through_their_module() -> None:
    """Outside the log package, ``msg.OccupancyGrid`` and ``msg.Path`` (or an alias such as
    ``RosGrid``), never the bare names: the ROS records must not meet
    ``youbot_logs.mapping.OccupancyGrid`` or ``pathlib.Path`` in one namespace."""
    offenders = []
    for package, folder in sorted(package_dirs().items()):
        if package.startswith("youbot_logs.log"):
            continue
        for path in sorted(folder.glob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ImportFrom) and node.module == "youbot_logs.log.messages":
                    offenders.extend(
                        f"{path.relative_to(ROOT)} imports {a.name}"
                        for a in node.names
                        if a.name in ("OccupancyGrid", "Path") and a.asname is None
                    )
    assert not offenders, offenders
