"""``youbot-logs compare``: options -> :mod:`youbot_logs.compare` -> a table, files, a plot."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from youbot_logs import config as configmod
from youbot_logs.cli.common import damage_note
from youbot_logs.cli.terminal import say, warn
from youbot_logs.compare import COVERAGE_AT_S, COVERAGE_TO, figures_of, json_rows, table
from youbot_logs.config import Config
from youbot_logs.errors import InputError
from youbot_logs.outputs import Output, check_outputs, staged, writing

_TRANSPOSED_MAX = 4
"""Up to this many logs the terminal table has one column per log (it fits 80 columns)."""

_LABELS: dict[str, str] = {
    "scene": "scene",
    "strategy": "strategy",
    "seed": "random seed",
    "changes": "changed keys",
    "duration_s": "duration",
    "end_reason": "ended by",
    "distance_m": "distance",
    **{f"coverage_{t}s": f"coverage at {t} s" for t in COVERAGE_AT_S},
    "coverage_end": "coverage at end",
    **{f"t_coverage_{round(c * 100)}": f"time to {round(c * 100)} %" for c in COVERAGE_TO},
    "accuracy_end": "accuracy at end",
    "false_free_end": "false-free at end",
    "ape_rmse_m": "pose error (APE RMSE)",
    "plans_ok": "plans ok",
    "plans_failed": "plans failed",
    "replans": "replans",
    "safety_stops": "safety stops",
    "collisions": "collisions",
    "branch_at_s": "branch point",
    "coverage_at_branch": "coverage at the branch point",
    "coverage_gain_after": "coverage gained after it",
    "distance_m_after": "distance after it",
    "plans_ok_after": "plans ok after it",
    "plans_failed_after": "plans failed after it",
    "replans_after": "replans after it",
    "collisions_after": "collisions after it",
}
_BRANCH_KEYS = frozenset(k for k in _LABELS if k.endswith("_after") or k.endswith("_branch"))
_BRANCH_KEYS = _BRANCH_KEYS | {"branch_at_s"}
_WIDE_COLUMNS = (
    "log",
    "strategy",
    "end_reason",
    "coverage_end",
    "t_coverage_95",
    "accuracy_end",
    "false_free_end",
    "collisions",
)


def _fmt(key: str, v: Any) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if key == "coverage_gain_after":
        return f"{100.0 * float(v):+.1f} pts"
    if key.startswith("coverage") or key in ("accuracy_end", "false_free_end"):
        return f"{100.0 * float(v):.1f} %"
    if key == "branch_at_s":
        return f"{float(v):.2f} s"
    if key.startswith("t_coverage") or key == "duration_s":
        return f"{float(v):.0f} s"
    if key in ("distance_m", "distance_m_after"):
        return f"{float(v):.1f} m"
    if key == "ape_rmse_m":
        return f"{100.0 * float(v):.2f} cm"
    return str(v)


def render(df: Any, console: Console) -> None:
    """The comparison on the terminal: figures as rows and one column per log (up to four
    logs), else one row per log with the headline figures."""
    rows = json_rows(df)
    if len(rows) <= _TRANSPOSED_MAX:
        t = Table(title="compare", title_justify="left")
        t.add_column("", no_wrap=True)
        for r in rows:
            t.add_column(str(r["log"]), justify="right", overflow="fold")
        for key, label in _LABELS.items():
            if key == "changes" and not any(r["changes"] for r in rows):
                continue
            if key in _BRANCH_KEYS and rows and rows[0].get("branch_at_s") is None:
                continue
            t.add_row(label, *(_fmt(key, r.get(key)) for r in rows))
        console.print(t)
    else:
        t = Table(title=f"compare: {len(rows)} logs (--csv for every column)", title_justify="left")
        heads = (
            "log",
            "strategy",
            "ended by",
            "coverage",
            "to 95 %",
            "accuracy",
            "false-free",
            "coll.",
        )
        for h in heads:
            t.add_column(h, justify="left" if h in ("log", "strategy", "ended by") else "right")
        for r in rows:
            t.add_row(*(_fmt(k, r.get(k)) for k in _WIDE_COLUMNS))
        console.print(t)
    notes = [f"{r['log']}: no {r['unavailable']}" for r in rows if r["unavailable"]]
    for note in notes:
        say(console, note, style="dim")


def _outputs(args: argparse.Namespace) -> list[Output]:
    outs: list[Output] = []
    for option, value in (
        ("--plot", args.plot),
        ("--rrd", args.rrd),
        ("--csv", args.csv),
        ("--parquet", args.parquet),
    ):
        if value:
            outs.append(Output(Path(value), option))
    return outs


def run_compare(args: argparse.Namespace) -> int:
    logs = [Path(p) for p in args.logs]
    if args.plot:
        from youbot_logs.replay.display.compare_plot import check_plot_path

        check_plot_path(Path(args.plot))
    if args.rrd and Path(args.rrd).suffix != ".rrd":
        raise InputError(f"{args.rrd}: --rrd writes a .rrd file")
    outs = _outputs(args)
    check_outputs(outs, force=args.force, inputs=logs)
    config = None
    if args.config or args.overrides:
        config = Config()
        if args.config:
            config = configmod.load(args.config, base=config)
        config = config.with_overrides(args.overrides)
    figures = figures_of(logs, truth=args.truth, jobs=args.jobs, config=config)
    err = Console(stderr=True)
    for f in figures:
        if f.damage is not None:
            warn(err, damage_note(Path(f.path), f.damage, "its figures are from what can be read"))
    df = table(figures)
    paths = [o.path for o in outs]
    with staged(paths) as tmps:
        written = dict(zip([o.option for o in outs], tmps, strict=True))
        final = {o.option: o.path for o in outs}
        if "--csv" in written:
            with writing(final["--csv"]):
                df.to_csv(written["--csv"], index=False)
        if "--parquet" in written:
            with writing(final["--parquet"]):
                df.to_parquet(written["--parquet"], index=False)
        if "--plot" in written:
            from youbot_logs.replay.display.compare_plot import write_plot

            with writing(final["--plot"]):
                _write_via(written["--plot"], Path(args.plot).suffix, write_plot, figures)
        if "--rrd" in written:
            from youbot_logs.replay.display.compare_rrd import write_rrd

            with writing(final["--rrd"]):
                write_rrd(figures, written["--rrd"])
    if args.json:
        # One object, as every --json prints: the rows under "logs" (as `replay A B --json`).
        print(json.dumps({"logs": json_rows(df)}, allow_nan=False, sort_keys=True))
    else:
        console = Console()
        render(df, console)
        for o in outs:
            say(console, f"wrote {o.path}")
    if getattr(args, "serve", False):
        _serve(figures, args)
    return 0


def _serve(figures: Sequence[Any], args: argparse.Namespace) -> None:
    """``--serve``: the side-by-side recording streamed to Rerun's web viewer on 127.0.0.1."""
    from youbot_logs.cli.serve import keep_serving, serving
    from youbot_logs.replay.display.compare_rrd import write_rrd

    console = Console(stderr=True)
    with serving(args, console) as viewer:
        write_rrd(figures, None, serve=viewer)
        keep_serving(viewer, console)


def _write_via(tmp: Path, suffix: str, writer: Any, figures: Sequence[Any]) -> None:
    """matplotlib picks the format from the suffix: write NAME.partial.png, then move it."""
    real = tmp.with_name(tmp.name + suffix)
    try:
        writer(figures, real)
        real.replace(tmp)
    finally:
        with contextlib.suppress(OSError):
            real.unlink()


__all__ = ["render", "run_compare"]
