"""``youbot-logs view``: a log itself in Rerun (map over time, scans, pose, goal, plan, PRM,
events, and coverage / command series).

:class:`ViewDrawer` draws one message at a time; :func:`log_to_rerun` feeds it a whole log, and
the live stream of a recording (:mod:`youbot_logs.replay.display.live`) feeds it the messages the
recorder writes, as it writes them: the same entities, drawn by the same code.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

import numpy as np

from youbot_logs import stack
from youbot_logs.frames import scan_hits_to_gps
from youbot_logs.log import messages as msg
from youbot_logs.log.messages import Record
from youbot_logs.log.reader import LogReader
from youbot_logs.replay.display import rerun_out as ro

if TYPE_CHECKING:
    from youbot_logs.bag.remap import RemapOptions
    from youbot_logs.replay.display.blueprints import Framed
    from youbot_logs.sources import LogSource

VIEW_TOPICS = ("/pose", "/scan", "/map", "/goal", "/plan", "/prm", "/events", "/cmd_vel")

CMD_SERIES = ("cmd_forward", "cmd_lateral", "cmd_yaw_rate")
"""The command series (``metrics/<name>``) of the view."""
PROGRESS_SERIES = ("coverage", "distance")
"""The session's own figures over time (``metrics/<name>``): what a live recording reports."""


class ViewDrawer:
    """Draws the messages of a log into a :class:`~youbot_logs.replay.display.rerun_out.RerunSink`,
    one at a time (:meth:`draw`), as ``view`` shows them. Scalar series are collected and sent
    by :meth:`flush_series` (a whole log: once at the end; a live stream: as they grow)."""

    def __init__(self, out: ro.RerunSink) -> None:
        self.out = out
        self.pose: tuple[float, float, float] | None = None
        """The last pose drawn (scans are placed at it)."""
        self._series: dict[str, tuple[list[float], dict[str, list[float]]]] = {}

    def draw(self, topic: str, t_ns: int, rec: Record) -> None:
        """Draw one message of ``topic`` at log time ``t_ns`` (other topics are ignored)."""
        out = self.out
        t = t_ns * 1e-9
        if isinstance(rec, msg.PoseStamped) and topic == "/pose":
            self.pose = rec.pose.xy_yaw()
            out.log_pose(ro.ROBOT, t, *self.pose)
        elif isinstance(rec, msg.PoseStamped) and topic == "/goal":
            out.log_goal(ro.GOAL, t, (rec.pose.position.x, rec.pose.position.y))
        elif isinstance(rec, msg.LaserScan) and topic == "/scan":
            if self.pose is None:
                return
            r = rec.ranges.astype(np.float64)
            a = stack.scan_angles(rec.angle_min, rec.angle_increment, r.size)
            out.log_scan(ro.SCAN, t, scan_hits_to_gps(r, a, self.pose))
        elif isinstance(rec, msg.OccupancyGrid) and topic == "/map":
            o = rec.info.origin.position
            out.log_map(ro.LOGGED_MAP, t, rec.grid, (o.x, o.y), rec.info.resolution)
        elif isinstance(rec, msg.Path) and topic == "/plan":
            out.log_path(ro.LOGGED_PLAN, t, rec.xy(), ro.LOGGED_COLOR)
        elif isinstance(rec, msg.MarkerArray) and topic == "/prm":
            nodes = np.zeros((0, 2))
            segs = np.zeros((0, 3))
            for m in rec.markers:
                if m.ns == msg.PRM_NODES_NS:
                    nodes = m.points[:, :2]
                elif m.ns == msg.PRM_EDGES_NS:
                    segs = m.points
            # Edges are stored as point pairs; index them as pairs of fresh nodes.
            pts = np.concatenate([nodes, segs[:, :2]]) if len(segs) else nodes
            k = len(nodes)
            edges = np.arange(k, k + len(segs)).reshape(-1, 2) if len(segs) else np.zeros((0, 2))
            out.log_roadmap(ro.LOGGED_PRM, t, pts, edges.astype(np.int64))
        elif isinstance(rec, msg.Log) and topic == "/events":
            if rec.name != "waypoint_reached":
                out.log_event(t, rec.name, rec.msg)
        elif isinstance(rec, msg.TwistStamped) and topic == "/cmd_vel":
            tw = rec.twist
            values = (tw.linear.x, tw.linear.y, tw.angular.z)
            self.add_series(t, dict(zip(CMD_SERIES, values, strict=True)))

    def add_series(self, t: float, values: dict[str, float]) -> None:
        """One sample of the series ``values`` (names under ``metrics/``) at ``t`` seconds;
        series given together share their times."""
        key = ",".join(values)
        times, cols = self._series.setdefault(key, ([], {name: [] for name in values}))
        times.append(t)
        for name, v in values.items():
            cols[name].append(float(v))

    def flush_series(self) -> None:
        """Send the series samples collected so far."""
        for times, cols in self._series.values():
            if times:
                self.out.log_scalars(
                    ro.METRICS, np.asarray(times), {k: np.asarray(v) for k, v in cols.items()}
                )
                times.clear()
                for v in cols.values():
                    v.clear()


