"""The recorder: the explore stack closed-loop in pybullet, written to one MCAP log.

From Python: :func:`~youbot_logs.recorder.record.record_session` (plain values in, a frozen
:class:`~youbot_logs.recorder.session.SessionSummary` out); the simulator is imported only when a
session runs.
"""

from youbot_logs.recorder.record import record_session, resolve_config
from youbot_logs.recorder.session import SessionSummary

__all__ = ["SessionSummary", "record_session", "resolve_config"]
