"""What only a foreign bag has in the commands: its ``info`` table (files, TF tree), the
re-mapping options, and ``replay`` as A vs B re-mapping (a bag has no logged map to replay).

Which logs are foreign is the source's to say (:func:`youbot_logs.cli.common.source_for`,
:mod:`youbot_logs.sources`): a rosbag2 folder or its ``metadata.yaml``, a file read with a
foreign-bag option (``--scan-topic``, ``--fixed-frame``, ``--base-frame``, ``--pose-topic``,
``--map-topic``, ``--truth``, ``--base-set``, ``--base-config``, ``--save-map``), or an MCAP file
without the topics the command needs of a youbot-logs recording (``/pose`` and ``/scan``;
``replay`` also ``/map/state``). ``info``, ``export`` and ``view`` read every source the same way.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich import box
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from youbot_logs.cli._no_pandas import without_pandas
from youbot_logs.cli.codes import EXIT_DIFF
from youbot_logs.cli.common import print_json, warn_damage
from youbot_logs.cli.terminal import human_size, say, warn
from youbot_logs.errors import ConfigError, LogError
from youbot_logs.outputs import Output, check_outputs, staged, writing

if TYPE_CHECKING:
    from youbot_logs.bag.info import BagInfo
    from youbot_logs.bag.remap import RemapOptions
    from youbot_logs.bag.session import ForeignReplay
    from youbot_logs.config import Config
    from youbot_logs.log.info import Contents
    from youbot_logs.sources import LogSource


def options(args: argparse.Namespace) -> RemapOptions:
    from youbot_logs.bag.remap import RemapOptions

    timeout = float(getattr(args, "transform_timeout", 0.1))
    if not (math.isfinite(timeout) and timeout >= 0):
        raise ConfigError(f"--transform-timeout {timeout}: must be >= 0 seconds")
    return RemapOptions(
        scan_topic=getattr(args, "scan_topic", None),
        fixed_frame=getattr(args, "fixed_frame", None),
        base_frame=getattr(args, "base_frame", None),
        transform_timeout_s=timeout,
        pose_topic=getattr(args, "pose_topic", None),
        extent=getattr(args, "map_extent", "first"),
    )


# -- info -------------------------------------------------------------------------------------


def bag_table(d: BagInfo) -> Table:
    """The ``info`` table of a foreign bag (what :func:`youbot_logs.sources.info_of` found):
    one row per topic, the files in the title, duration, scan topics and TF tree in the
    caption."""
    n = len(d.files)
    what = f"{n} file{'s' if n > 1 else ''}"
    distro = f", {d.distro}" if d.distro else ""
    table = Table(
        title=escape(f"{d.path} (a bag this tool did not write: {what}{distro})"),
        title_justify="left",
        caption_justify="left",
        box=box.SIMPLE_HEAD,
    )
    for name, just in (
        ("topic", "left"),
        ("type", "left"),
        ("count", "right"),
        ("Hz", "right"),
        ("first s", "right"),
        ("last s", "right"),
    ):
        table.add_column(name, justify=just)  # type: ignore[arg-type]

    def f(v: float | None, spec: str) -> str:
        return "-" if v is None else format(v, spec)

    for r in d.topics:
        table.add_row(
            escape(r.topic),
            escape(r.type_name.replace("/msg/", "/")),
            str(r.count),
            f(r.rate_hz, ".2f"),
            f(r.first_s, ".3f"),
            f(r.last_s, ".3f"),
        )
    tf = [f"{p} → {c} (static)" for p, c in d.static_links]
    tf += [f"{p} → {c} ({k} samples)" for p, c, k in d.dynamic_links]
    n = d.message_count
    caption = [
        f"duration {d.duration_s:.3f} s, {n:,} message{'' if n == 1 else 's'}; "
        f"LaserScan: {', '.join(d.scan_topics) or 'none'}; TF: {'; '.join(tf) or 'none'}"
    ]
    if d.contents is not None:
        caption.extend(_record_lines(d.contents))
    table.caption = escape("\n".join(caption))
    return table


def _record_lines(c: Contents) -> list[str]:
    """The attachments and metadata of the bag's files, a line each (channels without
    messages are rows of the table already)."""
    lines = [
        f"attachment {a.name} ({a.media_type or 'no media type'}, {human_size(a.bytes)})"
        for a in c.attachment_records
    ]
    for md in c.metadata_records:
        n = len(md.values)
        values = ", ".join(f"{k}={v}" for k, v in md.values.items())
        if n > 3 or len(values) > 60:  # a long record by its size (--json has it all)
            values = f"{n} keys"
        lines.append(f"metadata {md.name}" + (f": {values}" if values else " (empty)"))
    return lines


def something_drawn(path: Path, n: int, left: list[str]) -> None:
    """A bag with nothing ``view`` can draw is an error naming what it holds."""
    if n == 0:
        held = f": it has {', '.join(left)}" if left else ": it has no messages"
        raise LogError(
            f"{path}: nothing to draw (view draws LaserScan, TF, Odometry, PoseStamped, Path, "
            f"OccupancyGrid and MarkerArray topics){held}"
        )


# -- replay -----------------------------------------------------------------------------------


def configs(args: argparse.Namespace) -> tuple[Config, Config]:
    """A (defaults, then --base-config, then --base-set) and B (A, then --config, --set)."""
    from youbot_logs import config as configmod

    a = configmod.Config()
    if getattr(args, "base_config", None):
        a = configmod.load(args.base_config, base=a)
    a = a.with_overrides(getattr(args, "base_set", []) or [])
    b = a
    if args.config:
        b = configmod.load(args.config, base=b)
    b = b.with_overrides(args.overrides)
    return a, b


def run_replay(args: argparse.Namespace, src: LogSource) -> int:
    """``replay`` of a foreign bag (``src``): A vs B re-mapping, compared at instants."""
    from youbot_logs.bag.mapfile import load_map
    from youbot_logs.bag.session import replay_bag, summary
    from youbot_logs.cli.serve import keep_serving, serving

    if len(args.logs) > 1:
        raise LogError("a bag this tool did not write is replayed alone: give one bag")
    path = Path(args.logs[0])
    outs = _outputs(args)
    check_outputs(outs, force=args.force, inputs=[path])
    if not (math.isfinite(args.every) and args.every > 0):
        raise ConfigError(f"--every {args.every}: must be > 0 seconds")
    a_cfg, b_cfg = configs(args)
    bag = src.bag
    truth = load_map(args.truth) if args.truth else None
    opts = options(args)
    console = Console(stderr=True)
    warned = warn_damage(console, src, "replaying what can be read")
    if not args.json:
        _say_changes(console, a_cfg, b_cfg)
    rrd = Path(args.rrd) if args.rrd else None
    targets = [o.path for o in outs]
    # Rerun output needs no pandas (youbot_logs.cli._no_pandas); --metrics writes a table.
    with without_pandas(enabled=not args.metrics), serving(args, console) as viewer:
        with staged(targets, keep_on_interrupt=rrd is not None) as tmps:
            tmp_of = dict(zip(targets, tmps, strict=True))
            sink: Any = None
            observer: Any = None
            if rrd is not None or viewer is not None or not args.json:
                sink = _sink(path, tmp_of[rrd] if rrd is not None else None, viewer, console)
                if sink is not None:
                    from youbot_logs.replay.display import foreign as fr

                    observer = fr.ForeignReplaySink(sink, bag.duration_s, args.every)
            try:
                result = replay_bag(
                    bag,
                    a_cfg,
                    b_cfg,
                    opts,
                    map_topic=args.map_topic,
                    truth=truth,
                    every_s=args.every,
                    observer=observer,
                )
                if observer is not None:
                    observer.finish()
            finally:
                if sink is not None:
                    sink.close()
            if result.placement.note:
                warn(console, result.placement.note)
            written = _write_files(args, result, tmp_of)
        warn_damage(console, src, "replayed what could be read", already=warned)
        s = summary(result)
        if rrd is not None:
            s["rrd"] = str(rrd)
        s["written"] = [str(p) for p in written]
        if args.json:
            print_json(s)
        else:
            _render(s, Console())
            if rrd is not None:
                say(console, f"wrote {rrd} ({human_size(rrd.stat().st_size)}): `rerun {rrd}`")
            for p in written:
                say(console, f"wrote {p}")
        keep_serving(viewer, console)
    if args.fail_on_diff and result.differs:
        return EXIT_DIFF
    return 0


def _outputs(args: argparse.Namespace) -> list[Output]:
    """The files a bag's ``replay`` writes (``--rrd``, ``--metrics``, ``--save-map`` and its
    PGM), their names checked."""
    outs: list[Output] = []
    if args.rrd:
        outs.append(Output(Path(args.rrd), "--rrd"))
    if args.metrics:
        metrics_path = Path(args.metrics)
        if metrics_path.suffix.lower() not in (".parquet", ".csv"):
            raise LogError(f"--metrics {metrics_path}: the file name must end in .parquet or .csv")
        outs.append(Output(metrics_path, "--metrics"))
    if args.save_map:
        save = Path(args.save_map)
        if save.suffix.lower() not in (".yaml", ".yml"):
            raise LogError(f"--save-map {save}: the file name must end in .yaml")
        outs += [Output(save, "--save-map"), Output(save.with_suffix(".pgm"), "--save-map")]
    return outs


def _say_changes(console: Console, a_cfg: Config, b_cfg: Config) -> None:
    """What B changes against A (and a note when A maps coarsely for a real robot)."""
    changes = a_cfg.diff(b_cfg)
    if not changes:
        say(console, "B = A (every difference must be zero); change B with --set / --config")
    for key, old, new in changes:
        say(console, f"{key}: {old!r} → {new!r}")
    if a_cfg.mapping.cells_per_m <= 5:
        say(
            console,
            f"note: A maps at {a_cfg.mapping.cells_per_m} cells/m, coarse for a real "
            "robot's walls: try --base-set mapping.cells_per_m=20",
            style="yellow",
        )


def _sink(path: Path, rrd_tmp: Path | None, viewer: Any, console: Console) -> Any:
    """The Rerun sink of a bag's replay: to the (staged) ``--rrd`` file, to the ``--serve``
    viewer, else a native viewer when one can start (None, said, when none can)."""
    from youbot_logs.replay.display import foreign as fr
    from youbot_logs.replay.display import rerun_out as ro

    bp = fr.replay_blueprint()
    if rrd_tmp is not None:
        return ro.RerunSink.to_file(rrd_tmp, bp, name=path.stem, serve=viewer)
    if viewer is not None:
        return ro.RerunSink.serve(bp, viewer, name=path.stem)
    try:  # as for own logs: a viewer when one can start, else say so
        return ro.RerunSink.spawn(bp, name=path.stem)
    except ro.ViewerUnavailable as exc:
        warn(
            console,
            f"{exc}; the summary follows: use --rrd OUT.rrd and open it with "
            "`rerun OUT.rrd` where there is a display",
        )
        return None


def _write_files(
    args: argparse.Namespace, result: ForeignReplay, tmp_of: dict[Path, Path]
) -> list[Path]:
    """``--metrics`` (the instants' table) and ``--save-map`` (B's map as YAML + PGM), to their
    staged files; the final paths written."""
    from youbot_logs.bag.mapfile import write_map_files
    from youbot_logs.bag.session import INSTANT_COLUMNS

    written: list[Path] = []
    if args.metrics:
        import pandas as pd

        metrics_path = Path(args.metrics)
        rows = [i.row() for i in result.instants]
        df = pd.DataFrame(rows, columns=list(INSTANT_COLUMNS))
        tmp = tmp_of[metrics_path]
        with writing(metrics_path):
            if metrics_path.suffix.lower() == ".csv":
                df.to_csv(tmp, index=False)
            else:
                df.to_parquet(tmp, index=False)
        written.append(metrics_path)
    if args.save_map:
        save = Path(args.save_map)
        pgm = save.with_suffix(".pgm")
        # an OS error names its partial file: staged() names the final one
        write_map_files(tmp_of[save], tmp_of[pgm], result.b, pgm.name)
        written += [save, pgm]
    return written


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return "—" if math.isnan(v) else f"{v:.4f}"
    return str(v)


def _render(s: dict[str, Any], console: Console) -> None:
    t = Table(
        title=escape(
            f"replay of {s['bag']} ({s['scans']:,} scans of {s['scan_topic']} in "
            f"{s['fixed_frame']}, poses from {s['pose_source']})"
        ),
        title_justify="left",
    )
    t.add_column("metric", style="bold")
    t.add_column("A", justify="right")
    t.add_column("B", justify="right")
    t.add_row("cells changed A → B (final)", "", _fmt(s["cells_changed"]))
    t.add_row("occupied IoU A / B (final)", "", _fmt(s["occupied_iou"]))
    t.add_row("max |Δp| (final)", "", _fmt(s["max_abs_dp"]))
    if s.get("map_topic"):
        t.add_row(
            f"agreement with {s['map_topic']}",
            _fmt(s["map_agreement_a"]),
            _fmt(s["map_agreement_b"]),
        )
        t.add_row(f"occupied IoU with {s['map_topic']}", _fmt(s["map_iou_a"]), _fmt(s["map_iou_b"]))
    if s.get("truth"):
        t.add_row("accuracy vs truth", _fmt(s["accuracy_a"]), _fmt(s["accuracy_b"]))
        t.add_row("false-free rate vs truth", _fmt(s["false_free_a"]), _fmt(s["false_free_b"]))
        t.add_row("coverage vs truth", _fmt(s["coverage_a"]), _fmt(s["coverage_b"]))
    if s.get("localization_b"):
        t.add_row(
            "localization (scans matched)",
            f"{s['localization_a']} ({s['scan_matches_a']:,})",
            f"{s['localization_b']} ({s['scan_matches_b']:,})",
        )
    t.add_row("instants compared", "", str(s["instants"]))
    t.add_row("plans", "", str(s["plans"]))
    t.caption = escape(
        f"rays: {s['rays_used']:,} used ({s['rays_no_return']:,} no-return), skipped "
        f"{s['rays_skipped_nan']:,} NaN, {s['rays_skipped_too_close']:,} -inf, "
        f"{s['rays_skipped_below_min']:,} below range_min"
    )
    t.caption_justify = "left"
    console.print(t)


__all__ = ["bag_table", "configs", "options", "run_replay"]
