"""Flushing a Rerun recording into its ``.rrd`` file, and telling a full disk from a slow writer.

Rerun's file writer logs a write error and ends; a flush then fails without the cause, or, when it
was already queued, waits for ever (rerun-sdk 0.41). :func:`flush_to_file` waits in steps and
probes the folder while the file stops growing.
"""

from __future__ import annotations

import contextlib
import errno
import os
from pathlib import Path
from typing import Final

import rerun as rr

from youbot_logs.errors import RerunOutputError

_STUCK: list[rr.RecordingStream] = []
"""Streams whose file writer died with a flush on its way (see :func:`flush_to_file`): kept
referenced, because dropping one (or rerun's exit handler) would wait on it forever."""


def stuck_recordings() -> int:
    """How many recordings failed with their stream stuck: the process must then end without
    the interpreter's teardown (``os._exit``), which would wait on them forever."""
    return len(_STUCK)


FLUSH_POLL_S: Final = 1.0
FLUSH_STALL_S: Final = 120.0
"""How long an ``.rrd`` may stop growing, while a flush waits on it and a test write in its
folder succeeds, before the writer is taken for dead."""


def flush_to_file(rec: rr.RecordingStream, path: Path) -> None:
    """Flush ``rec`` into ``path``, or raise :class:`RerunOutputError` naming it and the cause
    when the file cannot be written (disk full, quota, I/O error, read-only file system).

    Rerun's file writer logs a write error and ends; the flush then either fails ("File-writer
    thread shut down prematurely", naming no cause) or, when it was already queued, waits
    forever (rerun-sdk 0.41). So the flush waits in steps, and while the file stops growing a
    test write beside it tells a dead writer (the write fails too, and says why) from a slow
    one. A stuck stream is kept in :data:`_STUCK` (see :func:`stuck_recordings`)."""
    size = _size(path)
    still = 0.0
    while True:
        try:
            rec.flush(timeout_sec=FLUSH_POLL_S)
            return
        except RuntimeError as exc:  # what the bindings raise
            if "timed out" not in str(exc).lower():
                rec.disconnect()  # the writer is gone: nothing waits on it
                raise RerunOutputError(
                    f"{path}: cannot write ({_write_probe(path) or 'the Rerun file writer failed'})"
                ) from None
        now = _size(path)
        if now != size:
            size, still = now, 0.0
            continue
        still += FLUSH_POLL_S
        cause = _write_probe(path)
        if cause is None and still < FLUSH_STALL_S:
            continue
        _STUCK.append(rec)
        raise RerunOutputError(
            f"{path}: cannot write ({cause or f'nothing written for {still:.0f} s'})"
        )


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return -1


def _write_probe(path: Path) -> str | None:
    """Why a write beside ``path`` fails (``No space left on device``), or None when it does
    not: 64 KiB written to ``PATH.probe``, synced and removed."""
    probe = path.with_name(path.name + ".probe")
    try:
        if os.statvfs(path.parent).f_flag & os.ST_RDONLY:
            return os.strerror(errno.EROFS)
        with open(probe, "wb") as f:
            f.write(bytes(64 << 10))
            f.flush()
            os.fsync(f.fileno())
    except OSError as exc:
        return os.strerror(exc.errno) if exc.errno else str(exc)
    finally:
        with contextlib.suppress(OSError):
            probe.unlink()
    return None


__all__ = ["FLUSH_POLL_S", "FLUSH_STALL_S", "flush_to_file", "stuck_recordings"]
