"""ROS 2 message records of ``visualization_msgs`` (ROS 2 Jazzy definitions; see
:mod:`youbot_logs.log.messages`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from youbot_logs.log.msgs._record import Record, _arr, _bool, _empty, _i32, _rec, _set, _str, _tuple
from youbot_logs.log.msgs.geometry_msgs import Pose, Vector3
from youbot_logs.log.msgs.sensor_msgs import CompressedImage
from youbot_logs.log.msgs.std_msgs import ColorRGBA, Duration, Header

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
U8 = NDArray[np.uint8]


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


__all__ = ["Marker", "MarkerArray", "MeshFile"]
