"""How the map kernels are compiled: :func:`jit` (an entry point, cached) and :func:`inline`
(a helper, inlined into its callers at numba's level).

Both are :func:`youbot_logs._jitcache.njit`: the cache of a kernel is stamped with every module
of the package it imports, so an edit to a helper it inlines (a walk of ``walk.py``, the
portable maths of :mod:`youbot_logs.pmath`) compiles it again. No ``fastmath``: the float
operations run in IEEE order. No GIL: the row bands of :mod:`.pair` run on threads.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from youbot_logs._jitcache import njit

F = TypeVar("F", bound=Callable[..., Any])


def jit(fn: F) -> F:
    """``fn`` compiled lazily (no GIL), cached on disk under the stamp of its imports."""
    return njit(nogil=True)(fn)


def inline(fn: F) -> F:
    """``fn`` inlined into every compiled caller (a call per ray would pass its arguments)."""
    return njit(nogil=True, inline="always")(fn)
