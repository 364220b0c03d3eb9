"""Compiled grid kernels (numba, cached): exact segment traversal and grid A*.

Coordinates here are *continuous grid units*: ``g = gps_to_map(p) * cells_per_m``, so cell
``(ix, iy)`` covers ``[ix, ix + 1) x [iy, iy + 1)`` and ``floor(g)`` is the cell of a point (the
same floor as :meth:`GridSpec.gps_to_cell`). Arrays are indexed ``[iy, ix]``.

The kernels are plain Python functions wrapped by :func:`youbot_logs._jitcache.njit` at import
time (compiled, or loaded from numba's cache, on first call); the typed wrappers in :mod:`.prm`
and :mod:`.grid` are the public face.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from youbot_logs import _pmath_nb as pmath
from youbot_logs._jitcache import njit

BoolGrid = NDArray[np.bool_]
F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


def _cell_ok_py(free: BoolGrid, ix: int, iy: int) -> bool:
    h, w = free.shape
    return 0 <= ix < w and 0 <= iy < h and bool(free[iy, ix])


_cell_ok: Callable[[BoolGrid, int, int], bool] = njit()(_cell_ok_py)


def _axis_py(g0: float, g1: float, i: int) -> tuple[int, float, float]:
    """One axis of a supercover traversal (Amanatides-Woo) from ``g0`` to ``g1`` starting in
    cell ``i``: the cell step (-1, 0, 1), the segment parameter per cell, and the parameter of
    the first cell edge crossed (inf when the segment does not move along this axis)."""
    d = g1 - g0
    if d > 0.0:
        td = 1.0 / d
        return 1, td, (i + 1.0 - g0) * td
    if d < 0.0:
        td = -1.0 / d
        return -1, td, (g0 - i) * td
    return 0, math.inf, math.inf


_axis: Callable[[float, float, int], tuple[int, float, float]] = njit()(_axis_py)


def _segment_free_py(
    free: BoolGrid, gx0: float, gy0: float, gx1: float, gy1: float, escape_t: float
) -> bool:
    """Supercover traversal (Amanatides-Woo, plus both side cells at an exact vertex crossing).

    Every cell the closed segment touches must be free; cells outside the grid are not free.
    ``escape_t >= 0``: the *leading* run of non-free cells entered at a segment parameter
    ``t <= escape_t`` is ignored (a robot leaving the inflated margin it stands in); the first
    free cell ends the run. ``escape_t < 0``: strict.
    """
    ix = math.floor(gx0)
    iy = math.floor(gy0)
    ex = math.floor(gx1)
    ey = math.floor(gy1)
    sx, tdx, tmx = _axis(gx0, gx1, ix)
    sy, tdy, tmy = _axis(gy0, gy1, iy)
    skipping = escape_t >= 0.0
    t = 0.0
    n_max = abs(ex - ix) + abs(ey - iy) + 3
    for _ in range(n_max):
        if _cell_ok(free, ix, iy):
            skipping = False
        elif not (skipping and t <= escape_t):
            return False
        if tmx > 1.0 and tmy > 1.0:
            return True
        if tmx < tmy:
            t = tmx
            ix += sx
            tmx += tdx
        elif tmy < tmx:
            t = tmy
            iy += sy
            tmy += tdy
        else:
            # The segment passes exactly through a cell vertex: the two cells beside the
            # vertex count as touched (no squeezing diagonally between two blocked cells).
            t = tmx
            for cx, cy in ((ix + sx, iy), (ix, iy + sy)):
                if _cell_ok(free, cx, cy):
                    skipping = False
                elif not (skipping and t <= escape_t):
                    return False
            ix += sx
            iy += sy
            tmx += tdx
            tmy += tdy
    return True


_segment_free: Callable[[BoolGrid, float, float, float, float, float], bool] = njit()(
    _segment_free_py
)


def _segments_free_py(free: BoolGrid, a: F64, b: F64) -> BoolGrid:
    """Strict :func:`_segment_free` for each row pair ``a[i] -> b[i]`` (grid units)."""
    n = a.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        out[i] = _segment_free(free, a[i, 0], a[i, 1], b[i, 0], b[i, 1], -1.0)
    return out


_segments_free: Callable[[BoolGrid, F64, F64], BoolGrid] = njit()(_segments_free_py)


def _roadmap_edges_py(free: BoolGrid, pts: F64, first_new: int, r2: float) -> I64:
    """Edges ``(i, j)``, ``i < j``, ``j >= first_new``, ``|pi - pj|^2 <= r2``, segment free.

    Row order is lexicographic in ``(i, j)``.
    """
    m = pts.shape[0]
    out = np.empty((max(m * (m - first_new), 0), 2), dtype=np.int64)
    k = 0
    for i in range(m):
        for j in range(max(i + 1, first_new), m):
            dx = pts[j, 0] - pts[i, 0]
            dy = pts[j, 1] - pts[i, 1]
            if dx * dx + dy * dy > r2:
                continue
            if _segment_free(free, pts[i, 0], pts[i, 1], pts[j, 0], pts[j, 1], -1.0):
                out[k, 0] = i
                out[k, 1] = j
                k += 1
    return out[:k].copy()


_roadmap_edges: Callable[[BoolGrid, F64, int, float], I64] = njit()(_roadmap_edges_py)


def _first_visible_py(free: BoolGrid, px: float, py: float, pts: F64, order: I64) -> int:
    """The first node of ``order`` whose segment from ``(px, py)`` is free; -1 if none."""
    for k in range(order.shape[0]):
        i = order[k]
        if _segment_free(free, px, py, pts[i, 0], pts[i, 1], -1.0):
            return int(i)
    return -1


_first_visible: Callable[[BoolGrid, float, float, F64, I64], int] = njit()(_first_visible_py)


def _octile_py(ax: int, ay: int) -> float:
    """The octile distance of a cell offset ``(ax, ay)`` (both >= 0): the A* heuristic of an
    8-connected grid with unit straight and sqrt(2) diagonal steps."""
    return float(max(ax, ay)) + (math.sqrt(2.0) - 1.0) * min(ax, ay)


_octile: Callable[[int, int], float] = njit()(_octile_py)


def _walk_back_py(parent: I64, start: int, goal: int) -> I64:
    """The node path ``start .. goal`` read back from an A* search's ``parent`` links."""
    count = 1
    cur = goal
    while cur != start:
        cur = parent[cur]
        count += 1
    out = np.empty(count, dtype=np.int64)
    cur = goal
    for i in range(count - 1, -1, -1):
        out[i] = cur
        cur = parent[cur]
    return out


