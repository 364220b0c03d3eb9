"""``youbot-logs record``: options → :func:`~youbot_logs.recorder.record.prepare_session` → a
progress bar and the summary table."""

from __future__ import annotations

import argparse
import contextlib
import gc
import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn
from rich.table import Table

from youbot_logs import stack
from youbot_logs.cli import stopping
from youbot_logs.cli.codes import signal_exit
from youbot_logs.cli.common import print_json
from youbot_logs.cli.serve import keep_serving, serving
from youbot_logs.cli.terminal import human_size, say, warn
from youbot_logs.errors import LogError, OutputError, ViewerUnavailable
from youbot_logs.log import live
from youbot_logs.outputs import Output, check_outputs
from youbot_logs.recorder.observe import SessionObserver
from youbot_logs.recorder.record import prepare_session, resolve_config, warm_up
from youbot_logs.recorder.session import Progress as SessionProgress
from youbot_logs.recorder.session import SessionSummary

if TYPE_CHECKING:
    from youbot_logs.replay.display.viewer import WebViewer


def run_record(args: argparse.Namespace) -> int:
    out = Path(args.output)
    # The log is written in place (not renamed into place): a killed recording stays on disk
    # under its name, for `recover`.
    check_outputs([Output(out)], force=args.force)
    if live.being_written(out):  # --force must not cut another recorder's file under it
        raise OutputError(f"{out}: another recorder is writing it; choose another output")
    cfg = resolve_config(args.preset, args.config, args.strategy, args.overrides, world=args.world)

    # Ctrl-C, SIGTERM or SIGHUP: the session stops at the next step and finishes the file.
    # One that came while the command started up (youbot_logs.cli.stopping defers it) stops
    # the session at its first step, so that `timeout -s TERM 3 youbot-logs record` leaves a
    # finished log however slow the start; a second one stops at once.
    stopped_by: int | None = None

    def on_stop(signum: int, frame: FrameType | None) -> None:
        nonlocal stopped_by
        if stopped_by is not None:
            stopping.stop_now(signum)
        stopped_by = signum

    console = Console(stderr=True)
    show = not (args.quiet or args.json)
    bar = _progress_bar(console, show)
    task = bar.add_task("record", total=args.duration, sim=0.0, cov=0.0, msgs=0, ok=0, failed=0)

    def progress(p: SessionProgress) -> None:
        bar.update(
            task,
            completed=p.sim_time,
            sim=p.sim_time,
            cov=p.coverage,
            msgs=p.messages,
            ok=p.plans_ok,
            failed=p.plans_failed,
        )

    session = prepare_session(
        out,
        cfg,
        scene=args.scene,
        seed=args.seed,
        duration=args.duration,
        until_coverage=args.until_coverage,
        start=args.start,
        preset=args.preset,
        progress=progress,
        stop_requested=lambda: stopped_by is not None,
    )
    session.realtime = getattr(args, "realtime", None)

    def record() -> int:
        nonlocal stopped_by
        with console.status(stack.WARM_UP_NOTE) if show else contextlib.nullcontext():
            warm_up(cfg)
        # Everything loaded so far (numba's compiler state above all) lives until the process ends:
        # out of the collector's sight, no collection walks it again, nor the one at exit (0.3 s).
        gc.freeze()
        stopped_by = stopping.pending()
        previous = {sig: signal.signal(sig, on_stop) for sig in _stop_signals()}
        wall = time.perf_counter()
        try:
            with bar, _salvage_hint(out):
                summary = session.run()
                bar.update(
                    task,
                    completed=summary.sim_time,
                    sim=summary.sim_time,
                    cov=summary.coverage,
                    msgs=summary.messages,
                )
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        wall = time.perf_counter() - wall
        for line in session.observer_failures:
            warn(console, f"{line}; the recording went on without it")
        if args.json:
            d = summary.as_dict()
            d["wall_time"] = wall
            print_json(d)
        else:
            render_summary(summary, wall, Console())
        if summary.reason == "interrupted":
            signum = stopped_by if stopped_by is not None else signal.SIGINT
            how = (
                "interrupted"
                if signum == signal.SIGINT
                else f"stopped by {signal.Signals(signum).name}"
            )
            say(console, f"{how}: {out} is finished and readable up to {summary.sim_time:.1f} s")
            return signal_exit(signum)  # 130 after Ctrl-C: a shell loop of recordings stops too
        return 0

    with serving(args, console) as viewer:
        observers = _observers(args, console, viewer, out.stem)
        session.observers = observers
        try:
            code = record()
        except BaseException:
            if not session.ran:
                for obs in observers:  # the session never started: nobody else closes them
                    obs.close(None)
            raise
        if code == 0:
            keep_serving(viewer, console)
    return code


