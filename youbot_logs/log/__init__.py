"""The session log: one MCAP file (ROS 2 profile, cdr + ros2msg schemas, zstd chunks).

- :mod:`~youbot_logs.log.messages` immutable message records; :mod:`~youbot_logs.log.schemas`
  their ROS 2 Jazzy definitions; :mod:`~youbot_logs.log.cdr` the numpy CDR codec;
  :mod:`~youbot_logs.log.topics` the topic registry.
- :class:`LogWriter` / :class:`LogReader` (damaged files included), :func:`recover`,
  :func:`info` (a frozen :class:`LogInfo`); pandas tables in :mod:`youbot_logs.log.tables`
  (imported on demand).

:class:`LogWriter` is imported on first use (``from youbot_logs.log import LogWriter`` works as
before): the writer and ``mcap.writer`` (which imports ``importlib.metadata``, some 30 ms) are
not needed to read a file, and every ``youbot_logs.log.*`` import runs this module first.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from youbot_logs.log.info import LogInfo, info
from youbot_logs.log.reader import LogReader, LogSummary, RawMessage, TopicInfo
from youbot_logs.log.recover import RecoverReport, recover
from youbot_logs.log.topics import TOPICS, TopicSpec

if TYPE_CHECKING:
    from youbot_logs.log.writer import LogWriter


def __getattr__(name: str) -> Any:
    if name == "LogWriter":
        from youbot_logs.log.writer import LogWriter

        return LogWriter
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "TOPICS",
    "LogInfo",
    "LogReader",
    "LogSummary",
    "LogWriter",
    "RawMessage",
    "RecoverReport",
    "TopicInfo",
    "TopicSpec",
    "info",
    "recover",
]
