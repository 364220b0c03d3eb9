"""Choice of exploration targets (the seed's random known-free cell ahead of the robot)."""

from youbot_logs.explore.frontier import (
    FrontierAnalysis,
    analyze_frontiers,
    choose_target_frontier,
    frontier_mask,
)
from youbot_logs.explore.params import FrontierParams
from youbot_logs.explore.seed import FREE, TargetChoice, choose_target

__all__ = [
    "FREE",
    "FrontierAnalysis",
    "FrontierParams",
    "TargetChoice",
    "analyze_frontiers",
    "choose_target",
    "choose_target_frontier",
    "frontier_mask",
]
