"""ROS 2 message records of ``geometry_msgs`` (ROS 2 Jazzy definitions; see
:mod:`youbot_logs.log.messages`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from youbot_logs.errors import InputError
from youbot_logs.frames import quaternion_to_yaw, yaw_to_quaternion
from youbot_logs.log.msgs._record import Record, _f64, _rec, _set, _str
from youbot_logs.log.msgs.std_msgs import Header


@dataclass(frozen=True, slots=True, eq=False)
class Point(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/Point"
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0

    def __post_init__(self) -> None:
        _f64(self, "x", "y", "z")


@dataclass(frozen=True, slots=True, eq=False)
class Vector3(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/Vector3"
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0

    def __post_init__(self) -> None:
        _f64(self, "x", "y", "z")


@dataclass(frozen=True, slots=True, eq=False)
class Quaternion(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/Quaternion"
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0

    def __post_init__(self) -> None:
        _f64(self, "x", "y", "z", "w")

    @classmethod
    def from_yaw(cls, yaw: float) -> Quaternion:
        """Rotation by ``yaw`` about +z (REP-103)."""
        return cls(*yaw_to_quaternion(yaw))

    def yaw(self) -> float:
        """Heading about +z (the ZYX yaw of the rotation)."""
        return quaternion_to_yaw(self.x, self.y, self.z, self.w)


@dataclass(frozen=True, slots=True, eq=False)
class Pose(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/Pose"
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)

    def __post_init__(self) -> None:
        _rec(self, "position", Point)
        _rec(self, "orientation", Quaternion)

    @classmethod
    def planar(cls, x: float, y: float, yaw: float, z: float = 0.0) -> Pose:
        return cls(Point(x, y, z), Quaternion.from_yaw(yaw))

    def xy_yaw(self) -> tuple[float, float, float]:
        return (self.position.x, self.position.y, self.orientation.yaw())


@dataclass(frozen=True, slots=True, eq=False)
class PoseStamped(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/PoseStamped"
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _rec(self, "pose", Pose)

    @classmethod
    def planar(cls, stamp_ns: int, frame_id: str, x: float, y: float, yaw: float) -> PoseStamped:
        return cls(Header.at(stamp_ns, frame_id), Pose.planar(x, y, yaw))


@dataclass(frozen=True, slots=True, eq=False)
class Twist(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/Twist"
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)

    def __post_init__(self) -> None:
        _rec(self, "linear", Vector3)
        _rec(self, "angular", Vector3)


@dataclass(frozen=True, slots=True, eq=False)
class TwistStamped(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/TwistStamped"
    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _rec(self, "twist", Twist)

    @classmethod
    def planar(
        cls, stamp_ns: int, frame_id: str, forward: float, lateral: float, yaw_rate: float
    ) -> TwistStamped:
        """Body velocity: x forward, y left, yaw rate about +z."""
        return cls(
            Header.at(stamp_ns, frame_id),
            Twist(Vector3(forward, lateral, 0.0), Vector3(0.0, 0.0, yaw_rate)),
        )


@dataclass(frozen=True, slots=True, eq=False)
class Transform(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/Transform"
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)

    def __post_init__(self) -> None:
        _rec(self, "translation", Vector3)
        _rec(self, "rotation", Quaternion)


@dataclass(frozen=True, slots=True, eq=False)
class TransformStamped(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/TransformStamped"
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _str(self, "child_frame_id")
        _rec(self, "transform", Transform)

    @classmethod
    def planar(
        cls,
        stamp_ns: int,
        parent: str,
        child: str,
        x: float,
        y: float,
        yaw: float,
        z: float = 0.0,
    ) -> TransformStamped:
        return cls(
            Header.at(stamp_ns, parent),
            child,
            Transform(Vector3(x, y, z), Quaternion.from_yaw(yaw)),
        )


def _cov36(obj: object, name: str) -> None:
    v = getattr(obj, name)
    try:
        values = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        raise InputError(f"{type(obj).__name__}.{name} must hold 36 numbers") from None
    if len(values) != 36:
        raise InputError(f"{type(obj).__name__}.{name} must hold 36 numbers, got {len(values)}")
    _set(obj, name, values)


ZERO_COV: tuple[float, ...] = (0.0,) * 36


def planar_covariance(cov3: tuple[float, ...]) -> tuple[float, ...]:
    """The 6 x 6 covariance (x, y, z, roll, pitch, yaw) of a planar 3 x 3 one (x, y, yaw)."""
    idx = (0, 1, 5)
    out = [0.0] * 36
    for i in range(3):
        for j in range(3):
            out[6 * idx[i] + idx[j]] = float(cov3[3 * i + j])
    return tuple(out)


@dataclass(frozen=True, slots=True, eq=False)
class PoseWithCovariance(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/PoseWithCovariance"
    pose: Pose = field(default_factory=Pose)
    covariance: tuple[float, ...] = ZERO_COV

    def __post_init__(self) -> None:
        _rec(self, "pose", Pose)
        _cov36(self, "covariance")


@dataclass(frozen=True, slots=True, eq=False)
class PoseWithCovarianceStamped(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/PoseWithCovarianceStamped"
    header: Header = field(default_factory=Header)
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _rec(self, "pose", PoseWithCovariance)

    @classmethod
    def planar(
        cls,
        stamp_ns: int,
        frame_id: str,
        x: float,
        y: float,
        yaw: float,
        cov3: tuple[float, ...] = (0.0,) * 9,
    ) -> PoseWithCovarianceStamped:
        return cls(
            Header.at(stamp_ns, frame_id),
            PoseWithCovariance(Pose.planar(x, y, yaw), planar_covariance(cov3)),
        )


@dataclass(frozen=True, slots=True, eq=False)
class TwistWithCovariance(Record):
    TYPE: ClassVar[str] = "geometry_msgs/msg/TwistWithCovariance"
    twist: Twist = field(default_factory=Twist)
    covariance: tuple[float, ...] = ZERO_COV

    def __post_init__(self) -> None:
        _rec(self, "twist", Twist)
        _cov36(self, "covariance")


__all__ = [
    "ZERO_COV",
    "Point",
    "Pose",
    "PoseStamped",
    "PoseWithCovariance",
    "PoseWithCovarianceStamped",
    "Quaternion",
    "Transform",
    "TransformStamped",
    "Twist",
    "TwistStamped",
    "TwistWithCovariance",
    "Vector3",
    "planar_covariance",
]
