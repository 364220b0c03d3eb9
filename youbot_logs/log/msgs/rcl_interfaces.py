"""ROS 2 message records of ``rcl_interfaces`` (ROS 2 Jazzy definitions; see
:mod:`youbot_logs.log.messages`)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from youbot_logs.log.msgs._record import Record, _rec, _str, _u8, _u32
from youbot_logs.log.msgs.std_msgs import Time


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


__all__ = ["Log"]
