"""The ray walk (Amanatides–Woo, exact), compiled: the one stepping loop of every insertion, into
one map (:mod:`.single`) or two at once (:mod:`.pair`).

From the start cell, step to the neighbour whose boundary the segment crosses first; the
crossing parameter of the vertical line ``X`` is ``(X - gx0) / (g1x - gx0)`` (likewise for y),
the same division wherever it is computed. Exactly ``|c1x - c0x|`` x-steps and ``|c1y - c0y|``
y-steps are taken, so the walk always ends in the endpoint cell. A tie (the segment passes
through a cell corner) goes to the cell that owns the corner point under the floor convention:
equal step signs -> one diagonal step; ``+x/-y`` -> x first; ``-x/+y`` -> y first.

A ray's cells in the map (or in a band of its rows) are one stretch of its walk
(:func:`stretch`, whether the ray starts or ends inside or not): only the stretch's crossing
parameters are computed, first and independently of each other, so they vectorize
(:func:`stretch_crossings`), then the walk (:func:`rays_of`) merges the two sorted lists, the
same comparisons in the same order, and updates each cell: no bounds test, no step outside the
map.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from youbot_logs.mapping.kernels._jit import inline, jit

F64 = NDArray[np.float64]

FREE = 0
"""A walk's update: ``l_free`` into each cell, clamped."""
MARKS = 1
"""A walk's update: each cell marked in the box's marks, listed when newly marked (per_cell)."""
PAIR = 2
"""A walk's update: the two maps' ``l_free`` into each cell's two interleaved levels."""


@inline
def clamp(v: int, lo: int, hi: int) -> int:
    """``v`` clamped to ``[lo, hi]`` (``lo <= hi``: :func:`~youbot_logs.mapping.levels_for`
    gives ``lo < 0 < hi``), as the reference clamps: two conditional moves."""
    return min(max(v, lo), hi)


@inline
def scan_box(
    gx0: float, gy0: float, g1x: F64, g1y: F64, h: int, w: int, box: NDArray[np.int64]
) -> None:
    """``box`` = ``(y0, y1, x0, x1)`` of the rays from ``(gx0, gy0)`` to ``(g1x, g1y)``
    (:func:`insert_rays`'s box); all 0 without rays."""
    n = g1x.shape[0]
    c0x = math.floor(gx0)
    c0y = math.floor(gy0)
    if n == 0:
        box[0] = 0
        box[1] = 0
        box[2] = 0
        box[3] = 0
        return
    mnx = g1x[0]
    mxx = g1x[0]
    mny = g1y[0]
    mxy = g1y[0]
    for k in range(1, n):
        mnx = min(mnx, g1x[k])
        mxx = max(mxx, g1x[k])
        mny = min(mny, g1y[k])
        mxy = max(mxy, g1y[k])
    box[0] = max(min(c0y, math.floor(mny)), 0)
    box[1] = min(max(c0y, math.floor(mxy)) + 1, h)
    box[2] = max(min(c0x, math.floor(mnx)), 0)
    box[3] = min(max(c0x, math.floor(mxx)) + 1, w)


@inline
def _crossings_before(t: float, b: float, s: float, g0: float, d: float, n: int, tie: bool) -> int:
    """How many of a ray's ``n`` crossing parameters ``((b + i s) - g0) / d`` (``i = 0 .. n -
    1``, increasing) lie before ``t``, counting one equal to ``t`` when ``tie``: the steps an axis
    has taken at parameter ``t``. The estimate ``t |d|`` is within a step or two; the count is
    settled on the parameters themselves, the same divisions as the walk's."""
    if n == 0 or t == -np.inf:
        return 0
    if t == np.inf:
        return n
    k = min(max(int(t * abs(d) - abs(b - g0)) + 1, 0), n)  # X_k ~ (|b - g0| + k) / |d|
    while k > 0:
        x = ((b + float(k - 1) * s) - g0) / d
        if x < t or (tie and x == t):
            break
        k -= 1
    while k < n:
        x = ((b + float(k) * s) - g0) / d
        if not (x < t or (tie and x == t)):
            break
        k += 1
    return k


