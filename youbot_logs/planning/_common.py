"""Shared pieces of the planners: the result record, input checks, grid units, start/goal snap."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import frames, pmath
from youbot_logs.config import RobotConfig
from youbot_logs.errors import InputError
from youbot_logs.frames import GridSpec, gps_to_map, map_to_gps
from youbot_logs.planning._kernels import segment_free_grid

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
BoolGrid = NDArray[np.bool_]

DEFAULT_SNAP_RADIUS: float = RobotConfig().radius
"""Default of ``snap_radius``: the robot radius (an inflated wall is at most that thick)."""


def _empty_f64() -> F64:
    return np.zeros((0, 2), dtype=np.float64)


def _empty_i64() -> I64:
    return np.zeros((0, 2), dtype=np.int64)


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Outcome of one plan request (also of a failed one: ``ok`` False, empty ``waypoints``).

    * ``waypoints`` ``(K, 2)`` GPS from the start to the goal as planned (see ``reason`` for a
      snapped start or goal).
    * ``nodes`` ``(M, 2)`` GPS: the sampled roadmap nodes in sampling order, then the start and
      the goal as planned (after any snap) at ``M - 2`` and ``M - 1``; empty for grid planners
      and for requests rejected before sampling.
    * ``edges`` ``(E, 2)`` int64 node indices ``i < j``, sorted: the roadmap edges plus the
      start / goal links of the last attempt.
    * ``attempts``: roadmap queries run (1 + the retries used).
    * ``length``: path length in metres (``inf`` on failure).
    """

    ok: bool
    waypoints: F64 = field(default_factory=_empty_f64)
    nodes: F64 = field(default_factory=_empty_f64)
    edges: I64 = field(default_factory=_empty_i64)
    attempts: int = 0
    length: float = math.inf
    reason: str = ""
    seed: tuple[int, ...] = ()
    """The entropy of the ``Generator``'s seed sequence, as the plan drew from it (for
    :func:`youbot_logs.rng.generator` that is ``(session seed, purpose, counter)``); empty for
    the grid planner and for a generator not built from a seed sequence."""


def seed_of(rng: np.random.Generator) -> tuple[int, ...]:
    """The seed a generator was built from: its ``SeedSequence`` entropy (and spawn key)."""
    seq = getattr(rng.bit_generator, "seed_seq", None)
    entropy = getattr(seq, "entropy", None)
    if entropy is None:
        return ()
    base = (
        (int(entropy),) if isinstance(entropy, int | np.integer) else tuple(int(e) for e in entropy)
    )
    return base + tuple(int(k) for k in getattr(seq, "spawn_key", ()))


def check_free(free: ArrayLike, spec: GridSpec) -> BoolGrid:
    """``free`` as a C-contiguous bool array of ``spec.shape``; anything else is InputError."""
    arr = np.asarray(free)
    if arr.dtype != np.bool_:
        raise InputError(f"free must be a bool array (True = traversable), got dtype {arr.dtype}")
    if arr.shape != spec.shape:
        raise InputError(f"free has shape {arr.shape}, the grid is {spec.shape}")
    return np.ascontiguousarray(arr)


def check_point(p: ArrayLike, name: str) -> F64:
    """A finite GPS point ``(x, y)`` (a pose ``(x, y, yaw)`` is accepted: its yaw is dropped)."""
    arr = np.asarray(p, dtype=np.float64).reshape(-1)
    if arr.size not in (2, 3) or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be a finite (x, y) point, got {p!r}")
    return arr[:2].copy()


def to_grid_units(spec: GridSpec, p: ArrayLike) -> F64:
    """Continuous grid coordinates: ``floor`` of them is :meth:`GridSpec.gps_to_cell`."""
    return gps_to_map(p, spec.origin_pos, spec.size_m) * spec.cells_per_m


def from_grid_units(spec: GridSpec, g: ArrayLike) -> F64:
    """Inverse of :func:`to_grid_units`."""
    return map_to_gps(
        np.asarray(g, dtype=np.float64) / spec.cells_per_m, spec.origin_pos, spec.size_m
    )


