"""ROS 2 message records of ``sensor_msgs`` (ROS 2 Jazzy definitions; see
:mod:`youbot_logs.log.messages`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from youbot_logs.log.msgs._record import Record, _arr, _empty, _f32, _rec, _set, _str
from youbot_logs.log.msgs.std_msgs import Header

F32 = NDArray[np.float32]
U8 = NDArray[np.uint8]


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


__all__ = ["CompressedImage", "LaserScan"]
