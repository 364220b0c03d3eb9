"""One rule set for the files every command writes.

- An output is checked before any work starts (:func:`check_outputs`).
- An existing file is replaced only with ``--force``; anything else that exists under that name
  (a folder, a device, a pipe) is never replaced.
- The folder an output goes in must exist: it is never created (a typo in a path is an error, not
  a new folder). A folder output (``export -o DIR``, ``campaign -o DIR``) creates ``DIR``
  itself, not its parent.
- An output is never one of the command's inputs, even with ``--force``.
- A file is written beside its final name (``NAME.partial``) and renamed into place when
  complete (:func:`staged`); on failure the partial file is removed, so nothing half-written is
  left behind. ``record`` is the one exception: it writes its log in place, because a killed
  recording is meant to be salvaged with ``recover``.
- A write that fails (disk full, quota, I/O error, read-only file system) is one line naming the
  file the user asked for (never its partial name) and the cause (:func:`write_fault`).
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from youbot_logs.errors import OutputError, YoubotLogsError

PARTIAL_SUFFIX = ".partial"

WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG})
"""OS errors that only a write raises: inside :func:`staged` they are the output's, whichever
library met them (pyarrow, matplotlib and Rerun do not always name the file)."""

_ERRNO_IN_TEXT = re.compile(r"\[?errno (\d+)\]?|os error (\d+)", re.IGNORECASE)


def fault_cause(exc: BaseException) -> str:
    """What went wrong, in the operating system's words (``No space left on device``), also
    when a library wrapped the OS error in its own text (pyarrow: ``Error writing bytes to
    file. Detail: [errno 28] ...``)."""
    code = getattr(exc, "errno", None)
    if not isinstance(code, int):
        found = _ERRNO_IN_TEXT.search(str(exc))
        code = int(found.group(1) or found.group(2)) if found else None
    if isinstance(code, int) and code > 0:
        return os.strerror(code)
    return str(getattr(exc, "strerror", None) or exc)


def write_fault(path: Path, exc: BaseException) -> OutputError:
    """The one line for a write of ``path`` that failed with ``exc``."""
    return OutputError(f"{path}: cannot write ({fault_cause(exc)})")


@dataclass(frozen=True)
class Output:
    """A file a command will write, and the option that named it (for the messages)."""

    path: Path
    option: str = "-o"


def partial(path: Path) -> Path:
    """Where ``path`` is written before it is renamed into place."""
    return path.with_name(path.name + PARTIAL_SUFFIX)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def check_folder(folder: Path, what: str) -> None:
    """The folder an output goes in: it must exist and be a writable folder."""
    if not folder.exists():
        raise OutputError(f"{what}: folder {folder} does not exist (create it first)")
    if not folder.is_dir():
        raise OutputError(f"{what}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{what}: cannot write in folder {folder} ({_why_not_writable(folder)})")


def _why_not_writable(folder: Path) -> str:
    try:
        if os.statvfs(folder).f_flag & os.ST_RDONLY:
            return "read-only file system"
    except OSError:
        pass
    return "permission denied"


def check_outputs(outputs: Sequence[Output], *, force: bool, inputs: Sequence[Path] = ()) -> None:
    """Raise :class:`OutputError` (one line naming the path) unless every output may be
    written: see the module docstring."""
    seen: list[Path] = []
    for out in outputs:
        p = out.path
        if any(_same_file(p, q) for q in seen):
            raise OutputError(f"{p}: named twice as an output; choose distinct names")
        seen.append(p)
        for src in inputs:
            if _same_file(p, src):
                raise OutputError(f"{p}: is an input of this command; choose another output")
        check_folder(p.parent if str(p.parent) else Path("."), str(p))
        if p.exists() or p.is_symlink():
            if not p.is_file():
                raise OutputError(f"{p}: exists and is not a regular file; choose another output")
            if not force:
                raise OutputError(f"{p}: already exists (use --force to replace it)")


def check_output_folder(folder: Path, files: Sequence[Path], *, force: bool) -> None:
    """An output folder (``export -o DIR``): ``DIR`` may exist (as a folder) or is created in an
    existing parent; the ``files`` that will be written in it follow :func:`check_outputs`."""
    if folder.exists():
        if not folder.is_dir():
            raise OutputError(f"{folder}: exists and is not a folder; choose another output")
    else:
        check_folder(folder.parent if str(folder.parent) else Path("."), str(folder))
    for f in files:
        if f.exists() or f.is_symlink():
            if not f.is_file():
                raise OutputError(f"{f}: exists and is not a regular file; choose another output")
            if not force:
                raise OutputError(f"{f}: already exists (use --force to replace it)")


@contextlib.contextmanager
def staged(paths: Sequence[Path], *, keep_on_interrupt: bool = False) -> Iterator[list[Path]]:
    """Yield the partial names of ``paths``; when the block succeeds, rename each into place;
    when it fails, remove them (nothing half-written stays behind). With ``keep_on_interrupt``
    a Ctrl-C still renames what was written (an ``.rrd`` closed with the replay so far)."""
    tmps = [partial(p) for p in paths]
    try:
        yield tmps
    except KeyboardInterrupt:
        if keep_on_interrupt:
            _commit(paths, tmps)
        else:
            _discard(tmps)
        raise
    except OSError as exc:
        _discard(tmps)
        target = _written_by(exc, paths, tmps)
        if target is None:
            raise
        raise write_fault(target, exc) from None
    except YoubotLogsError as exc:
        _discard(tmps)
        named = _final_names(exc, paths, tmps)
        if named is None:
            raise
        raise named from None
    except BaseException:
        _discard(tmps)
        raise
    _commit(paths, tmps)


@contextlib.contextmanager
def writing(path: Path) -> Iterator[None]:
    """An OS error inside the block (a write of ``path``, under whatever name) is
    :func:`write_fault`'s one line naming ``path``; so is a
    :class:`~youbot_logs.errors.YoubotLogsError` that names a partial name of it."""
    try:
        yield
    except OSError as exc:
        raise write_fault(path, exc) from None
    except YoubotLogsError as exc:
        named = _final_names(exc, [path], [partial(path)])
        if named is None:
            raise
        raise named from None


def _written_by(exc: OSError, paths: Sequence[Path], tmps: Sequence[Path]) -> Path | None:
    """The output an OS error inside :func:`staged` belongs to: the one it names, else (an
    error only a write raises, unnamed) the only output, or the first; None when it is not an
    output's (a read of an input, say)."""
    for p, t in zip(paths, tmps, strict=True):
        if exc.filename is not None and str(exc.filename).startswith(str(t)):
            return p
    if exc.errno in WRITE_ERRNOS and paths:
        return paths[0]
    return None