@jit  # called, not inlined: only rays not all inside take it, and the ray loop stays small
def stretch(
    c0x: int,
    c0y: int,
    nx: int,
    ny: int,
    sx: int,
    sy: int,
    gx0: float,
    gy0: float,
    dx: float,
    dy: float,
    w: int,
    r0: int,
    r1: int,
    tie_x: bool,
    tie_y: bool,
) -> tuple[int, int, int, int]:
    """``(i0, j0, i1, j1)``: the stretch of a ray's walk (``nx`` x steps of sign ``sx`` and
    ``ny`` y steps of sign ``sy`` from the cell ``(c0x, c0y)``) whose cells lie in columns ``0 ..
    w - 1`` and rows ``r0 .. r1 - 1`` (``0 <= r0``, ``r1 <=`` the map's rows): from the state
    after ``i0`` x and ``j0`` y steps to the one after ``i1`` and ``j1``; empty when ``i0 > i1``
    or ``j0 > j1`` (the ray passes by).

    The walk's cell after ``i`` x steps and ``j`` y steps is ``(c0x + sx i, c0y + sy j)``; both
    are monotone along the walk, so its cells in the columns are ``i`` in ``[iL, iH]``, in the
    rows ``j`` in ``[jL, jH]``, and the cells in both are one stretch of the walk (whether the
    ray starts or ends inside them or not). It starts after the later of the steps entering the
    two ranges and ends before the earlier of the steps leaving them; the other axis's steps
    taken there are counted on its crossing parameters with the walk's tie rule
    (:func:`_crossings_before`: after an entering step, an equal crossing of the other axis is
    taken when that axis goes first or with it; before a leaving step, only when it goes first,
    not in a diagonal). Both axes entering (leaving) at once, in a tie, start (end) it at ``(iL,
    jL)`` (``(iH, jH)``). The crossing parameters are the walk's own divisions."""
    bxf = float(c0x + 1 if sx > 0 else c0x)
    byf = float(c0y + 1 if sy > 0 else c0y)
    sxf = float(sx)
    syf = float(sy)
    # the steps whose cells lie in the columns / the rows
    il = max(-c0x if sx > 0 else c0x - (w - 1), 0)
    ih = min(w - 1 - c0x if sx > 0 else c0x, nx)
    jl = max(r0 - c0y if sy > 0 else c0y - (r1 - 1), 0)
    jh = min(r1 - 1 - c0y if sy > 0 else c0y - r0, ny)
    if il > ih or jl > jh:
        return 0, 0, -1, -1
    tx_in = ((bxf + float(il - 1) * sxf) - gx0) / dx if il > 0 else -np.inf
    ty_in = ((byf + float(jl - 1) * syf) - gy0) / dy if jl > 0 else -np.inf
    tx_out = ((bxf + float(ih) * sxf) - gx0) / dx if ih < nx else np.inf
    ty_out = ((byf + float(jh) * syf) - gy0) / dy if jh < ny else np.inf
    # entered / left by one axis: the other's steps counted there; by both at once (a tie, or
    # the ray's start / end): the stretch starts at (il, jl) / ends at (ih, jh)
    i0 = il
    j0 = jl
    if tx_in < ty_in:
        i0 = _crossings_before(ty_in, bxf, sxf, gx0, dx, nx, tie_x)
    elif ty_in < tx_in:
        j0 = _crossings_before(tx_in, byf, syf, gy0, dy, ny, tie_y)
    i1 = ih
    j1 = jh
    if ty_out < tx_out:
        i1 = _crossings_before(ty_out, bxf, sxf, gx0, dx, nx, tie_x and not tie_y)
    elif tx_out < ty_out:
        j1 = _crossings_before(tx_out, byf, syf, gy0, dy, ny, tie_y and not tie_x)
    return i0, j0, i1, j1


