"""``youbot-logs view``: a log of any origin (:mod:`youbot_logs.sources`) ->
:func:`youbot_logs.replay.display.view.source_to_rerun` -> a viewer or an ``.rrd``."""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

from youbot_logs.cli._no_pandas import without_pandas
from youbot_logs.cli.common import SESSION_TOPICS, source_for, warn_damage, writing_note
from youbot_logs.cli.serve import keep_serving, serving
from youbot_logs.cli.terminal import human_size, say, warn
from youbot_logs.errors import LogError
from youbot_logs.log import live
from youbot_logs.log.reader import LogReader
from youbot_logs.outputs import Output, check_outputs, staged
from youbot_logs.replay.display import rerun_out as ro
from youbot_logs.replay.display.view import (
    VIEW_TOPICS,
    ViewDrawer,
    source_to_rerun,
    source_view_blueprint,
)

if TYPE_CHECKING:
    from youbot_logs.replay.display.blueprints import Framed


def shown_topics(reader: LogReader) -> tuple[list[str], list[str]]:
    """The log's topics with messages that ``view`` shows, and those it leaves out."""
    have = [t for t, i in reader.summary.topics.items() if i.count]
    return [t for t in have if t in VIEW_TOPICS], [t for t in have if t not in VIEW_TOPICS]


@contextlib.contextmanager
def _sink(
    path: Path, rrd: Path | None, viewer: ro.WebViewer | None, blueprint: Framed | None = None
) -> Iterator[ro.RerunSink]:
    """Where ``view`` draws: ``--rrd`` (staged; streamed to ``viewer`` too), ``--serve``'s
    viewer, or a spawned native viewer; with ``blueprint`` (default: an own log's view)."""
    bp = blueprint if blueprint is not None else ro.view_blueprint()
    if rrd is not None:
        with (
            staged([rrd], keep_on_interrupt=True) as (tmp,),
            ro.RerunSink.to_file(tmp, bp, name=path.stem, serve=viewer) as out,
        ):
            yield out
    elif viewer is not None:
        with ro.RerunSink.serve(bp, viewer, name=path.stem) as out:
            yield out
    else:
        try:
            sink = ro.RerunSink.spawn(bp, name=path.stem)
        except ro.ViewerUnavailable as exc:
            raise LogError(
                f"{path}: {exc}; use --rrd OUT.rrd and open it with `rerun OUT.rrd` where "
                "there is a display"
            ) from None
        with sink as out:
            yield out


def _follow(path: Path, rrd: Path | None, console: Console, viewer: ro.WebViewer | None) -> int:
    """``view --follow``: what the log holds, then each chunk as it lands, until the recorder
    finishes it (or lets go of it unfinished); Ctrl-C stops following (exit 130)."""
    from youbot_logs.log.follow import Follower

    with _sink(path, rrd, viewer) as out:
        drawer = ViewDrawer(out)

        def idle() -> None:  # everything there is is drawn: send it
            drawer.flush_series()
            out.flush_rows()

        follower = Follower(path, idle=idle)
        if live.being_written(path):
            say(console, f"{path}: being written; following it (Ctrl-C stops)")
        n = 0
        for topic, t_ns, rec in follower.messages(VIEW_TOPICS):
            drawer.draw(topic, t_ns, rec)
            n += 1
        drawer.flush_series()
    last = follower.last_chunk_ns
    upto = "" if last is None else f" up to {last / 1e9:.1f} s"
    if follower.unfinished:
        warn(
            console,
            f"{path}: the recorder stopped before finishing it{upto}; salvage it with "
            "`youbot-logs recover`",
        )
    where = f"wrote {rrd}" if rrd is not None else "sent"
    say(console, f"{where} {n:,} messages of {path} ({follower.chunks} chunks{upto})")
    return 0


def run_view(args: argparse.Namespace) -> int:
    rrd = Path(args.rrd) if args.rrd else None
    if rrd is not None:
        check_outputs([Output(rrd, "--rrd")], force=args.force, inputs=[Path(args.log)])
    console = Console(stderr=True)
    # Rerun output and no table: the command runs without pandas (youbot_logs.cli._no_pandas).
    with without_pandas(), serving(args, console) as viewer:
        code = _view(args, console, viewer)
        keep_serving(viewer, console)
    return code


def _view(args: argparse.Namespace, console: Console, viewer: ro.WebViewer | None) -> int:
    from youbot_logs.cli.foreign import options, something_drawn
    from youbot_logs.sources import require_messages

    path = Path(args.log)
    follow = bool(getattr(args, "follow", False))
    if follow and live.being_written(path):  # its first chunks may not be there yet
        return _follow(path, Path(args.rrd) if args.rrd else None, console, viewer)
    rrd = Path(args.rrd) if args.rrd else None
    src = source_for(path, args, SESSION_TOPICS)
    require_messages(src)
    if follow and src.own:
        return _follow(path, rrd, console, viewer)
    opts = options(args)
    note = writing_note(src.reader, "showing what is there (--follow draws the rest as it lands)")
    if note is not None:
        say(console, note)
    warned = warn_damage(console, src, "showing what can be read")
    bar = Progress(
        TextColumn("[bold]converting[/]"),
        BarColumn(),
        MofNCompleteColumn(),
        console=console,
        disable=not console.is_terminal,  # a bar is for a person at a terminal, not a log file
    )
    task = bar.add_task("view", total=None)

    def progress(done: int, total: int) -> None:
        bar.update(task, completed=done, total=total)

    with _sink(path, rrd, viewer, source_view_blueprint(src)) as out, bar:
        n, shown, left_out = source_to_rerun(src, out, opts, progress)
        if not src.own:
            something_drawn(path, n, left_out)  # inside: a staged .rrd is left behind no more
    warn_damage(console, src, "what could be read is shown", already=warned)
    skipped = f"; not shown: {', '.join(left_out)}" if left_out else ""
    if rrd is not None:
        size = human_size(rrd.stat().st_size)
        say(
            Console(),
            f"wrote {rrd} ({size}, {n:,} messages of {', '.join(shown)}{skipped}); "
            f"open it with `rerun {rrd}`",
        )
    else:
        say(console, f"sent {n:,} messages of {', '.join(shown)}{skipped}")
    return 0


__all__ = ["run_view", "shown_topics"]
