"""``youbot-logs``: parse, run one command module, turn a known failure into one line.

Every known failure (a :class:`~youbot_logs.errors.YoubotLogsError`) becomes one line on stderr and
exit code 1; ``--debug`` shows the traceback instead. Each command lives in its own module of
this package and is imported only when it runs, so its heavy dependencies (pybullet, rerun,
pandas, numba) load only for the commands that need them.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Callable, Sequence

from youbot_logs.cli.codes import EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from youbot_logs.cli.parser import build_parser
from youbot_logs.errors import YoubotLogsError

COMMANDS: dict[str, tuple[str, str]] = {
    "record": ("youbot_logs.cli.record", "run_record"),
    "replay": ("youbot_logs.cli.replay", "run_replay"),
    "view": ("youbot_logs.cli.view", "run_view"),
    "info": ("youbot_logs.cli.info", "run_info"),
    "export": ("youbot_logs.cli.export", "run_export"),
    "recover": ("youbot_logs.cli.recover", "run_recover"),
    "compare": ("youbot_logs.cli.compare", "run_compare"),
    "campaign": ("youbot_logs.cli.campaign", "run_campaign"),
    "config": ("youbot_logs.cli.config", "run_config"),
}
"""Command name -> (module, function taking the parsed arguments and returning the exit code)."""


def _command(name: str) -> Callable[[argparse.Namespace], int]:
    module, func = COMMANDS[name]
    run: Callable[[argparse.Namespace], int] = getattr(importlib.import_module(module), func)
    return run


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``youbot-logs`` console script: the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(_command(args.command)(args))
    except YoubotLogsError as exc:
        if args.debug:
            raise
        print(f"youbot-logs: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        if args.debug:
            raise
        print("youbot-logs: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK


def run() -> None:
    """The console script: :func:`main`, and after an interruption the process ends by SIGINT
    (status 130 in the shell) so that a shell loop around it stops as well."""
    code = main()
    if code == EXIT_INTERRUPTED:
        sys.stdout.flush()
        sys.stderr.flush()
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGINT)
    sys.exit(code)


__all__ = ["COMMANDS", "main", "run"]
