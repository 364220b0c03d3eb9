"""``compare --rrd``: several sessions side by side in Rerun on one ``sim_time`` timeline.

One map view per log (its logged map, trajectory so far, robot, scan and goal), up to four in a
row and a grid beyond; below them the coverage of every log in one plot and the events of all
logs. Entity paths: ``world/logs/<name>/{map,trajectory,robot,scan,goal}``,
``coverage/<name>``, ``events/<name>``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from youbot_logs import stack
from youbot_logs.compare import SessionFigures, branch_point, short_names
from youbot_logs.frames import scan_hits_to_gps
from youbot_logs.log import messages as msg
from youbot_logs.log.reader import LogReader
from youbot_logs.replay.display import blueprints as bp
from youbot_logs.replay.display import palette
from youbot_logs.replay.display import rerun_out as ro

RRD_TOPICS = ("/pose", "/scan", "/map", "/goal", "/events")
TRAJECTORY_EVERY_S = 2.0
"""The trajectory line is re-sent every this many sim seconds (with the poses at 2 Hz)."""
_MAX_ROW = 4


def entity_name(name: str) -> str:
    """A log name as one entity path part (letters, digits, ``_`` and ``-``)."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_") or "log"


def compare_blueprint(names: Sequence[str]) -> bp.Framed:
    """One map view per log (a row up to four, a grid beyond), each framed to what that log
    explored; below, the coverage of every log over the whole session (one colour per log, as
    in ``--plot``) and the events; the time cursor at the end."""

    def build(seen: bp.Seen) -> rrb.Blueprint:
        views = []
        for name in names:
            base = f"world/logs/{entity_name(name)}"
            box = seen.extent([f"{base}/map", f"{base}/robot"])
            views.append(bp.map_view(name, [base], box))
        maps: rrb.Container = (
            rrb.Horizontal(*views) if len(views) <= _MAX_ROW else rrb.Grid(*views, grid_columns=3)
        )
        series = tuple(entity_name(n) for n in names)
        styles: dict[str, list[rr.AsComponents]] = {
            f"coverage/{s}": [
                rr.SeriesLines(colors=[palette.log_colour(k)], widths=[2.0], names=[names[k]])
            ]
            for k, s in enumerate(series)
        }
        plot = bp.Plot("Coverage (0-1)", series, legend="RightBottom")
        return bp.panels(
            rrb.Vertical(
                maps,
                rrb.Horizontal(
                    bp.time_series_view(plot, seen, prefix="coverage", styles=styles),
                    bp.events_view("/events"),
                    column_shares=[1.4, 1.0],
                ),
                row_shares=[3.0, 1.4],
            )
        )

    return bp.Framed(build)


def _stream_log(out: ro.RerunSink, path: str, name: str, colour: tuple[int, int, int, int]) -> int:
    base = f"world/logs/{entity_name(name)}"
    pose: tuple[float, float, float] | None = None
    trail: list[tuple[float, float]] = []
    last_trail_t = -1e9
    last_sample_t = -1e9
    n = 0
    with LogReader(path) as reader:
        for topic, t_ns, rec in reader.iter_messages(RRD_TOPICS):
            t = t_ns / 1e9
            n += 1
            if topic == "/pose" and isinstance(rec, msg.PoseStamped):
                pose = rec.pose.xy_yaw()
                out.log_pose(f"{base}/robot", t, *pose)
                if t - last_sample_t >= 0.5:
                    trail.append((pose[0], pose[1]))
                    last_sample_t = t
                if t - last_trail_t >= TRAJECTORY_EVERY_S:
                    out.log_trajectory(f"{base}/trajectory", t, trail, colour)
                    last_trail_t = t
            elif topic == "/goal" and isinstance(rec, msg.PoseStamped):
                xy = (rec.pose.position.x, rec.pose.position.y)
                out.log_goal(f"{base}/goal", t, xy, label=name)
            elif topic == "/scan" and isinstance(rec, msg.LaserScan) and pose is not None:
                r = rec.ranges.astype(np.float64)
                a = stack.scan_angles(rec.angle_min, rec.angle_increment, r.size)
                out.log_scan(f"{base}/scan", t, scan_hits_to_gps(r, a, pose))
            elif topic == "/map" and isinstance(rec, msg.OccupancyGrid):
                o = rec.info.origin.position
                out.log_map(f"{base}/map", t, rec.grid, (o.x, o.y), rec.info.resolution)
            elif topic == "/events" and isinstance(rec, msg.Log) and rec.name != "waypoint_reached":
                out.log_event(t, rec.name, rec.msg, entity=f"events/{entity_name(name)}")
        if trail and pose is not None:
            out.log_trajectory(f"{base}/trajectory", last_sample_t, trail, colour)
    return n


def write_rrd(
    figures: Sequence[SessionFigures],
    path: str | os.PathLike[str] | None,
    *,
    recording: str = "compare",
    serve: ro.WebViewer | None = None,
) -> Path | None:
    """Write the side-by-side recording of the logs behind ``figures`` to ``path``, and/or
    stream it to the running ``serve`` viewer (``compare --serve``)."""
    names = short_names([f.path for f in figures])
    out = Path(path) if path is not None else None
    bp = compare_blueprint(names)
    if out is not None:
        opened = ro.RerunSink.to_file(out, bp, name=recording, serve=serve)
    elif serve is not None:
        opened = ro.RerunSink.serve(bp, serve, name=recording)
    else:
        raise ValueError("write_rrd needs a path or a viewer")
    with opened as sink:
        at = branch_point(figures)
        if at is not None:  # a branch among the logs: where it parts from its parent
            sink.log_event(at, "branch_point", f"branch point {at:.2f} s", entity="events/branch")
        for k, (name, f) in enumerate(zip(names, figures, strict=True)):
            _stream_log(sink, f.path, name, palette.log_colour(k))
            if f.curves.t.size:
                sink.log_scalars("coverage", f.curves.t, {entity_name(name): f.curves.coverage})
    return out


__all__ = ["RRD_TOPICS", "compare_blueprint", "entity_name", "write_rrd"]
