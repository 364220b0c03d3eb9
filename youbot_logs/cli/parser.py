"""The argument parser of every ``youbot-logs`` subcommand (help texts, option checks)."""

from __future__ import annotations

import argparse
import textwrap
from typing import TypeAlias

from youbot_logs import __version__
from youbot_logs import config as configmod
from youbot_logs.cli.bag_args import add_bag_args
from youbot_logs.cli.codes import EXIT_DIFF, EXIT_INTERRUPTED, EXIT_LOST
from youbot_logs.presets import PRESETS

_EPILOG = """\
typical loop:
  youbot-logs record -o s.mcap              # 300 s, TRS house, random seed 0
  youbot-logs replay s.mcap --rrd same.rrd  # logged config: zero difference
  youbot-logs replay s.mcap --set mapping.update=per_cell --rrd cell.rrd
  rerun cell.rrd                            # logged | replayed | difference

try it first on the example log of the repository: examples/house_20s.mcap

exit codes: 0 ok, 1 error (one line; --debug shows the traceback),
            3 replay --fail-on-diff found a difference / recover lost something,
            130 interrupted (Ctrl-C: a shell loop stops too),
            143 / 129 stopped by SIGTERM / SIGHUP (taken as Ctrl-C: the file is
            finished)
"""

_FORCE_HELP = "replace an existing output file"


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def _add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--config",
        metavar="FILE.toml",
        help="TOML file layered over the defaults (record) or the logged configuration (replay)",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one key, e.g. --set mapping.p_free=0.35 (repeatable; see `config`)",
    )


SERVE_PORT = 9090
"""``--serve``: the web viewer's default HTTP port (its data server takes the next one)."""


def _port(text: str) -> int:
    value = _positive_int(text)
    if not 1024 <= value <= 65534:
        raise argparse.ArgumentTypeError(f"{value} is not a port in 1024..65534")
    return value


FOXGLOVE_PORT = 8765
"""``record --foxglove``: the port Foxglove's app connects to by default."""


def _factor(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{value} must be a positive factor, e.g. 1 or 4")
    return value


def _add_serve_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--serve",
        action="store_true",
        help="serve Rerun's web viewer on 127.0.0.1 and print its URL (for a machine without "
        "a display: forward the two ports over SSH, see the README); Ctrl-C stops it",
    )
    p.add_argument(
        "--port",
        type=_port,
        default=SERVE_PORT,
        metavar="N",
        help=f"--serve: the web viewer on port N, its data on N + 1 (default {SERVE_PORT})",
    )