_walk_back: Callable[[I64, int, int], I64] = njit()(_walk_back_py)


def _graph_astar_py(pos: F64, indptr: I64, indices: I64, start: int, goal: int) -> I64:
    """A* on a CSR graph with Euclidean edge costs and heuristic; the route start..goal.

    The open list is a heap of ``(f, index)``: ties break on the smaller index. Empty when the
    goal is unreachable.
    """
    n = pos.shape[0]
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    gx = pos[goal, 0]
    gy = pos[goal, 1]
    g[start] = 0.0
    heap = [(pmath.hypot(pos[start, 0] - gx, pos[start, 1] - gy), start)]
    found = False
    while len(heap) > 0:
        _, cur = heapq.heappop(heap)
        if closed[cur]:
            continue
        if cur == goal:
            found = True
            break
        closed[cur] = True
        cx = pos[cur, 0]
        cy = pos[cur, 1]
        for e in range(indptr[cur], indptr[cur + 1]):
            nb = indices[e]
            if closed[nb]:
                continue
            ng = g[cur] + pmath.hypot(pos[nb, 0] - cx, pos[nb, 1] - cy)
            if ng < g[nb]:
                g[nb] = ng
                parent[nb] = cur
                heapq.heappush(heap, (ng + pmath.hypot(pos[nb, 0] - gx, pos[nb, 1] - gy), nb))
    if not found:
        return np.zeros(0, dtype=np.int64)
    return _walk_back(parent, start, goal)


