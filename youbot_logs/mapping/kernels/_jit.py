"""How the map kernels are compiled: :func:`jit` (an entry point, cached) and :func:`inline`
(a helper, inlined into its callers at numba's level).

Numba keys a cached function to its own source file only: an entry point that inlines a helper
of another module would keep running the stale copy after that module changes. The entry
points compiled here are stamped with every module of this package and the portable maths
they inline (:mod:`youbot_logs.pmath`, :mod:`youbot_logs._pmath_nb`), so a change to any of
them compiles them again. No ``fastmath``: the float operations run in IEEE order.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
from numba.core.caching import CompileResultCacheImpl, FunctionCache

import youbot_logs

_ROOT = Path(youbot_logs.__file__).resolve().parent
_HERE = Path(__file__).resolve().parent


@functools.cache
def _sources_stamp() -> tuple[tuple[str, float, int], ...]:
    """``(name, mtime, size)`` of every file the kernels of this package are compiled from."""
    files = [*sorted(_HERE.glob("*.py")), _ROOT / "pmath.py", _ROOT / "_pmath_nb.py"]
    out = []
    for f in files:
        st = os.stat(f)
        out.append((f.name, st.st_mtime, st.st_size))
    return tuple(out)


def _stamped(cls: Any) -> type[object]:
    """Numba's locator ``cls`` (where the cache lives) with the package's stamp added to the
    function's own file's."""

    def get_source_stamp(self: Any) -> Any:
        return (cls.get_source_stamp(self), _sources_stamp())

    return type("Stamped" + cls.__name__, (cls,), {"get_source_stamp": get_source_stamp})


class _StampedImpl(CompileResultCacheImpl):  # type: ignore[misc]
    _locator_classes = [  # noqa: RUF012  (numba's own class attribute)
        _stamped(c) for c in CompileResultCacheImpl._locator_classes
    ]


class _StampedCache(FunctionCache):  # type: ignore[misc]
    _impl_class = _StampedImpl


def jit(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` compiled lazily (no GIL), cached on disk under the package's stamp."""
    disp: Any = numba.njit(cache=True, nogil=True)(fn)
    # numba's own cache, with the stamp of the whole package
    disp._cache = _StampedCache(fn)  # type: ignore[no-untyped-call]
    return disp  # type: ignore[no-any-return]


def inline(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` inlined into every compiled caller (a call per ray would pass its arguments)."""
    disp: Any = numba.njit(cache=True, nogil=True, inline="always")(fn)
    return disp  # type: ignore[no-any-return]
