"""``youbot-logs campaign record|replay|branch``: options -> :mod:`youbot_logs.replay.campaign`
(:mod:`youbot_logs.replay.branch_campaign`) -> DIR."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from youbot_logs.cli.terminal import say, warn
from youbot_logs.errors import InputError, OutputError, YoubotLogsError
from youbot_logs.outputs import write_fault

if TYPE_CHECKING:
    from rich.console import Console
    from rich.progress import Progress

    from youbot_logs.replay import campaign as cmp


def _csv(text: str | None) -> list[str]:
    return [] if not text else [t.strip() for t in text.split(",") if t.strip()]


def _out_dir(text: str) -> Path:
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a folder; choose another -o")
    parent = out.parent if str(out.parent) else Path(".")
    if not out.exists() and not parent.is_dir():
        raise OutputError(f"{out}: folder {parent} does not exist (create it first)")
    return out


def _seeds(text: str | None) -> tuple[int, ...]:
    try:
        return tuple(int(s) for s in _csv(text)) if text else (0,)
    except ValueError:
        raise InputError(f"--seed {text!r}: expected whole numbers, e.g. 0,1,2") from None


def record_campaign(args: argparse.Namespace) -> cmp.RecordCampaign:
    """The campaign of ``campaign record``: SPEC.toml, else (or overridden by) the options."""
    from youbot_logs.replay import campaign as cmp

    base = cmp.load_spec(args.spec) if args.spec else None
    grid = cmp.parse_grid(args.grid) if args.grid else (base.grid if base else ())
    return cmp.RecordCampaign(
        scenes=tuple(_csv(args.scene)) or (base.scenes if base else ("house",)),
        strategies=tuple(_csv(args.strategy)) or (base.strategies if base else ("seed",)),
        seeds=_seeds(args.seed) if args.seed else (base.seeds if base else (0,)),
        duration=float(args.duration)
        if args.duration is not None
        else (base.duration if base else 300.0),
        grid=grid,
    )


def _progress(console: Console, what: str) -> Progress:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn(f"[bold]{what}[/]"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        disable=not console.is_terminal,
        # Not rich's capture of sys.stdout / sys.stderr: what Ray prints there goes to its log
        # (or, with --debug, to the terminal as it is).
        redirect_stdout=False,
        redirect_stderr=False,
        # The bar moves once a run (seconds apart): 2 redraws a second instead of rich's 10
        # keep the driver off the cores the workers use.
        refresh_per_second=2,
    )


@contextlib.contextmanager
def _terminal() -> Iterator[TextIO]:
    """This command's own stderr, kept for its lines (the progress bar, a failed run, a lost
    node) while a campaign on Ray sends the process's file descriptors 1 and 2 to
    ``DIR/ray.log``: a duplicate of descriptor 2 taken now (``sys.stderr`` itself when it is
    not descriptor 2, as under a test's capture)."""
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        fd = -1
    if fd != 2:
        yield sys.stderr
        return
    sys.stderr.flush()
    stream = os.fdopen(
        os.dup(2), "w", buffering=1, encoding=sys.stderr.encoding or "utf-8", errors="replace"
    )
    try:
        yield stream
    finally:
        stream.close()


def _run(
    args: argparse.Namespace,
    fn: Any,
    tasks: list[tuple[Any, ...]],
    what: str,
    costs: list[float] | None = None,
) -> cmp.Outcome:
    """The runs, with a progress bar and one line per failed run, lost node or run started
    again; Ray's own output to ``DIR/ray.log`` (to the terminal with ``--debug``)."""
    from rich.console import Console

    from youbot_logs.replay import campaign as cmp

    out = Path(args.output)
    ray_log = None if args.debug else out / cmp.RAY_LOG
    try:
        with _terminal() as terminal:
            console = Console(file=terminal)
            with _progress(console, what) as bar:
                task = bar.add_task(what, total=len(tasks))

                def done(res: cmp.TaskResult) -> None:
                    bar.advance(task)
                    if res.error is not None:
                        warn(console, f"{res.name}: {res.error}")

                outcome = cmp.run_tasks(
                    fn,
                    tasks,
                    jobs=args.jobs,
                    backend=args.backend,
                    address=args.address,
                    on_result=done,
                    costs=costs,
                    retries=args.retries,
                    on_event=lambda text: warn(console, text),
                    ray_log=ray_log,
                )
    finally:
        if ray_log is not None:
            with contextlib.suppress(OSError):
                if ray_log.stat().st_size == 0:
                    ray_log.unlink()  # Ray had nothing to say
    if not outcome.interrupted:
        cmp.sweep_partials(out)
    return outcome


MANIFEST = "campaign.json"
"""What a campaign folder was made with, beyond what names its runs (the runs' sim duration):
a second command into the same folder with other such options would mix runs of two
campaigns, so it is refused. Written once a run has finished (a campaign that finished none
leaves nothing behind)."""


def _check_manifest(out: Path, kind: str, options: dict[str, Any]) -> None:
    """``out``'s manifest, if it has one, agrees with this campaign."""
    path = out / MANIFEST
    mine = {"campaign": kind, **options}
    try:
        theirs = json.loads(path.read_text())
    except FileNotFoundError:
        return
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not a campaign manifest ({exc})") from None
    if theirs != mine:
        differ = [k for k in sorted(set(mine) | set(theirs)) if mine.get(k) != theirs.get(k)]
        said = ", ".join(f"{k} {theirs.get(k)!r} there, {mine.get(k)!r} here" for k in differ)
        raise InputError(
            f"{out}: holds another campaign ({said}); resume it with the same options, or "
            "choose another -o"
        )


def _write_manifest(out: Path, kind: str, options: dict[str, Any]) -> None:
    """``out``'s manifest, written whole or not at all."""
    path = out / MANIFEST
    if path.exists():
        return
    tmp = path.with_name(path.name + ".partial")
    try:
        tmp.write_text(json.dumps({"campaign": kind, **options}, indent=1) + "\n")
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise write_fault(path, exc) from None


@contextlib.contextmanager
def _campaign_dir(out: Path, kind: str, options: dict[str, Any]) -> Iterator[None]:
    """``out`` created for the campaign when missing, and removed again when the campaign
    fails before any run (no Ray cluster at ``--address``, say): nothing left behind but
    what the runs wrote. A folder made by another campaign (:data:`MANIFEST`) is refused."""
    from youbot_logs.replay import campaign as cmp

    if out.is_dir():
        _check_manifest(out, kind, options)
    created = not out.exists()
    out.mkdir(exist_ok=True)
    try:
        yield
    except YoubotLogsError:
        with contextlib.suppress(OSError):
            if created and {p.name for p in out.iterdir()} <= {cmp.RAY_LOG}:
                (out / cmp.RAY_LOG).unlink(missing_ok=True)
                out.rmdir()
        raise


def _report(args: argparse.Namespace, outcome: cmp.Outcome, files: list[Path], kind: str) -> int:
    n = len(outcome.results)
    finished = outcome.finished
    skipped = sum(1 for r in finished if r.skipped)
    summary = {
        "runs": n,
        "finished": len(finished),
        "skipped": skipped,
        "failed": [{"run": r.name, "error": r.error} for r in outcome.errors],
        "retried": outcome.retried,
        "lost_nodes": outcome.lost_nodes,
        "interrupted": outcome.interrupted,
        "backend": outcome.backend,
        "files": [str(f) for f in files],
    }
    if args.json:
        print(json.dumps(summary))
    else:
        from rich.console import Console

        console = Console()
        say(
            console,
            f"{kind}: {len(finished)} of {n} runs finished ({skipped} already in {args.output}), "
            f"{len(outcome.errors)} failed, on {outcome.backend}",
        )
        for f in files:
            say(console, f"wrote {f}")
    if outcome.interrupted:
        raise KeyboardInterrupt
    return 1 if outcome.errors else 0


def run_campaign_record(args: argparse.Namespace) -> int:
    from youbot_logs.replay import campaign as cmp

    camp = record_campaign(args)
    cmp.check_grid_keys(camp.grid)
    from youbot_logs.sim.scenes import load_scene

    for scene in camp.scenes:
        load_scene(scene)  # a bad scene is one line now, not one per session later
    out = _out_dir(args.output)
    plot = _plot_path(args)
    sessions = camp.sessions()
    with _campaign_dir(out, "record", {"duration_s": camp.duration}):
        outcome = _run(
            args, cmp.record_task, [(k, s, str(out)) for k, s in enumerate(sessions)], "sessions"
        )
    if outcome.finished:
        _write_manifest(out, "record", {"duration_s": camp.duration})
    files: list[Path] = []
    if outcome.finished:
        table = cmp.sessions_table(outcome.results)
        cmp.write_table(table, out / cmp.SESSIONS_TABLE)
        files.append(out / cmp.SESSIONS_TABLE)
        if plot is not None:
            from youbot_logs.replay.display.campaign_plot import plot_record_campaign

            plot_record_campaign(table, plot)
            files.append(plot)
    return _report(args, outcome, files, "campaign record")


def run_campaign_replay(args: argparse.Namespace) -> int:
    from youbot_logs.replay import campaign as cmp

    for log in args.logs:
        if not Path(log).is_file():
            raise InputError(f"{log}: no such file")
    camp = cmp.ReplayCampaign(tuple(args.logs), cmp.parse_grid(args.grid))
    cmp.check_grid_keys(camp.grid)
    out = _out_dir(args.output)
    plot = _plot_path(args)
    runs = camp.runs()
    tasks = [(k, r, str(out)) for k, r in enumerate(runs)]
    # A run's length goes with its log's: the largest logs' runs go to the workers first.
    sizes = {log: float(Path(log).stat().st_size) for log in camp.logs}
    with _campaign_dir(out, "replay", {}):
        outcome = _run(args, cmp.replay_task, tasks, "replays", [sizes[r.log] for r in runs])
    if outcome.finished:
        _write_manifest(out, "replay", {})
    files: list[Path] = []
    if outcome.finished:
        table = cmp.replays_table(outcome.results)
        cmp.write_table(table, out / cmp.REPLAYS_TABLE)
        files += [out / cmp.REPLAYS_TABLE, out / cmp.INSTANTS_DIR]
        if plot is not None:
            from youbot_logs.replay.display.campaign_plot import plot_replay_campaign

            plot_replay_campaign(table, camp.grid, plot)
            files.append(plot)
    return _report(args, outcome, files, "campaign replay")


def run_campaign_branch(args: argparse.Namespace) -> int:
    from youbot_logs.replay import branch_campaign as bcmp
    from youbot_logs.replay import campaign as cmp

    for log in args.logs:
        if not Path(log).is_file():
            raise InputError(f"{log}: no such file")
    camp = bcmp.BranchCampaign(
        tuple(args.logs),
        tuple(args.at),
        cmp.parse_grid(args.grid),
        tuple(args.overrides),
        args.duration,
    )
    cmp.check_grid_keys(camp.grid)
    out = _out_dir(args.output)
    instants = camp.instants()  # a log that cannot be branched: one line, before any work
    from rich.console import Console

    console = Console(stderr=True)
    at = " or ".join(camp.at)
    for log in camp.logs:
        if not instants[log]:
            warn(console, f"{log}: no branch point for --at {at}; no runs for it")
    runs = camp.runs(instants)
    if not runs:
        raise InputError(f"--at {at}: names no instant in any of the {len(camp.logs)} log(s)")
    tasks = [(k, r, str(out)) for k, r in enumerate(runs)]
    with _campaign_dir(out, "branch", {"duration_s": camp.duration}):
        outcome = _run(args, bcmp.branch_task, tasks, "branches", [r.cost for r in runs])
    if outcome.finished:
        _write_manifest(out, "branch", {"duration_s": camp.duration})
    files: list[Path] = []
    if outcome.finished:
        table = bcmp.branches_table(outcome.results)
        cmp.write_table(table, out / bcmp.BRANCHES_TABLE)
        files += [out / bcmp.BRANCHES_TABLE, out / cmp.BRANCHES_DIR]
        if not args.json:
            _branch_table(table, Console())
    return _report(args, outcome, files, "campaign branch")


def _branch_table(df: Any, console: Console) -> None:
    """The rows of a branch campaign, figures after T."""
    from rich import box
    from rich.table import Table

    t = Table(
        title="branches: figures after the branch point T",
        caption="cov. +: coverage gained; plans: ok/failed; repl.: replans; coll.: collisions",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
    )
    t.add_column("log", overflow="fold", min_width=4)
    t.add_column("T s", no_wrap=True)
    t.add_column("event", overflow="fold", min_width=8)
    t.add_column("grid point", overflow="fold", min_width=8)
    for col in ("cov. +", "dist. m", "plans", "repl.", "coll."):
        t.add_column(col, justify="right", no_wrap=True)

    def num(v: Any, fmt: str) -> str:
        return "—" if v is None or v != v else format(v, fmt)

    for r in df.to_dict(orient="records"):
        t.add_row(
            str(r["log"]),
            f"{r['branch_at_s']:.2f}",
            str(r["event"]) or "—",
            str(r["config"]) + ("" if r["changes"] else " (parent)"),
            num(r["coverage_gain_after"], "+.1%"),
            num(r["distance_m_after"], ".1f"),
            f"{num(r['plans_ok_after'], 'd')}/{num(r['plans_failed_after'], 'd')}",
            num(r["replans_after"], "d"),
            num(r["collisions_after"], "d"),
        )
    console.print(t)


def _plot_path(args: argparse.Namespace) -> Path | None:
    if not args.plot:
        return None
    from youbot_logs.replay.display.compare_plot import check_plot_path

    p = Path(args.plot)
    check_plot_path(p)
    return p


def add_parser(sub: Any, positive_int: Any) -> None:
    """The ``campaign`` subcommand and its ``record`` / ``replay`` actions."""
    camp = sub.add_parser(
        "campaign",
        help="record, replay or branch many sessions as one job (on Ray, or local processes)",
        description=(
            "Record the product of scenes, strategies, seeds and a configuration grid, replay "
            "logs over a grid, or branch logs at their instants over a grid, as one job: each "
            "run exactly as record / replay / branch would do it alone. Runs go to Ray when it "
            "is installed (a local runtime, or a cluster with --address), else to local worker "
            "processes. A run lost with its worker or node starts again on the others "
            "(--retries); Ray's own output goes to DIR/ray.log (to the terminal with --debug). "
            "Running the same command again skips the runs already in DIR."
        ),
    )
    acts = camp.add_subparsers(dest="campaign_action", metavar="ACTION", required=True)

    def common(p: argparse.ArgumentParser, plot: bool = True) -> None:
        p.add_argument("-o", "--output", required=True, metavar="DIR", help="campaign folder")
        p.add_argument(
            "--jobs", type=positive_int, default=2, metavar="N", help="workers (default 2)"
        )
        p.add_argument(
            "--backend",
            choices=("auto", "ray", "local"),
            default="auto",
            help="auto: Ray if installed, else local worker processes",
        )
        p.add_argument(
            "--address",
            metavar="ADDR",
            help="an existing Ray cluster: HOST:PORT of its head (as `ray start --head` "
            "prints it), or auto; paths must be shared. A cluster that does not answer is one "
            "line and exit 1, within about 20 s",
        )
        p.add_argument(
            "--retries",
            type=int,
            default=2,
            metavar="N",
            help="start a run again up to N times when its worker process or Ray node is lost "
            "(default 2); after that it is reported failed, and the same command again "
            "finishes it",
        )
        if plot:
            p.add_argument(
                "--plot", metavar="OUT.png", help="a figure of the campaign (.png or .svg)"
            )
        p.add_argument("--json", action="store_true", help="print the outcome as one JSON object")

    rec = acts.add_parser(
        "record",
        help="record scenes x strategies x seeds x grid",
        description="Record every session of SPEC.toml (or of the options) into DIR/<name>.mcap "
        "and write DIR/sessions.parquet (parameters and the figures of `compare`).",
    )
    rec.add_argument(
        "spec", nargs="?", metavar="SPEC.toml", help="scenes, strategies, seeds, duration, [grid]"
    )
    rec.add_argument("--scene", metavar="S1,S2", help="scenes, e.g. house,random:1,office:0")
    rec.add_argument("--strategy", metavar="S1,S2", help="strategies, e.g. seed,frontier")
    rec.add_argument("--seed", metavar="N1,N2", help="random seeds, e.g. 0,1,2")
    rec.add_argument("--duration", type=float, metavar="S", help="sim seconds per session (300)")
    rec.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="a configuration grid axis (repeatable), e.g. mapping.p_free=0.3,0.35",
    )
    common(rec)

    rep = acts.add_parser(
        "replay",
        help="replay logs x grid points",
        description="Replay every log at every grid point and write DIR/replays.parquet (the "
        "--json summary of each run plus its grid values) and the per-instant map comparisons "
        "as a partitioned dataset DIR/instants/log=.../config=.../ .",
    )
    rep.add_argument("logs", nargs="+", metavar="FILE.mcap")
    rep.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="a configuration grid axis (repeatable), e.g. mapping.p_free=0.3,0.35",
    )
    common(rep)

    br = acts.add_parser(
        "branch",
        help="branch logs at their instants x grid points",
        description="Branch every log at every instant --at names, once per grid point, each "
        "run exactly as `branch LOG --at T --set ... -o OUT` would alone, into "
        "DIR/branches/<log>/t<T>_<point>.mcap, and write DIR/branches.parquet: one row per "
        "branch with its changes and the figures of `compare` after T (coverage gained, "
        "distance, plans ok/failed, replans, collisions) and over the whole session. --at "
        "event:KIND branches at every event of that kind (event:KIND:N at the N-th only; "
        "seconds at that instant); several --at add up.",
    )
    br.add_argument("logs", nargs="+", metavar="FILE.mcap")
    br.add_argument(
        "--at",
        action="append",
        required=True,
        metavar="T",
        help="branch points (repeatable): sim seconds, event:KIND (every one), event:KIND:N",
    )
    br.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="a configuration grid axis (repeatable), e.g. planner.kind=prm,astar",
    )
    br.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a change for every run (repeatable), before the grid point's",
    )
    br.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="sim seconds to run after T (default: to the logged session's end)",
    )
    common(br, plot=False)


def run_campaign(args: argparse.Namespace) -> int:
    if args.campaign_action == "record":
        return run_campaign_record(args)
    if args.campaign_action == "replay":
        return run_campaign_replay(args)
    if args.campaign_action == "branch":
        return run_campaign_branch(args)
    raise AssertionError(args.campaign_action)  # pragma: no cover


__all__ = ["add_parser", "record_campaign", "run_campaign"]