_graph_astar: Callable[[F64, I64, I64, int, int], I64] = njit()(_graph_astar_py)


def _merge_edges_py(a: I64, b: I64) -> I64:
    """The rows of two edge lists, each sorted lexicographically by ``(i, j)`` and none in
    both, merged in that order (what a stable sort of their stack gives)."""
    na = a.shape[0]
    nb = b.shape[0]
    out = np.empty((na + nb, 2), dtype=np.int64)
    p = 0
    q = 0
    for k in range(na + nb):
        if q >= nb or (
            p < na and (a[p, 0] < b[q, 0] or (a[p, 0] == b[q, 0] and a[p, 1] < b[q, 1]))
        ):
            out[k, 0] = a[p, 0]
            out[k, 1] = a[p, 1]
            p += 1
        else:
            out[k, 0] = b[q, 0]
            out[k, 1] = b[q, 1]
            q += 1
    return out


_merge_edges: Callable[[I64, I64], I64] = njit()(_merge_edges_py)


def _nearest_visible_py(free: BoolGrid, pts: F64, px: float, py: float) -> int:
    """The node nearest ``(px, py)`` (grid units) whose segment from it is free, ties to the
    lower index; -1 if none."""
    m = pts.shape[0]
    if m == 0:
        return -1
    d = np.empty(m, dtype=np.float64)
    for k in range(m):
        d[k] = pmath.hypot(pts[k, 0] - px, pts[k, 1] - py)
    order = np.argsort(d, kind="mergesort")  # stable: ties keep the lower index first
    return _first_visible(free, px, py, pts, order)


_nearest_visible: Callable[[BoolGrid, F64, float, float], int] = njit()(_nearest_visible_py)


def _graph_route_py(pos: F64, edges: I64, start: int, goal: int) -> I64:
    """:func:`graph_astar` compiled: the CSR of the undirected ``edges`` (each node's
    neighbours in increasing order), then :func:`_graph_astar_py`."""
    n = pos.shape[0]
    e = edges.shape[0]
    src = np.empty(2 * e, dtype=np.int64)
    dst = np.empty(2 * e, dtype=np.int64)
    for k in range(e):
        src[k] = edges[k, 0]
        dst[k] = edges[k, 1]
        src[e + k] = edges[k, 1]
        dst[e + k] = edges[k, 0]
    order = np.argsort(src * n + dst, kind="mergesort")
    indices = np.empty(2 * e, dtype=np.int64)
    indptr = np.zeros(n + 1, dtype=np.int64)
    for k in range(2 * e):
        indices[k] = dst[order[k]]
        indptr[src[k] + 1] += 1
    for v in range(n):
        indptr[v + 1] += indptr[v]
    return _graph_astar(pos, indptr, indices, start, goal)


_graph_route: Callable[[F64, I64, int, int], I64] = njit()(_graph_route_py)


