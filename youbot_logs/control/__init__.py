"""Driving along a plan: pure pursuit, the seed's omni-drive composition, the waypoint FIFO."""

from youbot_logs.control.follower import Command, FollowerStatus, WaypointFollower
from youbot_logs.control.pursuit import approach_speed, omni_command, pure_pursuit

__all__ = [
    "Command",
    "FollowerStatus",
    "WaypointFollower",
    "approach_speed",
    "omni_command",
    "pure_pursuit",
]
