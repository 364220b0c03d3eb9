"""``youbot-logs view``: a log of any origin (:mod:`youbot_logs.sources`) ->
:func:`youbot_logs.replay.display.view.source_to_rerun` -> a viewer or an ``.rrd``."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

from youbot_logs.cli._no_pandas import without_pandas
from youbot_logs.cli.common import SESSION_TOPICS, source_for, warn_damage
from youbot_logs.cli.serve import keep_serving, serving
from youbot_logs.cli.terminal import human_size, say
from youbot_logs.errors import LogError
from youbot_logs.outputs import Output, check_outputs, staged
from youbot_logs.replay.display import rerun_out as ro
from youbot_logs.replay.display.view import source_to_rerun, source_view_blueprint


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
    from youbot_logs.cli.foreign import options
    from youbot_logs.sources import require_messages

    path = Path(args.log)
    rrd = Path(args.rrd) if args.rrd else None
    src = source_for(path, args, SESSION_TOPICS)
    require_messages(src)
    opts = options(args)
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

    blueprint = source_view_blueprint(src)
    if rrd is not None:
        with (
            staged([rrd], keep_on_interrupt=True) as (tmp,),
            ro.RerunSink.to_file(tmp, blueprint, name=path.stem, serve=viewer) as out,
            bar,
        ):
            n, shown, left_out = source_to_rerun(src, out, opts, progress)
    elif viewer is not None:
        with ro.RerunSink.serve(blueprint, viewer, name=path.stem) as out, bar:
            n, shown, left_out = source_to_rerun(src, out, opts, progress)
    else:
        try:
            sink = ro.RerunSink.spawn(blueprint, name=path.stem)
        except ro.ViewerUnavailable as exc:
            raise LogError(
                f"{path}: {exc}; use --rrd OUT.rrd and open it with `rerun OUT.rrd` where "
                "there is a display"
            ) from None
        with sink as out, bar:
            n, shown, left_out = source_to_rerun(src, out, opts, progress)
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


__all__ = ["run_view"]
