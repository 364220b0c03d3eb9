"""``info``, ``export``, ``recover`` and ``config``: thin wrappers over :mod:`youbot_logs.log`."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from rich.console import Console

from youbot_logs import config as configmod
from youbot_logs.log.logged import logged_config
from youbot_logs.outputs import Output, check_output_folder, check_outputs
from youbot_logs.terminal import say, warn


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


def run_info(args: argparse.Namespace) -> int:
    from youbot_logs.log.info import info, render_info
    from youbot_logs.log.reader import LogReader

    reader = LogReader(Path(args.log))
    if not args.quick:
        reader.verify()
    reader.require_topics(SESSION_TOPICS)
    d = info(reader, quick=True)  # verified above (or trusted with --quick)
    if args.json:
        print_json(d)
    else:
        render_info(d, Console())
    return 0


def run_export(args: argparse.Namespace) -> int:
    from youbot_logs.log.reader import LogReader
    from youbot_logs.log.tables import TABLES, export

    src, out = Path(args.log), Path(args.output)
    check_output_folder(out, [out / f"{n}.{args.format}" for n in TABLES], force=args.force)
    err = Console(stderr=True)
    reader = LogReader(src)
    reader.require_topics(EXPORT_TOPICS)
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


def run_recover(args: argparse.Namespace) -> int:
    from youbot_logs.log.recover import recover

    src, dst = Path(args.log), Path(args.output)
    check_outputs([Output(dst)], force=args.force, inputs=[src])
    report = recover(src, dst, require_messages=True)
    if args.json:
        print_json(report.as_dict())
    else:
        report.render(Console())
    from youbot_logs.cli import EXIT_LOST

    return EXIT_LOST if report.lost else 0


def run_config(args: argparse.Namespace) -> int:
    if args.log:
        from youbot_logs.log.reader import LogReader

        with LogReader(Path(args.log)) as reader:
            cfg = logged_config(reader, Path(args.log))
    else:
        cfg = configmod.Config()
    if args.config:
        cfg = configmod.load(args.config, base=cfg)
    cfg = cfg.with_overrides(args.overrides)
    sys.stdout.write(cfg.to_toml())
    return 0
