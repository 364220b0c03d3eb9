"""Probabilistic occupancy grid: int16 log-odds, exact ray traversal, inflation.

See :mod:`youbot_logs.mapping.grid` for the precise update semantics and
:mod:`youbot_logs.mapping.reference` for the slow pure-Python baseline.
"""

from youbot_logs.mapping.grid import FREE, OCCUPIED, UNKNOWN, UPDATE_MODES, OccupancyGrid
from youbot_logs.mapping.inflation import disk, inflate, inflation_radius_cells, traversable
from youbot_logs.mapping.levels import (
    LOGODDS_SCALE,
    Levels,
    level_to_probability,
    levels_for,
    logit,
    logodds_level,
)

__all__ = [
    "FREE",
    "LOGODDS_SCALE",
    "OCCUPIED",
    "UNKNOWN",
    "UPDATE_MODES",
    "Levels",
    "OccupancyGrid",
    "disk",
    "inflate",
    "inflation_radius_cells",
    "level_to_probability",
    "levels_for",
    "logit",
    "logodds_level",
    "traversable",
]
