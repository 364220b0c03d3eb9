"""``youbot-logs replay``: re-map and re-plan a log, report, write Rerun and metric tables."""

from __future__ import annotations

import argparse
import contextlib
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.table import Table

from youbot_logs import stack
from youbot_logs.cli._no_pandas import without_pandas
from youbot_logs.cli.codes import EXIT_DIFF
from youbot_logs.cli.common import damage_note, print_json, source_for, writing_note
from youbot_logs.cli.replay_many import replay_progress
from youbot_logs.cli.serve import keep_serving, serving
from youbot_logs.cli.tables import metrics_paths, write_metrics
from youbot_logs.cli.terminal import human_size, say, warn
from youbot_logs.errors import LogError, ViewerUnavailable
from youbot_logs.outputs import Output, check_outputs, staged
from youbot_logs.replay.run import (
    ReplayInputs,
    log_summary,
    open_inputs,
    replay_log,
    replayed_key,
)

if TYPE_CHECKING:
    from youbot_logs.log.reader import LogReader
    from youbot_logs.replay.display import rerun_out as ro
    from youbot_logs.replay.display.rerun_replay import RerunReplaySink


REPLAY_TOPICS = ("/pose", "/scan", "/map/state")
"""What a replay needs of an own log (a file without them is replayed as a foreign bag)."""


def check_replay_outputs(args: argparse.Namespace) -> None:
    """Every output of a replay checked before any log is opened (see youbot_logs.outputs)."""
    outs: list[Output] = []
    if args.rrd:
        outs.append(Output(Path(args.rrd), "--rrd"))
    if args.metrics:
        outs.extend(Output(p, "--metrics") for p in metrics_paths(Path(args.metrics)))
    check_outputs(outs, force=args.force, inputs=[Path(x) for x in args.logs])


def run_replay(args: argparse.Namespace) -> int:
    try:
        src = source_for(Path(args.logs[0]), args, REPLAY_TOPICS)
    except LogError:
        check_replay_outputs(args)  # as for an own log: the outputs first, then the input
        raise
    if not src.own:  # a foreign bag: A vs B re-mapping (there is no logged map to replay)
        from youbot_logs.cli import foreign

        return foreign.run_replay(args, src)
    check_replay_outputs(args)
    if getattr(args, "serve", False) and len(args.logs) > 1:
        raise LogError("--serve shows one replay: give one log")
    if len(args.logs) > 1:
        from youbot_logs.cli.replay_many import run_replay_many

        return run_replay_many(args)
    console = Console(stderr=True)
    with serving(args, console) as viewer:
        code = _replay_one(args, src.reader, viewer)
        keep_serving(viewer, console)
    return code


def _replay_one(args: argparse.Namespace, reader: LogReader, viewer: ro.WebViewer | None) -> int:
    path = Path(args.logs[0])
    rrd = Path(args.rrd) if args.rrd else None
    console = Console(stderr=True)
    inputs = open_inputs(reader, path, args.config, args.overrides)
    _print_changes(inputs, console, quiet=args.json)
    note = writing_note(reader, "replaying what is there")
    if note is not None:
        say(console, note)
    if inputs.damaged:
        warn(console, damage_note(path, inputs.damage, "replaying up to the damage"))
    show = not (args.quiet or args.json)
    # The replay's Rerun output needs no pandas, and without it the command starts 0.3-0.45 s
    # sooner (youbot_logs.cli._no_pandas); --metrics writes tables, so it keeps pandas.
    with (
        without_pandas(enabled=not args.metrics),
        staged([rrd] if rrd is not None else [], keep_on_interrupt=True) as tmps,
    ):
        # rerun is imported only when there is something to show: --json alone never loads it.
        sink: ro.RerunSink | None = None
        engine_sink: RerunReplaySink | None = None
        if rrd is not None or viewer is not None or not args.json:
            from youbot_logs.replay.display.rerun_replay import RerunReplaySink

            sink = open_sink(path.stem, args.json, console, tmps[0] if tmps else None, viewer)
            engine_sink = RerunReplaySink(sink) if sink is not None else None
        with console.status(stack.WARM_UP_NOTE) if show else contextlib.nullcontext():
            stack.warm_up(inputs.cfg, batched=True)
        bar = replay_progress("scans", console, show)
        task = bar.add_task("replay", total=inputs.scans_in_log or None)
        try:
            with bar:
                result = replay_log(
                    reader,
                    inputs,
                    sink=engine_sink,
                    progress=(lambda n: bar.update(task, completed=n)) if show else None,
                )
        except KeyboardInterrupt:
            if rrd is not None:
                say(console, f"{rrd}: closed with the replay up to the interruption")
            raise
        finally:
            if sink is not None:
                sink.close()
    damaged = reader.damaged
    if damaged and not inputs.damaged:
        warn(console, damage_note(path, reader.problem, "replayed up to the damage"))
    summary = log_summary(result, inputs, path, reader).as_dict()
    if rrd is not None:
        summary["rrd"] = str(rrd)
    if args.metrics:
        summary["metrics"] = [str(p) for p in write_metrics(result, Path(args.metrics))]
    if args.json:
        print_json(summary)
    else:
        render_summary(summary, Console())
        if damaged:
            say(
                console,
                f"replayed {result.scans:,} scans (sim time 0 to {result.sim_time_s:.1f} s) of a "
                f"damaged log, up to its first damage; {result.unresolved} logged map states or "
                "plans whose scans were lost were skipped",
            )
        if rrd is not None:
            size = human_size(rrd.stat().st_size)
            say(console, f"wrote {rrd} ({size}): open it with `rerun {rrd}`")
        for m in summary.get("metrics", []):
            say(console, f"wrote {m}")
    if args.fail_on_diff and result.differs:
        return EXIT_DIFF
    return 0


