"""The better stack's planner: clearance-weighted grid A* on the inflated map, then smoothing.

``planner.kind = "astar"``. Why not the seed's PRM: a roadmap of 50 random nodes rarely has a
node inside a 1 m doorway (bench/planning.py measures it), and more nodes or narrow-passage
sampling only make that rarer, not impossible. A grid search over the inflated map finds a path
whenever one exists on that map, so a door the inflation leaves open is threaded every time.

1. **Clearance**: the capped chamfer distance from every traversable cell to the nearest
   non-traversable one (:func:`~youbot_logs.planning._kernels.clearance`, twelfths of a cell,
   capped at ``clearance_m``).
2. **Search**: 8-connected A* without corner cutting (the moves of
   :func:`~youbot_logs.planning.plan_grid_astar`) where entering a cell costs its step length
   times ``1 + clearance_weight * (1 - clearance / clearance_m)``: the path keeps to the middle
   of corridors and doors and pays for hugging a wall only when that saves a long detour.
3. **Smoothing** (``smooth``): greedy shortcuts over the cell centres; a shortcut is taken when
   every cell it touches is traversable and at least as far from obstacles as the path it
   replaces (or ``clearance_m`` away). No randomness: a replay re-plans the same path.

Start and goal follow the planners' snap rule (:func:`~youbot_logs.planning.snap_to_free`).
``PlanResult.nodes`` and ``edges`` are empty, ``attempts`` is 1.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from youbot_logs.config import PlannerConfig
from youbot_logs.frames import GridSpec
from youbot_logs.planning._common import (
    DEFAULT_SNAP_RADIUS,
    PlanResult,
    dedupe_consecutive,
    grid_endpoints,
    polyline_length,
    to_grid_units,
)
from youbot_logs.planning._kernels import CLEAR_STRAIGHT, astar_clear, clearance, smooth


def clearance_cap(cfg: PlannerConfig, cells_per_m: int) -> int:
    """``clearance_m`` in the clearance transform's units (twelfths of a cell), at least one
    cell."""
    return max(CLEAR_STRAIGHT, math.ceil(cfg.clearance_m * cells_per_m * CLEAR_STRAIGHT - 1e-9))


def plan_astar(
    free: ArrayLike,
    spec: GridSpec,
    start: ArrayLike,
    goal: ArrayLike,
    cfg: PlannerConfig,
    *,
    snap_radius: float = DEFAULT_SNAP_RADIUS,
) -> PlanResult:
    """Plan from ``start`` to ``goal`` (GPS) over the ``free`` mask (module docstring).

    Waypoints: the requested start, then (when the start was snapped) its snapped point, the
    kept cell centres, and the requested goal (its snapped point when the goal was snapped).
    Deterministic; never raises for an unreachable goal (``ok`` False, ``reason`` says why).
    """
    ends = grid_endpoints(free, spec, start, goal, snap_radius)
    if isinstance(ends, PlanResult):
        return ends
    grid, notes = ends.free, list(ends.notes)
    cap = clearance_cap(cfg, spec.cells_per_m)
    clear = clearance(grid, cap)
    flat = astar_clear(
        grid,
        clear,
        cap,
        cfg.clearance_weight,
        ends.start_cell,
        ends.goal_cell,
    )
    if flat.size == 0:
        return PlanResult(ok=False, attempts=1, reason="; ".join(["no path", *notes]))
    w = spec.cells
    cells = np.stack([flat % w, flat // w], axis=1)
    # the polyline: the point planned from, the centres of the cells between, the point planned to
    gps = np.vstack(
        [ends.start_point[None, :], spec.cell_to_gps(cells[1:-1]), ends.goal_point[None, :]]
    )
    if cfg.smooth and gps.shape[0] > 2:
        gps = gps[smooth(to_grid_units(spec, gps), clear, cap)]
    head = [ends.start[None, :]] if ends.start_snap.distance > 0.0 else []
    waypoints = dedupe_consecutive(np.vstack([*head, gps]))
    return PlanResult(
        ok=True,
        waypoints=waypoints,
        attempts=1,
        length=polyline_length(waypoints),
        reason="; ".join(["ok", *notes]),
    )


__all__ = ["clearance_cap", "plan_astar"]