def _prm_attempt_py(
    free: BoolGrid,
    pts_old: F64,
    pick: I64,
    u: F64,
    width: int,
    edges_old: I64,
    r2: float,
    sx: float,
    sy: float,
    gx: float,
    gy: float,
    direct: bool,
) -> tuple[F64, I64, int, int, I64, bool]:
    """One attempt of the PRM in one call (grid units): the nodes ``pts_old`` grown by the
    sampled cells ``pick`` (flat, row-major over ``width`` columns) at the offsets ``u``, the
    edges from each new node (:func:`_roadmap_edges_py`) merged into the sorted ``edges_old``,
    then the query: the start and goal each linked to its nearest visible node, the direct
    start-goal edge when ``direct``, and A* on the roadmap (start index ``m``, goal ``m + 1``).

    Returns ``(pts, edges, ns, ng, route, queried)``: the roadmap after the attempt, the nodes
    linked to the start and the goal (-1: none), the route (empty: none) and whether the search
    ran (not without two links)."""
    m_old = pts_old.shape[0]
    n_new = pick.shape[0]
    m = m_old + n_new
    pts = np.empty((m, 2), dtype=np.float64)
    for k in range(m_old):
        pts[k, 0] = pts_old[k, 0]
        pts[k, 1] = pts_old[k, 1]
    for k in range(n_new):
        c = pick[k]
        pts[m_old + k, 0] = float(c % width) + u[k, 0]
        pts[m_old + k, 1] = float(c // width) + u[k, 1]
    edges = edges_old
    if n_new > 0:
        edges = _merge_edges(edges_old, _roadmap_edges(free, pts, m_old, r2))
    ns = _nearest_visible(free, pts, sx, sy)
    ng = _nearest_visible(free, pts, gx, gy)
    links = np.empty((3, 2), dtype=np.int64)
    nl = 0
    if ns >= 0:
        links[nl, 0] = ns
        links[nl, 1] = m
        nl += 1
    if ng >= 0:
        links[nl, 0] = ng
        links[nl, 1] = m + 1
        nl += 1
    if direct:
        links[nl, 0] = m
        links[nl, 1] = m + 1
        nl += 1
    if nl < 2 and not direct:
        return pts, edges, ns, ng, np.zeros(0, dtype=np.int64), False
    pos = np.empty((m + 2, 2), dtype=np.float64)
    pos[:m] = pts
    pos[m, 0] = sx
    pos[m, 1] = sy
    pos[m + 1, 0] = gx
    pos[m + 1, 1] = gy
    e = edges.shape[0]
    both = np.empty((e + nl, 2), dtype=np.int64)
    both[:e] = edges
    both[e:] = links[:nl]
    return pts, edges, ns, ng, _graph_route(pos, both, m, m + 1), True


_prm_attempt: Callable[..., tuple[F64, I64, int, int, I64, bool]] = njit()(_prm_attempt_py)


def segment_free_grid(free: BoolGrid, a: F64, b: F64, escape_t: float = -1.0) -> bool:
    """Typed entry point: one segment in grid units (``free`` C-contiguous bool)."""
    return bool(_segment_free(free, float(a[0]), float(a[1]), float(b[0]), float(b[1]), escape_t))


def segments_free_grid(free: BoolGrid, a: F64, b: F64) -> BoolGrid:
    """Typed entry point: many segments in grid units; ``a``, ``b`` of shape ``(N, 2)``."""
    if a.shape[0] == 0:
        return np.zeros(0, dtype=np.bool_)
    out: Any = _segments_free(
        free, np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64)
    )
    return np.asarray(out, dtype=np.bool_)


def prm_attempt(
    free: BoolGrid,
    pts: F64,
    pick: I64,
    u: F64,
    width: int,
    edges: I64,
    radius: float,
    start: F64,
    goal: F64,
    direct: bool,
) -> tuple[F64, I64, int, int, I64, bool]:
    """Typed entry point of one PRM attempt (:func:`_prm_attempt_py`; grid units, the radius
    in grid units)."""
    out: Any = _prm_attempt(
        free,
        np.ascontiguousarray(pts, dtype=np.float64),
        np.ascontiguousarray(pick, dtype=np.int64),
        np.ascontiguousarray(u, dtype=np.float64).reshape(-1, 2),
        int(width),
        np.ascontiguousarray(edges, dtype=np.int64).reshape(-1, 2),
        radius * radius,
        float(start[0]),
        float(start[1]),
        float(goal[0]),
        float(goal[1]),
        bool(direct),
    )
    p, e, ns, ng, route, queried = out
    return p, e, int(ns), int(ng), route, bool(queried)