def _final_names(
    exc: YoubotLogsError, paths: Sequence[Path], tmps: Sequence[Path]
) -> YoubotLogsError | None:
    """``exc`` with its message naming the outputs by their final names rather than their
    partial ones (a writer handed the partial name reports that one); None if it names none."""
    if len(exc.args) != 1 or not isinstance(exc.args[0], str):
        return None
    text = exc.args[0]
    for p, t in zip(paths, tmps, strict=True):
        # the partial name, with a suffix a writer added to pick its format (NAME.partial.png)
        text = re.sub(re.escape(str(t)) + r"(\.[A-Za-z0-9]+)?(?![A-Za-z0-9])", str(p), text)
    if text == exc.args[0]:
        return None
    try:
        return type(exc)(text)
    except TypeError:
        return None


def _commit(paths: Sequence[Path], tmps: Sequence[Path]) -> None:
    try:
        for p, t in zip(paths, tmps, strict=True):
            if t.exists():
                os.replace(t, p)
    except OSError as exc:
        _discard(tmps)
        raise write_fault(p, exc) from None


def _discard(tmps: Sequence[Path]) -> None:
    for t in tmps:
        with contextlib.suppress(OSError):
            t.unlink()


__all__ = [
    "PARTIAL_SUFFIX",
    "Output",
    "OutputError",
    "check_folder",
    "check_output_folder",
    "check_outputs",
    "fault_cause",
    "partial",
    "staged",
    "write_fault",
    "writing",
]
