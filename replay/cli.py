"""``youbot-logs replay``: re-map and re-plan a log, report, write Rerun and metric tables."""

from __future__ import annotations

import argparse
import contextlib
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from rich.console import Console
from rich.table import Table

from replay import rerun_out as ro
from replay.batch import log_summary, replay_progress
from replay.engine import ReplayResult
from replay.run import ReplayInputs, open_inputs, replay_log, replayed_key
from youbot_logs import stack
from youbot_logs.cli import EXIT_DIFF
from youbot_logs.commands import print_json
from youbot_logs.errors import LogError
from youbot_logs.log.reader import LogReader
from youbot_logs.mapping import OccupancyGrid


class RerunReplaySink:
    """The engine's :class:`~replay.engine.Sink` over a :class:`~replay.rerun_out.RerunSink`."""

    def __init__(self, out: ro.RerunSink) -> None:
        self.out = out

    def maps(
        self, t: float, logged: OccupancyGrid, replayed: OccupancyGrid, diff: NDArray[np.uint8]
    ) -> None:
        self.out.log_map(
            ro.LOGGED_MAP, t, logged.to_ros(), logged.spec.corner, logged.spec.resolution
        )
        rs = replayed.spec
        self.out.log_map(ro.REPLAYED_MAP, t, replayed.to_ros(), rs.corner, rs.resolution)
        self.out.log_diff(ro.DIFF, t, diff, rs.corner, rs.resolution)

    def scan(self, t: float, points_xy: NDArray[np.float64]) -> None:
        self.out.log_scan(ro.SCAN, t, points_xy)

    def pose(self, t: float, pose: tuple[float, float, float]) -> None:
        self.out.log_pose(ro.ROBOT, t, *pose)

    def plans(
        self,
        t: float,
        logged: NDArray[np.float64],
        replayed: NDArray[np.float64],
        goal: tuple[float, float],
    ) -> None:
        self.out.log_path(ro.LOGGED_PLAN, t, logged, ro.LOGGED_COLOR)
        self.out.log_path(ro.REPLAYED_PLAN, t, replayed, ro.REPLAYED_COLOR)
        self.out.log_goal(ro.GOAL, t, goal)

    def event(self, t: float, kind: str, text: str) -> None:
        self.out.log_event(t, kind, text)

    def metrics(self, table: pd.DataFrame) -> None:
        cols = {
            c: table[c].to_numpy(dtype=np.float64) for c in table.columns if c not in ("t", "scans")
        }
        self.out.log_scalars(ro.METRICS, table["t"].to_numpy(dtype=np.float64), cols)


def _open_sink(args: argparse.Namespace, console: Console) -> ro.RerunSink | None:
    if args.rrd:
        return ro.RerunSink.to_file(args.rrd, ro.replay_blueprint(), name=Path(args.log).stem)
    if args.json:
        return None
    try:
        return ro.RerunSink.spawn(ro.replay_blueprint(), name=Path(args.log).stem)
    except ro.ViewerUnavailable as exc:
        console.print(
            f"[yellow]{exc}[/]; the summary follows: use --rrd OUT.rrd and open it with "
            "`rerun OUT.rrd` where there is a display",
            soft_wrap=True,
        )
        return None


def write_metrics(result: ReplayResult, target: Path) -> list[Path]:
    """The per-instant table at ``target`` and the per-plan table beside it
    (``NAME_plans.EXT``)."""
    return write_tables(result.maps, result.plans, target)


def write_tables(maps: pd.DataFrame, plans: pd.DataFrame, target: Path) -> list[Path]:
    """``maps`` at ``target`` (``.parquet`` or ``.csv``) and ``plans`` at ``NAME_plans.EXT``."""
    suffix = target.suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise LogError(f"--metrics {target}: the file name must end in .parquet or .csv")
    plans_path = target.with_name(f"{target.stem}_plans{target.suffix}")
    for df, path in ((maps, target), (plans, plans_path)):
        try:
            if suffix == ".parquet":
                df.to_parquet(path, index=False)
            else:
                df.to_csv(path, index=False)
        except OSError as exc:
            raise LogError(f"{path}: cannot write metrics ({exc.strerror or exc})") from None
    return [target, plans_path]


