"""A synthetic session log with every topic, for tests, benchmarks and demos.

Not a simulation: a robot drives a circle, scans are random, maps are random levels. The stream
has the shape of a real session (docs/log-format.md): static transform and ground truth once, pose /
tf / cmd_vel / scan every step, maps periodically and at plans, goals, plans (one failed), PRM
markers, events, and a final ``session_end``.
"""

from __future__ import annotations

import json
import math
import os
import zlib
from collections.abc import Iterator

import numpy as np

from youbot_logs import pmath
from youbot_logs.config import Config
from youbot_logs.log.messages import (
    Header,
    LaserScan,
    Log,
    MapMetaData,
    MapState,
    OccupancyGrid,
    Odometry,
    Path,
    Pose,
    PoseStamped,
    PoseWithCovarianceStamped,
    Record,
    SessionCheckpoint,
    String,
    TFMessage,
    Time,
    TransformStamped,
    TwistStamped,
    prm_markers,
)
from youbot_logs.log.topics import CHECKPOINT_TOPIC, CONFIG_TOPIC, SCENE_TOPIC
from youbot_logs.log.writer import LogWriter
from youbot_logs.mapping.levels import LOGODDS_SCALE


def _grid_info(width: int, cells_per_m: int, stamp: int) -> MapMetaData:
    size = width / cells_per_m
    return MapMetaData(
        Time.from_ns(stamp), 1.0 / cells_per_m, width, width, Pose.planar(-size / 2, -size / 2, 0.0)
    )


