"""Start numba's compiler target without the scipy import it does not need here.

The first compiled call in a process (even one loaded from numba's cache) initializes numba's
CPU target, and that imports ``numba.np.arraymath``, which probes for scipy's BLAS by importing
``scipy.linalg`` (0.1-0.3 s, a third of a short command's start-up). The probe only decides how
numba compiles ``np.cov``-like inner products, which no kernel of this package uses, so
:func:`start_target` initializes the target with ``scipy.linalg`` unimportable for that moment
(numba then takes its BLAS-free code path) and leaves imports as they were afterwards. Nothing
changes when scipy's ``linalg`` is already loaded.
"""

from __future__ import annotations

import importlib.abc
import sys
from collections.abc import Sequence
from importlib.machinery import ModuleSpec
from types import ModuleType

_started = False


class _NoScipyLinalg(importlib.abc.MetaPathFinder):
    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None,
        target: ModuleType | None = None,
    ) -> ModuleSpec | None:
        if fullname == "scipy.linalg" or fullname.startswith("scipy.linalg."):
            raise ImportError(f"{fullname} is not imported while numba starts (youbot_logs)")
        return None


def start_target() -> None:
    """Initialize numba's CPU target now (once per process), without importing scipy.linalg."""
    global _started
    if _started:
        return
    _started = True
    from numba.core.registry import cpu_target

    if "scipy.linalg" in sys.modules:
        cpu_target.target_context.refresh()
        return
    blocker = _NoScipyLinalg()
    sys.meta_path.insert(0, blocker)
    try:
        cpu_target.target_context.refresh()
    finally:
        sys.meta_path.remove(blocker)


__all__ = ["start_target"]
