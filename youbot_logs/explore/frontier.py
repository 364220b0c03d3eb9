"""Frontier-based target choice: the better strategy beside the seed's random cell ahead.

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

       score = gain_weight * gain_m - travel_m + corner_bonus_m * corner - penalty_m

   * ``gain_m``: the piece's size as frontier length, ``cells * resolution`` (what the robot
     may uncover there);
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

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import pmath
from youbot_logs.config import ExploreConfig
from youbot_logs.errors import ConfigError, InputError
from youbot_logs.explore.seed import FREE, TargetChoice
from youbot_logs.frames import GridSpec
from youbot_logs.planning import snap_to_free

OCCUPIED: int = 1
"""Class value of an occupied cell (the mapping package's ``OCCUPIED``)."""
UNKNOWN: int = -1
"""Class value of an unknown cell (the mapping package's ``UNKNOWN``)."""

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
BoolGrid = NDArray[np.bool_]

_STRAIGHT = 12
_DIAG = 17
"""Integer step costs of the distance transform (twelfths of a cell; 17/12 = 1.417 ~ sqrt 2)."""


# --------------------------------------------------------------------------------------------
# compiled kernels


def _frontier_clusters_py(cls: NDArray[Any], min_unknown: int) -> tuple[I64, I64, I64, I64]:
    """Frontier cells and their 8-connected clusters.

    A frontier cell is ``FREE`` with a 4-neighbour in an ``UNKNOWN`` region (4-connected) of at
    least ``min_unknown`` cells. Returns ``(fx, fy, lab, sizes)``: the frontier cells grouped by
    cluster, each cell's cluster ``lab`` and the cluster sizes. Clusters are numbered in the
    raster order of their first cell (``scipy.ndimage.label``'s numbering, from 0).
    """
    h, w = cls.shape
    # status of an unknown cell: 0 not yet known, 1 its region has >= min_unknown cells, 2 not.
    # Decided on demand for the unknown neighbours of free cells by a breadth-first search that
    # stops at min_unknown cells (or at a cell already known to be in a big region).
    status = np.zeros((h, w), dtype=np.int8)
    mark = np.zeros((h, w), dtype=np.int32)
    cap = max(min_unknown, 1) + 4
    qx = np.empty(cap, dtype=np.int64)
    qy = np.empty(cap, dtype=np.int64)
    ddx = np.array([1, -1, 0, 0])
    ddy = np.array([0, 0, 1, -1])
    stamp = 0
    isf = np.zeros((h, w), dtype=np.bool_)
    count = 0
    for iy in range(h):
        for ix in range(w):
            if cls[iy, ix] != 0:
                continue
            for k0 in range(4):
                ux = ix + ddx[k0]
                uy = iy + ddy[k0]
                if ux < 0 or ux >= w or uy < 0 or uy >= h or cls[uy, ux] != -1:
                    continue
                if status[uy, ux] == 0:
                    stamp += 1
                    mark[uy, ux] = stamp
                    qx[0] = ux
                    qy[0] = uy
                    n = 1
                    q = 0
                    found_big = n >= min_unknown
                    while q < n and not found_big:
                        cx = qx[q]
                        cy = qy[q]
                        q += 1
                        for k in range(4):
                            x = cx + ddx[k]
                            y = cy + ddy[k]
                            if x < 0 or x >= w or y < 0 or y >= h or cls[y, x] != -1:
                                continue
                            if mark[y, x] == stamp:
                                continue
                            if status[y, x] == 1:
                                found_big = True
                                break
                            mark[y, x] = stamp
                            qx[n] = x
                            qy[n] = y
                            n += 1
                            if n >= min_unknown:
                                found_big = True
                                break
                    for i in range(n):
                        status[qy[i], qx[i]] = 1 if found_big else 2
                if status[uy, ux] == 1:
                    isf[iy, ix] = True
                    count += 1
                    break
    fx = np.empty(count, dtype=np.int64)
    fy = np.empty(count, dtype=np.int64)
    lab = np.empty(count, dtype=np.int64)
    sizes = np.zeros(count, dtype=np.int64)
    seen = np.zeros((h, w), dtype=np.bool_)
    n = 0
    nlab = 0
    for iy in range(h):
        for ix in range(w):
            if not isf[iy, ix] or seen[iy, ix]:
                continue
            first = n
            seen[iy, ix] = True
            fx[n] = ix
            fy[n] = iy
            n += 1
            q = first
            while q < n:  # breadth-first over the cells appended so far
                cx = fx[q]
                cy = fy[q]
                q += 1
                for oy in range(-1, 2):
                    y = cy + oy
                    if y < 0 or y >= h:
                        continue
                    for ox in range(-1, 2):
                        x = cx + ox
                        if x < 0 or x >= w or not isf[y, x] or seen[y, x]:
                            continue
                        seen[y, x] = True
                        fx[n] = x
                        fy[n] = y
                        n += 1
            lab[first:n] = nlab
            sizes[nlab] = n - first
            nlab += 1
    return fx, fy, lab, sizes[:nlab].copy()


_frontier_clusters: Callable[[NDArray[Any], int], tuple[I64, I64, I64, I64]] = numba.njit(
    cache=True
)(_frontier_clusters_py)


def _distance_transform_py(free: BoolGrid, sx: int, sy: int) -> I64:
    """Dijkstra over ``free`` from cell ``(sx, sy)``: 8-connected, no corner cutting.

    Distances in twelfths of a cell (straight 12, diagonal 17), -1 where unreachable. Integer
    steps allow a bucket queue (Dial's algorithm: ``_DIAG + 1`` circular buckets, each a linked
    list of pushed entries), linear in the reachable cells. Works on a copy padded with a
    blocked border, so no bounds checks.
    """
    h, w = free.shape
    pw = w + 2
    pn = (h + 2) * pw
    ok = np.zeros(pn, dtype=np.bool_)
    for iy in range(h):
        row = (iy + 1) * pw + 1
        for ix in range(w):
            ok[row + ix] = free[iy, ix]
    nb = _DIAG + 1
    dist = np.full(pn, -1, dtype=np.int64)
    head = np.full(nb, -1, dtype=np.int64)
    # a cell is pushed only when its distance strictly improves, at most once per neighbour
    # processed: 8 entries per cell bound the buffer (np.empty: untouched pages cost nothing)
    cap = 8 * h * w + 1
    ent_cell = np.empty(cap, dtype=np.int64)
    ent_next = np.empty(cap, dtype=np.int64)
    # straight steps E, W, N, S, then diagonals NE, SE, NW, SW with their two side cells
    off = np.array([1, -1, pw, -pw, pw + 1, -pw + 1, pw - 1, -pw - 1])
    side_a = np.array([0, 0, 0, 0, 1, 1, -1, -1])
    side_b = np.array([0, 0, 0, 0, pw, -pw, pw, -pw])
    start = (sy + 1) * pw + sx + 1
    dist[start] = 0
    ent_cell[0] = start
    ent_next[0] = -1
    head[0] = 0
    ne = 1
    pending = 1
    cur_d = 0
    while pending > 0:
        b = cur_d % nb
        e = head[b]
        head[b] = -1
        while e >= 0:
            cur = ent_cell[e]
            e = ent_next[e]
            pending -= 1
            if dist[cur] != cur_d:
                continue  # stale: improved after this entry was pushed
            for k in range(8):
                ni = cur + off[k]
                if not ok[ni]:
                    continue
                if k < 4:
                    nd = cur_d + _STRAIGHT
                else:
                    if not (ok[cur + side_a[k]] and ok[cur + side_b[k]]):
                        continue
                    nd = cur_d + _DIAG
                if dist[ni] < 0 or nd < dist[ni]:
                    dist[ni] = nd
                    nbk = nd % nb
                    ent_cell[ne] = ni
                    ent_next[ne] = head[nbk]
                    head[nbk] = ne
                    ne += 1
                    pending += 1
        cur_d += 1
    return dist.reshape(h + 2, pw)[1 : h + 1, 1 : w + 1].copy()


_distance_transform: Callable[[BoolGrid, int, int], I64] = numba.njit(cache=True)(
    _distance_transform_py
)


def _line_clear_py(occ: BoolGrid, x0: int, y0: int, x1: int, y1: int) -> bool:
    """No ``occ`` cell on the line between two cell centres (samples at <= half-cell steps)."""
    dx = x1 - x0
    dy = y1 - y0
    steps = 2 * max(abs(dx), abs(dy))
    for i in range(1, steps):
        t = i / steps
        cx = math.floor(x0 + 0.5 + t * dx)
        cy = math.floor(y0 + 0.5 + t * dy)
        if occ[cy, cx]:
            return False
    return True


_line_clear: Callable[[BoolGrid, int, int, int, int], bool] = numba.njit(cache=True)(_line_clear_py)


def _piece_goals_py(
    fx: I64, fy: I64, piece: I64, cen: F64, dist: I64, occ: BoolGrid, reach: float, min_dist: int
) -> I64:
    """Per piece, the flat index of its goal cell (-1 when none); see the module docstring."""
    h, w = dist.shape
    npieces = cen.shape[0]
    best = np.full(npieces, -1, dtype=np.int64)
    best_d2 = np.full(npieces, np.inf)
    r = math.floor(reach)
    r2 = reach * reach
    for m in range(fx.shape[0]):
        x0 = fx[m]
        y0 = fy[m]
        p = piece[m]
        for oy in range(-r, r + 1):
            y = y0 + oy
            if y < 0 or y >= h:
                continue
            for ox in range(-r, r + 1):
                x = x0 + ox
                if x < 0 or x >= w or ox * ox + oy * oy > r2:
                    continue
                if dist[y, x] < 0 or dist[y, x] < min_dist:
                    continue
                ex = x + 0.5 - cen[p, 0]
                ey = y + 0.5 - cen[p, 1]
                d2 = ex * ex + ey * ey
                flat = y * w + x
                if d2 > best_d2[p] or (d2 == best_d2[p] and flat >= best[p]):
                    continue
                if _line_clear(occ, x, y, x0, y0):
                    best_d2[p] = d2
                    best[p] = flat
    return best


_piece_goals: Callable[[I64, I64, I64, F64, I64, BoolGrid, float, int], I64] = numba.njit(
    cache=True
)(_piece_goals_py)


def _corners_py(occ: BoolGrid, gx: I64, gy: I64, radius: int) -> F64:
    """The corner measure of each goal cell (module docstring)."""
    h, w = occ.shape
    ddx = np.array([1, 0, -1, 0])
    ddy = np.array([0, 1, 0, -1])
    out = np.zeros(gx.shape[0])
    side = np.zeros(4)
    for g in range(gx.shape[0]):
        for d in range(4):
            side[d] = 0.0
            for k in range(1, radius + 1):
                hit = False
                for j in range(-1, 2):
                    x = gx[g] + ddx[d] * k + ddy[d] * j
                    y = gy[g] + ddy[d] * k + ddx[d] * j
                    if 0 <= x < w and 0 <= y < h and occ[y, x]:
                        hit = True
                if hit:
                    side[d] = (radius + 1 - k) / radius
                    break
        best = 0.0
        for d in range(4):
            best = max(best, min(side[d], side[(d + 1) % 4]))
        out[g] = best
    return out


_corners: Callable[[BoolGrid, I64, I64, int], F64] = numba.njit(cache=True)(_corners_py)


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
    *,
    visited: ArrayLike | None = None,
    min_frontier_m: float = 0.6,
    min_unknown_m2: float = 0.2,
    split_m: float = 3.0,
    reach_m: float = 1.0,
    snap_m: float = 0.35,
    min_travel_m: float = 0.5,
    gain_weight: float = 1.0,
    corner_radius_m: float = 1.5,
    corner_bonus_m: float = 1.0,
    visited_radius_m: float = 1.0,
    visited_penalty_m: float = 4.0,
    visit_limit: int = 2,
) -> FrontierAnalysis:
    """Frontier pieces, their goals and scores (module docstring); no randomness, no I/O."""
    cls, grid, p, vis = _check_inputs(classes, spec, pose, free, visited)
    _check_params(
        min_frontier_m=min_frontier_m,
        min_unknown_m2=min_unknown_m2,
        split_m=split_m,
        reach_m=reach_m,
        snap_m=snap_m,
        min_travel_m=min_travel_m,
        gain_weight=gain_weight,
        corner_radius_m=corner_radius_m,
        corner_bonus_m=corner_bonus_m,
        visited_radius_m=visited_radius_m,
        visited_penalty_m=visited_penalty_m,
        visit_limit=visit_limit,
    )
    cpm = spec.cells_per_m
    res = spec.resolution
    w = spec.cells

    # 1-2. frontier cells, clusters, tiny ones dropped
    min_unknown = max(1, math.ceil(min_unknown_m2 * cpm * cpm - 1e-9))
    fx, fy, lab, sizes = _frontier_clusters(np.ascontiguousarray(cls), min_unknown)
    min_cells = max(1, math.ceil(min_frontier_m * cpm - 1e-9))
    keep = sizes >= min_cells
    nclusters = int(np.count_nonzero(keep))
    sel = keep[lab]
    fx, fy = fx[sel], fy[sel]
    lab = (np.cumsum(keep) - 1)[lab[sel]]
    front = np.zeros(spec.shape, dtype=bool)
    front[fy, fx] = True
    start = _start_cell(grid, spec, p, snap_m)
    if fx.size == 0 or start is None:
        return FrontierAnalysis(front, start, clusters=nclusters)

    # pieces: clusters wider than split_m cut into equal tiles of their bounding box
    piece = _split(fx, fy, lab, nclusters, float(split_m * cpm))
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
    dist = _distance_transform(grid, start[0], start[1])
    occ = np.ascontiguousarray(cls == OCCUPIED)
    args = (fx, fy, piece, cen, dist, occ, float(reach_m * cpm))
    goal_flat = _piece_goals(*args, math.ceil(min_travel_m * cpm * _STRAIGHT - 1e-9))
    if not np.any(goal_flat >= 0):
        goal_flat = _piece_goals(*args, 0)  # only goals near the robot: take them
    ok = goal_flat >= 0
    goal_flat = goal_flat[ok]
    if goal_flat.size == 0:
        return FrontierAnalysis(front, start, clusters=nclusters, pieces=npieces)
    goals = np.stack([goal_flat % w, goal_flat // w], axis=1).astype(np.int64)
    targets = spec.cell_to_gps(goals)
    size = size[ok].astype(np.int64)
    gain_m = np.asarray(size * res, dtype=np.float64)
    travel_m = dist.ravel()[goal_flat] / _STRAIGHT * res

    # 5. corners, visited places, score
    corner_r = max(1, round(corner_radius_m * cpm))
    corner = _corners(occ, goals[:, 0].copy(), goals[:, 1].copy(), corner_r)
    penalty_m = np.zeros(goals.shape[0])
    visits = np.zeros(goals.shape[0], dtype=np.int64)
    if vis.shape[0]:
        d = pmath.hypot_array(
            targets[:, 0, None] - vis[None, :, 0], targets[:, 1, None] - vis[None, :, 1]
        )
        near = d < visited_radius_m
        visits = np.count_nonzero(near, axis=1).astype(np.int64)
        penalty_m = visited_penalty_m * np.sum(np.maximum(0.0, 1.0 - d / visited_radius_m), axis=1)
    score = gain_weight * gain_m - travel_m + corner_bonus_m * corner - penalty_m
    if visit_limit > 0:
        score = np.where(visits >= visit_limit, -np.inf, score)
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
    min_frontier_m: float = 0.6,
    min_unknown_m2: float = 0.2,
    split_m: float = 3.0,
    reach_m: float = 1.0,
    snap_m: float = 0.35,
    min_travel_m: float = 0.5,
    gain_weight: float = 1.0,
    corner_radius_m: float = 1.5,
    corner_bonus_m: float = 1.0,
    visited_radius_m: float = 1.0,
    visited_penalty_m: float = 4.0,
    visit_limit: int = 2,
) -> TargetChoice:
    """The frontier strategy's next exploration target (see the module docstring).

    ``classes`` int8 ``[iy, ix]`` (``FREE`` 0, ``OCCUPIED`` 1, ``UNKNOWN`` -1) of the logged
    (uninflated) map; ``free`` the bool traversable mask of the inflated map; ``pose`` GPS
    ``(x, y, yaw)`` (yaw unused); ``visited`` ``(N, 2)`` GPS points or None.

    Returns the GPS centre of the best candidate's goal cell, reachable over ``free`` from the
    robot. ``half_angle_deg`` is 180 (the whole circle is searched); ``candidates`` counts the
    eligible candidates (reachable pieces not dropped by ``visit_limit``). No reachable
    frontier, or no free cell within ``snap_m`` of the robot: ``found`` False (a value, not an
    exception). ``cfg`` and ``rng`` are taken for parity with the seed's ``choose_target``;
    neither is used (no draw is made), so the result depends on the inputs alone.
    """
    del cfg, rng  # parity with choose_target; the choice is deterministic
    fa = analyze_frontiers(
        classes,
        spec,
        pose,
        free,
        visited=visited,
        min_frontier_m=min_frontier_m,
        min_unknown_m2=min_unknown_m2,
        split_m=split_m,
        reach_m=reach_m,
        snap_m=snap_m,
        min_travel_m=min_travel_m,
        gain_weight=gain_weight,
        corner_radius_m=corner_radius_m,
        corner_bonus_m=corner_bonus_m,
        visited_radius_m=visited_radius_m,
        visited_penalty_m=visited_penalty_m,
        visit_limit=visit_limit,
    )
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


def _check_params(**values: float) -> None:
    for name, value in values.items():
        if not (math.isfinite(value) and value >= 0.0):
            raise ConfigError(f"frontier parameter {name} = {value} must be finite and >= 0")
    for name in ("reach_m", "corner_radius_m", "visited_radius_m", "min_frontier_m"):
        if not values[name] > 0.0:
            raise ConfigError(f"frontier parameter {name} = {values[name]} must be positive")
    if int(values["visit_limit"]) != values["visit_limit"]:
        raise ConfigError(f"visit_limit = {values['visit_limit']} must be an integer")


def _start_cell(free: BoolGrid, spec: GridSpec, p: F64, snap_m: float) -> tuple[int, int] | None:
    """The robot's cell, or the nearest free cell whose centre is within ``snap_m`` (the
    planners' snap rule, :func:`~youbot_logs.planning.snap_to_free`)."""
    snap = snap_to_free(free, spec, np.asarray(p[:2], dtype=np.float64), snap_m, "start")
    if snap.point is None:
        return None
    ix, iy = (int(v) for v in spec.gps_to_cell(snap.point))
    return (ix, iy)


def _split_py(fx: I64, fy: I64, lab: I64, nlab: int, split_cells: float) -> I64:
    """Piece index of each frontier cell: cluster ``lab`` cut into equal tiles (module doc).

    Pieces are numbered by cluster, then by tile row, then tile column; empty tiles get none.
    """
    big = 1 << 62
    x0 = np.full(nlab, big, dtype=np.int64)
    y0 = np.full(nlab, big, dtype=np.int64)
    x1 = np.full(nlab, -1, dtype=np.int64)
    y1 = np.full(nlab, -1, dtype=np.int64)
    m = fx.shape[0]
    for i in range(m):
        c = lab[i]
        x0[c] = min(x0[c], fx[i])
        y0[c] = min(y0[c], fy[i])
        x1[c] = max(x1[c], fx[i])
        y1[c] = max(y1[c], fy[i])
    nx = np.ones(nlab, dtype=np.int64)
    ny = np.ones(nlab, dtype=np.int64)
    if split_cells > 0.0:
        for c in range(nlab):
            nx[c] = max(1, math.ceil((x1[c] - x0[c] + 1) / split_cells - 1e-9))
            ny[c] = max(1, math.ceil((y1[c] - y0[c] + 1) / split_cells - 1e-9))
    offset = np.zeros(nlab + 1, dtype=np.int64)
    for c in range(nlab):
        offset[c + 1] = offset[c] + nx[c] * ny[c]
    key = np.empty(m, dtype=np.int64)
    used = np.zeros(offset[nlab], dtype=np.int64)
    for i in range(m):
        c = lab[i]
        tx = (fx[i] - x0[c]) * nx[c] // (x1[c] - x0[c] + 1)
        ty = (fy[i] - y0[c]) * ny[c] // (y1[c] - y0[c] + 1)
        key[i] = offset[c] + ty * nx[c] + tx
        used[key[i]] = 1
    ids = np.cumsum(used) - 1
    out = np.empty(m, dtype=np.int64)
    for i in range(m):
        out[i] = ids[key[i]]
    return out


_split: Callable[[I64, I64, I64, int, float], I64] = numba.njit(cache=True)(_split_py)


__all__ = [
    "OCCUPIED",
    "UNKNOWN",
    "FrontierAnalysis",
    "analyze_frontiers",
    "choose_target_frontier",
    "frontier_mask",
]