@inline
def stretch_crossings(
    ts: F64,
    yo: int,
    ramp: F64,
    c0x: int,
    c0y: int,
    nx: int,
    ny: int,
    sx: int,
    sy: int,
    gx0: float,
    gy0: float,
    dx: float,
    dy: float,
    i0: int,
    j0: int,
    i1: int,
    j1: int,
) -> None:
    """The crossing parameters a non-empty stretch ``(i0, j0, i1, j1)`` of :func:`stretch`
    reads: x crossings ``i0 .. i1`` into ``ts[0 ..]`` (+inf after the ray's last), likewise y
    into ``ts[yo ..]``, so the stretch is walked from ``ts[0]`` / ``ts[yo]``. From index 0 / an
    unsigned index so the loops vectorize (with a signed index numba keeps its negative-index
    test, and they did not); the boundary of crossing ``i0`` is an integer, so ``bx + q sx``
    is exact and the divisions are the whole walk's."""
    sxf = float(sx)
    syf = float(sy)
    bx = float(c0x + 1 + i0 if sx > 0 else c0x - i0)
    m = min(i1, nx - 1) - i0 + 1
    for q in range(m):
        ts[q] = ((bx + ramp[q] * sxf) - gx0) / dx
    if i1 == nx:
        ts[nx - i0] = np.inf
    by = float(c0y + 1 + j0 if sy > 0 else c0y - j0)
    m = min(j1, ny - 1) - j0 + 1
    for q in range(m):
        ts[np.uint64(yo + q)] = ((by + ramp[q] * syf) - gy0) / dy
    if j1 == ny:
        ts[np.uint64(yo + ny - j0)] = np.inf


@inline
def walk_scratch(h: int, w: int) -> tuple[F64, F64]:
    """Room for a ray's crossing parameters, x at ``0 .. w`` and y from ``w + 1`` (one buffer:
    the walk keeps one base address in a register, not two), and ``ramp[i] = i``."""
    ts = np.empty(w + h + 2, np.float64)
    ramp = np.arange(max(w, h)).astype(np.float64)
    return ts, ramp


@inline
def _leaves_at(tx: float, ty: float, tie_x: bool) -> float:
    """The parameter where a ray leaves the walk's cell: the crossing of the step it takes next
    (``tx`` / ``ty``: the next x / y crossings)."""
    return tx if (tx < ty or (not ty < tx and tie_x)) else ty


@inline
def _visit(
    mode: int,
    cells: NDArray[np.int16],
    marks: NDArray[np.uint8],
    touched: NDArray[np.int32],
    m: int,
    idx: int,
    midx: int,
    lv: tuple[int, int, int, int, int, int],
    ok: bool,
) -> int:
    """One cell's update of a walk when ``ok`` (``mode``: :data:`FREE`, :data:`MARKS`,
    :data:`PAIR`; ``PAIR`` is always ``ok``); returns the new count of listed marks.

    Without a branch on the values: the loop it is inlined into keeps its arrays without a
    reference count a cell (a branch here cost one, five times the walk). ``touched[m]`` is
    written at every mark, kept only for a new one: ``touched`` has room for one more."""
    if mode == MARKS:
        u = np.uint64(midx)
        new = ok and marks[u] == 0
        marks[u] = 1 if new else marks[u]
        touched[np.uint64(m)] = midx
        m += 1 if new else 0
    elif mode == PAIR:
        u = np.uint64(2 * idx)
        v = u + np.uint64(1)
        cells[u] = np.int16(clamp(int(cells[u]) + lv[0], lv[1], lv[2]))
        cells[v] = np.int16(clamp(int(cells[v]) + lv[3], lv[4], lv[5]))
    else:
        u = np.uint64(idx)
        old = cells[u]
        new_level = np.int16(clamp(int(old) + lv[0], lv[1], lv[2]))
        cells[u] = new_level if ok else old
    return m


