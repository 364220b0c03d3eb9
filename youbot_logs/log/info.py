"""``info(path)``: what a session log holds, as a JSON-ready dict and as a rich table."""

from __future__ import annotations

import os
from typing import Any

from rich import box
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from youbot_logs.log.damage import Loss, TopicLoss, by_topic, span_text
from youbot_logs.log.messages import Log, Record
from youbot_logs.log.reader import LogReader
from youbot_logs.terminal import human_size, say

SESSION_METADATA = "youbot_logs"
"""Name of the metadata record with the format version, versions, scene, strategy and seed."""
SESSION_END = "session_end"
"""Kind of the ``/events`` record that closes a session."""


def _seconds(ns: int | None) -> float | None:
    return None if ns is None else ns / 1e9


def _maybe_int(v: str | None) -> int | str | None:
    if v is None:
        return None
    try:
        return int(v)
    except ValueError:
        return v


def info(path: str | os.PathLike[str] | LogReader, *, quick: bool = False) -> dict[str, Any]:
    """Summary of a log as plain JSON-serializable data.

    Unless ``quick``, every chunk is decompressed and checked (CRC, records) against the summary
    first, like ``mcap doctor``: the figures are what the file really holds, and a chunk that
    fails is reported as damage. ``quick`` trusts a summary section that checks out on its own
    (its CRC, statistics and chunk headers).

    Keys: ``path, file_bytes, profile, library, indexed, verified, damaged, damage, readable``
    (bytes, lost_bytes, chunks, messages), ``losses`` (offset, length, reason, start_ns, end_ns,
    messages, topics), ``lost_records``, ``start_s, end_s, duration_s, message_count,
    chunk_count``, ``topics`` (list of topic, type, count, rate_hz, first_s, last_s), ``scene,
    strategy, seed, format_version`` (from the ``youbot_logs`` metadata record), ``metadata`` and
    ``attachments`` (names), ``session`` (details of the last ``session_end`` event, or None)
    and ``session_end_s``.
    """
    reader = path if isinstance(path, LogReader) else LogReader(path)
    if not quick:
        reader.verify()
    meta = reader.metadata()
    session_meta = meta.get(SESSION_METADATA, {})
    session: dict[str, Any] | None = None
    session_end_s: float | None = None
    events = reader.summary.topics.get("/events")
    if events is not None and events.count:
        # session_end is the last event: look in the last chunk(s) first, then everywhere
        found = [(t, r) for _, t, r in reader.last_messages("/events") if _is_end(r)]
        if not found:
            found = [(t, r) for _, t, r in reader.iter_messages(["/events"]) if _is_end(r)]
        if found:
            t, rec = found[-1]
            assert isinstance(rec, Log)
            session = rec.details()
            session_end_s = t / 1e9
    s = reader.summary  # after reading: includes anything found damaged on the way
    topics = [
        {
            "topic": ti.topic,
            "type": ti.type_name,
            "count": ti.count,
            "rate_hz": ti.rate_hz,
            "first_s": _seconds(ti.first_ns),
            "last_s": _seconds(ti.last_ns),
        }
        for ti in s.topics.values()
    ]
    return {
        "path": str(s.path),
        "file_bytes": s.file_bytes,
        "profile": s.profile,
        "library": s.library,
        "indexed": s.indexed,
        "verified": s.verified,
        "damaged": s.damaged,
        "damage": s.damage,
        "readable": {
            "bytes": s.readable_bytes,
            "lost_bytes": s.lost_bytes,
            "chunks": s.chunk_count,
            "messages": s.message_count,
        },
        "losses": [x.as_dict() for x in s.losses],
        "lost_records": list(s.lost_records),
        "start_s": _seconds(s.start_ns),
        "end_s": _seconds(s.end_ns),
        "duration_s": s.duration_s,
        "message_count": s.message_count,
        "chunk_count": s.chunk_count,
        "topics": topics,
        "scene": session_meta.get("scene"),
        "strategy": session_meta.get("strategy"),
        "seed": _maybe_int(session_meta.get("seed")),
        "format_version": session_meta.get("format_version"),
        "metadata": sorted(meta),
        "attachments": list(s.attachment_names),
        "session": session,
        "session_end_s": session_end_s,
    }


def _is_end(rec: Record) -> bool:
    return isinstance(rec, Log) and rec.name == SESSION_END


