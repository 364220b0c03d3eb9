"""numba's on-disk cache, keyed to every file a kernel is compiled from: :func:`njit`.

numba keys a cached function (``numba.njit(cache=True)``) to its own source file only. A kernel
that calls a compiled helper of another module, or reads a constant from one, holds its own
copy of that code or value. When only the other module changes, plain numba keeps loading the
stale copy, and the kernel computes the old result. For a toolkit whose replays must repeat a
recording bit for bit, a stale kernel is a wrong answer. It shows in a working tree that edits
the helpers, and after an upgrade in place that changes a helper's module but not the kernel's
(numba's cache files in ``__pycache__`` outlive the package's files).

:func:`njit` compiles like ``numba.njit(cache=True, ...)``. Its cache entries are also stamped
with the content of every module of the package that the kernel's module imports, directly or
through other modules of the package (:func:`sources`). A change to any of them compiles the
kernel again. Modules outside the package (numba, numpy) are numba's own business: numba keys
its cache to its version.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba
from numba.core.caching import CompileResultCacheImpl, FunctionCache

_IMPORT = re.compile(
    r"^[ \t]*(?:from[ \t]+(?P<base>\.*[\w.]*)[ \t]+import[ \t]+(?P<names>\([^)]*\)|[^\n#]*)"
    r"|import[ \t]+(?P<mods>[^\n#]*))",
    re.MULTILINE,
)


def _origin(name: str) -> Path | None:
    """The source file of module ``name``, or None when it is not a module with one."""
    mod = sys.modules.get(name)
    file = getattr(mod, "__file__", None) if mod is not None else None
    if mod is None:
        parent = sys.modules.get(name.rpartition(".")[0])
        if parent is not None and not hasattr(parent, "__path__"):
            return None  # a name defined in a module, not a module
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            return None
        file = spec.origin if spec is not None else None
    if file is None or not file.endswith(".py"):
        return None
    return Path(file).resolve()


def _absolute(base: str, package: str) -> str:
    """``base`` of ``from base import ...`` written in a module of ``package``, made absolute."""
    dots = len(base) - len(base.lstrip("."))
    if dots == 0:
        return base
    parts = package.split(".")
    parent = ".".join(parts[: len(parts) - dots + 1])
    rest = base[dots:]
    return f"{parent}.{rest}" if rest else parent


def _imported(name: str, source: str, top: str, is_package: bool) -> list[str]:
    """Modules of package ``top`` that the source of module ``name`` imports, anywhere in the
    file (a function's own imports count too). Names imported from a module come back as
    ``module.name`` too: :func:`sources` keeps those that are modules."""
    package = name if is_package else name.rpartition(".")[0]
    out: list[str] = []
    for m in _IMPORT.finditer(source):
        if m.group("mods") is not None:
            for item in m.group("mods").split(","):
                mod = item.split(" as ")[0].strip()
                if mod.split(".")[0] == top:
                    out.append(mod)
            continue
        base = _absolute(m.group("base"), package)
        if base.split(".")[0] != top:
            continue
        out.append(base)
        names = m.group("names").strip().strip("()")
        for item in names.split(","):
            sub = item.split(" as ")[0].strip()
            if sub and sub != "*":
                out.append(f"{base}.{sub}")
    return out


@functools.cache
def sources(module: str) -> tuple[Path, ...]:
    """The source files of ``module`` and of every module of its top-level package that it
    imports, directly or through other modules of the package: what a kernel of ``module`` may
    have inlined. Sorted; the module's own file first."""
    top = module.split(".")[0]
    own = _origin(module)
    if own is None:
        return ()
    seen: dict[str, Path] = {module: own}
    todo = [module]
    while todo:
        name = todo.pop()
        path = seen[name]
        text = path.read_text(encoding="utf-8")
        for dep in _imported(name, text, top, path.name == "__init__.py"):
            if dep in seen:
                continue
            origin = _origin(dep)
            if origin is None:
                continue
            seen[dep] = origin
            todo.append(dep)
    rest = sorted({p for n, p in seen.items() if n != module} - {own})
    return (own, *rest)


@functools.cache
def _digest(path: Path) -> str:
    """sha256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


@functools.cache
def stamp(module: str) -> tuple[tuple[str, str], ...]:
    """``(path, sha256)`` of every file of :func:`sources`, the path relative to the folder
    that holds the package (read once per process)."""
    files = sources(module)
    if not files:
        return ()
    root = files[0].parents[module.count(".") + (files[0].name == "__init__.py")]
    return tuple((path.relative_to(root).as_posix(), _digest(path)) for path in files)


def _stamped(cls: Any) -> type[object]:
    """numba's locator ``cls`` (where the cache lives), with the stamp of the function's
    module added to numba's own of the function's file."""

    def __init__(self: Any, py_func: Callable[..., Any], py_file: str) -> None:
        cls.__init__(self, py_func, py_file)
        self._module = py_func.__module__

    def get_source_stamp(self: Any) -> Any:
        return (cls.get_source_stamp(self), stamp(self._module))

    attrs = {"__init__": __init__, "get_source_stamp": get_source_stamp}
    return type("Stamped" + cls.__name__, (cls,), attrs)


class _StampedImpl(CompileResultCacheImpl):  # type: ignore[misc]
    _locator_classes = [  # noqa: RUF012  (numba's own class attribute)
        _stamped(c) for c in CompileResultCacheImpl._locator_classes
    ]


class _StampedCache(FunctionCache):  # type: ignore[misc]
    _impl_class = _StampedImpl


F = TypeVar("F", bound=Callable[..., Any])


def njit(**options: Any) -> Callable[[F], F]:
    """``numba.njit(cache=True, **options)``, cached under :func:`stamp` of the function's
    module. No ``fastmath`` unless asked: the float operations run in IEEE order. The
    dispatcher is typed as the function it compiles (it takes the same arguments)."""

    def compile_(fn: F) -> F:
        # what numba.njit(cache=True) does (Dispatcher.enable_caching), with the stamped cache
        disp: Any = numba.njit(**options)(fn)
        disp._cache = _StampedCache(fn)  # type: ignore[no-untyped-call]
        return disp  # type: ignore[no-any-return]

    return compile_


__all__ = ["njit", "sources", "stamp"]
