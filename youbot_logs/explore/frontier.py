"""Frontier-based target choice: the better strategy beside the seed's random cell ahead.

The compiled kernels live in :mod:`youbot_logs.explore._kernels`.

The seed's notes list two things it does not do: "handle already visited places" and "privilege
corners". This strategy does both, on top of classic frontier exploration (Yamauchi 1997):

1. **Frontier cells**: known-``FREE`` cells of ``classes`` with an ``UNKNOWN`` 4-neighbour (cells
   beyond the map edge count as not unknown) that belongs to an unknown region (4-connected) of
   at least ``min_unknown_m2`` (``ceil(min_unknown_m2 * cells_per_m**2)`` cells): a one-cell
   hole no ray happened to cross inside explored space is not worth a trip.
2. **Clusters**: 8-connected (a compiled flood fill, numbered like ``scipy.ndimage.label``:
   raster order of a cluster's first cell); clusters smaller than
   ``min_frontier_m`` (in cells: ``ceil(min_frontier_m * cells_per_m)``) are noise and dropped.
   A cluster whose bounding box is wider than ``split_m`` on a side is cut into equal tiles of
   at most ``split_m`` (per axis, anchored at its bounding box) so that one long frontier (the
   whole rim of the first scan is a single cluster) offers several goals instead of one at a
   meaningless centroid; each tile's cells are a *piece*. A cluster at most ``split_m`` wide (a
   2 m doorway) stays whole. ``split_m = 0`` disables the cut.
3. **Travel distances**: one Dijkstra transform over ``free`` (8-connected, steps 1 and 17/12
   cells, no corner cutting: the grid A*'s moves; a bucket queue, linear in the free cells) from
   the robot cell; when inflation blocks that cell, from the nearest free cell whose centre lies
   within ``snap_m`` of the robot.
4. **Goal of a piece**: among the *reachable* cells whose centre lies within ``reach_m`` of one
   of the piece's frontier cells and that see that frontier cell (the straight line between the
   two centres crosses no ``OCCUPIED`` cell), the one nearest to the piece's centroid (ties: the
   lower flat index ``iy * w + ix``). No such cell: the piece is unreachable and not a candidate.
   Goal cells must lie at least ``min_travel_m`` of travel from the robot: a frontier right
   beside the robot (the unseen sector behind a 240 deg scanner) is resolved by driving a little
   *towards* it, which turns the robot, not by a target under its feet. When no piece has such
   a cell, the limit is dropped (near goals are better than none).
5. **Score** of a candidate, in metres of travel (higher is better)::

       score = gain_weight * gain_m + info_weight * info_m2 - travel_m
               + corner_bonus_m * corner - penalty_m

   * ``gain_m``: the piece's size as frontier length, ``cells * resolution`` (what the robot
     may uncover there);
   * ``info_m2``: the information gain, the unknown area a scan from the goal would see on the
     current map: ``gain_rays`` rays over a full turn from the goal cell's centre, sampled at
     one-cell steps out to ``gain_range_m``, each stopping at the first ``OCCUPIED`` cell (an
     ``UNKNOWN`` one does not stop it: the optimistic count of next-best-view planners), the
     distinct ``UNKNOWN`` cells they cross counted (0 when ``gain_rays`` is 0, the default);
   * ``travel_m``: the Dijkstra distance to the goal cell;
   * ``corner`` in ``[0, 1)``: the corner measure below;
   * ``penalty_m = visited_penalty_m * sum_k max(0, 1 - d_k / visited_radius_m)`` over the
     previously visited points ``k`` at distance ``d_k`` from the goal, a cone of height
     ``visited_penalty_m`` per visit. A goal with ``visit_limit`` or more visited points within
     ``visited_radius_m`` is dropped: a frontier that survived that many visits cannot be
     resolved from there (glass, a gap under furniture), and dropping it guarantees the
     exploration ends. ``visit_limit = 0`` never drops.

   The best score wins; ties go to the lowest piece index (pieces are ordered by cluster label,
   i.e. by the row-major position of a cluster's first cell, then by tile). No randomness.

**Corner measure** (privilege corners). From the goal cell, four axis-aligned *strips* of width
3 cells (the goal's row or column and its two neighbours) reach ``R = round(corner_radius_m *
cells_per_m)`` cells east, north, west and south. In each, ``s = (R + 1 - k) / R`` where ``k``
(1..R) is the step of the first ``OCCUPIED`` cell, 0 when none. The corner measure is the best
``min(s_a, s_b)`` over the four perpendicular pairs (E, N), (N, W), (W, S), (S, E): high only
when walls close in from two perpendicular sides, an L; a corridor (walls east and west only)
scores 0. Why it pays: leftover unknown pockets in room corners are the classic residue of
exploration; clearing one while the robot is nearby is cheaper than coming back for it later.
The goal sits at least the inflation radius off any wall, so ``R`` must exceed it (the default
1.5 m does for the 0.35 m robot). Walls that are not axis-aligned are measured roughly.

**Visited places** are passed as ``visited``: an ``(N, 2)`` array of GPS points (``N = 0`` is
fine), typically every target chosen so far (the robot's past positions work too, with a
smaller ``visit_limit`` meaning less). Points, not a grid: the caller keeps a short list, the
penalty is exact in metres and independent of the resolution.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import pmath
from youbot_logs.cells import FREE, OCCUPIED, UNKNOWN
from youbot_logs.config import ExploreConfig
from youbot_logs.errors import InputError
from youbot_logs.explore._kernels import (
    STRAIGHT,
    corners,
    distance_transform,
    frontier_clusters,
    info_gain,
    piece_goals,
    split,
)
from youbot_logs.explore.params import FrontierParams
from youbot_logs.explore.seed import TargetChoice
from youbot_logs.frames import GridSpec
from youbot_logs.planning import snap_to_free
from youbot_logs.planning._common import from_grid_units

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
BoolGrid = NDArray[np.bool_]

_distance_transform = distance_transform
"""The compiled Dijkstra transform (:mod:`youbot_logs.explore._kernels`), under its old name."""


# --------------------------------------------------------------------------------------------
# the result record


def _empty_f64(*shape: int) -> Callable[[], F64]:
    return lambda: np.zeros(shape, dtype=np.float64)


def _empty_i64(*shape: int) -> Callable[[], I64]:
    return lambda: np.zeros(shape, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class FrontierAnalysis:
    """Everything :func:`analyze_frontiers` computed (for choosing, testing and replay views).

    Per-candidate arrays have one row per *reachable* piece, in piece order; ``score`` is
    ``-inf`` for a candidate dropped by ``visit_limit``.
    """

    frontier: BoolGrid
    """Frontier cells (``[iy, ix]``) of the clusters kept (tiny ones removed)."""
    start_cell: tuple[int, int] | None
    """``(ix, iy)`` the distance transform started from; None: no free cell near the robot."""
    clusters: int = 0
    """Clusters kept (at least ``min_frontier_m`` large)."""
    pieces: int = 0
    """Pieces of those clusters after the ``split_m`` cut (reachable or not)."""
    goals: I64 = field(default_factory=_empty_i64(0, 2))
    """``(K, 2)`` goal cells ``(ix, iy)``."""
    targets: F64 = field(default_factory=_empty_f64(0, 2))
    """``(K, 2)`` GPS centres of the goal cells."""
    size: I64 = field(default_factory=_empty_i64(0))
    """Frontier cells of each candidate's piece."""
    gain_m: F64 = field(default_factory=_empty_f64(0))
    travel_m: F64 = field(default_factory=_empty_f64(0))
    corner: F64 = field(default_factory=_empty_f64(0))
    penalty_m: F64 = field(default_factory=_empty_f64(0))
    visits: I64 = field(default_factory=_empty_i64(0))
    """Visited points within ``visited_radius_m`` of each goal."""
    info_m2: F64 = field(default_factory=_empty_f64(0))
    """Information gain: unknown area (m^2) a full turn of rays from the goal would see on the
    current map (0 when ``gain_rays`` is 0)."""
    centroids: F64 = field(default_factory=_empty_f64(0, 2))
    """``(K, 2)`` GPS centroids of the candidates' frontier pieces (where to look from the
    goal)."""
    score: F64 = field(default_factory=_empty_f64(0))
    best: int = -1
    """Row of the chosen candidate; -1 when none is eligible."""

    @property
    def eligible(self) -> int:
        """Candidates not dropped by ``visit_limit``."""
        return int(np.count_nonzero(np.isfinite(self.score)))


