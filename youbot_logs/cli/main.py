"""``youbot-logs``: parse, run one command module, turn a known failure into one line.

Every known failure (a :class:`~youbot_logs.errors.YoubotLogsError`) becomes one line on stderr and
exit code 1; ``--debug`` shows the traceback instead. Each command lives in its own module of
this package and is imported only when it runs, so its heavy dependencies (pybullet, rerun,
pandas, numba) load only for the commands that need them.

As a process (:func:`run`, the console script), start-up and exit are kept short too: the
cyclic garbage collector is off while the command's modules are imported (tens of thousands of
objects that live until the end, and would be walked by every collection), and ``info`` and
``replay`` end without the interpreter's teardown (see :func:`_exit_now`).
"""

from __future__ import annotations

import argparse
import atexit
import gc
import importlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence

from youbot_logs.cli.codes import EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from youbot_logs.cli.parser import build_parser
from youbot_logs.errors import YoubotLogsError

COMMANDS: dict[str, tuple[str, str]] = {
    "record": ("youbot_logs.cli.record", "run_record"),
    "replay": ("youbot_logs.cli.replay", "run_replay"),
    "branch": ("youbot_logs.cli.branch", "run_branch"),
    "view": ("youbot_logs.cli.view", "run_view"),
    "info": ("youbot_logs.cli.info", "run_info"),
    "export": ("youbot_logs.cli.export", "run_export"),
    "recover": ("youbot_logs.cli.recover", "run_recover"),
    "compare": ("youbot_logs.cli.compare", "run_compare"),
    "campaign": ("youbot_logs.cli.campaign", "run_campaign"),
    "config": ("youbot_logs.cli.config", "run_config"),
}
"""Command name -> (module, function taking the parsed arguments and returning the exit code)."""


FAST_EXIT = frozenset({"info", "replay"})
"""Commands whose process ends without the interpreter's teardown (:func:`_exit_now`)."""

_gc_paused = False
"""True while :func:`run` keeps the collector off for the start-up."""


def _command(name: str) -> Callable[[argparse.Namespace], int]:
    module, func = COMMANDS[name]
    run: Callable[[argparse.Namespace], int] = getattr(importlib.import_module(module), func)
    return run


def _start_up_over() -> None:
    """After the command's imports: the collector back on (when :func:`run` turned it off), with
    everything loaded so far out of its sight (``gc.freeze``: modules, classes and functions
    live until the process ends anyway)."""
    global _gc_paused
    if _gc_paused:
        _gc_paused = False
        gc.freeze()
        gc.enable()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``youbot-logs`` console script: the exit code."""
    return _main(argv)[0]


def _main(argv: Sequence[str] | None) -> tuple[int, str | None]:
    """:func:`main`, and the command that ran."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE, None
    return _run_command(args), args.command


def _run_command(args: argparse.Namespace) -> int:
    try:
        command = _command(args.command)
        _start_up_over()
        return int(command(args))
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


def _recording_open() -> bool:
    """Whether a Rerun recording may still have rows on their way (rerun loaded, and a sink of
    :mod:`youbot_logs.replay.display.rerun_out` not closed, or rerun loaded by something else)."""
    if "rerun" not in sys.modules:
        return False
    out = sys.modules.get("youbot_logs.replay.display.rerun_out")
    return out is None or out.open_recordings() > 0


def _exit_now(code: int) -> None:
    """End the process with ``code`` now, without the interpreter's teardown, when that is safe;
    else return (and the caller exits as usual).

    After a replay the teardown (deallocating every module, numba's compiler state and the JIT's
    code, rerun's, pyarrow's and pandas' objects, a last full collection) takes 0.2-0.4 s, and
    frees nothing the operating system would not. What a normal exit does that matters is done
    here first: every ``atexit`` handler (logging's flush, ``weakref.finalize`` callbacks,
    numba's, llvmlite's, rerun's), then stdout and stderr are flushed. Only when no other Python
    thread is alive (nothing left to join) and every Rerun recording was closed (its rows are
    written: :func:`youbot_logs.replay.display.rerun_out.open_recordings`); a flush that fails (a
    closed
    pipe) leaves the exit to the interpreter, as before.
    """
    run_exitfuncs = getattr(atexit, "_run_exitfuncs", None)
    if run_exitfuncs is None or threading.active_count() > 1 or _recording_open():
        return
    run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        return
    os._exit(code)


def run() -> None:
    """The console script: :func:`main`, and after an interruption the process ends by SIGINT
    (status 130 in the shell) so that a shell loop around it stops as well."""
    global _gc_paused
    if gc.isenabled():
        gc.disable()
        _gc_paused = True
    try:
        code, command = _main(None)
    finally:
        _start_up_over()
    if code == EXIT_INTERRUPTED:
        sys.stdout.flush()
        sys.stderr.flush()
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGINT)
    if command in FAST_EXIT:
        _exit_now(code)
    sys.exit(code)


__all__ = ["COMMANDS", "main", "run"]
