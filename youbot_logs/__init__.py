"""youbot-logs: record-and-replay log analysis for a simulated KUKA youBot.

The core package is pure: importing it does not import pybullet or rerun. ``youbot_logs.branch``
(:func:`youbot_logs.recorder.branch.branch_log`: a closed-loop what-if from a logged instant,
a frozen :class:`~youbot_logs.recorder.branch.BranchResult` out) loads the simulator when first
used.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "branch": ("youbot_logs.recorder.branch", "branch_log"),
    "BranchResult": ("youbot_logs.recorder.branch", "BranchResult"),
}


def __getattr__(name: str) -> Any:
    home = _LAZY.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(home[0]), home[1])


__all__ = ["BranchResult", "__version__", "branch"]
