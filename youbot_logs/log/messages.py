"""Immutable records for the ROS 2 messages the log holds (ROS 2 Jazzy definitions).

Every record is a frozen dataclass whose field names are the ROS field names, so
:func:`to_dict` gives exactly the nested structure ``rclpy`` / ``mcap_ros2`` use. Bulk fields are
read-only numpy arrays (a record never changes after construction): ``LaserScan.ranges``,
``OccupancyGrid.data``, ``MapState.logodds``, ``Marker.points`` ``(N, 3)`` and friends. Scalars
are coerced on construction to what the wire can carry (``float32`` fields are rounded to float32,
integers are range-checked), so ``decode(encode(r)) == r`` holds exactly.

Equality compares arrays bit for bit (dtype, shape and bytes) and treats NaN scalars as equal.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import pmath
from youbot_logs.errors import InputError
from youbot_logs.frames import quaternion_to_yaw, yaw_to_quaternion

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
I8 = NDArray[np.int8]
I16 = NDArray[np.int16]
U8 = NDArray[np.uint8]

_NAN_KEY = ("nan",)


class Record:
    """Base of every message record: value equality (arrays bit for bit) and hashing."""

    __slots__ = ()
    TYPE: ClassVar[str] = ""
    """Full ROS type name, e.g. ``sensor_msgs/msg/LaserScan``."""
    STRUCT_ARRAYS: ClassVar[Mapping[str, tuple[str, ...]]] = {}
    """Array fields that hold a sequence of structs: field name -> the struct's member names."""

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(
            _value_eq(getattr(self, f.name), getattr(other, f.name))
            for f in fields(self)  # type: ignore[arg-type]
        )

    def __hash__(self) -> int:
        keys = (_hash_key(getattr(self, f.name)) for f in fields(self))  # type: ignore[arg-type]
        return hash((type(self).__name__, *keys))


R = TypeVar("R", bound=Record)


def _value_eq(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray):
        return (
            isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if isinstance(a, float):
        return isinstance(b, float) and (a == b or (math.isnan(a) and math.isnan(b)))
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(_value_eq, a, b))
    return a == b


def _hash_key(v: object) -> object:
    if isinstance(v, np.ndarray):
        return (v.dtype.str, v.shape, v.tobytes())
    if isinstance(v, float) and math.isnan(v):
        return _NAN_KEY
    if isinstance(v, tuple):
        return tuple(_hash_key(x) for x in v)
    return v


# ---------------------------------------------------------------------------------------------
# coercion helpers (used in __post_init__ of the frozen records)


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


def _int(obj: object, name: str, lo: int, hi: int) -> None:
    v = getattr(obj, name)
    if isinstance(v, bool) or not isinstance(v, int | np.integer):
        raise InputError(f"{type(obj).__name__}.{name} must be an integer, got {v!r}")
    v = int(v)
    if not lo <= v <= hi:
        raise InputError(f"{type(obj).__name__}.{name} = {v} is outside [{lo}, {hi}]")
    _set(obj, name, v)


def _i32(obj: object, *names: str) -> None:
    for n in names:
        _int(obj, n, -(2**31), 2**31 - 1)


def _u32(obj: object, *names: str) -> None:
    for n in names:
        _int(obj, n, 0, 2**32 - 1)


def _u8(obj: object, *names: str) -> None:
    for n in names:
        _int(obj, n, 0, 255)


