"""Immutable records for the ROS 2 messages the log holds (ROS 2 Jazzy definitions).

Every record is a frozen dataclass whose field names are the ROS field names, so
:func:`to_dict` gives exactly the nested structure ``rclpy`` / ``mcap_ros2`` use. Bulk fields are
read-only numpy arrays (a record never changes after construction): ``LaserScan.ranges``,
``OccupancyGrid.data``, ``MapState.logodds``, ``Marker.points`` ``(N, 3)`` and friends. Scalars
are coerced on construction to what the wire can carry (``float32`` fields are rounded to float32,
integers are range-checked), so ``decode(encode(r)) == r`` holds exactly.

Equality compares arrays bit for bit (dtype, shape and bytes) and treats NaN scalars as equal.

The records live one module per ROS package in :mod:`youbot_logs.log.msgs` (``nav_msgs``,
``geometry_msgs``, ...); this module gathers them, so ``msg.OccupancyGrid`` and
``nav_msgs.OccupancyGrid`` are the same class.
"""

from __future__ import annotations

from youbot_logs.log.msgs._record import Record, readonly_array, to_dict, unchecked
from youbot_logs.log.msgs.geometry_msgs import (
    ZERO_COV,
    Point,
    Pose,
    PoseStamped,
    PoseWithCovariance,
    PoseWithCovarianceStamped,
    Quaternion,
    Transform,
    TransformStamped,
    Twist,
    TwistStamped,
    TwistWithCovariance,
    Vector3,
    planar_covariance,
)
from youbot_logs.log.msgs.nav_msgs import MapMetaData, OccupancyGrid, Odometry, Path
from youbot_logs.log.msgs.rcl_interfaces import Log
from youbot_logs.log.msgs.sensor_msgs import CompressedImage, LaserScan
from youbot_logs.log.msgs.std_msgs import ColorRGBA, Duration, Header, String, Time
from youbot_logs.log.msgs.tf2_msgs import TFMessage
from youbot_logs.log.msgs.visualization_msgs import Marker, MarkerArray, MeshFile
from youbot_logs.log.msgs.youbot_logs_msgs import (
    PRM_EDGES_NS,
    PRM_NODES_NS,
    MapState,
    SessionCheckpoint,
    prm_markers,
    prm_node_count,
)

TOP_LEVEL: tuple[type[Record], ...] = (
    LaserScan,
    TFMessage,
    PoseStamped,
    TwistStamped,
    OccupancyGrid,
    MapState,
    Path,
    MarkerArray,
    Log,
    String,
    SessionCheckpoint,
    Odometry,
    PoseWithCovarianceStamped,
)
"""The record types written as whole messages on the log's topics."""


__all__ = [
    "PRM_EDGES_NS",
    "PRM_NODES_NS",
    "TOP_LEVEL",
    "ZERO_COV",
    "ColorRGBA",
    "CompressedImage",
    "Duration",
    "Header",
    "LaserScan",
    "Log",
    "MapMetaData",
    "MapState",
    "Marker",
    "MarkerArray",
    "MeshFile",
    "OccupancyGrid",
    "Odometry",
    "Path",
    "Point",
    "Pose",
    "PoseStamped",
    "PoseWithCovariance",
    "PoseWithCovarianceStamped",
    "Quaternion",
    "Record",
    "SessionCheckpoint",
    "String",
    "TFMessage",
    "Time",
    "Transform",
    "TransformStamped",
    "Twist",
    "TwistStamped",
    "TwistWithCovariance",
    "Vector3",
    "planar_covariance",
    "prm_markers",
    "prm_node_count",
    "readonly_array",
    "to_dict",
    "unchecked",
]
