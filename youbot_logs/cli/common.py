"""What every command shares: strict JSON on stdout, the topic check, the damage note."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any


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


def damage_note(path: Path, damage: str | None, doing: str) -> str:
    """The one-line warning every command prints when it reads a damaged file."""
    return f"{path}: damaged ({damage or 'incomplete file'}); {doing}"


__all__ = ["EXPORT_TOPICS", "SESSION_TOPICS", "damage_note", "json_safe", "print_json", "require"]
