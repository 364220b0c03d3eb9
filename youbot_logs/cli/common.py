"""What every command shares: strict JSON on stdout, the topic check, the damage note."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from youbot_logs.log.reader import LogReader


def json_safe(value: Any) -> Any:
    """``value`` with NaN / inf floats turned into None, so the output is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return json_safe(value.item())
    return value


def print_json(obj: Any) -> None:
    """Exactly one JSON object on stdout."""
    sys.stdout.write(json.dumps(json_safe(obj), sort_keys=True) + "\n")


SESSION_TOPICS = ("/pose", "/scan")
"""Every youbot-logs recording has these; a file without them is not one."""
EXPORT_TOPICS = ("/pose", "/scan", "/cmd_vel", "/events")


def require(path: Path, topics: tuple[str, ...]) -> None:
    """LogError (one line naming the file) unless ``path`` holds messages on ``topics``."""
    from youbot_logs.log.reader import LogReader

    with LogReader(path) as reader:
        reader.require_topics(topics)


_looked_at: dict[tuple[str, int, int], LogReader] = {}


def _key(path: Path) -> tuple[str, int, int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return (str(path.resolve()), st.st_size, st.st_mtime_ns)


def keep_open(path: Path, reader: LogReader) -> None:
    """Hand ``reader`` (just opened to look at ``path``) on to the command's :func:`open_log`,
    so that a command opens its log's index once."""
    key = _key(path)
    if key is not None:
        _looked_at.clear()
        _looked_at[key] = reader


def open_log(path: Path) -> LogReader:
    """The :class:`LogReader` of ``path``: the one :func:`keep_open` handed on, if the file is
    unchanged since, else a new one."""
    from youbot_logs.log.reader import LogReader

    key = _key(path)
    kept = _looked_at.pop(key, None) if key is not None else None
    _looked_at.clear()
    return kept if kept is not None else LogReader(path)


def damage_note(path: Path, damage: str | None, doing: str) -> str:
    """The one-line warning every command prints when it reads a damaged file."""
    return f"{path}: damaged ({damage or 'incomplete file'}); {doing}"


def writing_note(reader: LogReader, doing: str) -> str | None:
    """The one line every command prints when it reads a log that a recorder is still writing
    (None for any other file): never "damaged", and what is there is used."""
    s = reader.summary
    if not s.being_written:
        return None
    last = "no chunk yet" if s.end_ns is None else f"last chunk at {s.end_ns / 1e9:.1f} s"
    return f"{reader.path}: being written ({last}); {doing}"


__all__ = [
    "EXPORT_TOPICS",
    "SESSION_TOPICS",
    "damage_note",
    "json_safe",
    "keep_open",
    "open_log",
    "print_json",
    "require",
    "writing_note",
]
