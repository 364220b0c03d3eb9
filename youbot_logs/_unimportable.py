"""A package made unimportable for a moment: how a command keeps a heavy import it never uses
out of the process (numba's ``scipy.linalg`` probe in :mod:`youbot_logs._numba_init`, pyarrow's
pandas in :mod:`youbot_logs.cli._no_pandas`)."""

from __future__ import annotations

import contextlib
import importlib.abc
import sys
from collections.abc import Iterator, Sequence
from importlib.machinery import ModuleSpec
from types import ModuleType


class _Refuse(importlib.abc.MetaPathFinder):
    """``import package`` (or one of its modules) fails while this finder is on
    ``sys.meta_path``, with ``ModuleNotFoundError`` (an ``ImportError``) saying why."""

    def __init__(self, package: str, why: str) -> None:
        self.package = package
        self.why = why

    def find_spec(
        self,
        fullname: str,
        path: Sequence[str] | None,
        target: ModuleType | None = None,
    ) -> ModuleSpec | None:
        if fullname == self.package or fullname.startswith(self.package + "."):
            raise ModuleNotFoundError(f"No module named {fullname!r} ({self.why})", name=fullname)
        return None


@contextlib.contextmanager
def unimportable(package: str, why: str, enabled: bool = True) -> Iterator[bool]:
    """``package`` and its modules unimportable inside the block, unless ``package`` is loaded
    already or ``enabled`` is false (then nothing is done). Yields whether it was blocked."""
    if not enabled or package in sys.modules:
        yield False
        return
    finder = _Refuse(package, why)
    sys.meta_path.insert(0, finder)
    try:
        yield True
    finally:
        with contextlib.suppress(ValueError):
            sys.meta_path.remove(finder)


__all__ = ["unimportable"]
