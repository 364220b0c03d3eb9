"""The installed layout of the source tree, for the tools that read packages from folders.

``recorder/`` and ``replay/`` sit at the top of the tree and install as ``youbot_logs.recorder``
and ``youbot_logs.replay`` (setuptools' ``package-dir``). Python finds them through the install's
import hook; mypy and import-linter (grimp) walk folders instead, so they read a copy of the tree
laid out as a wheel lays it out: ``build/installed/youbot_logs/{recorder,replay}``.
"""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
INSTALLED = ROOT / "build" / "installed"


def package_dirs() -> dict[str, Path]:
    """Each installed package and the folder it comes from, as pyproject.toml maps them."""
    setup = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"][
        "setuptools"
    ]
    mapped: dict[str, str] = setup["package-dir"]
    out: dict[str, Path] = {}
    for package in setup["packages"]:
        prefix = max(
            (p for p in mapped if package == p or package.startswith(p + ".")),
            key=len,
            default=None,
        )
        if prefix is None:
            out[package] = ROOT.joinpath(*package.split("."))
        else:
            rest = package[len(prefix) :].lstrip(".").split(".") if package != prefix else []
            out[package] = ROOT.joinpath(mapped[prefix], *[r for r in rest if r])
    return out


def build_installed() -> Path:
    """(Re)build ``build/installed`` from the tree and return it (the folder to put on the path).

    Files keep their modification times, so mypy's cache stays valid between runs."""
    target = INSTALLED / "youbot_logs"
    if target.exists():
        shutil.rmtree(target)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "youbot_logs", target, ignore=ignore)
    for name in ("recorder", "replay"):
        shutil.copytree(ROOT / name, target / name, ignore=ignore)
    return INSTALLED


if __name__ == "__main__":  # the folder to run lint-imports in (docs/design.md)
    print(build_installed())