def draw_messages(
    messages: Iterable[tuple[str, int, Record]],
    out: ro.RerunSink,
    progress: Callable[[int], None] | None = None,
) -> int:
    """Draw every ``(topic, t_ns, record)`` of ``messages`` into ``out`` (series at the end);
    ``progress(done)`` every 500 messages. Returns the messages drawn."""
    drawer = ViewDrawer(out)
    n = 0
    for topic, t_ns, rec in messages:
        n += 1
        if progress is not None and n % 500 == 0:
            progress(n)
        drawer.draw(topic, t_ns, rec)
    drawer.flush_series()
    return n


def source_view_blueprint(src: LogSource) -> Framed:
    """The view's blueprint for a log of any origin."""
    if src.own:
        return ro.view_blueprint()
    from youbot_logs.replay.display import foreign as fr

    return fr.view_blueprint()


def source_to_rerun(
    src: LogSource,
    out: ro.RerunSink,
    opts: RemapOptions | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[int, list[str], list[str]]:
    """Draw what a log of any origin holds into ``out``: the messages drawn, the topics shown
    and those left out. An own log as :func:`log_to_rerun`, a foreign bag as
    :func:`youbot_logs.replay.display.foreign.bag_to_rerun` (``opts``: its frames and topics)."""
    if src.own:
        n = log_to_rerun(src.reader, out, progress)
        have = [t for t, i in src.reader.summary.topics.items() if i.count]
        return n, [t for t in have if t in VIEW_TOPICS], [t for t in have if t not in VIEW_TOPICS]
    from youbot_logs.bag.remap import RemapOptions
    from youbot_logs.replay.display import foreign as fr

    return fr.bag_to_rerun(src.bag, out, opts or RemapOptions(), progress)


def log_to_rerun(
    reader: LogReader,
    out: ro.RerunSink,
    progress: Callable[[int, int], None] | None = None,
) -> int:
    """Stream every viewable message of ``reader`` into ``out``; returns the messages used.
    ``progress(done, total)`` is called every 500 messages and at the end."""
    reader.require_topics(("/pose", "/scan"))
    counts = {name: t.count for name, t in reader.summary.topics.items()}
    total = sum(counts.get(t, 0) for t in VIEW_TOPICS)
    n = draw_messages(
        reader.iter_messages(VIEW_TOPICS),
        out,
        (lambda done: progress(done, total)) if progress is not None else None,
    )
    if progress is not None:
        progress(total, total)
    return n


__all__ = [
    "CMD_SERIES",
    "PROGRESS_SERIES",
    "VIEW_TOPICS",
    "ViewDrawer",
    "draw_messages",
    "log_to_rerun",
    "source_to_rerun",
    "source_view_blueprint",
]
