"""Replay: re-map and re-plan a log offline and compare with what it logged.

From Python: :func:`replay_file` (:mod:`youbot_logs.replay.run`) returns a
:class:`ReplayResult` with a frozen :class:`ReplaySummary`; the Rerun output is
:mod:`youbot_logs.replay.rerun_out` (the only place rerun is imported, loaded on demand).
"""

from youbot_logs.replay.engine import ReplayResult
from youbot_logs.replay.run import replay_file
from youbot_logs.replay.summary import ReplayFailure, ReplaySummary

__all__ = ["ReplayFailure", "ReplayResult", "ReplaySummary", "replay_file"]
