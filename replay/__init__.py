"""Replay: re-map and re-plan a log offline and compare with what it logged.

From Python: :func:`replay_file` (:mod:`youbot_logs.replay.run`) returns a
:class:`ReplayResult` with a frozen :class:`ReplaySummary`; the Rerun output is
:mod:`youbot_logs.replay.display.rerun_out` (the only place rerun is imported, loaded on demand).

The names are loaded when first used, so importing a light module of this package (the
campaign's, for the CLI's parser) does not load the engine and its compiled kernels.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from youbot_logs.replay.engine import ReplayResult
    from youbot_logs.replay.run import replay_file
    from youbot_logs.replay.summary import ReplayFailure, ReplaySummary

_HOMES = {
    "ReplayResult": "youbot_logs.replay.engine",
    "replay_file": "youbot_logs.replay.run",
    "ReplayFailure": "youbot_logs.replay.summary",
    "ReplaySummary": "youbot_logs.replay.summary",
}


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(home), name)


__all__ = ["ReplayFailure", "ReplayResult", "ReplaySummary", "replay_file"]
