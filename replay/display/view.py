"""``youbot-logs view``: a log itself in Rerun (map over time, scans, pose, goal, plan, PRM,
events, and coverage / command series)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from youbot_logs import stack
from youbot_logs.frames import scan_hits_to_gps
from youbot_logs.log import messages as msg
from youbot_logs.log.reader import LogReader
from youbot_logs.replay.display import rerun_out as ro

VIEW_TOPICS = ("/pose", "/scan", "/map", "/goal", "/plan", "/prm", "/events", "/cmd_vel")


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
    pose: tuple[float, float, float] | None = None
    cmd_t: list[float] = []
    cmd_cols: dict[str, list[float]] = {"cmd_forward": [], "cmd_lateral": [], "cmd_yaw_rate": []}
    n = 0
    for topic, t_ns, rec in reader.iter_messages(VIEW_TOPICS):
        t = t_ns * 1e-9
        n += 1
        if progress is not None and n % 500 == 0:
            progress(n, total)
        if isinstance(rec, msg.PoseStamped) and topic == "/pose":
            pose = rec.pose.xy_yaw()
            out.log_pose(ro.ROBOT, t, *pose)
        elif isinstance(rec, msg.PoseStamped) and topic == "/goal":
            out.log_goal(ro.GOAL, t, (rec.pose.position.x, rec.pose.position.y))
        elif isinstance(rec, msg.LaserScan):
            if pose is None:
                continue
            r = rec.ranges.astype(np.float64)
            a = stack.scan_angles(rec.angle_min, rec.angle_increment, r.size)
            out.log_scan(ro.SCAN, t, scan_hits_to_gps(r, a, pose))
        elif isinstance(rec, msg.OccupancyGrid):
            o = rec.info.origin.position
            out.log_map(ro.LOGGED_MAP, t, rec.grid, (o.x, o.y), rec.info.resolution)
        elif isinstance(rec, msg.Path):
            out.log_path(ro.LOGGED_PLAN, t, rec.xy(), ro.LOGGED_COLOR)
        elif isinstance(rec, msg.MarkerArray):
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
        elif isinstance(rec, msg.Log):
            if rec.name != "waypoint_reached":
                out.log_event(t, rec.name, rec.msg)
        elif isinstance(rec, msg.TwistStamped):
            cmd_t.append(t)
            cmd_cols["cmd_forward"].append(rec.twist.linear.x)
            cmd_cols["cmd_lateral"].append(rec.twist.linear.y)
            cmd_cols["cmd_yaw_rate"].append(rec.twist.angular.z)
    if cmd_t:
        out.log_scalars(
            ro.METRICS, np.asarray(cmd_t), {k: np.asarray(v) for k, v in cmd_cols.items()}
        )
    if progress is not None:
        progress(total, total)
    return n