_Sub: TypeAlias = "argparse._SubParsersAction[argparse.ArgumentParser]"
"""What ``add_subparsers`` returns: each command's function below adds its parser to it."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="youbot-logs",
        description=(
            "Record a youBot exploring a house in pybullet to MCAP, replay the mapping\n"
            "and planning offline with changed parameters, and look inside any log."
        ),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"youbot-logs {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _record(sub)
    _branch(sub)
    _replay(sub)
    _view(sub)
    _info(sub)
    _export(sub)
    _recover(sub)
    _compare(sub)
    from youbot_logs.cli.campaign import add_parser as add_campaign_parser

    add_campaign_parser(sub, _positive_int)
    _config(sub)
    return parser


def _record(sub: _Sub) -> None:
    """``record``: the session, its scene, strategy and stopping, and watching it live."""
    rec = sub.add_parser(
        "record",
        help="run the explore stack closed-loop in pybullet and write an MCAP log",
        description=(
            "Run mapping, target choice, PRM planning and pure pursuit closed-loop in a headless "
            "pybullet simulation and write scans, poses, maps, plans, commands and events to one "
            "MCAP file (ROS 2 messages: opens in Foxglove and Rerun). Ctrl-C, SIGTERM or SIGHUP "
            "finishes the file (also during the start-up: the session then stops at its first "
            "step); on a full disk what was recorded stays, for `recover`."
        ),
    )
    rec.add_argument("-o", "--output", required=True, metavar="FILE.mcap", help="log to write")
    rec.add_argument(
        "--scene",
        default="house",
        help="house (the TRS house), PLAN.yaml (a ROS map_server floor plan), PATH.json (a scene "
        "as a log's scene.json attachment holds it), random:N, or a family to measure on: "
        "office:N, maze:N, warehouse:N",
    )
    rec.add_argument(
        "--strategy",
        default=None,
        choices=configmod.CHOICES["explore.strategy"],
        help="exploration strategy: seed (the TRS project's, default) or frontier",
    )
    rec.add_argument(
        "--world",
        default=None,
        metavar="PROFILE",
        help="how imperfect the world is: ideal (exact sensors, default), realistic (datasheet "
        "noise on the Hokuyo, the wheel odometry and a 5 Hz fix) or realistic_x2 "
        "(world.profile)",
    )
    rec.add_argument(
        "--duration", type=float, default=300.0, metavar="S", help="sim seconds (default 300)"
    )
    rec.add_argument(
        "--until-coverage",
        type=float,
        default=None,
        metavar="F",
        help="stop once this fraction (0-1) of the reachable free area is mapped free",
    )
    rec.add_argument(
        "--preset",
        default=None,
        choices=tuple(PRESETS),
        help="a named stack under --config and --set: seed (the TRS stack, the defaults), best "
        "(frontier targets, 0.1 m per-cell map, A*, holonomic driving, collision guard; with a "
        "noisy scanner robust's map; in --world realistic a per-cell map at 15 cells/m of "
        "scans smoothed along their rays, with an EKF that learns the odometry's biases and "
        "takes each scan's walls as a measurement of its yaw) or "
        "robust (best for a scanner with range noise)",
    )
    rec.add_argument("--seed", type=int, default=0, help="random seed of the session (default 0)")
    rec.add_argument("--start", default=None, metavar="X,Y,YAW", help="override the start pose")
    rec.add_argument("--force", action="store_true", help=_FORCE_HELP)
    rec.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    rec.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_config_args(rec)
    _add_watch_args(rec)


def _add_watch_args(rec: argparse.ArgumentParser) -> None:
    """``record``'s options for watching the session live (Rerun, pacing, Foxglove)."""
    watch = rec.add_argument_group(
        "watching it live",
        "The view of `youbot-logs view` (map, scan, robot, goal, plan, roadmap, events, plus "
        "coverage and distance) streams to Rerun while the session runs, rate-limited; the log "
        "is the same with or without it, and a viewer that goes away never stops the recording.",
    )
    live = watch.add_mutually_exclusive_group()
    live.add_argument(
        "--connect",
        metavar="URL",
        help="stream to a running viewer or proxy, e.g. rerun+http://127.0.0.1:9876/proxy "
        "(`rerun` or `rerun --serve-grpc` there); nothing there: a warning, the recording goes on",
    )
    live.add_argument(
        "--serve",
        action="store_true",
        help="serve Rerun's web viewer on 127.0.0.1 and print its URL (for a machine without "
        "a display: forward the two ports over SSH, see the README); it stays up after the "
        "recording until Ctrl-C",
    )
    live.add_argument("--spawn", action="store_true", help="open Rerun's native viewer")
    watch.add_argument(
        "--port",
        type=_port,
        default=SERVE_PORT,
        metavar="N",
        help=f"--serve: the web viewer on port N, its data on N + 1 (default {SERVE_PORT})",
    )
    watch.add_argument(
        "--realtime",
        type=_factor,
        nargs="?",
        const=1.0,
        default=None,
        metavar="FACTOR",
        help="pace sim time to wall time: 1 (the default FACTOR) as on the robot, 4 four times "
        "faster; without it the sim runs as fast as it can",
    )
    watch.add_argument(
        "--foxglove",
        type=_port,
        nargs="?",
        const=FOXGLOVE_PORT,
        default=None,
        metavar="PORT",
        help="serve the session's messages live over the Foxglove WebSocket protocol on "
        f"ws://127.0.0.1:PORT (default {FOXGLOVE_PORT}), same topics and schemas as the log "
        "(needs the extra: pip install 'youbot-logs[foxglove]')",
    )


