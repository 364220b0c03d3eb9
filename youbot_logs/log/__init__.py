"""The session log: one MCAP file (ROS 2 profile, cdr + ros2msg schemas, zstd chunks).

- :mod:`~youbot_logs.log.messages` immutable message records; :mod:`~youbot_logs.log.schemas`
  their ROS 2 Jazzy definitions; :mod:`~youbot_logs.log.cdr` the numpy CDR codec;
  :mod:`~youbot_logs.log.topics` the topic registry.
- :class:`LogWriter` / :class:`LogReader` (damaged files included), :func:`recover`,
  :func:`info`; pandas tables in :mod:`youbot_logs.log.tables` (imported on demand).
"""

from __future__ import annotations

from youbot_logs.log.info import info
from youbot_logs.log.reader import LogReader, LogSummary, RawMessage, TopicInfo
from youbot_logs.log.recover import RecoverReport, recover
from youbot_logs.log.topics import TOPICS, TopicSpec
from youbot_logs.log.writer import LogWriter

__all__ = [
    "TOPICS",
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