# -- clearance-aware grid A* and path smoothing (planner.kind = "astar") ------------------------

CLEAR_STRAIGHT = 12
CLEAR_DIAG = 17
"""Chamfer steps of the clearance transform (twelfths of a cell)."""


def _clearance_py(free: BoolGrid, cap: int, y0: int, y1: int, x0: int, x1: int) -> NDArray[Any]:
    """Chamfer distance (12 / 17 per straight / diagonal step, in twelfths of a cell) from each
    free cell to the nearest non-free cell (a free cell beside one: 12), capped at ``cap``; -1
    on non-free cells.

    Computed in the window ``[y0, y1) x [x0, x1)`` (the caller passes the bounding box of the
    free cells grown by one); everything outside the window counts as non-free. Two raster
    passes (forward, backward) over the window: the exact chamfer transform.
    """
    h, w = free.shape
    out = np.full((h, w), -1, dtype=np.int32)
    for iy in range(y0, y1):
        for ix in range(x0, x1):
            if free[iy, ix]:
                out[iy, ix] = cap
    for iy in range(y0, y1):
        for ix in range(x0, x1):
            v = out[iy, ix]
            if v <= 0:
                continue
            best = v
            for oy, ox, c in ((0, -1, 12), (-1, -1, 17), (-1, 0, 12), (-1, 1, 17)):
                y = iy + oy
                x = ix + ox
                if y < y0 or x < x0 or x >= x1:
                    d = c  # outside the window: non-free (distance 0 there)
                else:
                    n = out[y, x]
                    d = (n if n > 0 else 0) + c
                if d < best:
                    best = d
            out[iy, ix] = best
    for iy in range(y1 - 1, y0 - 1, -1):
        for ix in range(x1 - 1, x0 - 1, -1):
            v = out[iy, ix]
            if v <= 0:
                continue
            best = v
            for oy, ox, c in ((0, 1, 12), (1, 1, 17), (1, 0, 12), (1, -1, 17)):
                y = iy + oy
                x = ix + ox
                if y >= y1 or x >= x1 or x < x0:
                    d = c
                else:
                    n = out[y, x]
                    d = (n if n > 0 else 0) + c
                if d < best:
                    best = d
            out[iy, ix] = best
    return out


_clearance: Callable[..., NDArray[Any]] = njit()(_clearance_py)


def _astar_py(
    free: BoolGrid,
    clear: NDArray[Any],
    cap: int,
    weight: float,
    sx: int,
    sy: int,
    gx: int,
    gy: int,
) -> I64:
    """8-connected A* over free cells (no corner cutting), octile heuristic: the grid A* of both
    planners.

    Entering cell ``n`` costs its length ``step`` (1 or sqrt 2), times ``1 + weight * (cap -
    min(clear[n], cap)) / cap`` unless ``weight`` is 0 (the plain search; ``clear`` is not read):
    a cell ``cap`` twelfths or more from any non-free cell costs its length, one beside an
    obstacle up to ``1 + weight`` times it. The heuristic is admissible (every factor is >= 1;
    a factor of ``1 + 0 * x`` is 1, so the plain search is the weighted one at weight 0, bit for
    bit). Ties in the open list (a heap of ``(f, index)``) go to the smaller flat index. Returns
    the flat indices ``iy * w + ix`` from start to goal, empty when unreachable.
    """
    h, w = free.shape
    n = h * w
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    start = sy * w + sx
    goal = gy * w + gx
    sq2 = math.sqrt(2.0)
    ddx = np.array([1, -1, 0, 0, 1, 1, -1, -1])
    ddy = np.array([0, 0, 1, -1, 1, -1, 1, -1])
    weighted = weight != 0.0
    inv_cap = 1.0 / cap
    g[start] = 0.0
    heap = [(_octile(abs(gx - sx), abs(gy - sy)), start)]
    found = False
    while len(heap) > 0:
        _, cur = heapq.heappop(heap)
        if closed[cur]:
            continue
        if cur == goal:
            found = True
            break
        closed[cur] = True
        cx = cur % w
        cy = cur // w
        for k in range(8):
            nx = cx + ddx[k]
            ny = cy + ddy[k]
            if not _cell_ok(free, nx, ny):
                continue
            diag = ddx[k] != 0 and ddy[k] != 0
            if diag and not (free[cy, nx] and free[ny, cx]):
                continue
            ni = ny * w + nx
            if closed[ni]:
                continue
            step = sq2 if diag else 1.0
            if weighted:
                c = clear[ny, nx]
                if c > cap:
                    c = cap
                step = step * (1.0 + weight * ((cap - c) * inv_cap))
            ng = g[cur] + step
            if ng < g[ni]:
                g[ni] = ng
                parent[ni] = cur
                heapq.heappush(heap, (ng + _octile(abs(gx - nx), abs(gy - ny)), ni))
    if not found:
        return np.zeros(0, dtype=np.int64)
    return _walk_back(parent, start, goal)


