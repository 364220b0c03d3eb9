"""``youbot-logs``: parse, run one command module, turn a known failure into one line.

Every known failure (a :class:`~youbot_logs.errors.YoubotLogsError`) becomes one line on stderr and
exit code 1; ``--debug`` shows the traceback instead. So does an OS error no command turned into
one (a write fault that came by another way than :func:`youbot_logs.outputs.staged`), and Rerun's
own log lines are off unless ``--debug`` (or ``RUST_LOG`` set by the user) asks for them.
SIGTERM and SIGHUP are taken as Ctrl-C (:mod:`youbot_logs.cli.stopping`): the command finishes
its file as after a Ctrl-C, says so in one line, and the process ends by that signal (exit
status 128 + its number: 143, 129; 130 for Ctrl-C). Each command lives in its own module of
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
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress

from youbot_logs.cli.codes import EXIT_ERROR, EXIT_OK, EXIT_USAGE, signal_exit
from youbot_logs.cli.parser import build_parser
from youbot_logs.cli.stopping import STOP_SIGNALS, Terminated, interruption_line, signals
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

DEFER_STOP = frozenset({"record"})
"""Commands that finish their file even when stopped while they start up
(:mod:`youbot_logs.cli.stopping`)."""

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


@contextmanager
def _rerun_quiet(debug: bool) -> Iterator[None]:
    """Rerun's own log lines (``re_log_encoding`` ... on a full disk) off, unless ``--debug``
    or the user's ``RUST_LOG`` asks for them: the command says what failed in its one line.
    Rerun reads ``RUST_LOG`` once, when it is loaded (by the command, after this)."""
    if debug or "RUST_LOG" in os.environ:
        yield
        return
    os.environ["RUST_LOG"] = "off"
    try:
        yield
    finally:
        os.environ.pop("RUST_LOG", None)


def _os_error_line(exc: OSError) -> str:
    from youbot_logs.outputs import fault_cause

    where = exc.filename if exc.filename is not None else None
    return (
        f"youbot-logs: {where}: {fault_cause(exc)}" if where else f"youbot-logs: {fault_cause(exc)}"
    )


def _run_command(args: argparse.Namespace) -> int:
    try:
        with signals(defer=args.command in DEFER_STOP), _rerun_quiet(args.debug):
            command = _command(args.command)
            _start_up_over()
            return int(command(args))
    except YoubotLogsError as exc:
        if args.debug:
            raise
        print(f"youbot-logs: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt as exc:
        if args.debug:
            raise
        signum = exc.signum if isinstance(exc, Terminated) else signal.SIGINT
        print(interruption_line(signum), file=sys.stderr)
        return signal_exit(signum)
    except BrokenPipeError:
        return EXIT_OK
    except OSError as exc:  # a fault of the machine no command put in its own words
        if args.debug:
            raise
        print(_os_error_line(exc), file=sys.stderr)
        return EXIT_ERROR


def _recording_open() -> bool:
    """Whether a Rerun recording may still have rows on their way (rerun loaded, and a sink of
    :mod:`youbot_logs.replay.display.rerun_out` not closed, or rerun loaded by something else)."""
    if "rerun" not in sys.modules:
        return False
    out = sys.modules.get("youbot_logs.replay.display.rerun_out")
    return out is None or out.open_recordings() > 0


def _rerun_stuck() -> bool:
    """Whether a Rerun file writer failed with its stream stuck (see
    :func:`youbot_logs.replay.display.rerun_out.stuck_recordings`): the interpreter's teardown (and
    rerun's exit handler) would wait on it forever."""
    out = sys.modules.get("youbot_logs.replay.display.rerun_out")
    stuck: Callable[[], int] | None = getattr(out, "stuck_recordings", None)
    return stuck is not None and stuck() > 0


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
    """The console script: :func:`main`, and after an interruption the process ends by the
    signal that stopped it (SIGINT: status 130 in the shell, so that a shell loop around it
    stops as well; SIGTERM 143, SIGHUP 129)."""
    global _gc_paused
    if gc.isenabled():
        gc.disable()
        _gc_paused = True
    try:
        code, command = _main(None)
    finally:
        _start_up_over()
    by = code - 128
    if by in (signal.SIGINT, *STOP_SIGNALS):
        sys.stdout.flush()
        sys.stderr.flush()
        signal.signal(by, signal.SIG_DFL)
        os.kill(os.getpid(), by)
    if _rerun_stuck():
        for stream in (sys.stdout, sys.stderr):
            with suppress(OSError, ValueError):
                stream.flush()
        os._exit(code)
    if command in FAST_EXIT:
        _exit_now(code)
    sys.exit(code)


__all__ = ["COMMANDS", "main", "run"]
