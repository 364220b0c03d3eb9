"""``youbot-logs export``: a log's pandas tables as Parquet or CSV files in a folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console

from youbot_logs.cli.common import EXPORT_TOPICS, damage_note, open_log, writing_note
from youbot_logs.cli.terminal import say, warn
from youbot_logs.outputs import check_output_folder


def run_export(args: argparse.Namespace) -> int:
    from youbot_logs.cli import foreign
    from youbot_logs.log.tables import TABLES, export

    src, out = Path(args.log), Path(args.output)
    if foreign.is_foreign(src, args, EXPORT_TOPICS):
        return foreign.run_export(args)
    check_output_folder(out, [out / f"{n}.{args.format}" for n in TABLES], force=args.force)
    err = Console(stderr=True)
    reader = open_log(src)
    reader.require_topics(EXPORT_TOPICS)
    note = writing_note(reader, "exporting what is there")
    if note is not None:
        say(err, note)
    warned = reader.damaged
    if warned:
        warn(err, damage_note(src, reader.problem, "exporting what can be read"))
    written = export(reader, out, fmt=args.format, force=args.force)
    if reader.damaged and not warned:
        warn(err, damage_note(src, reader.problem, "the tables hold what could be read"))
    console = Console()
    for path in written:
        say(console, f"wrote {path}")
    return 0


__all__ = ["run_export"]
