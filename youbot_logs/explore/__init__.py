"""Choice of exploration targets (the seed's random known-free cell ahead of the robot)."""

from youbot_logs.explore.seed import FREE, TargetChoice, choose_target

__all__ = ["FREE", "TargetChoice", "choose_target"]