_astar: Callable[..., I64] = njit()(_astar_py)

_NO_CLEARANCE = np.zeros((1, 1), dtype=np.int32)
"""The clearance the plain search passes (never read at weight 0)."""


def _clear_at_py(clear: NDArray[Any], ix: int, iy: int) -> int:
    h, w = clear.shape
    if 0 <= ix < w and 0 <= iy < h:
        return int(clear[iy, ix])
    return -1


_clear_at: Callable[..., int] = njit()(_clear_at_py)


def _segment_min_clear_py(
    clear: NDArray[Any], gx0: float, gy0: float, gx1: float, gy1: float, stop: int
) -> int:
    """The smallest ``clear`` value over the cells the closed segment touches (the supercover
    traversal of :func:`_segment_free_py`; -1 for a non-free or off-grid cell). Stops early and
    returns as soon as a value below ``stop`` is met."""
    ix = math.floor(gx0)
    iy = math.floor(gy0)
    ex = math.floor(gx1)
    ey = math.floor(gy1)
    sx, tdx, tmx = _axis(gx0, gx1, ix)
    sy, tdy, tmy = _axis(gy0, gy1, iy)
    best = _clear_at(clear, ix, iy)
    if best < stop:
        return best
    n_max = abs(ex - ix) + abs(ey - iy) + 3
    for _ in range(n_max):
        if tmx > 1.0 and tmy > 1.0:
            return best
        if tmx < tmy:
            ix += sx
            tmx += tdx
        elif tmy < tmx:
            iy += sy
            tmy += tdy
        else:
            for cx, cy in ((ix + sx, iy), (ix, iy + sy)):
                v = _clear_at(clear, cx, cy)
                if v < best:
                    best = v
                    if best < stop:
                        return best
            ix += sx
            iy += sy
            tmx += tdx
            tmy += tdy
        v = _clear_at(clear, ix, iy)
        if v < best:
            best = v
            if best < stop:
                return best
    return best


_segment_min_clear: Callable[..., int] = njit()(_segment_min_clear_py)


def _smooth_py(pts: F64, clear: NDArray[Any], comfort: int) -> I64:
    """Indices of the points kept by greedy shortcutting of the polyline ``pts`` (grid units).

    From each kept point, the polyline is followed as far as the straight shortcut to the next
    point keeps, over every cell it touches, a clearance of at least the smaller of ``comfort``
    and the lowest clearance of the points it replaces (a shortcut never runs closer to an
    obstacle than the path it replaces, unless it stays ``comfort`` away). The first and the
    last point are always kept.
    """
    n = pts.shape[0]
    keep = np.empty(n, dtype=np.int64)
    k = 0
    keep[k] = 0
    k += 1
    a = 0
    while a < n - 1:
        low = _clear_at(clear, math.floor(pts[a, 0]), math.floor(pts[a, 1]))
        best = a + 1
        for j in range(a + 1, n):
            cj = _clear_at(clear, math.floor(pts[j, 0]), math.floor(pts[j, 1]))
            if cj < low:
                low = cj
            if j == a + 1:
                continue
            thr = comfort if comfort < low else low
            got = _segment_min_clear(clear, pts[a, 0], pts[a, 1], pts[j, 0], pts[j, 1], thr)
            if got >= thr and got >= 0:
                best = j
            else:
                break
        keep[k] = best
        k += 1
        a = best
    return keep[:k].copy()


