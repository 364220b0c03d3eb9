"""Start numba's compiler target for kernels loaded from numba's cache: only what they need.

The first compiled call in a process, even one loaded from numba's cache, starts numba's CPU
target through ``target_context.refresh()``: it initializes numba's runtime (NRT), imports some
40 modules of numba's implementations (``numba.cpython.*``, ``numba.np.*``, typed containers,
jitclass ...) and installs their lowering and typing registries. That is 0.2-0.5 s, and a
kernel loaded from the cache needs none of it: its machine code is in the cache, and what its
environment refers to is imported by the cache's loader anyway. The registries are needed only
to *compile* a kernel. :func:`start_target` therefore

- initializes the NRT now (the loaded code calls it);
- makes numba's cache load a CPU kernel after initializing the NRT alone, not after a full
  ``refresh()`` (``numba.core.caching.Cache.load_overload``, patched for this process; any
  other target keeps numba's own). A kernel that is not in the cache, or whose cache entry does
  not fit, is compiled as before: numba's compiler refreshes the target itself first, and
  ``cpu_target.target_context.refresh()`` still does the full work whenever anything calls it.
  The loaded machine code is the cached one either way: no result changes.
- keeps ``scipy.linalg`` out of the process on the way. Importing ``numba.np.arraymath`` (by a
  full refresh, or by loading a kernel whose environment refers to it) probes for scipy's BLAS
  by importing ``scipy.linalg`` (0.1-0.3 s). The probe only decides how numba compiles
  ``np.dot``/``np.cov``-like inner products, which no kernel of this package uses, so the
  refresh and the cache loads run with ``scipy.linalg`` unimportable for that moment (numba then
  takes its BLAS-free code path) and imports are as they were afterwards. Nothing changes when
  scipy's ``linalg`` is already loaded.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import Any

from youbot_logs._unimportable import unimportable

_started = False
_LOADER_PARTS = ("load_overload", "_load_overload", "_guard_against_spurious_io_errors")


def _no_scipy_linalg() -> contextlib.AbstractContextManager[bool]:
    """``scipy.linalg`` unimportable inside (unless it is loaded already: then nothing)."""
    return unimportable("scipy.linalg", "not imported while numba starts (youbot_logs)")


def start_target() -> None:
    """Prepare numba's CPU target for cached kernels now (once per process): the NRT, the
    cache loader that needs nothing more, and no ``scipy.linalg`` import (module docstring)."""
    global _started
    if _started:
        return
    _started = True
    from numba.core import caching
    from numba.core.registry import cpu_target
    from numba.core.runtime.nrt import rtsys

    ctx = cpu_target.target_context
    full_refresh: Callable[[], None] = ctx.refresh

    def refresh() -> None:
        with _no_scipy_linalg():
            full_refresh()

    # numba calls ``self.refresh()`` / ``targetctx.refresh()``: the instance attribute is found
    # first, so every later full refresh (a compilation's) skips the scipy import too.
    ctx.refresh = refresh
    numba_load: Callable[[Any, Any, Any], Any] = caching.Cache.load_overload

    def load_overload(self: Any, sig: Any, target_context: Any) -> Any:
        if target_context is not ctx:
            return numba_load(self, sig, target_context)
        rtsys.initialize(target_context)
        with _no_scipy_linalg(), self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)

    load_overload.__doc__ = numba_load.__doc__
    # numba's own load_overload is ``refresh()`` then exactly this (numba 0.57-0.68); another
    # numba keeps its own.
    if all(hasattr(caching.Cache, a) for a in _LOADER_PARTS):
        caching.Cache.load_overload = load_overload  # type: ignore[method-assign]
    with _no_scipy_linalg():
        rtsys.initialize(ctx)


__all__ = ["start_target"]
