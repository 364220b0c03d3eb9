"""``youbot-logs replay A.mcap B.mcap ...``: one change, many logs, one table.

Each log is replayed exactly as a single replay would (its own logged configuration, then the
same ``--config`` and ``--set``), optionally in ``--jobs`` worker processes; results come back
in the order the logs were given. A log that cannot be replayed (missing, not MCAP, without the
needed topics) is one line on stderr and one ``error`` row, and the others still run.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich import box
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from youbot_logs import config as configmod
from youbot_logs.cli.codes import EXIT_DIFF, EXIT_ERROR
from youbot_logs.cli.common import damage_note, print_json
from youbot_logs.cli.terminal import say, warn
from youbot_logs.errors import LogError
from youbot_logs.replay.run import Outcome, replay_one
from youbot_logs.replay.summary import ReplayFailure, ReplaySummary

if TYPE_CHECKING:
    import pandas as pd


def replay_progress(unit: str, console: Console, show: bool) -> Progress:
    """The replay's progress bar: ``done/total unit`` and the elapsed time."""
    return Progress(
        TextColumn("[bold]replaying[/]"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn(unit),
        TimeElapsedColumn(),
        console=console,
        disable=not show or not console.is_terminal,
    )


def _ignore_sigint() -> None:
    """Worker processes leave Ctrl-C to the parent, which stops them (no traceback each)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _outcomes(args: argparse.Namespace, logs: list[str]) -> Iterator[Outcome]:
    if args.jobs <= 1 or len(logs) == 1:
        for log in logs:
            yield replay_one(log, args.config, args.overrides)
        return
    pool = cf.ProcessPoolExecutor(max_workers=min(args.jobs, len(logs)), initializer=_ignore_sigint)
    try:
        # the worker processes share the cores: each maps on its own thread (no second one)
        futures = [pool.submit(replay_one, log, args.config, args.overrides, False) for log in logs]
        for f in futures:
            yield f.result()
    except KeyboardInterrupt:
        for proc in list(getattr(pool, "_processes", {}).values()):  # no public way to stop them
            proc.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def run_replay_many(args: argparse.Namespace) -> int:
    """Replay every log of ``args.logs``; exit 1 if any failed, else 3 on ``--fail-on-diff``
    when any differs, else 0."""
    logs: list[str] = list(args.logs)
    if args.rrd:
        raise LogError(
            "--rrd writes one recording: replay one log for Rerun, or several with "
            "--json / --metrics"
        )
    # One bad --set or --config is one error, not one per log.
    cfg = configmod.Config()
    if args.config:
        cfg = configmod.load(args.config, base=cfg)
    cfg.with_overrides(args.overrides)

    console = Console(stderr=True)
    show = not (args.quiet or args.json)
    bar = replay_progress("logs", console, show)
    outcomes: list[ReplaySummary | ReplayFailure] = []
    maps: list[pd.DataFrame] = []
    plans: list[pd.DataFrame] = []
    with bar:
        task = bar.add_task("logs", total=len(logs))
        for outcome, m, p in _outcomes(args, logs):
            outcomes.append(outcome)
            if isinstance(outcome, ReplayFailure):
                say(console, f"youbot-logs: {outcome.error}")
            elif outcome.damaged:
                warn(
                    console,
                    damage_note(Path(outcome.log), outcome.damage, "replayed up to the damage"),
                )
            if m is not None and p is not None:
                maps.append(m.assign(log=outcome.log))
                plans.append(p.assign(log=outcome.log))
            bar.update(task, advance=1)

    failed = [o for o in outcomes if isinstance(o, ReplayFailure)]
    differ = [o for o in outcomes if not isinstance(o, ReplayFailure) and o.differs]
    summaries = [o.as_dict() for o in outcomes]
    out: dict[str, Any] = {
        "logs": summaries,
        "replayed": len(summaries) - len(failed),
        "differ": len(differ),
        "failed": len(failed),
    }
    if args.metrics:
        out["metrics"] = [str(x) for x in _write_tables(maps, plans, Path(args.metrics))]
    if args.json:
        print_json(out)
    else:
        render_many(out, Console())
        for x in out.get("metrics", []):
            say(console, f"wrote {x}")
    if failed:
        return EXIT_ERROR
    if args.fail_on_diff and differ:
        return EXIT_DIFF
    return 0


def _write_tables(maps: list[pd.DataFrame], plans: list[pd.DataFrame], target: Path) -> list[Path]:
    import pandas as pd

    from youbot_logs.cli.tables import write_tables

    def stack(frames: list[pd.DataFrame]) -> pd.DataFrame:
        if not frames:
            return pd.DataFrame({"log": []})
        df = pd.concat(frames, ignore_index=True)
        return df[["log", *[c for c in df.columns if c != "log"]]]

    return write_tables(stack(maps), stack(plans), target)


def _pct(v: Any) -> str:
    return "—" if v is None or v != v else f"{100.0 * float(v):.1f}"


def render_many(out: dict[str, Any], console: Console) -> None:
    """One row per log: what changed, and both maps against the ground truth."""
    t = Table(title=f"replay of {len(out['logs'])} logs", title_justify="left", box=box.SIMPLE_HEAD)
    t.add_column("log", no_wrap=True, overflow="ellipsis", ratio=1)
    for col in ("scans", "cells Δ", "IoU", "plans Δ", "coverage %", "false-free %"):
        t.add_column(col, justify="right", no_wrap=True, min_width=len(col))
    for s in out["logs"]:
        name = Path(s["log"]).name
        if "error" in s:
            t.add_row(name, "[red]error[/]", "", "", "", "", "")
            continue
        iou = s["occupied_iou_final"]
        t.add_row(
            name + (" [yellow]*[/]" if s["damaged"] else ""),
            str(s["scans"]),
            str(s["cells_changed_max"]),
            "—" if iou is None or iou != iou else f"{iou:.3f}",
            f"{s['plans_changed']}/{s['plans_compared']}",
            f"{_pct(s['coverage_logged'])}→{_pct(s['coverage_replayed'])}",
            f"{_pct(s['false_free_logged'])}→{_pct(s['false_free_replayed'])}",
        )
    console.print(t)
    for line in many_footer(out):
        say(console, line)


def many_footer(out: dict[str, Any]) -> list[str]:
    """The lines under the many-logs table (printed as lines, never folded into the table)."""
    lines = [
        f"{out['replayed']} replayed, {out['differ']} differ from their log, "
        f"{out['failed']} failed",
        "cells Δ: most cells whose class changed at one instant",
        "IoU: occupied cells at the end; plans Δ: changed / compared",
        "% logged→replayed, against the ground truth",
    ]
    if any(s.get("damaged") for s in out["logs"]):
        lines.append("*: damaged log, replayed up to its first damage")
    return lines
