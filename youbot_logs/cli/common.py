"""What every command shares: strict JSON on stdout, the topic check, the damage note."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import argparse

    from rich.console import Console

    from youbot_logs.log.reader import LogReader
    from youbot_logs.sources import LogSource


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


def source_for(
    path: Path,
    args: argparse.Namespace | None,
    own_topics: tuple[str, ...] = SESSION_TOPICS,
    *,
    verify: bool = False,
) -> LogSource:
    """The log a command reads, of any origin, through the one source interface
    (:func:`youbot_logs.sources.open_source`). It reads as a foreign bag when it is a rosbag2
    folder or its ``metadata.yaml``, when a foreign-bag option is given (``--scan-topic``,
    ``--fixed-frame``, ...: :mod:`youbot_logs.cli.bag_args`), or when an MCAP file lacks
    messages on ``own_topics`` (what the command needs of a youbot-logs recording)."""
    from youbot_logs.cli.bag_args import PLACE_OPTIONS, REPLAY_OPTIONS
    from youbot_logs.sources import open_source

    foreign = args is not None and any(
        getattr(args, n, None) for n in PLACE_OPTIONS + REPLAY_OPTIONS
    )
    return open_source(path, own_topics=own_topics, foreign=foreign, verify=verify)


def warn_damage(console: Console, src: LogSource, doing: str, *, already: bool = False) -> bool:
    """The one-line damage warning (:func:`damage_note`) when ``src`` is damaged, as far as read,
    and it was not said yet (``already``); returns whether it has been said."""
    if already or not src.damaged:
        return already
    from youbot_logs.cli.terminal import warn

    warn(console, damage_note(src.path, src.verdict.damage, doing))
    return True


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
    "print_json",
    "require",
    "source_for",
    "warn_damage",
    "writing_note",
]
