"""``youbot-logs recover``: salvage a damaged log into a valid one, and say what was lost."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich import box
from rich.console import Console
from rich.table import Table

from youbot_logs.cli.codes import EXIT_LOST
from youbot_logs.cli.common import print_json
from youbot_logs.log.damage import UNKNOWN_TOPIC, TopicLosses, span_text
from youbot_logs.log.recover import RecoverReport
from youbot_logs.outputs import Output, check_outputs


def run_recover(args: argparse.Namespace) -> int:
    from youbot_logs.log.recover import recover

    src, dst = Path(args.log), Path(args.output)
    check_outputs([Output(dst)], force=args.force, inputs=[src])
    report = recover(src, dst, require_messages=True)
    if args.json:
        print_json(report.as_dict())
    else:
        render_report(report, Console())
    return EXIT_LOST if report.lost else 0


def report_table(report: RecoverReport) -> Table:
    """Per topic: messages kept, messages lost and when."""
    lost = report.lost_by_topic
    table = Table(
        title=f"recovered {report.in_path} -> {report.out_path}",
        title_justify="left",
        box=box.SIMPLE_HEAD,
    )
    table.add_column("topic", style="bold", no_wrap=True)
    table.add_column("kept", justify="right", no_wrap=True)
    table.add_column("lost", justify="right", no_wrap=True)
    table.add_column("lost at")
    for topic in [*report.messages, *(t for t in lost if t not in report.messages)]:
        tl = lost.get(topic)
        table.add_row(
            "(unknown topics)" if topic == UNKNOWN_TOPIC else topic,
            str(report.messages.get(topic, 0)),
            "" if tl is None else ("unknown" if tl.messages is None else str(tl.messages)),
            "" if tl is None else _spans(tl),
        )
    return table


def render_report(report: RecoverReport, console: Console) -> Table:
    """The :func:`report_table`, then the report's lines (never folded into the table)."""
    table = report_table(report)
    console.print(table)
    for line in report.describe().splitlines()[1:]:
        console.print(line, soft_wrap=True, markup=False, highlight=False)
    return table


def _spans(tl: TopicLosses) -> str:
    parts = [span_text(s) for s in tl.spans[:2]]
    if len(tl.spans) > 2:
        parts.append(f"+{len(tl.spans) - 2} more")
    return ", ".join(parts)


__all__ = ["render_report", "report_table", "run_recover"]
