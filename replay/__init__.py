"""Replay: re-map and re-plan a log offline and compare with what it logged.

From Python: :func:`replay_file` (``replay.run``); the Rerun output is :mod:`replay.rerun_out`
(the only module that imports rerun, loaded on demand).
"""

from replay.engine import ReplayResult
from replay.run import replay_file

__all__ = ["ReplayResult", "replay_file"]