def open_sink(
    name: str,
    quiet: bool,
    console: Console,
    rrd: Path | None,
    viewer: ro.WebViewer | None,
) -> ro.RerunSink | None:
    """Where the replay's Rerun output goes: ``rrd`` (and the served viewer with ``--serve``),
    the served viewer alone, nothing when ``quiet`` (``--json``), else a native viewer (a
    warning and no viewer where none can start). ``name``: the recording's name."""
    from youbot_logs.replay.display import rerun_out as ro

    if rrd is not None:
        return ro.RerunSink.to_file(rrd, ro.replay_blueprint(), name=name, serve=viewer)
    if viewer is not None:
        return ro.RerunSink.serve(ro.replay_blueprint(), viewer, name=name)
    if quiet:
        return None
    try:
        return ro.RerunSink.spawn(ro.replay_blueprint(), name=name)
    except ViewerUnavailable as exc:
        warn(
            console,
            f"{exc}; the summary follows: use --rrd OUT.rrd and open it with `rerun OUT.rrd` "
            "where there is a display",
        )
        return None


def _print_changes(inputs: ReplayInputs, console: Console, quiet: bool) -> None:
    if quiet:
        return
    changes = inputs.logged.diff(inputs.cfg)
    if not changes:
        say(console, "configuration: as logged (every difference must be zero)")
        return
    for key, old, new in changes:
        note = "" if replayed_key(key) else " (not re-run by a replay: no effect)"
        say(console, f"{key}: {old!r} → {new!r}{note}", style=None if not note else "yellow")


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "—" if math.isnan(v) else f"{v:.4f}"
    return str(v)


def _pct(v: Any) -> str:
    """A share as ``compare`` prints it: ``16.62 %`` (``--json`` keeps the fraction)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    return f"{100.0 * float(v):.2f} %"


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
    t.add_row("coverage (final)", _pct(s["coverage_logged"]), _pct(s["coverage_replayed"]))
    t.add_row("accuracy (final)", _pct(s["accuracy_logged"]), _pct(s["accuracy_replayed"]))
    t.add_row(
        "false-free rate (final)", _pct(s["false_free_logged"]), _pct(s["false_free_replayed"])
    )
    solid = (s.get("false_free_solid_logged"), s.get("false_free_solid_replayed"))
    if all(isinstance(v, float) and math.isfinite(v) for v in solid):
        t.add_row("false-free, solid cells (final)", _pct(solid[0]), _pct(solid[1]))
    if s.get("localization", "logged") != "logged":
        t.add_row(
            f"poses ({s['localization']}) compared / changed",
            "",
            f"{s['poses_compared']} / {s['poses_changed']}",
        )
    if str(s.get("trajectory", "")).startswith("against"):
        for label, key, scale, unit in (
            ("APE RMSE", "ape_rmse_m", 100.0, "cm"),
            ("APE max", "ape_max_m", 100.0, "cm"),
            ("APE yaw RMSE", "ape_yaw_rmse_rad", 1000.0, "mrad"),
            ("RPE RMSE (1 m)", "rpe_rmse_m", 100.0, "cm"),
        ):
            t.add_row(
                label,
                _unit(s[f"{key}_logged"], scale, unit),
                _unit(s[f"{key}_replayed"], scale, unit),
            )
    elif s.get("trajectory"):
        t.add_row("trajectory error", "", str(s["trajectory"]).split(":")[0])
    console.print(t)


def _unit(v: Any, scale: float, unit: str) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    return f"{scale * float(v):.2f} {unit}"
