"""The classes of an occupancy-grid cell, one home for every layer (maps, metrics, targets,
floor plans): a cell is ``FREE`` (p < 0.5), ``OCCUPIED`` (p > 0.5) or ``UNKNOWN`` (p = 0.5
exactly, never observed or observed as much free as occupied)."""

from typing import Final

FREE: Final = 0
"""Class of a cell with p < 0.5 (log-odds level < 0)."""
OCCUPIED: Final = 1
"""Class of a cell with p > 0.5 (log-odds level > 0)."""
UNKNOWN: Final = -1
"""Class of a cell with p = 0.5 exactly (log-odds level 0)."""

__all__ = ["FREE", "OCCUPIED", "UNKNOWN"]
