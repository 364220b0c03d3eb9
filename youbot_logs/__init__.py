"""youbot-logs: record-and-replay log analysis for a simulated KUKA youBot.

The core package is pure: importing it does not import pybullet or rerun.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
