"""ROS 2 message records of ``tf2_msgs`` (ROS 2 Jazzy definitions; see
:mod:`youbot_logs.log.messages`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from youbot_logs.log.msgs._record import Record, _tuple
from youbot_logs.log.msgs.geometry_msgs import TransformStamped


@dataclass(frozen=True, slots=True, eq=False)
class TFMessage(Record):
    TYPE: ClassVar[str] = "tf2_msgs/msg/TFMessage"
    transforms: tuple[TransformStamped, ...] = ()

    def __post_init__(self) -> None:
        _tuple(self, "transforms", TransformStamped)


__all__ = ["TFMessage"]