_smooth: Callable[..., I64] = njit()(_smooth_py)


def clearance(free: BoolGrid, cap: int) -> NDArray[np.int32]:
    """Typed entry point of the capped clearance transform (twelfths of a cell, -1 blocked)."""
    rows = np.flatnonzero(free.any(axis=1))
    h, w = free.shape
    if rows.size == 0:
        return np.full((h, w), -1, dtype=np.int32)
    cols = np.flatnonzero(free.any(axis=0))
    y0, y1 = max(int(rows[0]) - 1, 0), min(int(rows[-1]) + 2, h)
    x0, x1 = max(int(cols[0]) - 1, 0), min(int(cols[-1]) + 2, w)
    out: Any = _clearance(free, int(cap), y0, y1, x0, x1)
    return np.asarray(out, dtype=np.int32)


def grid_astar(free: BoolGrid, start: tuple[int, int], goal: tuple[int, int]) -> I64:
    """Typed entry point of the grid A* (cells ``(ix, iy)`` both free and inside)."""
    out: Any = _astar(
        free, _NO_CLEARANCE, 1, 0.0, int(start[0]), int(start[1]), int(goal[0]), int(goal[1])
    )
    return np.asarray(out, dtype=np.int64)


def astar_clear(
    free: BoolGrid,
    clear: NDArray[np.int32],
    cap: int,
    weight: float,
    start: tuple[int, int],
    goal: tuple[int, int],
) -> I64:
    """Typed entry point of the clearance-weighted grid A* (cells ``(ix, iy)``, both free)."""
    out: Any = _astar(
        free,
        clear,
        int(cap),
        float(weight),
        int(start[0]),
        int(start[1]),
        int(goal[0]),
        int(goal[1]),
    )
    return np.asarray(out, dtype=np.int64)


def smooth(pts: F64, clear: NDArray[np.int32], comfort: int) -> I64:
    """Typed entry point of the greedy shortcut smoothing (points in grid units)."""
    out: Any = _smooth(np.ascontiguousarray(pts, dtype=np.float64), clear, int(comfort))
    return np.asarray(out, dtype=np.int64)


def _hausdorff_sq_py(a: F64, b: F64) -> float:
    """The squared symmetric Hausdorff distance of two point sets ``(N, 2)``, ``(M, 2)`` (both
    non-empty): ``max(max_i min_j d2, max_j min_i d2)`` with ``d2 = dx * dx + dy * dy``, the
    arithmetic of the numpy expression it replaces (``np.sum((a - b) ** 2, axis=-1)``)."""
    n = a.shape[0]
    m = b.shape[0]
    col = np.full(m, np.inf)
    best_row = 0.0
    for i in range(n):
        ax = a[i, 0]
        ay = a[i, 1]
        row = np.inf
        for j in range(m):
            dx = ax - b[j, 0]
            dy = ay - b[j, 1]
            d = dx * dx + dy * dy
            if d < row:
                row = d
            if d < col[j]:
                col[j] = d
        if row > best_row or i == 0:
            best_row = row
    best_col = col[0]
    for j in range(1, m):
        if col[j] > best_col:
            best_col = col[j]
    return best_row if best_row > best_col else best_col


hausdorff_sq: Callable[[F64, F64], float] = njit(nogil=True)(_hausdorff_sq_py)
