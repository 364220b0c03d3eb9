"""Entity paths and the timeline of every youbot-logs Rerun recording (the README copies the
table in :mod:`youbot_logs.replay.display.rerun_out`). No Rerun import: plain names shared by the
sink
and the blueprints."""

from __future__ import annotations

from typing import Final

APPLICATION_ID: Final = "youbot-logs"
TIMELINE: Final = "sim_time"

WORLD: Final = "world"
LOGGED_MAP: Final = "world/logged/map"
REPLAYED_MAP: Final = "world/replayed/map"
DIFF: Final = "world/diff"
SCAN: Final = "world/scan"
ROBOT: Final = "world/robot"
GOAL: Final = "world/goal"
LOGGED_PLAN: Final = "world/logged/plan"
REPLAYED_PLAN: Final = "world/replayed/plan"
LOGGED_PRM: Final = "world/logged/prm"
REPLAYED_PRM: Final = "world/replayed/prm"
METRICS: Final = "metrics"
EVENTS: Final = "events"
DIFF_KEY: Final = "key/diff"
"""The colour key of the diff classes (static boxes with labels, outside ``world``)."""

__all__ = [
    "APPLICATION_ID",
    "DIFF",
    "DIFF_KEY",
    "EVENTS",
    "GOAL",
    "LOGGED_MAP",
    "LOGGED_PLAN",
    "LOGGED_PRM",
    "METRICS",
    "REPLAYED_MAP",
    "REPLAYED_PLAN",
    "REPLAYED_PRM",
    "ROBOT",
    "SCAN",
    "TIMELINE",
    "WORLD",
]
