"""``youbot-logs info``: verify a log, then its topics and session as a table (or ``--json``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from rich import box
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from youbot_logs.cli.common import SESSION_TOPICS, print_json, source_for, writing_note
from youbot_logs.cli.terminal import human_size, say
from youbot_logs.errors import LogError
from youbot_logs.log.damage import Loss, TopicLoss, by_topic, loss_text
from youbot_logs.log.schemas import short_name


def run_info(args: argparse.Namespace) -> int:
    from youbot_logs.sources import info_of

    src = source_for(Path(args.log), args, SESSION_TOPICS, verify=not args.quick)
    d = info_of(src)
    if args.json:
        print_json(d)
    else:
        render_info(d, Console())
        note = writing_note(src.reader, "these figures are what it holds so far")
        if note is not None:
            say(Console(), note, style="bold")
    return 0


def _fmt(v: float | None, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def _short(type_name: str) -> str:
    """``pkg/msg/Type`` as ``pkg/Type`` for the table (a name that is not one, unchanged)."""
    try:
        return short_name(type_name)
    except LogError:
        return type_name


def render_info(d: dict[str, Any], console: Console | None = None) -> Table:
    """A rich table of :func:`youbot_logs.sources.info_of`'s dict: one row per topic, the
    session (an own log) or the files and TF tree (a foreign bag) in title and caption, the
    damage lines below. Printed to ``console`` when one is given; returned either way."""
    if d.get("kind", "own") != "own":
        from youbot_logs.cli.foreign import bag_table

        table = bag_table(d)
        if console is not None:
            console.print(table)
            _print_damage(d, console)
        return table
    who = ", ".join(
        f"{label} {d[k]}"
        for k, label in (("scene", "scene"), ("strategy", "strategy"), ("seed", "random seed"))
        if d.get(k) not in (None, "")
    )
    title = escape(f"{d['path']}" + (f" ({who})" if who else ""))
    table = Table(title=title, title_justify="left", caption_justify="left", box=box.SIMPLE_HEAD)
    rows = [
        (
            str(t["topic"]),
            _short(str(t["type"])),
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
        f"{_count(d['message_count'], 'message')}, {_count(d['chunk_count'], 'chunk')}, "
        f"{d['duration_s']:.3f} s, {human_size(d['file_bytes'])}"
    ]
    if d.get("session") is not None:
        res = ", ".join(f"{k}={_brief(v)}" for k, v in sorted(d["session"].items()))
        caption.append(f"session end at {_fmt(d['session_end_s'], '.3f')} s: {res}")
    elif not d["damaged"] and not d.get("being_written"):
        caption.append("no session_end event")
    if d["attachments"]:
        caption.append(f"attachments: {', '.join(d['attachments'])}")
    b = d.get("branch")
    if b is not None:
        what = ", ".join(b["changes"]) or "no change"
        sha = str(b["parent_sha256"] or "")[:12]
        caption.append(
            f"branch of {b['parent']} (sha256 {sha}…) at {_fmt(b['at_s'], '.2f')} s "
            f"(--at {b['at']}): {what}"
        )
    table.caption = escape("\n".join(caption))
    if console is not None:
        console.print(table)
        _print_damage(d, console)
    return table


def _print_damage(d: dict[str, Any], console: Console) -> None:
    """The damage lines and the notes below a table (an own log's or a bag's)."""
    for line in damage_lines(d):
        say(console, line, style="bold red" if line.startswith("DAMAGED") else None)
    for note in d.get("notes", []):
        say(console, f"note: {note}")


def _count(n: int, what: str) -> str:
    """``1 message``, ``2 messages``."""
    return f"{n} {what}" if n == 1 else f"{n} {what}s"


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
    lines.extend(f"lost {loss_text(tl)}" for tl in by_topic(_losses(d)).values())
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


__all__ = ["damage_lines", "render_info", "run_info"]
