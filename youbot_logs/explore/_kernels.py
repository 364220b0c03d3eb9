"""Compiled kernels of the frontier strategy (numba, cached; never ``fastmath``).

The typed, documented face is :mod:`youbot_logs.explore.frontier`; the semantics of each kernel
are in its docstring here. Arrays are indexed ``[iy, ix]``; cells are ``(ix, iy)``. Everything is
integer or IEEE basic arithmetic in a fixed order (the ray directions of :func:`info_gain` come
in as tables computed with :mod:`youbot_logs.pmath`), so the results are the same bits on every
CPU.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from youbot_logs._jitcache import njit

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
BoolGrid = NDArray[np.bool_]

STRAIGHT = 12
DIAG = 17
"""Integer step costs of the distance transform (twelfths of a cell; 17/12 = 1.417 ~ sqrt 2)."""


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


frontier_clusters: Callable[[NDArray[Any], int], tuple[I64, I64, I64, I64]] = njit()(
    _frontier_clusters_py
)


def _distance_transform_py(free: BoolGrid, sx: int, sy: int) -> I64:
    """Dijkstra over ``free`` from cell ``(sx, sy)``: 8-connected, no corner cutting.

    Distances in twelfths of a cell (straight 12, diagonal 17), -1 where unreachable. Integer
    steps allow a bucket queue (Dial's algorithm: ``DIAG + 1`` circular buckets, each a linked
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
    nb = DIAG + 1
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
                    nd = cur_d + STRAIGHT
                else:
                    if not (ok[cur + side_a[k]] and ok[cur + side_b[k]]):
                        continue
                    nd = cur_d + DIAG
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


distance_transform: Callable[[BoolGrid, int, int], I64] = njit()(_distance_transform_py)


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


line_clear: Callable[[BoolGrid, int, int, int, int], bool] = njit()(_line_clear_py)


def _piece_goals_py(
    fx: I64, fy: I64, piece: I64, cen: F64, dist: I64, occ: BoolGrid, reach: float, min_dist: int
) -> I64:
    """Per piece, the flat index of its goal cell (-1 when none); see the module docstring.

    Frontier cells are visited nearest to their piece's centroid first, and one whose every
    candidate is farther from the centroid than the best goal found so far is skipped (the
    result does not depend on the visiting order: the nearest candidate wins, ties to the lower
    flat index)."""
    h, w = dist.shape
    npieces = cen.shape[0]
    best = np.full(npieces, -1, dtype=np.int64)
    best_d2 = np.full(npieces, np.inf)
    r = math.floor(reach)
    r2 = reach * reach
    n = fx.shape[0]
    dc = np.empty(n)
    for m in range(n):
        ex = fx[m] + 0.5 - cen[piece[m], 0]
        ey = fy[m] + 0.5 - cen[piece[m], 1]
        dc[m] = math.sqrt(ex * ex + ey * ey)
    order = np.argsort(dc, kind="mergesort")
    for i in range(n):
        m = order[i]
        x0 = fx[m]
        y0 = fy[m]
        p = piece[m]
        lower = dc[m] - reach - 1e-9  # no candidate of this cell is nearer the centroid
        if lower > 0.0 and lower * lower > best_d2[p]:
            continue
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
                if line_clear(occ, x, y, x0, y0):
                    best_d2[p] = d2
                    best[p] = flat
    return best


piece_goals: Callable[[I64, I64, I64, F64, I64, BoolGrid, float, int], I64] = njit()(
    _piece_goals_py
)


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


corners: Callable[[BoolGrid, I64, I64, int], F64] = njit()(_corners_py)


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


split: Callable[[I64, I64, I64, int, float], I64] = njit()(_split_py)


def _info_gain_py(
    cls: NDArray[Any],
    gx: I64,
    gy: I64,
    dx: F64,
    dy: F64,
    range_cells: float,
    cap: int,
) -> I64:
    """Unknown cells a full turn of rays from each goal cell would see on the current map.

    From the centre of goal cell ``(gx[g], gy[g])`` one ray per direction ``(dx[k], dy[k])``
    (unit vectors) is sampled at one-cell steps out to ``range_cells``; a ray stops at the first
    ``OCCUPIED`` (1) cell or the map edge. ``UNKNOWN`` (-1) cells do not stop it (the map does not
    know yet what is there: the optimistic count of next-best-view planners). Each goal counts
    its *distinct* unknown cells (a stamp per goal); the count stops at ``cap`` (0: no cap).
    """
    h, w = cls.shape
    ng = gx.shape[0]
    out = np.zeros(ng, dtype=np.int64)
    stamp = np.zeros((h, w), dtype=np.int32)
    steps = math.floor(range_cells)
    for g in range(ng):
        tag = g + 1
        x0 = gx[g] + 0.5
        y0 = gy[g] + 0.5
        count = 0
        for k in range(dx.shape[0]):
            ux = dx[k]
            uy = dy[k]
            for i in range(1, steps + 1):
                cx = math.floor(x0 + i * ux)
                cy = math.floor(y0 + i * uy)
                if cx < 0 or cx >= w or cy < 0 or cy >= h:
                    break
                v = cls[cy, cx]
                if v == 1:
                    break
                if v == -1 and stamp[cy, cx] != tag:
                    stamp[cy, cx] = tag
                    count += 1
            if cap > 0 and count >= cap:
                count = cap
                break
        out[g] = count
    return out


info_gain: Callable[[NDArray[Any], I64, I64, F64, F64, float, int], I64] = njit()(_info_gain_py)


__all__ = [
    "DIAG",
    "STRAIGHT",
    "corners",
    "distance_transform",
    "frontier_clusters",
    "info_gain",
    "line_clear",
    "piece_goals",
    "split",
]