# --------------------------------------------------------------------------------------------
# public functions


def frontier_mask(classes: ArrayLike) -> BoolGrid:
    """``FREE`` cells with an ``UNKNOWN`` 4-neighbour (off-map neighbours are not unknown)."""
    cls = np.asarray(classes)
    unk = cls == UNKNOWN
    near = np.zeros(cls.shape, dtype=bool)
    near[1:, :] |= unk[:-1, :]
    near[:-1, :] |= unk[1:, :]
    near[:, 1:] |= unk[:, :-1]
    near[:, :-1] |= unk[:, 1:]
    out: BoolGrid = (cls == FREE) & near
    return out


def analyze_frontiers(
    classes: ArrayLike,
    spec: GridSpec,
    pose: ArrayLike,
    free: ArrayLike,
    params: FrontierParams | None = None,
    *,
    visited: ArrayLike | None = None,
) -> FrontierAnalysis:
    """Frontier pieces, their goals and scores (module docstring); no randomness, no I/O.

    ``params`` tunes it (None: :class:`FrontierParams`'s defaults, the configuration's)."""
    cls, grid, p, vis = _check_inputs(classes, spec, pose, free, visited)
    fp = FrontierParams() if params is None else params
    cpm = spec.cells_per_m
    res = spec.resolution
    w = spec.cells

    # Everything outside the box of the known cells (grown by one) is unknown, and every
    # traversable cell is known: the kernels work on that window (the same results as on the
    # whole grid: unknown regions reaching the box edge stay connected, through its unknown
    # rim, to more than any min_unknown cells, as they are to the unknown outside).
    y0, y1, x0, x1 = _known_window(cls)

    # 1-2. frontier cells, clusters, tiny ones dropped
    min_unknown = max(1, math.ceil(fp.min_unknown_m2 * cpm * cpm - 1e-9))
    fx, fy, lab, sizes = frontier_clusters(np.ascontiguousarray(cls[y0:y1, x0:x1]), min_unknown)
    fx, fy = fx + x0, fy + y0
    min_cells = max(1, math.ceil(fp.min_frontier_m * cpm - 1e-9))
    keep = sizes >= min_cells
    nclusters = int(np.count_nonzero(keep))
    sel = keep[lab]
    fx, fy = fx[sel], fy[sel]
    lab = (np.cumsum(keep) - 1)[lab[sel]]
    front = np.zeros(spec.shape, dtype=bool)
    front[fy, fx] = True
    start = _start_cell(grid, spec, p, fp.snap_m)
    if fx.size == 0 or start is None:
        return FrontierAnalysis(front, start, clusters=nclusters)

    # pieces: clusters wider than split_m cut into equal tiles of their bounding box
    piece = split(fx, fy, lab, nclusters, float(fp.split_m * cpm))
    npieces = int(piece.max()) + 1
    size = np.bincount(piece, minlength=npieces)
    cen = np.stack(
        [
            np.bincount(piece, weights=fx + 0.5, minlength=npieces) / size,
            np.bincount(piece, weights=fy + 0.5, minlength=npieces) / size,
        ],
        axis=1,
    )

    # 3-4. travel distances and a reachable goal per piece
    dist = np.full(spec.shape, -1, dtype=np.int64)
    dist[y0:y1, x0:x1] = distance_transform(
        np.ascontiguousarray(grid[y0:y1, x0:x1]), start[0] - x0, start[1] - y0
    )
    occ = np.ascontiguousarray(cls == OCCUPIED)
    args = (fx, fy, piece, cen, dist, occ, float(fp.reach_m * cpm))
    goal_flat = piece_goals(*args, math.ceil(fp.min_travel_m * cpm * STRAIGHT - 1e-9))
    if not np.any(goal_flat >= 0):
        goal_flat = piece_goals(*args, 0)  # only goals near the robot: take them
    ok = goal_flat >= 0
    cen = cen[ok]
    goal_flat = goal_flat[ok]
    if goal_flat.size == 0:
        return FrontierAnalysis(front, start, clusters=nclusters, pieces=npieces)
    goals = np.stack([goal_flat % w, goal_flat // w], axis=1).astype(np.int64)
    targets = spec.cell_to_gps(goals)
    size = size[ok].astype(np.int64)
    gain_m = np.asarray(size * res, dtype=np.float64)
    travel_m = dist.ravel()[goal_flat] / STRAIGHT * res

    # 5. corners, visited places, score
    corner_r = max(1, round(fp.corner_radius_m * cpm))
    corner = corners(occ, goals[:, 0].copy(), goals[:, 1].copy(), corner_r)
    info_m2 = np.zeros(goals.shape[0])
    if fp.gain_rays > 0:
        s_dir, c_dir = pmath.sincos_array(np.arange(fp.gain_rays) * (2.0 * pmath.PI / fp.gain_rays))
        seen = info_gain(
            np.ascontiguousarray(cls),
            goals[:, 0].copy(),
            goals[:, 1].copy(),
            c_dir,
            s_dir,
            float(fp.gain_range_m * cpm),
            0,
        )
        info_m2 = np.asarray(seen * (res * res), dtype=np.float64)
    penalty_m = np.zeros(goals.shape[0])
    visits = np.zeros(goals.shape[0], dtype=np.int64)
    if vis.shape[0]:
        d = pmath.hypot_array(
            targets[:, 0, None] - vis[None, :, 0], targets[:, 1, None] - vis[None, :, 1]
        )
        near = d < fp.visited_radius_m
        visits = np.count_nonzero(near, axis=1).astype(np.int64)
        penalty_m = fp.visited_penalty_m * np.sum(
            np.maximum(0.0, 1.0 - d / fp.visited_radius_m), axis=1
        )
    gain = fp.gain_weight * gain_m + fp.info_weight * info_m2
    score = gain - travel_m + fp.corner_bonus_m * corner - penalty_m
    if fp.visit_limit > 0:
        score = np.where(visits >= fp.visit_limit, -np.inf, score)
    best = int(np.argmax(score)) if np.any(np.isfinite(score)) else -1
    return FrontierAnalysis(
        front,
        start,
        clusters=nclusters,
        pieces=npieces,
        goals=goals,
        targets=targets,
        size=size,
        gain_m=gain_m,
        travel_m=travel_m,
        corner=corner,
        penalty_m=penalty_m,
        visits=visits,
        info_m2=info_m2,
        centroids=from_grid_units(spec, cen),
        score=score,
        best=best,
    )


def choose_target_frontier(
    classes: ArrayLike,
    spec: GridSpec,
    pose: ArrayLike,
    free: ArrayLike,
    cfg: ExploreConfig,
    rng: np.random.Generator,
    *,
    visited: ArrayLike | None = None,
    params: FrontierParams | None = None,
) -> TargetChoice:
    """The frontier strategy's next exploration target (see the module docstring).

    ``classes`` int8 ``[iy, ix]`` (``FREE`` 0, ``OCCUPIED`` 1, ``UNKNOWN`` -1) of the logged
    (uninflated) map; ``free`` the bool traversable mask of the inflated map; ``pose`` GPS
    ``(x, y, yaw)`` (yaw unused); ``visited`` ``(N, 2)`` GPS points or None.

    Returns the GPS centre of the best candidate's goal cell, reachable over ``free`` from the
    robot. ``half_angle_deg`` is 180 (the whole circle is searched); ``candidates`` counts the
    eligible candidates (reachable pieces not dropped by ``visit_limit``). No reachable
    frontier, or no free cell within ``snap_m`` of the robot: ``found`` False (a value, not an
    exception). ``params``: the analysis's (None: :class:`FrontierParams`'s defaults, the
    configuration's). ``cfg`` and ``rng`` are taken for parity with the seed's
    ``choose_target``; neither is used (no draw is made), so the result depends on the inputs
    alone.
    """
    del cfg, rng  # parity with choose_target; the choice is deterministic
    fa = analyze_frontiers(classes, spec, pose, free, params, visited=visited)
    if fa.best < 0:
        return TargetChoice(False, None, 180.0, 0)
    tx, ty = (float(v) for v in fa.targets[fa.best])
    return TargetChoice(True, (tx, ty), 180.0, fa.eligible)


# --------------------------------------------------------------------------------------------
# helpers


def _check_inputs(
    classes: ArrayLike,
    spec: GridSpec,
    pose: ArrayLike,
    free: ArrayLike,
    visited: ArrayLike | None,
) -> tuple[NDArray[Any], BoolGrid, F64, F64]:
    cls = np.asarray(classes)
    if cls.shape != spec.shape:
        raise InputError(f"classes has shape {cls.shape}, the grid is {spec.shape}")
    if not np.issubdtype(cls.dtype, np.integer):
        raise InputError(f"classes must be an integer class array, got dtype {cls.dtype}")
    grid = np.asarray(free)
    if grid.dtype != np.bool_:
        raise InputError(f"free must be a bool array (True = traversable), got dtype {grid.dtype}")
    if grid.shape != spec.shape:
        raise InputError(f"free has shape {grid.shape}, the grid is {spec.shape}")
    p = np.asarray(pose, dtype=np.float64).reshape(-1)
    if p.size != 3 or not np.all(np.isfinite(p)):
        raise InputError(f"pose must be a finite (x, y, yaw), got {pose!r}")
    if visited is None:
        vis = np.zeros((0, 2), dtype=np.float64)
    else:
        vis = np.asarray(visited, dtype=np.float64)
        if vis.size == 0:
            vis = vis.reshape(0, 2)
        if vis.ndim != 2 or vis.shape[1] != 2 or not np.all(np.isfinite(vis)):
            raise InputError(f"visited must be finite (N, 2) GPS points, got shape {vis.shape}")
    return cls, np.ascontiguousarray(grid), p, vis


def _known_window(cls: NDArray[Any]) -> tuple[int, int, int, int]:
    """``(y0, y1, x0, x1)``: the box of the cells that are not ``UNKNOWN``, grown by one cell
    (clipped to the grid); an empty box when every cell is unknown."""
    known = cls != UNKNOWN
    rows = np.flatnonzero(known.any(axis=1))
    if rows.size == 0:
        return (0, 0, 0, 0)
    cols = np.flatnonzero(known.any(axis=0))
    h, w = cls.shape
    return (
        max(int(rows[0]) - 1, 0),
        min(int(rows[-1]) + 2, h),
        max(int(cols[0]) - 1, 0),
        min(int(cols[-1]) + 2, w),
    )


def _start_cell(free: BoolGrid, spec: GridSpec, p: F64, snap_m: float) -> tuple[int, int] | None:
    """The robot's cell, or the nearest free cell whose centre is within ``snap_m`` (the
    planners' snap rule, :func:`~youbot_logs.planning.snap_to_free`)."""
    snap = snap_to_free(free, spec, np.asarray(p[:2], dtype=np.float64), snap_m, "start")
    if snap.point is None:
        return None
    ix, iy = (int(v) for v in spec.gps_to_cell(snap.point))
    return (ix, iy)


__all__ = [
    "OCCUPIED",
    "UNKNOWN",
    "FrontierAnalysis",
    "FrontierParams",
    "analyze_frontiers",
    "choose_target_frontier",
    "frontier_mask",
]
