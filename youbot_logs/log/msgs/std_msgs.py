"""ROS 2 message records of ``builtin_interfaces`` and ``std_msgs`` (ROS 2 Jazzy definitions; see
:mod:`youbot_logs.log.messages`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from youbot_logs.log.msgs._record import Record, _f32, _i32, _rec, _str, _u32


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


@dataclass(frozen=True, slots=True, eq=False)
class String(Record):
    """``std_msgs/msg/String``; on ``/youbot_logs/config`` (the configuration as TOML) and
    ``/youbot_logs/scene`` (the scene as JSON), latched, so that they survive tools that drop
    MCAP metadata and attachments (rosbag2 conversions)."""

    TYPE: ClassVar[str] = "std_msgs/msg/String"
    data: str = ""

    def __post_init__(self) -> None:
        _str(self, "data")


__all__ = ["ColorRGBA", "Duration", "Header", "String", "Time"]