def _fmt(v: float | None, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def render_info(d: dict[str, Any], console: Console | None = None) -> Table:
    """A rich table of :func:`info`'s dict: one row per topic, the session in title and
    caption. Printed to ``console`` when one is given; returned either way."""
    who = ", ".join(
        f"{k} {d[k]}" for k in ("scene", "strategy", "seed") if d.get(k) not in (None, "")
    )
    title = escape(f"{d['path']}" + (f" ({who})" if who else ""))
    table = Table(title=title, title_justify="left", caption_justify="left", box=box.SIMPLE_HEAD)
    rows = [
        (
            str(t["topic"]),
            str(t["type"]).replace("/msg/", "/"),
            str(t["count"]),
            _fmt(t["rate_hz"], ".2f"),
            _fmt(t["first_s"], ".3f"),
            _fmt(t["last_s"], ".3f"),
        )
        for t in d["topics"]
    ]
    headers = ("topic", "type", "count", "Hz", "first s", "last s")
    # Every column but the type keeps its full width; the type gives way (ellipsis) on a
    # narrow terminal.
    widths = [max([len(h), *(len(r[i]) for r in rows)]) for i, h in enumerate(headers)]
    table.add_column("topic", style="bold", no_wrap=True, min_width=widths[0])
    width = console.width if console is not None else 80
    room = width - sum(w for i, w in enumerate(widths) if i != 1) - 3 * len(headers) - 2
    table.add_column("type", overflow="ellipsis", no_wrap=True, max_width=max(12, room))
    for i, col in enumerate(headers[2:], start=2):
        table.add_column(col, justify="right", no_wrap=True, min_width=widths[i])
    for r in rows:
        table.add_row(*r)
    caption = [
        f"{d['message_count']} messages, {d['chunk_count']} chunks, "
        f"{d['duration_s']:.3f} s, {human_size(d['file_bytes'])}"
    ]
    if d.get("session") is not None:
        res = ", ".join(f"{k}={_brief(v)}" for k, v in sorted(d["session"].items()))
        caption.append(f"session end at {_fmt(d['session_end_s'], '.3f')} s: {res}")
    elif not d["damaged"]:
        caption.append("no session_end event")
    if d["attachments"]:
        caption.append(f"attachments: {', '.join(d['attachments'])}")
    table.caption = escape("\n".join(caption))
    if console is not None:
        console.print(table)
        for line in damage_lines(d):
            say(console, line, style="bold red" if line.startswith("DAMAGED") else None)
    return table


def damage_lines(d: dict[str, Any]) -> list[str]:
    """What :func:`render_info` prints below the table of a damaged file: one line each (never
    folded into the table's width)."""
    if not d["damaged"]:
        return []
    r = d["readable"]
    lines = [
        f"DAMAGED: {d['damage']}",
        f"readable: {r['bytes']} of {d['file_bytes']} bytes ({r['chunks']} chunks, "
        f"{r['messages']} messages); {r['lost_bytes']} bytes lost",
    ]
    for topic, tl in by_topic(_losses(d)).items():
        n = "?" if tl.messages is None else str(tl.messages)
        what = "message" if n == "1" else "messages"
        lines.append(f"lost {topic}: {n} {what}, {', '.join(span_text(x) for x in tl.spans)}")
    lines.extend(f"lost: {name}" for name in d.get("lost_records", []))
    lines.append("salvage it with `youbot-logs recover`")
    return lines


def _losses(d: dict[str, Any]) -> list[Loss]:
    return [
        Loss(
            x["offset"],
            x["length"],
            x["reason"],
            x["start_ns"],
            x["end_ns"],
            tuple(
                TopicLoss(t["topic"], t["messages"], t["start_ns"], t["end_ns"])
                for t in x["topics"]
            ),
        )
        for x in d.get("losses", [])
    ]


def _brief(v: Any) -> str:
    """A session-result value for humans: floats to 4 significant digits (``--json`` keeps all)."""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def print_info(d: dict[str, Any], console: Console | None = None) -> None:
    """Print :func:`render_info` to ``console`` (a new stdout console by default)."""
    render_info(d, console or Console())


__all__ = ["SESSION_END", "SESSION_METADATA", "damage_lines", "info", "print_info", "render_info"]
