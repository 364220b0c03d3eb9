"""Path planning on the inflated map: the seed's PRM, a grid A* baseline, and the better
stack's clearance-weighted A* with smoothing (:mod:`youbot_logs.planning.astar`).

Inputs are plain arrays: ``free`` is a bool mask of ``spec.shape`` indexed ``[iy, ix]``
(True = traversable), points are GPS ``(x, y)``. Every planner returns a :class:`PlanResult`
and never raises for an unreachable goal.
"""

from youbot_logs.planning._common import (
    DEFAULT_SNAP_RADIUS,
    PlanResult,
    Snap,
    segment_free,
    snap_to_free,
)
from youbot_logs.planning.astar import plan_astar
from youbot_logs.planning.grid import plan_grid_astar
from youbot_logs.planning.prm import plan_prm

__all__ = [
    "DEFAULT_SNAP_RADIUS",
    "PlanResult",
    "Snap",
    "plan_astar",
    "plan_grid_astar",
    "plan_prm",
    "segment_free",
    "snap_to_free",
]