def sample_messages(
    duration_s: float = 10.0,
    dt: float = 0.05,
    seed: int = 0,
    width: int = 60,
    rays: int = 684,
    map_period_s: float = 2.0,
    plan_period_s: float = 3.0,
) -> Iterator[tuple[str, int, Record]]:
    """``(topic, log_time_ns, record)`` of a synthetic session, in log-time order."""
    # the configuration and scene on their latched topics first, as the recorder writes them
    yield CONFIG_TOPIC, 0, String(Config().to_toml())
    yield SCENE_TOPIC, 0, String('{"name": "sample"}')
    rng = np.random.default_rng(seed)
    step_ns = round(dt * 1e9)
    steps = round(duration_s / dt)
    cpm = 5
    fov = math.radians(240.0)
    yield (
        "/tf_static",
        0,
        TFMessage((TransformStamped.planar(0, "base_link", "laser", 0.0, 0.0, 0.0, 0.174),)),
    )
    truth = np.where(rng.random((width, width)) < 0.2, 100, 0).astype(np.int8)
    yield (
        "/ground_truth/map",
        0,
        OccupancyGrid(Header.at(0, "world"), _grid_info(width, cpm, 0), truth),
    )
    levels = np.zeros((width, width), dtype=np.int16)
    plans = 0
    for k in range(steps + 1):
        t = k * step_ns
        a = 0.1 * k * dt
        sa, ca = pmath.sincos(a)
        x, y, yaw = 2.0 * ca, 2.0 * sa, a + math.pi / 2
        yield (
            "/tf",
            t,
            TFMessage((TransformStamped.planar(t, "world", "base_link", x, y, yaw),)),
        )
        yield "/pose", t, PoseStamped.planar(t, "world", x, y, yaw)
        cov3 = (1e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0, 4e-4)
        yield "/pose/covariance", t, PoseWithCovarianceStamped.planar(t, "world", x, y, yaw, cov3)
        yield "/ground_truth/pose", t, PoseStamped.planar(t, "world", x, y, yaw)
        yield "/odom", t, Odometry.planar(t, "odom", "base_link", x, y, yaw, twist=(0.2, 0, 0.1))
        if k % 4 == 0:
            yield "/gps", t, PoseWithCovarianceStamped.planar(t, "world", x, y, yaw, cov3)
        ranges = rng.uniform(0.2, 6.0, rays).astype(np.float32)
        ranges[ranges > 5.0] = np.inf
        yield (
            "/scan",
            t,
            LaserScan(
                Header.at(t, "laser"),
                -fov / 2,
                fov / 2,
                fov / (rays - 1),
                0.0,
                dt,
                0.05,
                5.0,
                ranges,
            ),
        )
        yield "/cmd_vel", t, TwistStamped.planar(t, "base_link", 0.2, 0.0, 0.1)
        if k % round(map_period_s / dt) == 1:  # a checkpoint-shaped record (not a real state)
            state = json.dumps({"version": 1, "step": k, "t_ns": t, "sample": True})
            buf = np.zeros(8, dtype=np.uint8)
            crc = zlib.crc32(buf.tobytes(), zlib.crc32(state.encode())) & 0xFFFFFFFF
            yield (
                CHECKPOINT_TOPIC,
                t,
                SessionCheckpoint(Header.at(t, "world"), 1, k, crc, state, buf),
            )
        levels = np.clip(levels + rng.integers(-300, 300, levels.shape), -32767, 32767).astype(
            np.int16
        )
        planning = k > 0 and k % round(plan_period_s / dt) == 0
        if k % round(map_period_s / dt) == 0 or planning:
            data = np.where(levels == 0, -1, np.where(levels < 0, 20, 80)).astype(np.int8)
            yield "/map", t, OccupancyGrid(Header.at(t, "world"), _grid_info(width, cpm, t), data)
            yield (
                "/map/state",
                t,
                MapState(
                    Header.at(t, "world"),
                    k,
                    -2.125,
                    -4.975,
                    width / cpm,
                    cpm,
                    LOGODDS_SCALE,
                    width,
                    width,
                    levels,
                ),
            )
        if planning:
            plans += 1
            sy, cy = pmath.sincos(yaw)
            goal = (x + 3.0 * cy, y + 3.0 * sy)
            ok = plans % 3 != 0
            yield (
                "/events",
                t,
                Log.event(t, "target_chosen", {"target": list(goal), "candidates": 12}),
            )
            yield "/goal", t, PoseStamped.planar(t, "world", goal[0], goal[1], 0.0)
            inflated = np.where(rng.random((width, width)) < 0.3, 100, 0).astype(np.int8)
            yield (
                "/map/inflated",
                t,
                OccupancyGrid(Header.at(t, "world"), _grid_info(width, cpm, t), inflated),
            )
            nodes = rng.uniform(-5, 5, (50, 2))
            edges = np.array([(i, i + 1) for i in range(49)])
            yield "/prm", t, prm_markers(t, nodes, edges)
            if ok:
                xy = np.linspace((x, y), goal, 5)
                path = Path.from_xy(t, "world", xy)
                length = pmath.hypot(goal[0] - x, goal[1] - y)
            else:
                path = Path(Header.at(t, "world"), ())
                length = math.inf
            yield "/plan", t, path
            yield (
                "/events",
                t,
                Log.event(
                    t,
                    "plan_ok" if ok else "plan_failed",
                    {
                        "start": [x, y],
                        "goal": list(goal),
                        "nodes": 50,
                        "attempts": 1,
                        "length": length if ok else None,
                        "reason": "" if ok else "no path",
                        "why": "start",
                    },
                ),
            )
    end = steps * step_ns
    yield (
        "/events",
        end,
        Log.event(end, "session_end", {"result": "duration", "plans": plans, "sim_time": end}),
    )


def write_sample(
    path: str | os.PathLike[str],
    duration_s: float = 10.0,
    *,
    seed: int = 0,
    dt: float = 0.05,
    width: int = 60,
    rays: int = 684,
    chunk_size: int = 262144,
    chunk_max_s: float = 1.0,
) -> dict[str, int]:
    """Write :func:`sample_messages` (plus metadata and attachments) to ``path``; returns the
    message count per topic."""
    counts: dict[str, int] = {}
    cfg = Config()
    with LogWriter(path, chunk_size=chunk_size, chunk_max_s=chunk_max_s) as w:
        w.add_metadata(
            "youbot_logs",
            {
                "format_version": "1",
                "package_version": "0.1.0",
                "pybullet_version": "none (synthetic sample)",
                "scene": "sample",
                "strategy": "seed",
                "seed": str(seed),
            },
        )
        w.add_metadata("config", {k: repr(v) for k, v in cfg.flat().items()})
        w.add_attachment("config.toml", "application/toml", cfg.to_toml().encode(), 0)
        w.add_attachment("scene.json", "application/json", b'{"name": "sample"}', 0)
        for topic, t, rec in sample_messages(duration_s, dt, seed, width, rays):
            w.write(topic, t, rec)
            counts[topic] = counts.get(topic, 0) + 1
    return counts


__all__ = ["LOGODDS_SCALE", "sample_messages", "write_sample"]
