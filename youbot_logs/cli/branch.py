"""``youbot-logs branch``: resume a logged session at an instant, run it on with a change."""

from __future__ import annotations

import argparse
import signal
from pathlib import Path
from types import FrameType

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn
from rich.table import Table

from youbot_logs.cli.codes import EXIT_INTERRUPTED
from youbot_logs.cli.common import print_json
from youbot_logs.cli.terminal import human_size, say
from youbot_logs.outputs import Output, check_outputs
from youbot_logs.recorder.branch import BranchResult, branch_log
from youbot_logs.recorder.session import Progress as SessionProgress


def run_branch(args: argparse.Namespace) -> int:
    out = Path(args.output)
    src = Path(args.log)
    check_outputs([Output(out)], force=args.force, inputs=[src])
    console = Console(stderr=True)
    show = not (args.quiet or args.json)
    interrupted = False

    def on_sigint(signum: int, frame: FrameType | None) -> None:
        nonlocal interrupted
        interrupted = True

    bar = Progress(
        TextColumn("[bold]branching[/]"),
        BarColumn(bar_width=10),
        TextColumn("{task.fields[sim]:>6.1f} s sim"),
        TextColumn("coverage {task.fields[cov]:>6.1%}"),
        TextColumn("plans {task.fields[ok]}/{task.fields[failed]} ok/failed"),
        console=console,
        disable=not show or not console.is_terminal,
        transient=True,
    )
    task = bar.add_task("branch", total=None, sim=0.0, cov=0.0, ok=0, failed=0)

    def progress(p: SessionProgress) -> None:
        bar.update(
            task,
            completed=p.sim_time,
            total=p.duration,
            sim=p.sim_time,
            cov=p.coverage,
            ok=p.plans_ok,
            failed=p.plans_failed,
        )

    def note(line: str) -> None:
        if not args.json:
            say(console, line)

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        with bar:
            res = branch_log(
                src,
                args.at,
                out,
                overrides=args.overrides,
                config_file=args.config,
                duration=args.duration,
                progress=progress,
                stop_requested=lambda: interrupted,
                note=note,
            )
    finally:
        signal.signal(signal.SIGINT, previous)
    if args.json:
        print_json(res.as_dict())
    else:
        render(res, Console())
    if res.summary.reason == "interrupted":
        say(
            console,
            f"interrupted: {out} is finished and readable up to {res.summary.sim_time:.1f} s",
        )
        return EXIT_INTERRUPTED
    return 0


def render(res: BranchResult, console: Console) -> None:
    s = res.summary
    t = Table(title=f"branched {res.path}", show_header=False)
    t.add_row("parent", f"{res.parent} (sha256 {res.parent_sha256[:12]}…)")
    t.add_row("branch point", f"{res.at:.2f} s (step {res.at_step})")
    changes = ", ".join(f"{k} = {b} (was {a})" for k, a, b in res.changes) or "none"
    t.add_row("changes", changes)
    resumed = "re-simulated from 0 s" if res.resumed_from is None else f"{res.resumed_from:.2f} s"
    t.add_row("resumed from", resumed)
    t.add_row("ended by", s.reason)
    t.add_row(
        "sim time", f"{s.sim_time:.1f} s ({s.sim_time - res.at:.1f} s after the branch point)"
    )
    t.add_row("coverage", f"{s.coverage:.1%} of the reachable free area")
    t.add_row("distance driven", f"{s.distance:.1f} m")
    t.add_row("collisions", str(s.collisions))
    t.add_row("plans ok / failed", f"{s.plans_ok} / {s.plans_failed}")
    t.add_row("messages", f"{s.messages:,}")
    t.add_row("file size", human_size(s.file_size))
    t.add_row("wall time", f"{res.wall_s:.2f} s")
    console.print(t)
