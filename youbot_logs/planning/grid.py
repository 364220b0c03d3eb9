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
    check_free,
    check_point,
    dedupe_consecutive,
    polyline_length,
    snap_to_free,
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
    grid = check_free(free, spec)
    s_req = check_point(start, "start")
    g_req = check_point(goal, "goal")
    s_snap = snap_to_free(grid, spec, s_req, snap_radius, "start")
    g_snap = snap_to_free(grid, spec, g_req, snap_radius, "goal")
    for snap in (s_snap, g_snap):
        if snap.point is None:
            return PlanResult(ok=False, reason=snap.note)
    assert s_snap.point is not None and g_snap.point is not None
    notes = [n for n in (s_snap.note, g_snap.note) if n]
    sc = spec.gps_to_cell(s_snap.point)
    gc = spec.gps_to_cell(g_snap.point)
    flat = grid_astar(grid, (int(sc[0]), int(sc[1])), (int(gc[0]), int(gc[1])))
    if flat.size == 0:
        return PlanResult(ok=False, attempts=1, reason="; ".join(["no path", *notes]))
    w = spec.cells
    cells = np.stack([flat % w, flat // w], axis=1)
    centres = spec.cell_to_gps(_turning_cells(cells))
    tail = [g_req[None, :]] if g_snap.distance == 0.0 else []
    waypoints = dedupe_consecutive(np.vstack([s_req[None, :], centres, *tail]))

    # The requested start / goal lie inside their cells: skip those cells' centres when the
    # straight leg past them is free (avoids a back-and-forth of up to a cell).
    def clear(a: F64, b: F64) -> bool:
        return segment_free_grid(grid, to_grid_units(spec, a), to_grid_units(spec, b))

    if s_snap.distance == 0.0 and waypoints.shape[0] >= 3 and clear(waypoints[0], waypoints[2]):
        waypoints = np.delete(waypoints, 1, axis=0)
    if g_snap.distance == 0.0 and waypoints.shape[0] >= 3 and clear(waypoints[-3], waypoints[-1]):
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
