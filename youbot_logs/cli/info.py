"""``youbot-logs info``: verify a log, then its topics and session as a table (or ``--json``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich import box
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from youbot_logs.cli.common import SESSION_TOPICS, print_json, source_for, writing_note
from youbot_logs.cli.terminal import human_size, say
from youbot_logs.errors import LogError
from youbot_logs.log.damage import Verdict, by_topic, loss_text
from youbot_logs.log.info import LogInfo
from youbot_logs.log.schemas import short_name

if TYPE_CHECKING:
    from youbot_logs.bag.info import BagInfo


def run_info(args: argparse.Namespace) -> int:
    from youbot_logs.sources import info_of

    src = source_for(Path(args.log), args, SESSION_TOPICS, verify=not args.quick)
    found = info_of(src)
    if args.json:
        print_json(found.to_json())
    else:
        render_info(found, Console())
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


def render_info(info: LogInfo | BagInfo, console: Console | None = None) -> Table:
    """A rich table of what :func:`youbot_logs.sources.info_of` found: one row per topic, the
    session (an own log) or the files and TF tree (a foreign bag) in title and caption, the
    damage lines below. Printed to ``console`` when one is given; returned either way."""
    if isinstance(info, LogInfo):
        table = _own_table(info, console.width if console is not None else 80)
        notes = info.contents.notes
    else:
        from youbot_logs.cli.foreign import bag_table

        table = bag_table(info)
        notes = info.contents.notes if info.contents is not None else ()
    if console is not None:
        console.print(table)
        if info.verdict is not None:
            for line in damage_lines(info.verdict):
                say(console, line, style="bold red" if line.startswith("DAMAGED") else None)
        for note in notes:
            say(console, f"note: {note}")
    return table


def _own_table(d: LogInfo, width: int) -> Table:
    """The table of a session log, for a terminal ``width`` wide."""
    who = ", ".join(
        f"{label} {v}"
        for v, label in ((d.scene, "scene"), (d.strategy, "strategy"), (d.seed, "random seed"))
        if v not in (None, "")
    )
    title = escape(f"{d.path}" + (f" ({who})" if who else ""))
    table = Table(title=title, title_justify="left", caption_justify="left", box=box.SIMPLE_HEAD)
    rows = [
        (
            t.topic,
            _short(t.type_name),
            str(t.count),
            _fmt(t.rate_hz, ".2f"),
            _fmt(t.first_s, ".3f"),
            _fmt(t.last_s, ".3f"),
        )
        for t in d.topics
    ]
    headers = ("topic", "type", "count", "Hz", "first s", "last s")
    # Every column but the type keeps its full width; the type gives way (ellipsis) on a
    # narrow terminal.
    widths = [max([len(h), *(len(r[i]) for r in rows)]) for i, h in enumerate(headers)]
    table.add_column("topic", style="bold", no_wrap=True, min_width=widths[0])
    room = width - sum(w for i, w in enumerate(widths) if i != 1) - 3 * len(headers) - 2
    table.add_column("type", overflow="ellipsis", no_wrap=True, max_width=max(12, room))
    for i, col in enumerate(headers[2:], start=2):
        table.add_column(col, justify="right", no_wrap=True, min_width=widths[i])
    for r in rows:
        table.add_row(*r)
    caption = [
        f"{_count(d.message_count, 'message')}, {_count(d.chunk_count, 'chunk')}, "
        f"{d.duration_s:.3f} s, {human_size(d.file_bytes)}"
    ]
    if d.session is not None:
        res = ", ".join(f"{k}={_brief(v)}" for k, v in sorted(d.session.items()))
        caption.append(f"session end at {_fmt(d.session_end_s, '.3f')} s: {res}")
    elif not d.damaged and not d.being_written:
        caption.append("no session_end event")
    if d.attachments:
        caption.append(f"attachments: {', '.join(d.attachments)}")
    b = d.branch
    if b is not None:
        what = ", ".join(b.changes) or "no change"
        sha = str(b.parent_sha256 or "")[:12]
        caption.append(
            f"branch of {b.parent} (sha256 {sha}…) at {_fmt(b.at_s, '.2f')} s (--at {b.at}): {what}"
        )
    table.caption = escape("\n".join(caption))
    return table


def _count(n: int, what: str) -> str:
    """``1 message``, ``2 messages``."""
    return f"{n} {what}" if n == 1 else f"{n} {what}s"


def damage_lines(v: Verdict) -> list[str]:
    """What :func:`render_info` prints below the table of a damaged file: one line each (never
    folded into the table's width)."""
    if not v.damaged:
        return []
    lines = [
        f"DAMAGED: {v.damage}",
        f"readable: {v.readable_bytes} of {v.file_bytes} bytes ({v.chunk_count} chunks, "
        f"{v.message_count} messages); {v.lost_bytes} bytes lost",
    ]
    lines.extend(f"lost {loss_text(tl)}" for tl in by_topic(v.losses).values())
    lines.extend(f"lost: {name}" for name in v.lost_records)
    lines.append("salvage it with `youbot-logs recover`")
    return lines


def _brief(v: Any) -> str:
    """A session-result value for humans: floats to 4 significant digits (``--json`` keeps all)."""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


__all__ = ["damage_lines", "render_info", "run_info"]
