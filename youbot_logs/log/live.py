"""Whether a log is still being written: the writer's advisory lock.

:class:`~youbot_logs.log.writer.LogWriter` takes an exclusive ``flock`` on the file it writes,
from the moment it creates it until the file is finished (summary, footer, closing magic) and
closed. A reader asks for a shared lock without waiting: refused means a writer holds the file
now. Why a lock, and not "no footer and a recent modification time":

- it is exact: the kernel drops the lock when the writing process ends, however it ends, so a
  recorder killed with SIGKILL leaves an unfinished file that reads as *unfinished* (salvage it
  with ``recover``) at once, never "being written" for the next minutes; and a writer that is
  slow (a sim paced to wall time, a paused process) still holds it, where an mtime guess would
  call its file abandoned after a few seconds without a flush;
- it follows the writer process: the lock belongs to the open file, which a background writer
  process inherits (:class:`~youbot_logs.log.writer.LogWriter` ``background``), so it is held
  exactly while some process can still write the file;
- it costs two system calls, and nothing is written beside the log (no lock file to clean up).

Where ``flock`` is missing (Windows) or the file system refuses it (some network mounts), the
guess takes over: no footer and modified within :data:`RECENT_S`.
"""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path
from typing import IO, Final

RECENT_S: Final = 10.0
"""Without locks: an unfinished file modified this recently is taken as being written (a
recorder flushes a chunk every ``log.chunk_max_s`` of sim time, faster than real time)."""

_MAGIC: Final = b"\x89MCAP0\r\n"

try:
    import fcntl as _fcntl
except ImportError:  # pragma: no cover - Windows
    _fcntl = None  # type: ignore[assignment]


def hold(file: IO[bytes]) -> bool:
    """Take the writer's exclusive lock on ``file`` (just created); whether it is held. A reader
    that holds its shared lock for an instant is waited for; a file system without locks gives
    False (readers then guess, see the module docstring)."""
    if _fcntl is None:
        return False
    try:
        _fcntl.flock(file.fileno(), _fcntl.LOCK_EX)
    except OSError:
        return False
    return True


def _locked(path: Path) -> bool | None:
    """Whether a writer holds ``path``'s lock (None: locks cannot say here)."""
    if _fcntl is None:
        return None
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        _fcntl.flock(fd, _fcntl.LOCK_SH | _fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return None
    else:
        with contextlib.suppress(OSError):
            _fcntl.flock(fd, _fcntl.LOCK_UN)
        return False
    finally:
        os.close(fd)


def finished(path: Path) -> bool:
    """Whether ``path`` ends with the MCAP closing magic (its writer finished it)."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            if size < 16:
                return False
            f.seek(size - 8)
            return f.read(8) == _MAGIC
    except OSError:
        return False


def being_written(path: str | os.PathLike[str]) -> bool:
    """Whether a writer is still writing ``path`` (an unfinished MCAP file whose writer holds
    its lock; without locks, one modified within :data:`RECENT_S`)."""
    p = Path(path)
    if finished(p):
        return False
    locked = _locked(p)
    if locked is not None:
        return locked and not finished(p)  # it may have finished in between
    try:
        age = time.time() - p.stat().st_mtime
    except OSError:
        return False
    return age < RECENT_S


__all__ = ["RECENT_S", "being_written", "finished", "hold"]