def _f64(obj: object, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        try:
            _set(obj, n, float(v))
        except (TypeError, ValueError):
            raise InputError(f"{type(obj).__name__}.{n} must be a number, got {v!r}") from None


_F32 = struct.Struct("<f")


def _to_f32(v: float) -> float:
    try:
        out: float = _F32.unpack(_F32.pack(v))[0]
    except OverflowError:  # beyond float32: rounds to +-inf as a float32 cast does
        return math.copysign(math.inf, v)
    return out


def _f32(obj: object, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        try:
            _set(obj, n, _to_f32(float(v)))
        except (TypeError, ValueError, struct.error):
            raise InputError(f"{type(obj).__name__}.{n} must be a number, got {v!r}") from None


def _bool(obj: object, *names: str) -> None:
    for n in names:
        _set(obj, n, bool(getattr(obj, n)))


def _str(obj: object, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not isinstance(v, str):
            raise InputError(f"{type(obj).__name__}.{n} must be a str, got {v!r}")


def _rec(obj: object, name: str, cls: type[Record]) -> None:
    v = getattr(obj, name)
    if not isinstance(v, cls):
        raise InputError(f"{type(obj).__name__}.{name} must be a {cls.__name__}, got {v!r}")


def _tuple(obj: object, name: str, cls: type[Record]) -> None:
    v = getattr(obj, name)
    items = tuple(v)
    for item in items:
        if not isinstance(item, cls):
            raise InputError(
                f"{type(obj).__name__}.{name} must hold {cls.__name__} records, got {item!r}"
            )
    _set(obj, name, items)


def readonly_array(value: ArrayLike, dtype: type[np.generic], tail: tuple[int, ...] = ()) -> Any:
    """``value`` as a C-contiguous read-only array of ``dtype`` and shape ``(N, *tail)``.

    An array that already is read-only, C-contiguous and of the right dtype is kept as is (the
    decoder hands over zero-copy views of the message bytes); anything else is copied, so a
    caller's array is never frozen or aliased.
    """
    if (
        isinstance(value, np.ndarray)
        and value.dtype == dtype
        and not value.flags.writeable
        and value.flags.c_contiguous
    ):
        arr = value
    else:
        arr = np.array(value, dtype=dtype, copy=True, order="C")
        arr.flags.writeable = False
    if arr.size == 0 and arr.shape != (0, *tail):
        arr = arr.reshape((0, *tail))
    if arr.ndim != 1 + len(tail) or arr.shape[1:] != tail:
        want = "(N" + "".join(f", {t}" for t in tail) + ")"
        raise InputError(f"expected an array of shape {want}, got {arr.shape}")
    return arr


def _arr(obj: object, name: str, dtype: type[np.generic], tail: tuple[int, ...] = ()) -> None:
    try:
        _set(obj, name, readonly_array(getattr(obj, name), dtype, tail))
    except InputError as exc:
        raise InputError(f"{type(obj).__name__}.{name}: {exc}") from None
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{type(obj).__name__}.{name}: {exc}") from None


def _empty(dtype: type[np.generic], tail: tuple[int, ...] = ()) -> Any:
    arr = np.zeros((0, *tail), dtype=dtype)
    arr.flags.writeable = False
    return arr


# ---------------------------------------------------------------------------------------------
# builtin_interfaces, std_msgs


@dataclass(frozen=True, slots=True, eq=False)
class Time(Record):
    """``builtin_interfaces/msg/Time``: ``int32 sec``, ``uint32 nanosec``."""

    TYPE: ClassVar[str] = "builtin_interfaces/msg/Time"
    sec: int = 0
    nanosec: int = 0

    def __post_init__(self) -> None:
        _i32(self, "sec")
        _u32(self, "nanosec")

    @classmethod
    def from_ns(cls, ns: int) -> Time:
        sec, nanosec = divmod(int(ns), 1_000_000_000)
        return cls(sec, nanosec)

    def to_ns(self) -> int:
        return self.sec * 1_000_000_000 + self.nanosec

    def to_sec(self) -> float:
        return self.sec + self.nanosec * 1e-9


@dataclass(frozen=True, slots=True, eq=False)
class Duration(Record):
    """``builtin_interfaces/msg/Duration``: ``int32 sec``, ``uint32 nanosec``."""

    TYPE: ClassVar[str] = "builtin_interfaces/msg/Duration"
    sec: int = 0
    nanosec: int = 0

    def __post_init__(self) -> None:
        _i32(self, "sec")
        _u32(self, "nanosec")

    @classmethod
    def from_ns(cls, ns: int) -> Duration:
        sec, nanosec = divmod(int(ns), 1_000_000_000)
        return cls(sec, nanosec)

    def to_ns(self) -> int:
        return self.sec * 1_000_000_000 + self.nanosec


@dataclass(frozen=True, slots=True, eq=False)
class Header(Record):
    """``std_msgs/msg/Header``."""

    TYPE: ClassVar[str] = "std_msgs/msg/Header"
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""

    def __post_init__(self) -> None:
        _rec(self, "stamp", Time)
        _str(self, "frame_id")

    @classmethod
    def at(cls, stamp_ns: int, frame_id: str) -> Header:
        return cls(Time.from_ns(stamp_ns), frame_id)


@dataclass(frozen=True, slots=True, eq=False)
class ColorRGBA(Record):
    """``std_msgs/msg/ColorRGBA`` (float32 channels in [0, 1])."""

    TYPE: ClassVar[str] = "std_msgs/msg/ColorRGBA"
    r: float = 0.0
    g: float = 0.0
    b: float = 0.0
    a: float = 0.0

    def __post_init__(self) -> None:
        _f32(self, "r", "g", "b", "a")


# ---------------------------------------------------------------------------------------------
# geometry_msgs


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


# ---------------------------------------------------------------------------------------------
# tf2_msgs, sensor_msgs, nav_msgs


@dataclass(frozen=True, slots=True, eq=False)
class TFMessage(Record):
    TYPE: ClassVar[str] = "tf2_msgs/msg/TFMessage"
    transforms: tuple[TransformStamped, ...] = ()

    def __post_init__(self) -> None:
        _tuple(self, "transforms", TransformStamped)


@dataclass(frozen=True, slots=True, eq=False)
class LaserScan(Record):
    """``sensor_msgs/msg/LaserScan``; ``ranges`` / ``intensities`` are float32, ``+inf`` = no
    return (REP-117)."""

    TYPE: ClassVar[str] = "sensor_msgs/msg/LaserScan"
    header: Header = field(default_factory=Header)
    angle_min: float = 0.0
    angle_max: float = 0.0
    angle_increment: float = 0.0
    time_increment: float = 0.0
    scan_time: float = 0.0
    range_min: float = 0.0
    range_max: float = 0.0
    ranges: F32 = field(default_factory=lambda: _empty(np.float32))
    intensities: F32 = field(default_factory=lambda: _empty(np.float32))

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _f32(
            self,
            "angle_min",
            "angle_max",
            "angle_increment",
            "time_increment",
            "scan_time",
            "range_min",
            "range_max",
        )
        _arr(self, "ranges", np.float32)
        _arr(self, "intensities", np.float32)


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
class CompressedImage(Record):
    TYPE: ClassVar[str] = "sensor_msgs/msg/CompressedImage"
    header: Header = field(default_factory=Header)
    format: str = ""
    data: U8 = field(default_factory=lambda: _empty(np.uint8))

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _str(self, "format")
        if isinstance(self.data, bytes | bytearray | memoryview):
            _set(self, "data", np.frombuffer(bytes(self.data), dtype=np.uint8))
        _arr(self, "data", np.uint8)


# ---------------------------------------------------------------------------------------------
# visualization_msgs


@dataclass(frozen=True, slots=True, eq=False)
class MeshFile(Record):
    TYPE: ClassVar[str] = "visualization_msgs/msg/MeshFile"
    filename: str = ""
    data: U8 = field(default_factory=lambda: _empty(np.uint8))

    def __post_init__(self) -> None:
        _str(self, "filename")
        if isinstance(self.data, bytes | bytearray | memoryview):
            _set(self, "data", np.frombuffer(bytes(self.data), dtype=np.uint8))
        _arr(self, "data", np.uint8)


@dataclass(frozen=True, slots=True, eq=False)
class Marker(Record):
    """``visualization_msgs/msg/Marker`` (Jazzy: with the texture and mesh-file fields).

    ``points (N, 3)`` float64, ``colors (N, 4)`` float32 RGBA, ``uv_coordinates (N, 2)`` float32.
    """

    TYPE: ClassVar[str] = "visualization_msgs/msg/Marker"
    STRUCT_ARRAYS: ClassVar[Mapping[str, tuple[str, ...]]] = {
        "points": ("x", "y", "z"),
        "colors": ("r", "g", "b", "a"),
        "uv_coordinates": ("u", "v"),
    }
    ARROW: ClassVar[int] = 0
    CUBE: ClassVar[int] = 1
    SPHERE: ClassVar[int] = 2
    CYLINDER: ClassVar[int] = 3
    LINE_STRIP: ClassVar[int] = 4
    LINE_LIST: ClassVar[int] = 5
    CUBE_LIST: ClassVar[int] = 6
    SPHERE_LIST: ClassVar[int] = 7
    POINTS: ClassVar[int] = 8
    TEXT_VIEW_FACING: ClassVar[int] = 9
    MESH_RESOURCE: ClassVar[int] = 10
    TRIANGLE_LIST: ClassVar[int] = 11
    ADD: ClassVar[int] = 0
    DELETE: ClassVar[int] = 2
    DELETEALL: ClassVar[int] = 3

    header: Header = field(default_factory=Header)
    ns: str = ""
    id: int = 0
    type: int = 0
    action: int = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: F64 = field(default_factory=lambda: _empty(np.float64, (3,)))
    colors: F32 = field(default_factory=lambda: _empty(np.float32, (4,)))
    texture_resource: str = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: F32 = field(default_factory=lambda: _empty(np.float32, (2,)))
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: bool = False

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _str(self, "ns", "texture_resource", "text", "mesh_resource")
        _i32(self, "id", "type", "action")
        _rec(self, "pose", Pose)
        _rec(self, "scale", Vector3)
        _rec(self, "color", ColorRGBA)
        _rec(self, "lifetime", Duration)
        _bool(self, "frame_locked", "mesh_use_embedded_materials")
        _arr(self, "points", np.float64, (3,))
        _arr(self, "colors", np.float32, (4,))
        _rec(self, "texture", CompressedImage)
        _arr(self, "uv_coordinates", np.float32, (2,))
        _rec(self, "mesh_file", MeshFile)


@dataclass(frozen=True, slots=True, eq=False)
class MarkerArray(Record):
    TYPE: ClassVar[str] = "visualization_msgs/msg/MarkerArray"
    markers: tuple[Marker, ...] = ()

    def __post_init__(self) -> None:
        _tuple(self, "markers", Marker)


# ---------------------------------------------------------------------------------------------
# rcl_interfaces, project message


@dataclass(frozen=True, slots=True, eq=False)
class String(Record):
    """``std_msgs/msg/String``; on ``/youbot_logs/config`` (the configuration as TOML) and
    ``/youbot_logs/scene`` (the scene as JSON), latched, so that they survive tools that drop
    MCAP metadata and attachments (rosbag2 conversions)."""

    TYPE: ClassVar[str] = "std_msgs/msg/String"
    data: str = ""

    def __post_init__(self) -> None:
        _str(self, "data")


@dataclass(frozen=True, slots=True, eq=False)
class Log(Record):
    """``rcl_interfaces/msg/Log``; on ``/events``: ``name`` = event kind, ``msg`` = JSON details
    with sorted keys (:meth:`event`, :meth:`details`)."""

    TYPE: ClassVar[str] = "rcl_interfaces/msg/Log"
    DEBUG: ClassVar[int] = 10
    INFO: ClassVar[int] = 20
    WARN: ClassVar[int] = 30
    ERROR: ClassVar[int] = 40
    FATAL: ClassVar[int] = 50

    stamp: Time = field(default_factory=Time)
    level: int = 20
    name: str = ""
    msg: str = ""
    file: str = ""
    function: str = ""
    line: int = 0

    def __post_init__(self) -> None:
        _rec(self, "stamp", Time)
        _u8(self, "level")
        _str(self, "name", "msg", "file", "function")
        _u32(self, "line")

    @classmethod
    def event(cls, stamp_ns: int, kind: str, details: Mapping[str, Any], level: int = 20) -> Log:
        """An ``/events`` record: ``msg`` is ``details`` as JSON with sorted keys."""
        text = json.dumps(dict(details), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return cls(Time.from_ns(stamp_ns), level, kind, text)

    def details(self) -> dict[str, Any]:
        """``msg`` parsed as a JSON object (empty dict when it is not one)."""
        try:
            value = json.loads(self.msg) if self.msg else {}
        except json.JSONDecodeError:
            return {}
        return value if isinstance(value, dict) else {}


@dataclass(frozen=True, slots=True, eq=False)
class MapState(Record):
    """``youbot_logs/msg/MapState``: the exact internal map state (raw int16 log-odds levels,
    row-major ``[iy, ix]``, row 0 = lowest y). A 2-D input is flattened."""

    TYPE: ClassVar[str] = "youbot_logs/msg/MapState"
    header: Header = field(default_factory=Header)
    scans_inserted: int = 0
    origin_x: float = 0.0
    origin_y: float = 0.0
    size_m: float = 0.0
    cells_per_m: int = 0
    logodds_scale: float = 0.0
    width: int = 0
    height: int = 0
    logodds: I16 = field(default_factory=lambda: _empty(np.int16))

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _u32(self, "scans_inserted", "cells_per_m", "width", "height")
        _f64(self, "origin_x", "origin_y", "size_m", "logodds_scale")
        if isinstance(self.logodds, np.ndarray) and self.logodds.ndim > 1:
            _set(self, "logodds", self.logodds.reshape(-1))
        _arr(self, "logodds", np.int16)
        if self.logodds.size != self.width * self.height:
            raise InputError(
                f"MapState.logodds has {self.logodds.size} cells, "
                f"width x height is {self.width} x {self.height}"
            )

    @property
    def grid(self) -> I16:
        """``logodds`` as a read-only ``(height, width)`` view indexed ``[iy, ix]``."""
        out: I16 = self.logodds.reshape(self.height, self.width)
        return out


# ---------------------------------------------------------------------------------------------
# PRM markers (the convention /prm uses and tables.py reads back)

PRM_NODES_NS = "prm/nodes"
PRM_EDGES_NS = "prm/edges"


def prm_markers(
    stamp_ns: int,
    nodes: ArrayLike,
    edges: ArrayLike,
    frame_id: str = "world",
    z: float = 0.05,
    node_size: float = 0.12,
    edge_width: float = 0.03,
) -> MarkerArray:
    """A roadmap as two markers: nodes as a ``SPHERE_LIST`` (ns ``prm/nodes``) and edges as a
    ``LINE_LIST`` (ns ``prm/edges``, two points per edge). ``nodes (M, 2)``, ``edges (E, 2)``
    node indices."""
    nd = np.asarray(nodes, dtype=np.float64).reshape(-1, 2)
    ed = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    pts = np.column_stack([nd, np.full(len(nd), z)])
    seg = pts[ed.reshape(-1)] if len(ed) else np.zeros((0, 3))
    header = Header.at(stamp_ns, frame_id)
    return MarkerArray(
        (
            Marker(
                header=header,
                ns=PRM_NODES_NS,
                id=0,
                type=Marker.SPHERE_LIST,
                scale=Vector3(node_size, node_size, node_size),
                color=ColorRGBA(0.2, 0.6, 1.0, 1.0),
                points=pts,
            ),
            Marker(
                header=header,
                ns=PRM_EDGES_NS,
                id=1,
                type=Marker.LINE_LIST,
                scale=Vector3(edge_width, 0.0, 0.0),
                color=ColorRGBA(0.2, 0.6, 1.0, 0.5),
                points=seg,
            ),
        )
    )


def prm_node_count(markers: MarkerArray) -> int | None:
    """Number of roadmap nodes in a ``/prm`` record (None when it has no node marker)."""
    for m in markers.markers:
        if m.ns == PRM_NODES_NS and m.action == Marker.ADD:
            return int(m.points.shape[0])
    return None


# ---------------------------------------------------------------------------------------------
# trusted construction (the decoder's fast path)


def unchecked(cls: type[R]) -> Callable[..., R]:
    """A positional constructor for ``cls`` that skips ``__post_init__``'s coercion and checks.

    For the CDR decoder only: its values already have the wire's types and ranges (struct-decoded
    ints and float32-exact floats, read-only arrays of the right dtype and shape). It writes the
    slots directly (generated straight-line code, as dataclasses itself does), which is what
    makes decoding small messages cheap.
    """
    names = [f.name for f in fields(cls)]  # type: ignore[arg-type]
    env: dict[str, Any] = {"new": object.__new__, "cls": cls}
    body = ["    obj = new(cls)"]
    for i, n in enumerate(names):
        env[f"set{i}"] = cls.__dict__[n].__set__
        body.append(f"    set{i}(obj, v{i})")
    body.append("    return obj")
    args = ", ".join(f"v{i}" for i in range(len(names)))
    exec(f"def make({args}):\n" + "\n".join(body), env)
    make: Callable[..., R] = env["make"]
    return make


# ---------------------------------------------------------------------------------------------
# plain nested dicts (what rclpy / mcap_ros2 take and give)


def to_dict(record: Record) -> dict[str, Any]:
    """The record as nested dicts and lists keyed by ROS field names (struct arrays as lists of
    dicts), e.g. for ``mcap_ros2``'s encoder or JSON."""
    out: dict[str, Any] = {}
    structs = type(record).STRUCT_ARRAYS
    for f in fields(record):  # type: ignore[arg-type]
        out[f.name] = _plain(getattr(record, f.name), structs.get(f.name))
    return out


def _plain(v: object, struct: tuple[str, ...] | None) -> Any:
    if isinstance(v, Record):
        return to_dict(v)
    if isinstance(v, tuple):
        return [_plain(x, None) for x in v]
    if isinstance(v, np.ndarray):
        if struct is not None:
            return [dict(zip(struct, row, strict=True)) for row in v.tolist()]
        return v.tolist()
    return v


"""Every record type (nested ones included)."""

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
)
"""The record types written as whole messages on the log's topics."""


__all__ = [
    "PRM_EDGES_NS",
    "PRM_NODES_NS",
    "TOP_LEVEL",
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
    "Path",
    "Point",
    "Pose",
    "PoseStamped",
    "Quaternion",
    "Record",
    "String",
    "TFMessage",
    "Time",
    "Transform",
    "TransformStamped",
    "Twist",
    "TwistStamped",
    "Vector3",
    "prm_markers",
    "prm_node_count",
    "readonly_array",
    "to_dict",
    "unchecked",
]
