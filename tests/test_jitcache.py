"""numba's on-disk cache of the package's kernels follows every file they are compiled from
(youbot_logs._jitcache): an edit to a helper or a constant in another module compiles the
kernel again instead of loading a stale copy."""

from __future__ import annotations

import importlib
import json
import os
import pkgutil
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numba
import pytest
from numba.core.caching import NullCache

import youbot_logs
from youbot_logs import _jitcache, rng

HELPER = """\
from numba.extending import register_jitable

K = 2.0


@register_jitable
def twice(x):
    return x * 2.0
"""

KERNEL = """\
from kp import helper
from kp.helper import K
from youbot_logs._jitcache import njit


def _g(x):
    return helper.twice(x) + K


g = njit()(_g)
"""

RUN = """\
import json
from kp.kern import g
v = g(1.0)
print(json.dumps({"value": v, "hits": sum(g.stats.cache_hits.values()),
                  "misses": sum(g.stats.cache_misses.values())}))
"""


def _run(root: Path) -> dict[str, Any]:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]),
        "NUMBA_CACHE_DIR": str(root / "cache"),
    }
    done = subprocess.run(
        [sys.executable, "-c", RUN], env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    out: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return out


def test_an_edit_to_an_imported_module_compiles_the_kernel_again(tmp_path: Path) -> None:
    pkg = tmp_path / "kp"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "helper.py").write_text(HELPER)
    (pkg / "kern.py").write_text(KERNEL)

    first = _run(tmp_path)
    assert first["value"] == 4.0
    again = _run(tmp_path)
    assert again == {"value": 4.0, "hits": 1, "misses": 0}  # loaded from the cache

    # the helper's body changes; the kernel's own file does not
    (pkg / "helper.py").write_text(HELPER.replace("x * 2.0", "x * 3.0"))
    assert _run(tmp_path)["value"] == 5.0
    # a constant the kernel froze at compile time
    (pkg / "helper.py").write_text(HELPER.replace("x * 2.0", "x * 3.0").replace("2.0\n", "5.0\n"))
    assert _run(tmp_path)["value"] == 8.0
    assert _run(tmp_path) == {"value": 8.0, "hits": 1, "misses": 0}


def _modules() -> list[str]:
    names = ["youbot_logs"]
    for info in pkgutil.walk_packages(youbot_logs.__path__, "youbot_logs."):
        if not info.name.endswith(".__main__"):  # importing it runs the CLI
            names.append(info.name)
    return names


def test_every_cached_kernel_of_the_package_is_stamped() -> None:
    rng._box_muller_kernel()  # compiled on first use only
    kernels = 0
    plain = []
    for name in _modules():
        try:
            mod = importlib.import_module(name)
        except ImportError:
            continue  # an optional extra (rerun, ray ...) that this environment lacks
        for attr, value in vars(mod).items():
            if not isinstance(value, numba.core.registry.CPUDispatcher):
                continue
            if value.py_func.__module__ != name:
                continue  # imported from the module that defines it
            cache = value._cache
            if isinstance(cache, NullCache):
                continue  # not cached on disk at all
            kernels += 1
            if not isinstance(cache, _jitcache._StampedCache):
                plain.append(f"{name}.{attr}")
    assert kernels > 60
    assert plain == []


@pytest.mark.parametrize(
    ("module", "files"),
    [
        ("youbot_logs.localization._kernels", {"_pmath_nb.py", "pmath.py"}),
        ("youbot_logs.planning._kernels", {"_pmath_nb.py", "pmath.py"}),
        ("youbot_logs.mapping.kernels.single", {"walk.py", "rays.py", "pmath.py"}),
        ("youbot_logs.control.guard", {"kinematics.py", "config.py", "pmath.py"}),
    ],
)
def test_sources_follow_the_imports(module: str, files: set[str]) -> None:
    importlib.import_module(module)
    found = _jitcache.sources(module)
    assert found[0].name == Path(sys.modules[module].__file__ or "").name
    assert files <= {p.name for p in found}
    assert all(p.suffix == ".py" and youbot_logs.__name__ in p.parts for p in found)
    names = [n for n, _ in _jitcache.stamp(module)]
    assert names[0] == module.replace(".", "/") + ".py"
    assert len(set(names)) == len(names)


def test_relative_and_parenthesised_imports_are_followed() -> None:
    source = textwrap.dedent(
        """\
        from . import a
        from .b import (
            c,
            d as e,
        )
        import top.f as g, os
        def h():
            from top.i import j  # a function's own import
        """
    )
    got = _jitcache._imported("top.pkg.mod", source, "top", is_package=False)
    assert got == [
        "top.pkg",
        "top.pkg.a",
        "top.pkg.b",
        "top.pkg.b.c",
        "top.pkg.b.d",
        "top.f",
        "top.i",
        "top.i.j",
    ]