@functools.cache
def rays_of(mode: int, chord: bool) -> Callable[..., int]:
    """The rays of a scan walked, for one update (``mode``: :data:`FREE`, :data:`MARKS`,
    :data:`PAIR`; ``chord``: with a minimum chord), compiled; one function for each pair:
    ``rays(cells, marks, touched, ts, ramp, gx0, gy0, g1x, g1y, hit, lv, ends, h, w, r0, r1,
    box, min_chord)``, the rays from ``(gx0, gy0)`` to ``(g1x[k], g1y[k])`` in order over
    ``cells`` (a map of ``h`` rows of width ``w``, flat; two values a cell for :data:`PAIR`),
    their cells in rows ``r0 .. r1 - 1`` only (``0 <= r0``, ``r1 <= h``). Returns the count of
    cells listed in ``touched``.

    Each ray's stretch in the rows (all of it when it lies inside, else :func:`stretch`) is
    walked: every cell but a hit's end cell (``hit[k]``) updated as ``mode`` says, then a
    hit's end cell gets ``l_end`` (``MARKS``: its mark 2, listed when new). ``marks`` are the
    flat marks of the box ``box`` = ``(y0, y1, x0, x1)``, ``touched[:m]`` the cells marked
    (``MARKS``); ``lv`` the levels ``(free, lo, hi)`` of the map, then of the second map
    (``PAIR``), ``ends`` = ``(l_end, l_end of the second map)``; ``ts`` and ``ramp``:
    :func:`walk_scratch`'s room.

    ``chord``: only the cells a ray crosses over at least ``min_chord`` (grid units): the
    length is ``(t_out - t_in) * L``, the parameters where the ray leaves and entered the cell
    (0 at the start, 1 at the end) times its length ``L = sqrt(dx^2 + dy^2)``.

    ``mode`` and ``chord`` are constants of the closure: numba prunes the other updates'
    branches, so each function is the loop of its update alone. The loop is the function's
    own code, not an inlined helper: arrays passed to an inlined function are counted (a
    reference count in and out) at every call, here every ray, and numba copies an inlined
    function's IR at a cost that grows as its blocks times its variables."""

    @jit
    def rays(
        cells: NDArray[np.int16],
        marks: NDArray[np.uint8],
        touched: NDArray[np.int32],
        ts: F64,
        ramp: F64,
        gx0: float,
        gy0: float,
        g1x: F64,
        g1y: F64,
        hit: NDArray[np.bool_],
        lv: tuple[int, int, int, int, int, int],
        ends: tuple[int, int],
        h: int,
        w: int,
        r0: int,
        r1: int,
        box: NDArray[np.int64],
        min_chord: float,
    ) -> int:
        c0x = math.floor(gx0)
        c0y = math.floor(gy0)
        yo = w + 1  # the y crossings' offset in ts (walk_scratch)
        by0 = box[0]
        bx0 = box[2]
        bw = max(box[3] - bx0, 0)
        m = 0
        for k in range(g1x.shape[0]):
            ex = g1x[k]
            ey = g1y[k]
            hk = hit[k]
            c1x = math.floor(ex)
            c1y = math.floor(ey)
            nx = abs(c1x - c0x)
            ny = abs(c1y - c0y)
            sx = 1 if c1x > c0x else -1
            sy = 1 if c1y > c0y else -1
            dx = ex - gx0
            dy = ey - gy0
            tie_x = sx == sy or sx > 0
            tie_y = sx == sy or sx < 0
            # a hit's end cell in the rows first: the walk skips it (the stretch's last cell), so
            # the order is the same for every cell, and fewer values are live across the walk
            if hk and 0 <= c1x < w and r0 <= c1y < r1:
                if mode == MARKS:
                    u = np.uint64((c1y - by0) * bw + (c1x - bx0))
                    if marks[u] == 0:
                        touched[np.uint64(m)] = (c1y - by0) * bw + (c1x - bx0)
                        m += 1
                    marks[u] = 2
                elif mode == PAIR:
                    u = np.uint64(2 * (c1y * w + c1x))
                    v = u + np.uint64(1)
                    cells[u] = np.int16(clamp(int(cells[u]) + ends[0], lv[1], lv[2]))
                    cells[v] = np.int16(clamp(int(cells[v]) + ends[1], lv[4], lv[5]))
                else:
                    u = np.uint64(c1y * w + c1x)
                    cells[u] = np.int16(clamp(int(cells[u]) + ends[0], lv[1], lv[2]))
            rem = -1  # the stretch's steps (-1: the ray passes by)
            i0 = 0
            j0 = 0
            i1 = nx
            j1 = ny
            t_in = 0.0  # chord: where the ray entered the stretch's first cell
            if 0 <= c0x < w and 0 <= c1x < w and r0 <= c0y < r1 and r0 <= c1y < r1:
                # inside: all of it, its crossing parameters from the start cell's boundaries
                if nx > 0:
                    bxf = float(c0x + 1 if sx > 0 else c0x)
                    sxf = float(sx)
                    for q in range(nx):
                        ts[q] = ((bxf + ramp[q] * sxf) - gx0) / dx
                ts[nx] = np.inf
                if ny > 0:
                    byf = float(c0y + 1 if sy > 0 else c0y)
                    syf = float(sy)
                    for q in range(ny):
                        ts[np.uint64(yo + q)] = ((byf + ramp[q] * syf) - gy0) / dy
                ts[np.uint64(yo + ny)] = np.inf
                rem = nx + ny
            elif (
                max(c0y, c1y) >= r0
                and min(c0y, c1y) < r1
                and max(c0x, c1x) >= 0
                and min(c0x, c1x) < w
            ):
                # not all of it inside: the stretch that is, if any
                i0, j0, i1, j1 = stretch(
                    c0x, c0y, nx, ny, sx, sy, gx0, gy0, dx, dy, w, r0, r1, tie_x, tie_y
                )
                if i0 <= i1 and j0 <= j1:
                    stretch_crossings(
                        ts, yo, ramp, c0x, c0y, nx, ny, sx, sy, gx0, gy0, dx, dy, i0, j0, i1,
                        j1,
                    )  # fmt: skip
                    rem = (i1 - i0) + (j1 - j0)
                    if chord and i0 > 0:  # the largest of the crossings before it
                        bx = float(c0x + i0 if sx > 0 else c0x - i0 + 1)
                        t_in = (bx - gx0) / dx
                    if chord and j0 > 0:
                        by = float(c0y + j0 if sy > 0 else c0y - j0 + 1)
                        ty = (by - gy0) / dy
                        if i0 == 0 or ty > t_in:
                            t_in = ty
            if rem >= 0:
                # the walk: merge the two sorted lists of crossings, update each cell
                at_end = i1 == nx and j1 == ny  # before the loop: fewer values live across it
                visit_last = not (hk and at_end)  # the stretch's last cell, unless a hit's end
                length = math.sqrt(dx * dx + dy * dy) if chord else 0.0
                cx = c0x + sx * i0
                cy = c0y + sy * j0
                idx = cy * w + cx
                midx = (cy - by0) * bw + (cx - bx0)
                xstep = sx
                ystep = sy * w
                mystep = sy * bw
                i = 0
                j = yo
                tx = ts[0]
                ty = ts[np.uint64(yo)]
                ok = True
                while rem > 0:
                    if chord:
                        t_out = _leaves_at(tx, ty, tie_x)
                        ok = (t_out - t_in) * length >= min_chord
                        t_in = t_out
                    m = _visit(mode, cells, marks, touched, m, idx, midx, lv, ok)
                    if tx < ty:
                        idx += xstep
                        midx += xstep
                        i += 1
                        tx = ts[np.uint64(i)]
                        rem -= 1
                    elif ty < tx:
                        idx += ystep
                        midx += mystep
                        j += 1
                        ty = ts[np.uint64(j)]
                        rem -= 1
                    else:  # a tie: both when the signs agree, else x going right, y going left
                        if tie_x:
                            idx += xstep
                            midx += xstep
                            i += 1
                            tx = ts[np.uint64(i)]
                            rem -= 1
                        if tie_y:
                            idx += ystep
                            midx += mystep
                            j += 1
                            ty = ts[np.uint64(j)]
                            rem -= 1
                if visit_last:
                    if chord:
                        t_out = 1.0 if at_end else _leaves_at(tx, ty, tie_x)
                        ok = (t_out - t_in) * length >= min_chord
                    m = _visit(mode, cells, marks, touched, m, idx, midx, lv, ok)
        return m

    return rays  # type: ignore[no-any-return]


__all__ = [
    "FREE",
    "MARKS",
    "PAIR",
    "clamp",
    "rays_of",
    "scan_box",
    "stretch",
    "stretch_crossings",
    "walk_scratch",
]