def run_replay(args: argparse.Namespace) -> int:
    if len(args.logs) > 1:
        from replay.batch import run_replay_many

        return run_replay_many(args)
    args.log = args.logs[0]
    path = Path(args.log)
    console = Console(stderr=True)
    with LogReader(path) as reader:
        inputs = open_inputs(reader, path, args.config, args.overrides)
        _print_changes(inputs, console, quiet=args.json)
        if inputs.damaged:
            console.print(
                f"[yellow]{path}: damaged ({inputs.damage}); replaying what can be read[/]"
            )
        sink = _open_sink(args, console)
        show = not (args.quiet or args.json)
        with console.status(stack.WARM_UP_NOTE) if show else contextlib.nullcontext():
            stack.warm_up(inputs.cfg)
        bar = replay_progress("scans", console, show)
        task = bar.add_task("replay", total=inputs.scans_in_log or None)
        try:
            with bar:
                result = replay_log(
                    reader,
                    inputs,
                    sink=RerunReplaySink(sink) if sink is not None else None,
                    progress=(lambda n: bar.update(task, completed=n)) if show else None,
                )
        except KeyboardInterrupt:
            if args.rrd:
                console.print(f"{args.rrd}: closed with the replay up to the interruption")
            raise
        finally:
            if sink is not None:
                sink.close()
    summary = log_summary(result, inputs, path)
    if args.rrd:
        summary["rrd"] = str(args.rrd)
    if args.metrics:
        summary["metrics"] = [str(p) for p in write_metrics(result, Path(args.metrics))]
    if args.json:
        print_json(summary)
    else:
        render_summary(summary, Console())
        if inputs.damaged:
            console.print(
                f"replayed {result.scans:,} scans (sim time 0 to {result.sim_time_s:.1f} s) of a "
                f"damaged log; the rest of the file is unreadable; {result.unresolved} logged map "
                "states or plans whose scans were lost were skipped"
            )
        if args.rrd:
            size = Path(args.rrd).stat().st_size / 1e6
            console.print(f"wrote {args.rrd} ({size:.1f} MB): open it with `rerun {args.rrd}`")
        for m in summary.get("metrics", []):
            console.print(f"wrote {m}")
    if args.fail_on_diff and result.differs:
        return EXIT_DIFF
    return 0


def _print_changes(inputs: ReplayInputs, console: Console, quiet: bool) -> None:
    if quiet:
        return
    changes = inputs.logged.diff(inputs.cfg)
    if not changes:
        console.print("configuration: as logged (every difference must be zero)")
        return
    for key, old, new in changes:
        note = "" if replayed_key(key) else " [yellow](not re-run by a replay: no effect)[/]"
        console.print(f"{key}: {old!r} → {new!r}{note}")


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "—" if math.isnan(v) else f"{v:.4f}"
    return str(v)


def render_summary(s: dict[str, Any], console: Console) -> None:
    """The replay's headline table: logged vs replayed."""
    t = Table(title=f"replay of {s['log']}", title_justify="left")
    t.add_column("metric", style="bold")
    t.add_column("logged", justify="right")
    t.add_column("replayed", justify="right")
    t.add_row("scans re-mapped", str(s["scans_in_log"]), str(s["scans"]))
    t.add_row("maps compared", "", str(s["maps_compared"]))
    t.add_row(
        "cells changed (max / final)", "", f"{s['cells_changed_max']} / {s['cells_changed_final']}"
    )
    t.add_row("occupied IoU (final)", "", _fmt(s["occupied_iou_final"]))
    t.add_row("max |Δp|", "", _fmt(s["max_abs_dp_max"]))
    t.add_row("plans compared / changed", "", f"{s['plans_compared']} / {s['plans_changed']}")
    t.add_row("plans ok", str(s["plans_ok_logged"]), str(s["plans_ok_replayed"]))
    t.add_row("coverage (final)", _fmt(s["coverage_logged"]), _fmt(s["coverage_replayed"]))
    t.add_row("accuracy (final)", _fmt(s["accuracy_logged"]), _fmt(s["accuracy_replayed"]))
    t.add_row(
        "false-free rate (final)", _fmt(s["false_free_logged"]), _fmt(s["false_free_replayed"])
    )
    console.print(t)
