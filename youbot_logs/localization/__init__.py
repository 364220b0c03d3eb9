"""Localization: where the robot is, from odometry and an absolute fix, and how far off it is.

Pure algorithms over numpy arrays and Python floats, with every transcendental from
:mod:`youbot_logs.pmath`, so an estimate repeats bit for bit on any CPU:

- :mod:`.ekf`: a planar extended Kalman filter that fuses wheel odometry increments with an
  absolute (GPS-like) fix;
- :mod:`.trajectory`: trajectory error against a truth, as evo defines it (APE, RPE).
"""

from youbot_logs.localization.ekf import EkfNoise, EkfState, predict, update_fix
from youbot_logs.localization.trajectory import TrajectoryError, trajectory_error

__all__ = [
    "EkfNoise",
    "EkfState",
    "TrajectoryError",
    "predict",
    "trajectory_error",
    "update_fix",
]
