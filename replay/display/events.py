"""Logged events as one readable line each (``plan_failed: plan 3, 11 attempts, goal (-2.4,
1.3)``); the JSON details stay beside the line in the Rerun recording for those who want them.

An ``/events`` message has the event kind as its name and a JSON object of details as its text
(docs/log-format.md, Topics). :func:`event_line` knows the kinds the recorder writes and falls
back on ``key=value`` pairs for any other, and on the text itself when it is not a JSON object.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["event_line", "event_line_of", "parse_details"]


def parse_details(text: str) -> dict[str, Any] | None:
    """The JSON object of an event's text, or None when the text is not one."""
    try:
        value = json.loads(text)
    except ValueError:
        return None
    return value if isinstance(value, dict) else None


def _num(v: Any, fmt: str = ".1f") -> str:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return "?"
    return format(v, fmt)


def _xy(v: Any) -> str:
    if isinstance(v, list | tuple) and len(v) >= 2:
        return f"({_num(v[0])}, {_num(v[1])})"
    return "(?)"


def _plural(n: Any, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _reason(d: Mapping[str, Any]) -> str:
    """The planner's note, without the bare "ok" of a plain success."""
    r = str(d.get("reason") or "")
    r = r.removeprefix("ok; ").removeprefix("ok")
    return f"; {r}" if r else ""


def _target(d: Mapping[str, Any]) -> str:
    out = f"target {_xy(d.get('target'))}"
    if "candidates" in d:
        out += f" of {_plural(d['candidates'], 'candidate')}"
    if "half_angle_deg" in d:
        out += f", within ±{_num(d['half_angle_deg'], '.0f')}°"
    return out


def _plan_ok(d: Mapping[str, Any]) -> str:
    wps = d.get("waypoints")
    parts = [f"plan {d.get('counter', '?')}", f"{_num(d.get('length'))} m"]
    if isinstance(wps, list):
        parts.append(_plural(len(wps), "waypoint"))
    parts.append(f"goal {_xy(d.get('goal'))}")
    if d.get("attempts", 1) != 1:
        parts.append(_plural(d.get("attempts"), "attempt"))
    return ", ".join(parts) + _reason(d)


def _plan_failed(d: Mapping[str, Any]) -> str:
    return (
        f"plan {d.get('counter', '?')}, {_plural(d.get('attempts', '?'), 'attempt')}, "
        f"goal {_xy(d.get('goal'))}{_reason(d)}"
    )


def _nodes_added(d: Mapping[str, Any]) -> str:
    return f"plan {d.get('counter', '?')}: +{d.get('added', '?')} nodes ({d.get('nodes', '?')})"


def _session_end(d: Mapping[str, Any]) -> str:
    cov = d.get("coverage")
    parts = [
        f"{d.get('reason', '?')} at {_num(d.get('sim_time'))} s",
        f"coverage {_num(100.0 * cov if isinstance(cov, int | float) else None)} %",
        f"{_num(d.get('distance'))} m driven",
        f"plans {d.get('plans_ok', '?')} ok / {d.get('plans_failed', '?')} failed",
        _plural(d.get("collisions", "?"), "collision"),
    ]
    return ", ".join(parts)


_FORMATS: dict[str, Callable[[Mapping[str, Any]], str]] = {
    "target_chosen": _target,
    "plan_ok": _plan_ok,
    "plan_failed": _plan_failed,
    "nodes_added": _nodes_added,
    "waypoint_reached": lambda d: f"waypoint {_xy(d.get('waypoint'))}",
    "replan": lambda d: str(d.get("why", "?")),
    "collision": lambda d: f"at {_xy(d.get('pose'))}",
    "safety_stop": lambda d: f"at {_xy(d.get('pose'))}",
    "no_target": lambda d: "no reachable target left",
    "session_end": _session_end,
}


def _generic(d: Mapping[str, Any]) -> str:
    def short(v: Any) -> str:
        if isinstance(v, float):
            return _num(v, ".3g")
        if isinstance(v, list | dict):
            return "…" if len(v) > 3 else json.dumps(v, separators=(",", ":"))
        return str(v)

    return ", ".join(f"{k}={short(v)}" for k, v in d.items())


def event_line(kind: str, text: str) -> str:
    """One readable line for an event: ``kind: summary``.

    ``text`` is the event's logged text: a JSON object of details (summarized per kind), or any
    other text (shown as it is).
    """
    return event_line_of(kind, text, parse_details(text))


def event_line_of(kind: str, text: str, details: Mapping[str, Any] | None) -> str:
    """:func:`event_line` for a caller that has ``details = parse_details(text)`` already."""
    if details is None:
        return f"{kind}: {text}" if text else kind
    fmt = _FORMATS.get(kind, _generic)
    try:
        body = fmt(details)
    except (TypeError, ValueError, KeyError):  # odd details from a foreign log: say them plainly
        body = _generic(details)
    return f"{kind}: {body}" if body else kind
