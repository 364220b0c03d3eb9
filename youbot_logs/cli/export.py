"""``youbot-logs export``: a log's pandas tables as Parquet or CSV files in a folder; a log of
any origin (:mod:`youbot_logs.sources`): an own log's session tables, a foreign bag's table per
topic of a known type."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console

from youbot_logs.cli.common import EXPORT_TOPICS, source_for, warn_damage, writing_note
from youbot_logs.cli.terminal import say, warn
from youbot_logs.errors import LogError
from youbot_logs.outputs import check_output_folder


def run_export(args: argparse.Namespace) -> int:
    from youbot_logs.sources import export_tables, export_targets

    out = Path(args.output)
    try:
        src = source_for(Path(args.log), args, EXPORT_TOPICS)
    except LogError:  # as for an own log: the output folder first, then the input
        from youbot_logs.log.tables import TABLES

        check_output_folder(out, [out / f"{n}.{args.format}" for n in TABLES], force=args.force)
        raise
    check_output_folder(out, export_targets(src, out, args.format), force=args.force)
    err = Console(stderr=True)
    note = writing_note(src.reader, "exporting what is there")
    if note is not None:
        say(err, note)
    warned = warn_damage(err, src, "exporting what can be read")
    done = export_tables(src, out, fmt=args.format, force=args.force)
    warn_damage(err, src, "the tables hold what could be read", already=warned)
    console = Console()
    for path in done.written:
        say(console, f"wrote {path}")
    for topic, why in done.skipped:
        warn(err, f"skipped {topic}: {why}")
    return 0


__all__ = ["run_export"]
