"""Localization: where the robot is, from odometry, an absolute fix and the scans, and how far
off it is.

Pure algorithms over numpy arrays and Python floats, with every transcendental from
:mod:`youbot_logs.pmath`, so an estimate repeats bit for bit on any CPU:

- :mod:`.ekf`: a planar extended Kalman filter that fuses wheel odometry increments with an
  absolute (GPS-like) fix;
- :mod:`.scan_match`: a correlative scan matcher (an exhaustive search over ``(x, y, yaw)`` on a
  look-up table of the map, coarse to fine, as in Olson's real-time correlative matching) that
  corrects a predicted pose against the current map;
- :mod:`.trajectory`: trajectory error against a truth, as evo defines it (APE, RPE).
"""

from youbot_logs.localization.ekf import EkfNoise, EkfState, predict, update_fix
from youbot_logs.localization.scan_match import LookupTable, Match, MatchWindow, lookup_table, match
from youbot_logs.localization.trajectory import TrajectoryError, trajectory_error

__all__ = [
    "EkfNoise",
    "EkfState",
    "LookupTable",
    "Match",
    "MatchWindow",
    "TrajectoryError",
    "lookup_table",
    "match",
    "predict",
    "trajectory_error",
    "update_fix",
]
