"""Ctrl-C, SIGTERM and SIGHUP: one way to stop every command.

SIGTERM (what ``timeout``, systemd, docker and Ray send) and SIGHUP (a closed terminal) are taken
as Ctrl-C: while a command runs (:func:`signals`) they raise :class:`Terminated`, a
:class:`KeyboardInterrupt`, so every command finishes its file on them as on a Ctrl-C; the
command then ends with 128 + the signal's number (:func:`youbot_logs.cli.codes.signal_exit`).

``record`` finishes a log even when it is stopped before the recording starts (while Python
loads the simulator and numba warms up, seconds on a busy machine): with ``defer=True`` the
first stop signal is only noted (:func:`pending`), and the session stops at its first step; a
second one stops at once.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from types import FrameType

STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
"""Taken as Ctrl-C."""


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where Ctrl-C's KeyboardInterrupt would be."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_pending: int | None = None
_deferring = False


def pending() -> int | None:
    """The stop signal that came while :func:`signals` deferred it (None if none did)."""
    return _pending


def stop_now(signum: int) -> None:
    """Raise what signal ``signum`` raises in a command: KeyboardInterrupt or Terminated."""
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(signum)


def _on_signal(signum: int, frame: FrameType | None) -> None:
    global _pending
    if _deferring and _pending is None:
        _pending = signum
        os.write(2, b"youbot-logs: stopping once the recording has started (again: at once)\n")
        return
    stop_now(signum)


@contextlib.contextmanager
def signals(*, defer: bool = False) -> Iterator[None]:
    """SIGTERM and SIGHUP raise :class:`Terminated` while the block runs (the handlers there
    were come back after); with ``defer``, the first stop signal, Ctrl-C included, is only
    noted (:func:`pending`). Only in the main thread, and never where a signal came in ignored
    (``nohup`` ignores SIGHUP, a background job of a script SIGINT: they stay ignored)."""
    global _pending, _deferring
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    wanted = (signal.SIGINT, *STOP_SIGNALS) if defer else STOP_SIGNALS
    previous: dict[signal.Signals, object] = {}
    for sig in wanted:
        if signal.getsignal(sig) is not signal.SIG_IGN:
            previous[sig] = signal.signal(sig, _on_signal)
    _pending, _deferring = None, defer
    try:
        yield
    finally:
        _pending, _deferring = None, False
        for sig, handler in previous.items():
            signal.signal(sig, handler)  # type: ignore[arg-type]


def interruption_line(signum: int) -> str:
    """The one line of a command that a signal stopped."""
    if signum == signal.SIGINT:
        return "youbot-logs: interrupted"
    return f"youbot-logs: stopped by {signal.Signals(signum).name}"


__all__ = ["STOP_SIGNALS", "Terminated", "interruption_line", "pending", "signals", "stop_now"]
