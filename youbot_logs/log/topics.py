"""The log's topics (docs/log-format.md#topics): topic -> record type, schema, QoS."""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from youbot_logs.errors import LogError
from youbot_logs.log.messages import (
    LaserScan,
    Log,
    MapState,
    MarkerArray,
    OccupancyGrid,
    Odometry,
    Path,
    PoseStamped,
    PoseWithCovarianceStamped,
    Record,
    SessionCheckpoint,
    String,
    TFMessage,
    TwistStamped,
)
from youbot_logs.log.schemas import SCHEMAS

# rosbag2's offered_qos_profiles YAML (the mcap ros2 profile requires the key). Latched topics
# are transient-local so that a late subscriber of a `ros2 bag play` still gets them.
_QOS = """\
- history: 1
  depth: {depth}
  reliability: 1
  durability: {durability}
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: 1
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""
QOS_VOLATILE = _QOS.format(depth=10, durability=2)
QOS_LATCHED = _QOS.format(depth=1, durability=1)


@dataclass(frozen=True)
class TopicSpec:
    """One topic of the log."""

    topic: str
    record: type[Record]
    latched: bool
    description: str

    @property
    def type_name(self) -> str:
        return self.record.TYPE

    @property
    def schema(self) -> str:
        return SCHEMAS[self.record.TYPE]

    @property
    def qos(self) -> str:
        return QOS_LATCHED if self.latched else QOS_VOLATILE


_SPECS = (
    TopicSpec("/scan", LaserScan, False, "every scan, frame laser, +inf = no return"),
    TopicSpec("/tf", TFMessage, False, "world -> base_link, every control step"),
    TopicSpec("/tf_static", TFMessage, True, "base_link -> laser, once"),
    TopicSpec("/pose", PoseStamped, False, "the pose the stack used (its estimate), every step"),
    TopicSpec(
        "/pose/covariance",
        PoseWithCovarianceStamped,
        False,
        "the estimate with its covariance, every step (localization.kind ekf, scan_match)",
    ),
    TopicSpec("/ground_truth/pose", PoseStamped, False, "the simulator's true pose, every step"),
    TopicSpec("/odom", Odometry, False, "raw wheel odometry, frame odom, every step"),
    TopicSpec("/gps", PoseWithCovarianceStamped, False, "the raw absolute fix, at its rate"),
    TopicSpec("/cmd_vel", TwistStamped, False, "x forward, y left, yaw rate, every step"),
    TopicSpec("/map", OccupancyGrid, True, "0-100, -1 exactly unknown; periodic and at plans"),
    TopicSpec("/map/state", MapState, True, "exact internal map state, same instants as /map"),
    TopicSpec("/map/inflated", OccupancyGrid, True, "inflated map, at every plan"),
    TopicSpec("/goal", PoseStamped, False, "at every target choice"),
    TopicSpec("/plan", Path, False, "at every plan, empty when it failed"),
    TopicSpec("/prm", MarkerArray, False, "roadmap nodes and edges, at every PRM plan"),
    TopicSpec("/events", Log, False, "name = event kind, msg = JSON details"),
    TopicSpec("/ground_truth/map", OccupancyGrid, True, "ground truth, same grid as /map"),
    TopicSpec("/youbot_logs/config", String, True, "the configuration as TOML, once"),
    TopicSpec("/youbot_logs/scene", String, True, "the scene as JSON, once"),
    # (CONFIG_TOPIC and SCENE_TOPIC below name these two)
    TopicSpec(
        "/youbot_logs/checkpoint",
        SessionCheckpoint,
        False,
        "the closed loop's state (every log.checkpoint_period_s, after plans): branch resumes",
    ),
)

CONFIG_TOPIC = "/youbot_logs/config"
"""The session's configuration as TOML (a copy of the ``config.toml`` attachment)."""
SCENE_TOPIC = "/youbot_logs/scene"
"""The session's scene as JSON (a copy of the ``scene.json`` attachment)."""

CHECKPOINT_TOPIC = "/youbot_logs/checkpoint"
"""The recorder's checkpoints of the closed loop (:mod:`youbot_logs.recorder.checkpoint`)."""

TOPICS: Mapping[str, TopicSpec] = MappingProxyType({s.topic: s for s in _SPECS})
"""Every topic of the log, in the order of docs/log-format.md."""


def topic_spec(topic: str) -> TopicSpec:
    """The spec of ``topic``; LogError with a suggestion for an unknown one."""
    spec = TOPICS.get(topic)
    if spec is None:
        close = difflib.get_close_matches(topic, list(TOPICS), n=1, cutoff=0.5)
        hint = f" (did you mean {close[0]}?)" if close else f" (known: {', '.join(TOPICS)})"
        raise LogError(f"unknown topic {topic!r}{hint}")
    return spec


__all__ = [
    "CHECKPOINT_TOPIC",
    "CONFIG_TOPIC",
    "QOS_LATCHED",
    "QOS_VOLATILE",
    "SCENE_TOPIC",
    "TOPICS",
    "TopicSpec",
    "topic_spec",
]
