"""The layers contract (issue 9): imports only point down, and no module imports itself back.

The import graph is read from the sources (every ``import``, also inside functions and under
``TYPE_CHECKING``: a lazy import is a dependency too). An import names the module it loads: ``from
youbot_logs.log import messages`` depends on ``youbot_logs.log.messages``, not on the package's
``__init__`` (which Python runs anyway, and which may re-export its own modules).

Layers, top to bottom; a module may import its own layer and the ones below:

    cli          youbot_logs.cli                      argparse, rich, exit codes
    replay       youbot_logs.replay                   log -> recomputed -> diffs -> Rerun
    recorder     youbot_logs.recorder                 sim + stack -> log
    io           log, bag, sources, sim, stack, compare, outputs   files, bags, the simulator...
    algorithms   mapping, planning, explore, control, metrics
    base         cells, errors, config, frames, pmath, _pmath_nb, rng, presets, the package itself
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "youbot_logs"

LAYERS: dict[str, int] = {
    "cli": 5,
    "replay": 4,
    "recorder": 3,
    "log": 2,
    "bag": 2,
    "sim": 2,
    "stack": 2,
    "compare": 2,
    "outputs": 2,
    "sources": 2,
    "mapping": 1,
    "planning": 1,
    "explore": 1,
    "control": 1,
    "metrics": 1,
    "cells": 0,
    "errors": 0,
    "config": 0,
    "frames": 0,
    "pmath": 0,
    "_pmath_nb": 0,
    "_numba_init": 0,
    "_unimportable": 0,
    "rng": 0,
    "presets": 0,
    "": 0,
}
NAMES = {5: "cli", 4: "replay", 3: "recorder", 2: "io", 1: "algorithms", 0: "base"}


def _modules() -> dict[str, Path]:
    """Every module of the installed layout: youbot_logs.recorder / .replay are the top-level
    recorder/ and replay/ folders (linked into youbot_logs/)."""
    mods: dict[str, Path] = {}

    def walk(folder: Path, prefix: list[str]) -> None:
        for p in sorted(folder.iterdir()):
            if p.is_dir() and (p / "__init__.py").exists():
                walk(p, [*prefix, p.name])
            elif p.suffix == ".py":
                parts = prefix if p.name == "__init__.py" else [*prefix, p.stem]
                mods[".".join(parts)] = p

    walk(PKG, ["youbot_logs"])
    return mods


MODULES = _modules()


def _deps(name: str, path: Path) -> set[str]:
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            subs = [f"{module}.{a.name}" for a in node.names if f"{module}.{a.name}" in MODULES]
            targets = subs if len(subs) == len(node.names) else [module, *subs]
        for t in targets:
            while t and t not in MODULES:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


GRAPH = {name: _deps(name, path) for name, path in MODULES.items()}


def _layer(module: str) -> tuple[str, int]:
    parts = module.split(".")
    group = parts[1] if len(parts) > 1 else ""
    assert group in LAYERS, f"{module}: no layer for youbot_logs.{group} (add it to LAYERS)"
    return group, LAYERS[group]


def test_the_layout_is_the_installed_one() -> None:
    assert "youbot_logs.recorder.session" in MODULES
    assert "youbot_logs.replay.engine" in MODULES
    assert "youbot_logs.cli.main" in MODULES
    for path in [*ROOT.glob("recorder/*.py"), *ROOT.glob("replay/*.py")]:
        assert f"youbot_logs.{path.parent.name}.{path.stem}".removesuffix(".__init__") in MODULES


def test_imports_only_point_down() -> None:
    wrong = []
    for module, deps in sorted(GRAPH.items()):
        rank = _layer(module)[1]
        for dep in sorted(deps):
            dep_rank = _layer(dep)[1]
            if dep_rank > rank:
                wrong.append(
                    f"{module} ({NAMES[rank]}) imports {dep} ({NAMES[dep_rank]}, a layer above)"
                )
    assert not wrong, "\n".join(wrong)


def test_no_import_cycles() -> None:
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(GRAPH[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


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
    """Only youbot_logs.recorder / youbot_logs.replay exist once installed."""
    offenders = [
        path.relative_to(ROOT).as_posix()
        for folder in ("youbot_logs", "recorder", "replay", "tests", "bench", "tools")
        for path in sorted((ROOT / folder).rglob("*.py"))
        if _top_level_imports(path) & {"recorder", "replay"}
    ]
    assert not offenders, offenders


@pytest.mark.parametrize("module", ["argparse", "rich", "rerun", "pybullet"])
def test_importing_the_package_loads_no_cli_viewer_or_simulator(module: str) -> None:
    code = f"import sys, youbot_logs; assert {module!r} not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT / "tests")


def test_argparse_and_rich_only_in_the_cli() -> None:
    offenders = [
        module
        for module, path in sorted(MODULES.items())
        if not module.startswith("youbot_logs.cli")
        and _top_level_imports(path) & {"argparse", "rich"}
    ]
    assert not offenders, offenders


def test_message_records_are_used_through_their_module() -> None:
    """Outside the log package, ``msg.OccupancyGrid`` and ``msg.Path`` (or an alias such as
    ``RosGrid``), never the bare names: the ROS records must not meet
    ``youbot_logs.mapping.OccupancyGrid`` or ``pathlib.Path`` in one namespace."""
    offenders = []
    for module, path in sorted(MODULES.items()):
        if module.startswith("youbot_logs.log"):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module == "youbot_logs.log.messages":
                offenders.extend(
                    f"{module} imports {a.name}"
                    for a in node.names
                    if a.name in ("OccupancyGrid", "Path") and a.asname is None
                )
    assert not offenders, offenders