def segment_free(
    free: ArrayLike, spec: GridSpec, a: ArrayLike, b: ArrayLike, *, escape_m: float | None = None
) -> bool:
    """Whether the straight segment ``a -> b`` (GPS) touches only free cells.

    Exact supercover traversal of the grid: every cell the closed segment passes through
    (Amanatides-Woo), plus both cells beside a vertex the segment crosses exactly. Cells outside
    the grid are not free. With ``escape_m`` (metres, >= 0) the leading run of non-free cells
    within ``escape_m`` of ``a`` is ignored (a robot standing in an inflated margin may leave it;
    ``escape_m=0`` ignores only ``a``'s own cell); the first free cell ends that run.
    """
    grid = check_free(free, spec)
    pa = check_point(a, "a")
    pb = check_point(b, "b")
    escape_t = -1.0
    if escape_m is not None:
        if not escape_m >= 0.0:
            raise InputError(f"escape_m must be >= 0, got {escape_m}")
        length = pmath.hypot(float(pb[0] - pa[0]), float(pb[1] - pa[1]))
        escape_t = math.inf if length == 0.0 else escape_m / length
    return segment_free_grid(grid, to_grid_units(spec, pa), to_grid_units(spec, pb), escape_t)


@dataclass(frozen=True)
class Snap:
    """Where a planner starts (or ends) for a requested point."""

    point: F64 | None
    """The point planned from: the request itself when its cell is free, else the centre of the
    nearest free cell within the snap radius; None when there is none (or it is off the map)."""
    distance: float
    note: str


def snap_to_free(free: BoolGrid, spec: GridSpec, p: F64, radius: float, name: str) -> Snap:
    """The snap rule shared by the planners (see :func:`~youbot_logs.planning.plan_prm`)."""
    ix, iy = (int(v) for v in spec.gps_to_cell(p))
    h, w = free.shape
    if not (0 <= ix < w and 0 <= iy < h):
        return Snap(None, math.inf, f"{name} ({p[0]:.3f}, {p[1]:.3f}) is outside the map")
    if free[iy, ix]:
        return Snap(p, 0.0, "")
    r = math.ceil(radius * spec.cells_per_m) + 1
    x0, x1 = max(ix - r, 0), min(ix + r + 1, w)
    y0, y1 = max(iy - r, 0), min(iy + r + 1, h)
    win = free[y0:y1, x0:x1]
    cy, cx = np.nonzero(win)  # row-major order: ties go to the lowest (iy, ix)
    if cx.size:
        cells = np.stack([cx + x0, cy + y0], axis=1)
        centres = spec.cell_to_gps(cells)
        d = pmath.hypot_array(centres[:, 0] - p[0], centres[:, 1] - p[1])
        k = int(np.argmin(d))
        if d[k] <= radius:
            return Snap(
                centres[k], float(d[k]), f"{name} snapped {d[k]:.2f} m to the nearest free cell"
            )
    return Snap(None, math.inf, f"{name} cell is not free and no free cell lies within {radius} m")


@dataclass(frozen=True)
class Endpoints:
    """A grid planner's checked inputs: the free mask, the requested start and goal, where each
    was snapped to (the points planned between), the snap notes, and the cells of the snapped
    points."""

    free: BoolGrid
    start: F64
    goal: F64
    start_snap: Snap
    goal_snap: Snap
    start_point: F64
    goal_point: F64
    notes: tuple[str, ...]
    start_cell: tuple[int, int]
    goal_cell: tuple[int, int]


def grid_endpoints(
    free: ArrayLike, spec: GridSpec, start: ArrayLike, goal: ArrayLike, snap_radius: float
) -> Endpoints | PlanResult:
    """Check a grid planner's inputs and snap its start and goal (:func:`snap_to_free`); the
    failed :class:`PlanResult` when either cannot be snapped."""
    grid = check_free(free, spec)
    s_req = check_point(start, "start")
    g_req = check_point(goal, "goal")
    s_snap = snap_to_free(grid, spec, s_req, snap_radius, "start")
    g_snap = snap_to_free(grid, spec, g_req, snap_radius, "goal")
    if s_snap.point is None:
        return PlanResult(ok=False, reason=s_snap.note)
    if g_snap.point is None:
        return PlanResult(ok=False, reason=g_snap.note)
    sc = spec.gps_to_cell(s_snap.point)
    gc = spec.gps_to_cell(g_snap.point)
    return Endpoints(
        grid,
        s_req,
        g_req,
        s_snap,
        g_snap,
        s_snap.point,
        g_snap.point,
        tuple(n for n in (s_snap.note, g_snap.note) if n),
        (int(sc[0]), int(sc[1])),
        (int(gc[0]), int(gc[1])),
    )


def polyline_length(points: F64) -> float:
    """Sum of the segment lengths of ``(K, 2)`` points."""
    return frames.polyline_length(points)


def dedupe_consecutive(points: F64) -> F64:
    """Drop points equal to their predecessor."""
    if points.shape[0] < 2:
        return points
    keep = np.ones(points.shape[0], dtype=bool)
    keep[1:] = np.any(points[1:] != points[:-1], axis=1)
    return points[keep]
