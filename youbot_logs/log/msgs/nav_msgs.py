"""ROS 2 message records of ``nav_msgs`` (ROS 2 Jazzy definitions; see
:mod:`youbot_logs.log.messages`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import pmath
from youbot_logs.errors import InputError
from youbot_logs.log.msgs._record import (
    Record,
    _arr,
    _empty,
    _f32,
    _rec,
    _set,
    _str,
    _tuple,
    _u32,
)
from youbot_logs.log.msgs.geometry_msgs import (
    Pose,
    PoseStamped,
    PoseWithCovariance,
    Twist,
    TwistWithCovariance,
    Vector3,
    planar_covariance,
)
from youbot_logs.log.msgs.std_msgs import Header, Time

F64 = NDArray[np.float64]
I8 = NDArray[np.int8]


@dataclass(frozen=True, slots=True, eq=False)
class MapMetaData(Record):
    TYPE: ClassVar[str] = "nav_msgs/msg/MapMetaData"
    map_load_time: Time = field(default_factory=Time)
    resolution: float = 0.0
    width: int = 0
    height: int = 0
    origin: Pose = field(default_factory=Pose)

    def __post_init__(self) -> None:
        _rec(self, "map_load_time", Time)
        _f32(self, "resolution")
        _u32(self, "width", "height")
        _rec(self, "origin", Pose)


@dataclass(frozen=True, slots=True, eq=False)
class OccupancyGrid(Record):
    """``nav_msgs/msg/OccupancyGrid``; ``data`` is the flat int8 row-major array (row 0 = lowest
    y); 0..100 occupancy, -1 unknown. A 2-D ``(height, width)`` input is flattened."""

    TYPE: ClassVar[str] = "nav_msgs/msg/OccupancyGrid"
    header: Header = field(default_factory=Header)
    info: MapMetaData = field(default_factory=MapMetaData)
    data: I8 = field(default_factory=lambda: _empty(np.int8))

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _rec(self, "info", MapMetaData)
        if isinstance(self.data, np.ndarray) and self.data.ndim > 1:
            _set(self, "data", self.data.reshape(-1))
        _arr(self, "data", np.int8)
        if self.data.size != self.info.width * self.info.height:
            raise InputError(
                f"OccupancyGrid.data has {self.data.size} cells, "
                f"info says {self.info.width} x {self.info.height}"
            )

    @property
    def grid(self) -> I8:
        """``data`` as a read-only ``(height, width)`` view indexed ``[iy, ix]``."""
        out: I8 = self.data.reshape(self.info.height, self.info.width)
        return out


@dataclass(frozen=True, slots=True, eq=False)
class Path(Record):
    TYPE: ClassVar[str] = "nav_msgs/msg/Path"
    header: Header = field(default_factory=Header)
    poses: tuple[PoseStamped, ...] = ()

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _tuple(self, "poses", PoseStamped)

    @classmethod
    def from_xy(
        cls, stamp_ns: int, frame_id: str, xy: ArrayLike, yaws: ArrayLike | None = None
    ) -> Path:
        """A path through ``xy (K, 2)``; headings from ``yaws`` or along the segments."""
        pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if yaws is None:
            d = np.diff(pts, axis=0)
            head = pmath.atan2_array(d[:, 1], d[:, 0]) if len(d) else np.zeros(0)
            yaw_arr = np.concatenate([head, head[-1:]]) if len(head) else np.zeros(len(pts))
        else:
            yaw_arr = np.asarray(yaws, dtype=np.float64).reshape(-1)
        header = Header.at(stamp_ns, frame_id)
        poses = tuple(
            PoseStamped(header, Pose.planar(float(p[0]), float(p[1]), float(a)))
            for p, a in zip(pts, yaw_arr, strict=True)
        )
        return cls(header, poses)

    def xy(self) -> F64:
        """Positions ``(K, 2)``."""
        return np.array(
            [(p.pose.position.x, p.pose.position.y) for p in self.poses], dtype=np.float64
        ).reshape(-1, 2)


@dataclass(frozen=True, slots=True, eq=False)
class Odometry(Record):
    TYPE: ClassVar[str] = "nav_msgs/msg/Odometry"
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _str(self, "child_frame_id")
        _rec(self, "pose", PoseWithCovariance)
        _rec(self, "twist", TwistWithCovariance)

    @classmethod
    def planar(
        cls,
        stamp_ns: int,
        frame_id: str,
        child: str,
        x: float,
        y: float,
        yaw: float,
        cov3: tuple[float, ...] = (0.0,) * 9,
        twist: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> Odometry:
        """A planar pose in ``frame_id`` and a body twist (forward, lateral, yaw rate)."""
        return cls(
            Header.at(stamp_ns, frame_id),
            child,
            PoseWithCovariance(Pose.planar(x, y, yaw), planar_covariance(cov3)),
            TwistWithCovariance(
                Twist(Vector3(twist[0], twist[1], 0.0), Vector3(0.0, 0.0, twist[2]))
            ),
        )


__all__ = ["MapMetaData", "OccupancyGrid", "Odometry", "Path"]
