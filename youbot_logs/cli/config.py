"""``youbot-logs config``: the defaults' (or a log's) configuration as TOML."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from youbot_logs import config as configmod
from youbot_logs.log.logged import logged_config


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


__all__ = ["run_config"]