def _branch(sub: _Sub) -> None:
    """``branch``: resume a logged session at an instant with a changed configuration."""
    br = sub.add_parser(
        "branch",
        help="resume a logged session at an instant and run it on with a changed configuration",
        description=textwrap.fill(
            "Closed-loop what-if: restore the whole state of a recorded session at sim time T "
            "(from the last checkpoint at or before T, stepping on to T exactly), then run the "
            "closed loop with the logged configuration changed by --config and --set. OUT is a "
            "complete session log: the parent's messages before T, then the branch. With no "
            "change every message from T on is the parent's, byte for byte.",
            78,
        ),
        epilog=(
            "examples:\n"
            "  youbot-logs branch s.mcap --at 143 --set planner.kind=astar -o astar.mcap\n"
            "  youbot-logs branch s.mcap --at event:plan_failed --duration 60 -o b.mcap\n"
            "  youbot-logs branch s.mcap --at event:plan_failed:3 --set planner.nodes=400 \\\n"
            "      -o b.mcap\n"
            "  youbot-logs compare s.mcap astar.mcap     # parent and branch side by side\n\n"
            "--at: seconds of sim time, event:KIND (its first), event:KIND:N or\n"
            "event:collision.\n"
            "keys that cannot change at T: sim.*, sensor.* (but sensor.noise), mapping.*,\n"
            "robot.length, robot.width, explore.strategy, world.*, localization.*."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    br.add_argument("log", metavar="LOG.mcap", help="a youbot-logs recording")
    br.add_argument(
        "--at",
        required=True,
        metavar="T",
        help="branch point: sim seconds, or event:plan_failed, event:plan_failed:3, "
        "event:collision, ...",
    )
    br.add_argument("-o", "--output", required=True, metavar="OUT.mcap", help="log to write")
    br.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="sim seconds to run after T (default: to the logged session's end)",
    )
    _add_config_args(br)
    br.add_argument("--force", action="store_true", help=_FORCE_HELP)
    br.add_argument("--json", action="store_true", help="print the result as one JSON object")
    br.add_argument("--quiet", action="store_true", help="no progress bar")


def _replay(sub: _Sub) -> None:
    """``replay``: re-map and re-plan offline against one log or several."""
    rep = sub.add_parser(
        "replay",
        help="re-map and re-plan offline against a log and report what changed",
        description=textwrap.fill(
            "Re-run mapping on every logged scan at its logged pose and re-plan every logged "
            "plan request, with the logged configuration, then --config, then --set. Compares "
            "logged vs replayed maps and plans (and both against the ground truth). With the "
            "logged configuration every difference is exactly zero.",
            78,
        ),
        epilog=(
            "examples:\n"
            "  youbot-logs replay s.mcap --json --fail-on-diff     # must be all zero\n"
            "  youbot-logs replay s.mcap --set mapping.update=per_cell --rrd cell.rrd\n"
            "  youbot-logs replay s.mcap --set mapping.p_free=0.4 --metrics pfree.parquet\n"
            "  youbot-logs replay logs/*.mcap --set planner.nodes=200 --jobs 2\n\n"
            "A damaged log is replayed up to its first damage, and says so.\n"
            f"exit codes: 0 ok, 1 error, {EXIT_DIFF} --fail-on-diff found a difference, "
            f"{EXIT_INTERRUPTED} interrupted"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    rep.add_argument(
        "logs",
        metavar="FILE.mcap",
        nargs="+",
        help="one log, or several: one summary row each (no --rrd, no viewer)",
    )
    _add_config_args(rep)
    rep.add_argument("--rrd", metavar="OUT.rrd", help="write a Rerun recording with a blueprint")
    _add_serve_args(rep)
    rep.add_argument("--force", action="store_true", help="replace existing --rrd / --metrics")
    rep.add_argument(
        "--metrics", metavar="OUT.parquet|OUT.csv", help="write the per-instant and per-plan tables"
    )
    rep.add_argument("--json", action="store_true", help="print one JSON object, open no viewer")
    rep.add_argument(
        "--fail-on-diff",
        action="store_true",
        help=f"exit {EXIT_DIFF} when any map or plan differs (for regression tests in CI)",
    )
    rep.add_argument("--quiet", action="store_true", help="no progress bar")
    rep.add_argument(
        "--jobs",
        type=_positive_int,
        default=1,
        metavar="N",
        help="with several logs: replay N at a time in worker processes (default 1)",
    )
    add_bag_args(rep, replay=True)


def _view(sub: _Sub) -> None:
    """``view``: a log (or a bag) in Rerun."""
    view = sub.add_parser(
        "view",
        help="show a log in Rerun (map over time, scans, pose, goal, plan, roadmap, events)",
        description=textwrap.fill(
            "Convert a log itself (no replay) into a Rerun recording: the logged map over time, "
            "scans in the world frame, the robot pose, goal, plans, PRM roadmap, events and the "
            "command series. Opens a viewer, or writes an .rrd with --rrd.",
            78,
        ),
    )
    view.add_argument("log", metavar="FILE.mcap")
    view.add_argument("--rrd", metavar="OUT.rrd", help="write a .rrd instead of opening a viewer")
    view.add_argument(
        "--follow",
        action="store_true",
        help="follow a log that a recorder is still writing: draw what is there, then each "
        "chunk as it lands (every log.chunk_max_s of sim time), until the recorder finishes "
        "it; Ctrl-C stops",
    )
    _add_serve_args(view)
    view.add_argument("--force", action="store_true", help=_FORCE_HELP)
    add_bag_args(view, replay=False)


def _info(sub: _Sub) -> None:
    """``info``: what a log holds, verified."""
    info = sub.add_parser(
        "info",
        help="summarize a log: topics, rates, duration, session result",
        description=textwrap.fill(
            "Topics with types, counts and rates, duration, scene, strategy, seed and the "
            "session result. Every chunk is decompressed and checked against the summary "
            "first (like `mcap doctor`); on a damaged file: what is readable, what was lost, "
            "by topic and time.",
            78,
        ),
    )
    info.add_argument("log", metavar="FILE.mcap")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.add_argument(
        "--quick",
        action="store_true",
        help="trust a summary that checks out on its own (no chunk is decompressed)",
    )


def _export(sub: _Sub) -> None:
    """``export``: a log's tables as Parquet or CSV."""
    exp = sub.add_parser(
        "export",
        help="export a log's tables (poses, commands, events, ...)",
        description=textwrap.fill(
            "Write the pandas tables poses, commands, events, plans, scans and maps of a log as "
            "DIR/<table>.parquet or .csv (DIR is created in an existing folder). A damaged log "
            "is exported as far as it can be read, and says so.",
            78,
        ),
    )
    exp.add_argument("log", metavar="FILE.mcap")
    exp.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    exp.add_argument(
        "--format",
        choices=("parquet", "csv"),
        default="parquet",
        help="table file format (default parquet)",
    )
    exp.add_argument("--force", action="store_true", help="replace existing table files")


def _recover(sub: _Sub) -> None:
    """``recover``: salvage a damaged recording."""
    recov = sub.add_parser(
        "recover",
        help="salvage everything readable of a damaged, truncated or killed recording",
        description=textwrap.fill(
            "Rewrite every intact chunk, metadata record and attachment of a damaged file into "
            "a valid, indexed MCAP file (messages in log-time order), stepping over damaged "
            "stretches, and report what was kept and what was lost, by topic and time range.",
            78,
        ),
        epilog=f"exit codes: 0 nothing lost, 1 error, {EXIT_LOST} something was lost",
    )
    recov.add_argument("log", metavar="IN.mcap")
    recov.add_argument(
        "-o", "--output", required=True, metavar="OUT.mcap", help="the salvaged log to write"
    )
    recov.add_argument("--force", action="store_true", help=_FORCE_HELP)
    recov.add_argument("--json", action="store_true", help="print the report as one JSON object")


def _compare(sub: _Sub) -> None:
    """``compare``: whole sessions side by side."""
    cmp = sub.add_parser(
        "compare",
        help="compare whole sessions: coverage, accuracy, plans, collisions per log",
        description=textwrap.fill(
            "One row of figures per log: scene, strategy, seed, changed configuration keys "
            "(against the first log), duration, end reason, distance, coverage at 60/120/300/"
            "600 s and at the end, sim time to 50/90/95/99 % coverage, accuracy and false-free "
            "rate at the end, plans, replans, safety stops, collisions. Coverage is always of "
            "each log's own reachable free area, so logs of different scenes compare too. Each "
            "log is streamed once (no scans are decoded).",
            78,
        ),
        epilog=textwrap.dedent(
            """\
            examples:
              youbot-logs compare seed.mcap frontier.mcap --plot cmp.png
              youbot-logs compare runs/*.mcap --csv runs.csv --jobs 2
              youbot-logs compare a.mcap b.mcap --rrd side_by_side.rrd"""
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    cmp.add_argument("logs", nargs="+", metavar="FILE.mcap", help="logs to compare (in order)")
    cmp.add_argument("--json", action="store_true", help="print the rows as one JSON array")
    cmp.add_argument("--csv", metavar="OUT.csv", help="write the table as CSV")
    cmp.add_argument("--parquet", metavar="OUT.parquet", help="write the table as Parquet")
    cmp.add_argument(
        "--plot",
        metavar="OUT.png",
        help="coverage, distance, accuracy and false-free curves of every log (.png or .svg)",
    )
    cmp.add_argument(
        "--rrd", metavar="OUT.rrd", help="the logs side by side in Rerun on one timeline"
    )
    _add_serve_args(cmp)
    cmp.add_argument(
        "--truth",
        metavar="SCENE",
        help="score the maps against this scene (house, PLAN.yaml, random:N, ...) instead of "
        "each log's own scene attachment; a foreign bag (a rosbag2 folder, an MCAP without "
        "/pose) is re-mapped from its TF poses and scored against a map_server PLAN.yaml",
    )
    cmp.add_argument(
        "--jobs", type=_positive_int, default=1, metavar="N", help="worker processes (default 1)"
    )
    cmp.add_argument(
        "--config",
        metavar="FILE.toml",
        help="foreign bags: the mapping they are re-mapped with (own logs keep their maps)",
    )
    cmp.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="foreign bags: one mapping key, e.g. --set mapping.cells_per_m=20 (repeatable)",
    )
    cmp.add_argument("--force", action="store_true", help="replace existing output files")


def _config(sub: _Sub) -> None:
    """``config``: the default (or a log's) configuration as TOML."""
    cfg = sub.add_parser(
        "config",
        help="print the default (or a log's) configuration as TOML",
        description=textwrap.fill(
            "Print every configuration key with its value as TOML: the defaults, or the "
            "configuration a log was recorded with, then --config and --set (checked the way "
            "record and replay check them).",
            78,
        ),
    )
    cfg.add_argument("log", nargs="?", metavar="FILE.mcap", help="print this log's configuration")
    _add_config_args(cfg)
