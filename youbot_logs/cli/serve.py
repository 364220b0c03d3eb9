"""``--serve`` for ``replay``, ``view`` and ``compare``: Rerun's web viewer on 127.0.0.1.

:func:`serving` starts a :class:`~youbot_logs.replay.display.rerun_out.WebViewer` (when
``args.serve``),
prints the URL to open and how to reach it over SSH, and stops it when the command fails or is
interrupted; :func:`keep_serving` holds it up after the command's work is done, until Ctrl-C.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import TYPE_CHECKING

from rich.console import Console

from youbot_logs.cli.terminal import say

if TYPE_CHECKING:
    from youbot_logs.replay.display import rerun_out as ro


def ssh_hint(viewer: ro.WebViewer) -> str:
    """The port forward that shows this viewer on another machine's browser."""
    p, g = viewer.port, viewer.grpc_port
    return f"ssh -L {p}:127.0.0.1:{p} -L {g}:127.0.0.1:{g} THIS_HOST"


@contextlib.contextmanager
def serving(args: argparse.Namespace, console: Console) -> Iterator[ro.WebViewer | None]:
    """The started viewer with ``--serve`` (else None); stopped on the way out, also on
    Ctrl-C, SIGTERM and SIGHUP (:func:`youbot_logs.cli.main.signals` raises those as Ctrl-C),
    so no server outlives the command."""
    if not getattr(args, "serve", False):
        yield None
        return
    from youbot_logs.replay.display import rerun_out as ro

    viewer = ro.WebViewer(args.port)
    try:
        viewer.start()
        say(console, f"Rerun web viewer: {viewer.url}")
        say(console, f"(127.0.0.1 only; from another machine: {ssh_hint(viewer)})", style="dim")
        yield viewer
    finally:
        viewer.stop()


def keep_serving(viewer: ro.WebViewer | None, console: Console) -> None:
    """Keep the viewer up until Ctrl-C, which ends the command as an interruption (exit
    status 130, like every command); returns at once without ``--serve``."""
    if viewer is None:
        return
    say(console, f"serving {viewer.url} — Ctrl-C to stop")
    if threading.current_thread() is threading.main_thread():
        # Ctrl-C must stop it even where SIGINT came in ignored (a job started with `&`).
        signal.signal(signal.SIGINT, signal.default_int_handler)
    viewer.wait()


__all__ = ["keep_serving", "serving", "ssh_hint"]