def _progress_bar(console: Console, show: bool) -> Progress:
    """The recording's progress bar (sim time, coverage, messages, plans), on a terminal."""
    return Progress(
        TextColumn("[bold]recording[/]"),
        BarColumn(bar_width=10),
        TextColumn("{task.fields[sim]:>6.1f}/{task.total:.0f} s sim"),
        TextColumn("coverage {task.fields[cov]:>6.1%}"),
        TextColumn("{task.fields[msgs]:>7,} msgs"),
        TextColumn("plans {task.fields[ok]}/{task.fields[failed]} ok/failed"),
        console=console,
        disable=not show or not console.is_terminal,
        transient=False,
    )


def _observers(
    args: argparse.Namespace, console: Console, viewer: WebViewer | None, name: str
) -> list[SessionObserver]:
    """The live outputs the options ask for, started (a port in use: one line, exit 1;
    ``--connect`` to nothing: a warning, and the recording goes on without it)."""
    observers: list[SessionObserver] = []
    port = getattr(args, "foxglove", None)
    if port is not None:
        from youbot_logs.recorder.foxglove_live import FoxgloveLive

        fox = FoxgloveLive(port)
        say(console, f"Foxglove: connect to {fox.url} (Open connection > Foxglove WebSocket)")
        observers.append(fox)
    url = getattr(args, "connect", None)
    if not (url or viewer is not None or getattr(args, "spawn", False)):
        return observers
    if not getattr(args, "debug", False):
        # Rerun's SDK logs to stderr from its own threads (a viewer that went away: ERROR
        # lines); the user gets this command's one line instead, Rerun's with --debug.
        os.environ.setdefault("RUST_LOG", "off")
    from youbot_logs.replay.display.live import LiveRerun

    def tell(text: str) -> None:
        warn(console, text)

    try:
        if viewer is not None:
            observers.append(LiveRerun.serve(viewer, tell, name=name))
        elif url:
            try:
                observers.append(LiveRerun.connect(url, tell, name=name))
                say(console, f"streaming live to {url}")
            except ViewerUnavailable as exc:
                warn(console, f"--connect: {exc}; recording without a live view")
        else:
            try:
                observers.append(LiveRerun.spawn(tell, name=name))
            except ViewerUnavailable as exc:
                raise ViewerUnavailable(
                    f"--spawn: {exc}; use --serve (and an SSH port forward) or --connect URL"
                ) from None
    except BaseException:
        for obs in observers:
            obs.close(None)
        raise
    return observers


@contextlib.contextmanager
def _salvage_hint(out: Path) -> Iterator[None]:
    """A write fault of the log (disk full) says, in its one line, that what was recorded
    before it stays in ``out`` for ``recover``."""
    try:
        yield
    except LogError as exc:
        text = str(exc)
        if not text.startswith(f"{out}: cannot write") or not _has_bytes(out):
            raise
        raise LogError(
            f"{text}; the recording up to it stays there: salvage it with "
            f"`youbot-logs recover {out} -o OUT.mcap`"
        ) from None


def _has_bytes(path: Path) -> bool:
    try:
        return path.stat().st_size > 0
    except OSError:
        return False


def _stop_signals() -> list[signal.Signals]:
    """What stops a recording as Ctrl-C does: SIGINT, SIGTERM and SIGHUP, unless SIGTERM or
    SIGHUP came in ignored (SIGHUP under ``nohup`` stays ignored)."""
    return [signal.SIGINT] + [
        s for s in (signal.SIGTERM, signal.SIGHUP) if signal.getsignal(s) is not signal.SIG_IGN
    ]


def render_summary(s: SessionSummary, wall: float, console: Console) -> None:
    """The end-of-recording table."""
    t = Table(title=f"recorded {s.path}", show_header=False, title_justify="left")
    t.add_column(style="bold")
    t.add_column(justify="right")
    t.add_row("ended by", s.reason)
    t.add_row(
        "sim time",
        f"{s.sim_time:.1f} s ({s.sim_time / wall:.0f}x real time)"
        if wall > 0
        else f"{s.sim_time:.1f} s",
    )
    t.add_row("coverage", f"{s.coverage:.1%} of the reachable free area")
    t.add_row("distance driven", f"{s.distance:.1f} m")
    t.add_row("collisions", str(s.collisions))
    t.add_row("plans ok / failed", f"{s.plans_ok} / {s.plans_failed}")
    t.add_row("scans", f"{s.scans:,}")
    t.add_row("messages", f"{s.messages:,}")
    t.add_row("file size", human_size(s.file_size))
    console.print(t)


__all__ = ["render_summary", "run_record"]
