"""Grid A*: the baseline the PRM is measured against (8-connected, octile, no corner cutting)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from youbot_logs.frames import GridSpec
from youbot_logs.planning._common import (
    DEFAULT_SNAP_RADIUS,
    F64,
    I64,
    PlanResult,
    dedupe_consecutive,
    grid_endpoints,
    polyline_length,
    to_grid_units,
)
from youbot_logs.planning._kernels import grid_astar, segment_free_grid


def plan_grid_astar(
    free: ArrayLike,
    spec: GridSpec,
    start: ArrayLike,
    goal: ArrayLike,
    *,
    snap_radius: float = DEFAULT_SNAP_RADIUS,
) -> PlanResult:
    """Shortest 8-connected cell path from ``start`` to ``goal`` (GPS) over ``free``.

    Same start / goal rule as :func:`~youbot_logs.planning.plan_prm` (snap to the nearest free
    cell within ``snap_radius``). Diagonal moves need both side cells free. The waypoints are the
    requested start, the centres of the start cell, of the cells where the path turns and of the
    goal cell, then the requested goal unless it was snapped; collinear cells are dropped, and
    so are the start / goal cell centres when the straight leg past them is free.
    Deterministic (no randomness); ``nodes`` and ``edges`` are empty, ``attempts`` is 1.
    """
    ends = grid_endpoints(free, spec, start, goal, snap_radius)
    if isinstance(ends, PlanResult):
        return ends
    grid, notes = ends.free, list(ends.notes)
    flat = grid_astar(grid, ends.start_cell, ends.goal_cell)
    if flat.size == 0:
        return PlanResult(ok=False, attempts=1, reason="; ".join(["no path", *notes]))
    w = spec.cells
    cells = np.stack([flat % w, flat // w], axis=1)
    centres = spec.cell_to_gps(_turning_cells(cells))
    tail = [ends.goal[None, :]] if ends.goal_snap.distance == 0.0 else []
    waypoints = dedupe_consecutive(np.vstack([ends.start[None, :], centres, *tail]))

    # The requested start / goal lie inside their cells: skip those cells' centres when the
    # straight leg past them is free (avoids a back-and-forth of up to a cell).
    def clear(a: F64, b: F64) -> bool:
        return segment_free_grid(grid, to_grid_units(spec, a), to_grid_units(spec, b))

    if (
        ends.start_snap.distance == 0.0
        and waypoints.shape[0] >= 3
        and clear(waypoints[0], waypoints[2])
    ):
        waypoints = np.delete(waypoints, 1, axis=0)
    if (
        ends.goal_snap.distance == 0.0
        and waypoints.shape[0] >= 3
        and clear(waypoints[-3], waypoints[-1])
    ):
        waypoints = np.delete(waypoints, -2, axis=0)
    return PlanResult(
        ok=True,
        waypoints=waypoints,
        attempts=1,
        length=polyline_length(waypoints),
        reason="; ".join(["ok", *notes]),
    )


def _turning_cells(cells: I64) -> I64:
    """The first and last cells and every cell where the step direction changes."""
    if cells.shape[0] <= 2:
        return np.asarray(cells, dtype=np.int64)
    step = np.diff(cells, axis=0)
    turn = np.any(step[1:] != step[:-1], axis=1)
    keep = np.concatenate([[True], turn, [True]])
    return np.asarray(cells[keep], dtype=np.int64)
