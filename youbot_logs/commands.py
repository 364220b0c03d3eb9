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
from youbot_logs.errors import LogError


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


def run_info(args: argparse.Namespace) -> int:
    from youbot_logs.log.info import info, render_info

    require(Path(args.log), SESSION_TOPICS)
    d = info(Path(args.log))
    if args.json:
        print_json(d)
    else:
        render_info(d, Console())
    return 0


def run_export(args: argparse.Namespace) -> int:
    from youbot_logs.log.reader import LogReader
    from youbot_logs.log.tables import export

    src = Path(args.log)
    with LogReader(src) as reader:
        reader.require_topics(EXPORT_TOPICS)
        damage = reader.problem if reader.damaged else None
    if damage is not None:
        Console(stderr=True).print(
            f"[yellow]{src}: damaged ({damage}); exporting what can be read[/]"
        )
    written = export(src, Path(args.output), fmt=args.format)
    console = Console()
    for path in written:
        console.print(f"wrote {path}")
    return 0


def run_recover(args: argparse.Namespace) -> int:
    from youbot_logs.log.recover import recover

    src, dst = Path(args.log), Path(args.output)
    if dst.exists() and not args.force:
        raise LogError(f"{dst}: already exists (use --force to overwrite)")
    report = recover(src, dst)
    if report.messages_kept == 0:
        dst.unlink(missing_ok=True)
        raise LogError(f"{src}: no complete chunk with messages to salvage")
    if args.json:
        print_json(report.as_dict())
    else:
        report.render(Console())
    return 0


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


def logged_config(reader: Any, path: Path) -> configmod.Config:
    """The configuration stored in a log's ``config.toml`` attachment."""
    attachments = reader.attachments()
    if "config.toml" not in attachments:
        raise LogError(f"{path}: has no config.toml attachment (not a youbot-logs recording?)")
    return configmod.loads(attachments["config.toml"].decode("utf-8"), source=f"{path}:config.toml")
