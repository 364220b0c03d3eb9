"""Compiled scan insertion (numba): the fast path of :meth:`OccupancyGrid.insert_scan`.

The semantics are defined in :mod:`youbot_logs.mapping.grid`; this module implements them and
:mod:`youbot_logs.mapping.reference` implements them again, independently and slowly, and the
tests require both to agree cell for cell. Both work in *grid units*: ``g = ((gps - origin) +
size_m / 2) * cells_per_m`` (the formula of :meth:`GridSpec.gps_to_cell`), so the cell of a point
is ``floor(g)``.

Numba notes: every function is compiled lazily with ``cache=True`` and always called with the
same argument types (C-contiguous float64 / int16 arrays, Python float / int / bool scalars), so
there is exactly one specialization, compiled once per machine and then loaded from the cache.
No ``fastmath``: the float operations run in IEEE order, exactly as in the pure-Python reference.
The trigonometry is :func:`youbot_logs.pmath.sincos` (its own functions, compiled through
:mod:`youbot_logs._pmath_nb`, in a branch-free arrangement that vectorizes), not libm, so the
endpoints are the same bits on every CPU. Vectorized loops compute each value with the same
operations as the scalar ones (add, multiply, divide, floor: correctly rounded, no FMA), so they
change the speed, never a bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from youbot_logs import _pmath_nb  # noqa: F401  (registers pmath's kernels with numba)
from youbot_logs import pmath as _pm

F64 = NDArray[np.float64]

_INV_PIO2 = _pm._INV_PIO2
_TRIG_LIMIT = _pm._TRIG_LIMIT
_NAN = _pm._NAN


def _sincos_bf_impl(th: float) -> tuple[float, float]:
    """:func:`youbot_logs.pmath.sincos` of ``th`` written without branches, so that a loop
    calling it (inlined) vectorizes: the same operations on the same values (the argument
    reduction and the polynomials are the very functions ``sincos`` calls; ``k`` is kept as the
    float ``floor(...)``, which is exactly ``float(k)``, and ``k & 3`` is ``k - 4 floor(k / 4)``),
    then the quadrant picks and negates ``s`` or ``c`` (exact), and ``NaN`` for ``|θ| ≥ 1e15``
    as ``sincos`` returns it."""
    ok = abs(th) < _TRIG_LIMIT
    th = th if ok else 0.0
    kf = np.floor(th * _INV_PIO2 + 0.5)
    rr = _pm._reduce_pio2(th, kf)
    s = _pm._ksin(rr)
    c = _pm._kcos(rr)
    q = kf - 4.0 * np.floor(kf * 0.25)
    sn = s if q == 0.0 else (c if q == 1.0 else (-s if q == 2.0 else -c))
    cs = c if q == 0.0 else (-s if q == 1.0 else (-c if q == 2.0 else s))
    return (sn if ok else _NAN), (cs if ok else _NAN)


_sincos_bf: Callable[..., tuple[float, float]] = numba.njit(
    cache=True, nogil=True, inline="always"
)(_sincos_bf_impl)


def _endpoints_into(
    x: float,
    y: float,
    yaw: float,
    ox: float,
    oy: float,
    half: float,
    cpm: float,
    ranges: F64,
    angles: F64,
    max_range: float,
    hit_offset: float,
    g1x: F64,
    g1y: F64,
    hit: NDArray[np.bool_],
) -> None:
    """The loop of :func:`scan_endpoints` over contiguous (already strided) rays.

    The sine and cosine are :func:`_sincos_bf`'s (``sincos`` without branches, inlined, so
    that the loop vectorizes).
    """
    for j in range(ranges.shape[0]):
        r = ranges[j]
        h = r <= max_range
        r = r + hit_offset if h else max_range
        th = yaw + angles[j]
        sn, cs = _sincos_bf(th)
        ex = x + r * cs
        ey = y + r * sn
        g1x[j] = ((ex - ox) + half) * cpm
        g1y[j] = ((ey - oy) + half) * cpm
        hit[j] = h


def _scan_endpoints_py(
    x: float,
    y: float,
    yaw: float,
    ox: float,
    oy: float,
    half: float,
    cpm: float,
    ranges: F64,
    angles: F64,
    max_range: float,
    stride: int,
    hit_offset: float,
) -> tuple[F64, F64, NDArray[np.bool_]]:
    """Grid-unit endpoints and hit flags of rays ``0, stride, 2*stride, ...``.

    A ray hits iff its range is ``<= max_range`` (``+inf`` and longer ranges are "no return" and
    end at ``max_range``). Endpoint in GPS: ``x + r * cos(yaw + angle)``, then grid units, where
    a hit's ``r`` is its range plus ``hit_offset`` (``r + 0.0`` is ``r``: the seed's endpoints).
    The sine and cosine are :func:`youbot_logs.pmath.sincos`'s, bit for bit.
    """
    n = ranges.shape[0]
    m = (n + stride - 1) // stride
    g1x = np.empty(m, np.float64)
    g1y = np.empty(m, np.float64)
    hit = np.empty(m, np.bool_)
    if stride == 1:
        _endpoints(
            x, y, yaw, ox, oy, half, cpm, ranges, angles, max_range, hit_offset, g1x, g1y, hit
        )
    else:
        rs = np.empty(m, np.float64)
        an = np.empty(m, np.float64)
        for j in range(m):
            rs[j] = ranges[j * stride]
            an[j] = angles[j * stride]
        _endpoints(x, y, yaw, ox, oy, half, cpm, rs, an, max_range, hit_offset, g1x, g1y, hit)
    return g1x, g1y, hit


_jit: Callable[..., Any] = numba.njit(cache=True, nogil=True)
_endpoints = _jit(_endpoints_into)


def _add_impl(logodds: NDArray[np.int16], iy: int, ix: int, delta: int, lo: int, hi: int) -> None:
    """``logodds[iy, ix] += delta``, then clamp to ``[lo, hi]``."""
    v = int(logodds[iy, ix]) + delta
    if v < lo:
        v = lo
    elif v > hi:
        v = hi
    logodds[iy, ix] = np.int16(v)


_add = _jit(_add_impl)


def _walk_free_impl(
    flat: NDArray[np.int16],
    idx: int,
    xstep: int,
    ystep: int,
    txs: F64,
    tys: F64,
    rem: int,
    tie_x: bool,
    tie_y: bool,
    hk: bool,
    l_free: int,
    lo: int,
    hi: int,
) -> None:
    """The in-map walk of one ray, per ray: ``l_free`` into every cell (flat index ``idx``,
    ``+ xstep`` per x step, ``+ ystep`` per y step) but a hit's last one, clamped to ``[lo,
    hi]`` (``min(max(...))`` is the clamp of :func:`_add` only when ``lo <= hi``: the caller
    checks). ``txs`` / ``tys``: the x / y crossing parameters in order, +inf after the last;
    ``rem`` steps in all; ``tie_x`` / ``tie_y``: which steps a tie takes."""
    i = 0
    j = 0
    tx = txs[0]
    ty = tys[0]
    while rem > 0:
        u = np.uint64(idx)
        flat[u] = np.int16(min(max(int(flat[u]) + l_free, lo), hi))  # the clamp, as lo <= hi
        if tx < ty:
            idx += xstep
            i += 1
            tx = txs[np.uint64(i)]
            rem -= 1
        elif ty < tx:
            idx += ystep
            j += 1
            ty = tys[np.uint64(j)]
            rem -= 1
        else:  # a tie: both when the signs agree, else x going right, y going left
            if tie_x:
                idx += xstep
                i += 1
                tx = txs[np.uint64(i)]
                rem -= 1
            if tie_y:
                idx += ystep
                j += 1
                ty = tys[np.uint64(j)]
                rem -= 1
    if not hk:
        u = np.uint64(idx)
        flat[u] = np.int16(min(max(int(flat[u]) + l_free, lo), hi))


def _walk_marks_impl(
    mflat: NDArray[np.uint8],
    touched: NDArray[np.int32],
    m: int,
    idx: int,
    xstep: int,
    ystep: int,
    txs: F64,
    tys: F64,
    rem: int,
    tie_x: bool,
    tie_y: bool,
    hk: bool,
) -> int:
    """:func:`_walk_free_impl` for ``per_cell``: mark the cells (flat indices into the box)
    instead, list the newly marked ones in ``touched[m:]``; returns the new ``m``."""
    i = 0
    j = 0
    tx = txs[0]
    ty = tys[0]
    while True:
        if rem == 0 and hk:
            break
        u = np.uint64(idx)
        if mflat[u] == 0:
            mflat[u] = 1
            touched[np.uint64(m)] = idx
            m += 1
        if rem == 0:
            break
        if tx < ty:
            idx += xstep
            i += 1
            tx = txs[np.uint64(i)]
            rem -= 1
        elif ty < tx:
            idx += ystep
            j += 1
            ty = tys[np.uint64(j)]
            rem -= 1
        else:
            if tie_x:
                idx += xstep
                i += 1
                tx = txs[np.uint64(i)]
                rem -= 1
            if tie_y:
                idx += ystep
                j += 1
                ty = tys[np.uint64(j)]
                rem -= 1
    return m


def _walk_chord_impl(
    flat: NDArray[np.int16],
    mflat: NDArray[np.uint8],
    touched: NDArray[np.int32],
    m: int,
    per_cell: bool,
    idx: int,
    midx: int,
    xstep: int,
    ystep: int,
    mystep: int,
    txs: F64,
    tys: F64,
    rem: int,
    tie_x: bool,
    tie_y: bool,
    hk: bool,
    l_free: int,
    lo: int,
    hi: int,
    length: float,
    min_chord: float,
) -> int:
    """The in-map walk of one ray with ``min_chord > 0``: the cells it crosses over at least
    ``min_chord`` get :func:`_walk_free_impl`'s update (``per_cell``: :func:`_walk_marks_impl`'s
    mark, ``midx`` the flat index in the box, ``+ mystep`` per y step); the chord test is the
    general walk's, on the same crossing parameters. Returns the new ``m``."""
    i = 0
    j = 0
    tx = txs[0]
    ty = tys[0]
    t_in = 0.0
    while True:
        last = rem == 0
        if last and hk:
            break
        step_x = False
        step_y = False
        if not last:
            if tx < ty:
                step_x = True
            elif ty < tx:
                step_y = True
            else:
                step_x = tie_x
                step_y = tie_y
        t_out = 1.0 if last else (tx if step_x else ty)
        if (t_out - t_in) * length >= min_chord:
            if per_cell:
                u = np.uint64(midx)
                if mflat[u] == 0:
                    mflat[u] = 1
                    touched[np.uint64(m)] = midx
                    m += 1
            else:
                u = np.uint64(idx)
                flat[u] = np.int16(min(max(int(flat[u]) + l_free, lo), hi))
        t_in = t_out
        if last:
            break
        if step_x:
            idx += xstep
            midx += xstep
            i += 1
            tx = txs[np.uint64(i)]
            rem -= 1
        if step_y:
            idx += ystep
            midx += mystep
            j += 1
            ty = tys[np.uint64(j)]
            rem -= 1
    return m


# inlined at numba's level: a call per ray would pass ~40 words of arguments
_walk_free: Callable[..., None] = numba.njit(cache=True, nogil=True, inline="always")(
    _walk_free_impl
)
_walk_marks: Callable[..., int] = numba.njit(cache=True, nogil=True, inline="always")(
    _walk_marks_impl
)
_walk_chord: Callable[..., int] = numba.njit(cache=True, nogil=True, inline="always")(
    _walk_chord_impl
)


def _scan_box_impl(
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


_scan_box: Callable[..., None] = numba.njit(cache=True, nogil=True, inline="always")(_scan_box_impl)


def _crossings_before_impl(
    t: float, b: float, s: float, g0: float, d: float, n: int, tie: bool
) -> int:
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


_crossings_before: Callable[..., int] = numba.njit(cache=True, nogil=True, inline="always")(
    _crossings_before_impl
)


def _stretch_impl(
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


_stretch: Callable[..., tuple[int, int, int, int]] = numba.njit(
    cache=True, nogil=True, inline="always"
)(_stretch_impl)


def _stretch_crossings_impl(
    txs: F64,
    tys: F64,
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
    """The crossing parameters a non-empty stretch ``(i0, j0, i1, j1)`` of :func:`_stretch`
    reads: x crossings ``i0 .. i1`` into ``txs[0 ..]`` (+inf after the ray's last), likewise y
    into ``tys``, so the stretch is walked from ``txs[0]`` / ``tys[0]``. From index 0 so the
    loops vectorize (from a non-zero start numba kept its negative-index test and did not); the
    boundary of crossing ``i0`` is an integer, so ``bx + q sx`` is exact and the divisions are
    the whole walk's."""
    sxf = float(sx)
    syf = float(sy)
    bx = float(c0x + 1 + i0 if sx > 0 else c0x - i0)
    m = min(i1, nx - 1) - i0 + 1
    for q in range(m):
        txs[q] = ((bx + ramp[q] * sxf) - gx0) / dx
    if i1 == nx:
        txs[nx - i0] = np.inf
    by = float(c0y + 1 + j0 if sy > 0 else c0y - j0)
    m = min(j1, ny - 1) - j0 + 1
    for q in range(m):
        tys[q] = ((by + ramp[q] * syf) - gy0) / dy
    if j1 == ny:
        tys[ny - j0] = np.inf


_stretch_crossings: Callable[..., None] = numba.njit(cache=True, nogil=True, inline="always")(
    _stretch_crossings_impl
)


def _insert_rays_py(
    logodds: NDArray[np.int16],
    gx0: float,
    gy0: float,
    g1x: F64,
    g1y: F64,
    hit: NDArray[np.bool_],
    l_free: int,
    l_end: int,
    l_occ: int,
    lo: int,
    hi: int,
    per_cell: bool,
    min_chord: float,
    box: NDArray[np.int64],
) -> None:
    """Integrate rays from ``(gx0, gy0)`` to ``(g1x[k], g1y[k])`` into ``logodds`` in place.

    ``box`` (4 int64) receives ``(y0, y1, x0, x1)``: half-open cell ranges, clipped to the map,
    holding every cell a ray can touch (the box of the start and end cells: a walk never
    leaves it); all 0 without rays. ``per_cell`` marks cells in an array of that box only, so
    its cost follows the scan's extent, not the map's size.

    ``min_chord > 0`` (grid units): a cell the ray crosses over a shorter length than that (it
    clips a corner of the cell) gets no free update from it. The length is ``(t_out - t_in) *
    L``, the ray's parameters where it leaves and entered the cell (0 at the start, 1 at the
    end, else the crossing parameters below) times its length ``L = sqrt(dx^2 + dy^2)``.

    Walk (Amanatides–Woo, exact): from the start cell, step to the neighbour whose boundary the
    segment crosses first; the crossing parameter of the vertical line ``X`` is
    ``(X - gx0) / (g1x - gx0)`` (likewise for y), recomputed from scratch at every step. Exactly
    ``|c1x - c0x|`` x-steps and ``|c1y - c0y|`` y-steps are taken, so the walk always ends in the
    endpoint cell. A tie (the segment passes through a cell corner) goes to the cell that owns the
    corner point under the floor convention: equal step signs -> one diagonal step; ``+x/-y`` ->
    x first; ``-x/+y`` -> y first.

    Three ways to walk it, the same cells with the same values in the same order: a ray inside
    the map walks its crossing parameters computed first, without bounds tests; with
    ``lo <= hi``, ``per_ray`` and no minimum chord (the default, and what a foreign bag's remap
    runs, where many rays start outside the map) any other ray walks only its stretch inside the
    map (:func:`_stretch`); the rest take the general walk, a division and a bounds test per
    step, over the cells outside the map too.
    """
    h, w = logodds.shape
    n = g1x.shape[0]
    c0x = math.floor(gx0)
    c0y = math.floor(gy0)
    _scan_box(gx0, gy0, g1x, g1y, h, w, box)
    by0 = box[0]
    bx0 = box[2]
    bh = max(box[1] - by0, 0)
    bw = max(box[3] - bx0, 0)
    if per_cell:
        mark = np.zeros((bh, bw), np.uint8)
        touched = np.empty(bh * bw, np.int32)
    else:
        mark = np.zeros((1, 1), np.uint8)
        touched = np.empty(1, np.int32)
    m = 0
    # The in-map fast path: the crossing parameters of one ray (+inf after the last one), the
    # map and the marks as flat arrays, ``ramp[i] = i``.
    txs = np.empty(w + 1, np.float64)
    tys = np.empty(h + 1, np.float64)
    ramp = np.arange(max(w, h)).astype(np.float64)
    flat = logodds.reshape(h * w)
    mflat = mark.reshape(mark.size)
    fast = lo <= hi  # the fast walks clamp with min(max(...)) (_walk_free_impl)
    clip = fast and not per_cell and min_chord == 0.0  # rays not inside the map: _stretch
    for k in range(n):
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
        bx = c0x + 1 if sx > 0 else c0x
        by = c0y + 1 if sy > 0 else c0y
        cx = c0x
        cy = c0y
        if fast and 0 <= c0x < w and 0 <= c1x < w and 0 <= c0y < h and 0 <= c1y < h:
            # The ray lies inside the map: no bounds tests. All its crossing parameters first:
            # the same divisions ``(X - gx0) / dx`` (``X`` an integer, so ``bx + i * sx`` is
            # exact in floats too), independent of each other, so they vectorize; then the walk
            # merges the two sorted lists, the same comparisons in the same order (an exhausted
            # axis reads +inf, where the general walk tests nx, ny), and with min_chord > 0 the
            # same chord tests on the same parameters.
            if nx > 0:
                bxf = float(bx)
                sxf = float(sx)
                for i in range(nx):
                    txs[i] = ((bxf + ramp[i] * sxf) - gx0) / dx
            txs[nx] = np.inf
            if ny > 0:
                byf = float(by)
                syf = float(sy)
                for i in range(ny):
                    tys[i] = ((byf + ramp[i] * syf) - gy0) / dy
            tys[ny] = np.inf
            tie_x = sx == sy or sx > 0
            tie_y = sx == sy or sx < 0
            if min_chord > 0.0:
                m = _walk_chord(
                    flat,
                    mflat,
                    touched,
                    m,
                    per_cell,
                    cy * w + cx,
                    (cy - by0) * bw + (cx - bx0),
                    sx,
                    sy * w,
                    sy * bw,
                    txs,
                    tys,
                    nx + ny,
                    tie_x,
                    tie_y,
                    hk,
                    l_free,
                    lo,
                    hi,
                    math.sqrt(dx * dx + dy * dy),
                    min_chord,
                )
            elif per_cell:
                m = _walk_marks(
                    mflat,
                    touched,
                    m,
                    (cy - by0) * bw + (cx - bx0),
                    sx,
                    sy * bw,
                    txs,
                    tys,
                    nx + ny,
                    tie_x,
                    tie_y,
                    hk,
                )
            else:
                _walk_free(
                    flat,
                    cy * w + cx,
                    sx,
                    sy * w,
                    txs,
                    tys,
                    nx + ny,
                    tie_x,
                    tie_y,
                    hk,
                    l_free,
                    lo,
                    hi,
                )
            cx = c1x
            cy = c1y
        elif clip:
            # The ray starts and/or ends outside the map: its cells in the map are one stretch
            # of its walk (:func:`_stretch`, the pair kernel's), walked as above from its first
            # cell with only its crossing parameters computed; the cells outside are the ones
            # the general walk skips, and none is stepped over (a far ray costs a few tests).
            if (
                max(c0x, c1x) >= 0
                and min(c0x, c1x) < w
                and max(c0y, c1y) >= 0
                and min(c0y, c1y) < h
            ):
                tie_x = sx == sy or sx > 0
                tie_y = sx == sy or sx < 0
                i0, j0, i1, j1 = _stretch(
                    c0x, c0y, nx, ny, sx, sy, gx0, gy0, dx, dy, w, 0, h, tie_x, tie_y
                )
                if i0 <= i1 and j0 <= j1:
                    _stretch_crossings(
                        txs, tys, ramp, c0x, c0y, nx, ny, sx, sy, gx0, gy0, dx, dy, i0, j0, i1, j1
                    )
                    _walk_free(
                        flat,
                        (c0y + sy * j0) * w + (c0x + sx * i0),
                        sx,
                        sy * w,
                        txs,
                        tys,
                        (i1 - i0) + (j1 - j0),
                        tie_x,
                        tie_y,
                        hk and i1 == nx and j1 == ny,
                        l_free,
                        lo,
                        hi,
                    )
            cx = c1x
            cy = c1y
        else:
            tx = (bx - gx0) / dx if nx > 0 else 0.0
            ty = (by - gy0) / dy if ny > 0 else 0.0
            length = math.sqrt(dx * dx + dy * dy) if min_chord > 0.0 else 0.0
            t_in = 0.0
            while True:
                last = nx == 0 and ny == 0
                if last and hk:
                    break
                step_x = False
                step_y = False
                if not last:
                    if nx > 0 and (ny == 0 or tx < ty):
                        step_x = True
                    elif ny > 0 and (nx == 0 or ty < tx):
                        step_y = True
                    elif sx == sy:
                        step_x = True
                        step_y = True
                    elif sx > 0:
                        step_x = True
                    else:
                        step_y = True
                crossed = True
                if min_chord > 0.0:
                    t_out = 1.0 if last else (tx if step_x else ty)
                    crossed = (t_out - t_in) * length >= min_chord
                    t_in = t_out
                if crossed and 0 <= cx < w and 0 <= cy < h:
                    if per_cell:
                        if mark[cy - by0, cx - bx0] == 0:
                            mark[cy - by0, cx - bx0] = 1
                            touched[m] = (cy - by0) * bw + (cx - bx0)
                            m += 1
                    else:
                        _add(logodds, cy, cx, l_free, lo, hi)
                if last:
                    break
                if step_x:
                    cx += sx
                    nx -= 1
                    bx += sx
                    if nx > 0:
                        tx = (bx - gx0) / dx
                if step_y:
                    cy += sy
                    ny -= 1
                    by += sy
                    if ny > 0:
                        ty = (by - gy0) / dy
        if hk and 0 <= cx < w and 0 <= cy < h:
            if per_cell:
                if mark[cy - by0, cx - bx0] == 0:
                    touched[m] = (cy - by0) * bw + (cx - bx0)
                    m += 1
                mark[cy - by0, cx - bx0] = 2
            else:
                u = np.uint64(cy * w + cx)
                v = int(flat[u]) + l_end
                if v < lo:
                    v = lo
                elif v > hi:
                    v = hi
                flat[u] = np.int16(v)
    if per_cell:
        for j in range(m):
            idx = touched[j]
            my = idx // bw
            mx = idx - my * bw
            iy = by0 + my
            ix = bx0 + mx
            if mark[my, mx] == 2:
                _add(logodds, iy, ix, l_end, lo, hi)
                _add(logodds, iy, ix, l_occ, lo, hi)
            else:
                _add(logodds, iy, ix, l_free, lo, hi)
    else:
        for k in range(n):
            if hit[k]:
                cx = math.floor(g1x[k])
                cy = math.floor(g1y[k])
                if 0 <= cx < w and 0 <= cy < h:
                    u = np.uint64(cy * w + cx)
                    v = int(flat[u]) + l_occ
                    if v < lo:
                        v = lo
                    elif v > hi:
                        v = hi
                    flat[u] = np.int16(v)


def _traversable_window_py(
    logodds: NDArray[np.int16],
    out: NDArray[np.bool_],
    r: int,
    unknown_is_free: bool,
    y0: int,
    y1: int,
    x0: int,
    x1: int,
) -> None:
    """``out[y, x]`` for the window: the cell does not block and no blocking cell lies within
    the disk ``dx^2 + dy^2 <= r^2`` (cells off the map do not block). A cell blocks when its
    level is ``> 0`` (``>= 0`` unless ``unknown_is_free``). Blocking counts per row of the window
    grown by ``r``, as prefix sums, answer each disk row in constant time."""
    h, w = logodds.shape
    by0 = max(y0 - r, 0)
    by1 = min(y1 + r, h)
    bx0 = max(x0 - r, 0)
    bx1 = min(x1 + r, w)
    nw = bx1 - bx0
    pre = np.zeros((by1 - by0, nw + 1), dtype=np.int32)
    for yy in range(by0, by1):
        acc = 0
        for xx in range(bx0, bx1):
            v = logodds[yy, xx]
            if v > 0 or (v == 0 and not unknown_is_free):
                acc += 1
            pre[yy - by0, xx - bx0 + 1] = acc
    half = np.zeros(2 * r + 1, dtype=np.int64)
    for dy in range(-r, r + 1):
        k = 0
        while (k + 1) * (k + 1) + dy * dy <= r * r:
            k += 1
        half[dy + r] = k
    for y in range(y0, y1):
        for x in range(x0, x1):
            v = logodds[y, x]
            if v > 0 or (v == 0 and not unknown_is_free):
                out[y, x] = False
                continue
            ok = True
            for dy in range(-r, r + 1):
                yy = y + dy
                if yy < by0 or yy >= by1:
                    continue
                k = half[dy + r]
                a = max(x - k, bx0) - bx0
                b = min(x + k + 1, bx1) - bx0
                if pre[yy - by0, b] - pre[yy - by0, a] > 0:
                    ok = False
                    break
            out[y, x] = ok


def _fill_region_py(free: NDArray[np.bool_], iy: int, ix: int) -> NDArray[np.bool_]:
    """The cells of ``free`` 4-connected to ``(iy, ix)`` through free cells (all False when
    that cell is not free): a depth-first fill with an explicit stack of flat indices."""
    h, w = free.shape
    out = np.zeros((h, w), np.bool_)
    if not free[iy, ix]:
        return out
    stack = np.empty(h * w, np.int64)
    stack[0] = iy * w + ix
    out[iy, ix] = True
    n = 1
    while n > 0:
        n -= 1
        idx = stack[n]
        y = idx // w
        x = idx - y * w
        if x > 0 and free[y, x - 1] and not out[y, x - 1]:
            out[y, x - 1] = True
            stack[n] = idx - 1
            n += 1
        if x + 1 < w and free[y, x + 1] and not out[y, x + 1]:
            out[y, x + 1] = True
            stack[n] = idx + 1
            n += 1
        if y > 0 and free[y - 1, x] and not out[y - 1, x]:
            out[y - 1, x] = True
            stack[n] = idx - w
            n += 1
        if y + 1 < h and free[y + 1, x] and not out[y + 1, x]:
            out[y + 1, x] = True
            stack[n] = idx + w
            n += 1
    return out


scan_endpoints: Callable[..., tuple[F64, F64, NDArray[np.bool_]]] = _jit(_scan_endpoints_py)
fill_region: Callable[..., NDArray[np.bool_]] = _jit(_fill_region_py)
traversable_window: Callable[..., None] = _jit(_traversable_window_py)
insert_rays: Callable[..., None] = _jit(_insert_rays_py)


def _scan_code_impl(ranges: F64, angles: F64) -> int:
    """0, or ``k + 1`` when ray ``k`` is the first NaN range, ``n + k + 1`` when it is the first
    negative one (no NaN), ``2 n + 1`` for a non-finite angle (``n`` rays)."""
    n: int = ranges.shape[0]
    bad = False
    for k in range(n):  # one pass without branches (it vectorizes) finds any problem
        r = ranges[k]
        bad |= (r != r) | (r < 0.0) | (abs(angles[k]) == math.inf) | (angles[k] != angles[k])
    if bad:
        for k in range(n):
            if ranges[k] != ranges[k]:
                return k + 1
        for k in range(n):
            if ranges[k] < 0.0:
                return n + k + 1
        for k in range(n):
            if not math.isfinite(angles[k]):
                return 2 * n + 1
    return 0


_scan_code: Callable[..., int] = numba.njit(cache=True, nogil=True, inline="always")(
    _scan_code_impl
)


def _insert_scan_py(
    logodds: NDArray[np.int16],
    x: float,
    y: float,
    yaw: float,
    ox: float,
    oy: float,
    half: float,
    cpm: float,
    ranges: F64,
    angles: F64,
    max_range: float,
    stride: int,
    hit_offset: float,
    l_free: int,
    l_end: int,
    l_occ: int,
    lo: int,
    hi: int,
    per_cell: bool,
    min_chord: float,
    box: NDArray[np.int64],
) -> int:
    """One scan in one call: check the ranges and angles, :func:`scan_endpoints`, then
    :func:`insert_rays` from the laser cell ``((x - ox) + half) * cpm`` (likewise y).

    Returns 0, or (nothing inserted) ``k + 1`` when ray ``k`` is the first NaN range,
    ``n + k + 1`` when it is the first negative one (no NaN), ``2 n + 1`` for a non-finite
    angle (``n`` rays)."""
    code = _scan_code(ranges, angles)
    if code != 0:
        return code
    g1x, g1y, hit = scan_endpoints(
        x, y, yaw, ox, oy, half, cpm, ranges, angles, max_range, stride, hit_offset
    )
    insert_rays(
        logodds,
        ((x - ox) + half) * cpm,
        ((y - oy) + half) * cpm,
        g1x,
        g1y,
        hit,
        l_free,
        l_end,
        l_occ,
        lo,
        hi,
        per_cell,
        min_chord,
        box,
    )
    return 0


insert_scan: Callable[..., int] = _jit(_insert_scan_py)


# Many scans in one call. It lives in this module on purpose: numba's cache of a function is
# keyed to its own source file only, so a batch kernel in another module would keep running a
# stale copy of insert_scan after this file changes.
def _insert_batch_py(
    logodds: NDArray[np.int16],
    poses: F64,
    ranges: F64,
    r_off: NDArray[np.int64],
    angles: F64,
    a_off: NDArray[np.int64],
    max_ranges: F64,
    n: int,
    ox: float,
    oy: float,
    half: float,
    cpm: float,
    stride: int,
    hit_offset: float,
    l_free: int,
    l_end: int,
    l_occ: int,
    lo: int,
    hi: int,
    per_cell: bool,
    min_chord: float,
    snap_at: NDArray[np.int64],
    snaps: NDArray[np.int16],
    boxes: NDArray[np.int64],
    status: NDArray[np.int64],
) -> None:
    """Insert scans ``0 .. n-1`` into ``logodds`` in place: scan ``i`` at the laser pose
    ``poses[i]`` = ``(x, y, yaw)``, its ``m = r_off[i + 1] - r_off[i]`` ranges
    ``ranges[r_off[i]:r_off[i + 1]]`` along ``angles[a_off[i]:a_off[i] + m]``, its range limit
    ``max_ranges[i]``; ``boxes[i]`` receives scan
    ``i``'s box (see :func:`_kernel.insert_rays`). ``snaps[s]`` receives a copy of the grid as it
    is after the first ``snap_at[s]`` scans (``snap_at`` non-decreasing, in ``0 .. n``).

    ``status`` (2 int64) receives ``(i, code)``: the first scan ``i`` whose values are refused,
    with :func:`_kernel.insert_scan`'s code (nothing of it is inserted, no later scan is
    tried and no later copy taken), else ``(n, 0)``."""
    k = snap_at.shape[0]
    s = 0
    for i in range(n):
        while s < k and snap_at[s] == i:
            snaps[s, :, :] = logodds
            s += 1
        r0 = r_off[i]
        m = r_off[i + 1] - r0
        a0 = a_off[i]
        code = insert_scan(
            logodds,
            poses[i, 0],
            poses[i, 1],
            poses[i, 2],
            ox,
            oy,
            half,
            cpm,
            ranges[r0 : r0 + m],
            angles[a0 : a0 + m],
            max_ranges[i],
            stride,
            hit_offset,
            l_free,
            l_end,
            l_occ,
            lo,
            hi,
            per_cell,
            min_chord,
            boxes[i],
        )
        if code != 0:
            status[0] = i
            status[1] = code
            return
    while s < k:
        snaps[s, :, :] = logodds
        s += 1
    status[0] = n
    status[1] = 0


insert_batch: Callable[..., None] = _jit(_insert_batch_py)


# -- two maps of one geometry in one walk, split in row bands over threads ----------------------
#
# A vs B on one bag (:class:`youbot_logs.mapping.pair.PairBatch`): two configurations that differ
# only in their levels walk the same cells, so one walk updates both, their levels interleaved
# cell by cell (``pair[y, x, 0]`` is A's, ``pair[y, x, 1]`` B's: one cache line serves both).
# The walk of a scan is split in row bands ``[r0, r1)``, one per thread: every cell lies in one
# band and its updates keep their order, so the maps end exactly as
# :func:`insert_batch` leaves them, one configuration at a time (tested).


def _walk_free2_impl(
    pair: NDArray[np.int16],
    idx: int,
    xstep: int,
    ystep: int,
    txs: F64,
    tys: F64,
    rem: int,
    tie_x: bool,
    tie_y: bool,
    hk: bool,
    fa: int,
    loa: int,
    hia: int,
    fb: int,
    lob: int,
    hib: int,
) -> None:
    """:func:`_walk_free_impl` into both levels of ``pair`` (flat, two values a cell: cell
    ``idx``'s are ``pair[2 idx]`` and ``pair[2 idx + 1]``); the same steps in the same order."""
    i = 0
    j = 0
    tx = txs[0]
    ty = tys[0]
    while rem > 0:
        u = np.uint64(2 * idx)
        pair[u] = np.int16(min(max(int(pair[u]) + fa, loa), hia))
        pair[u + np.uint64(1)] = np.int16(min(max(int(pair[u + np.uint64(1)]) + fb, lob), hib))
        if tx < ty:
            idx += xstep
            i += 1
            tx = txs[np.uint64(i)]
            rem -= 1
        elif ty < tx:
            idx += ystep
            j += 1
            ty = tys[np.uint64(j)]
            rem -= 1
        else:
            if tie_x:
                idx += xstep
                i += 1
                tx = txs[np.uint64(i)]
                rem -= 1
            if tie_y:
                idx += ystep
                j += 1
                ty = tys[np.uint64(j)]
                rem -= 1
    if not hk:
        u = np.uint64(2 * idx)
        pair[u] = np.int16(min(max(int(pair[u]) + fa, loa), hia))
        pair[u + np.uint64(1)] = np.int16(min(max(int(pair[u + np.uint64(1)]) + fb, lob), hib))


_walk_free2: Callable[..., None] = numba.njit(cache=True, nogil=True, inline="always")(
    _walk_free2_impl
)


def _add2_impl(pair: NDArray[np.int16], u: int, da: int, la: Any, db: int, lb: Any) -> None:
    """``_add`` of ``da`` / ``db`` into cell ``u``'s two levels (``la`` / ``lb``: the levels,
    ``[free, end, occ, lo, hi]``)."""
    v = np.uint64(2 * u)
    a = int(pair[v]) + da
    if a < la[3]:
        a = la[3]
    elif a > la[4]:
        a = la[4]
    pair[v] = np.int16(a)
    b = int(pair[v + np.uint64(1)]) + db
    if b < lb[3]:
        b = lb[3]
    elif b > lb[4]:
        b = lb[4]
    pair[v + np.uint64(1)] = np.int16(b)


_add2: Callable[..., None] = numba.njit(cache=True, nogil=True, inline="always")(_add2_impl)


def _pair_ray_impl(
    pair: NDArray[np.int16],
    h: int,
    w: int,
    gx0: float,
    gy0: float,
    ex: float,
    ey: float,
    hk: bool,
    b0: int,
    b1: int,
    txs: F64,
    tys: F64,
    ramp: F64,
    la: NDArray[np.int64],
    lb: NDArray[np.int64],
) -> None:
    """One ray of :func:`insert_rays` (``per_ray``, ``min_chord = 0``, ``lo <= hi``) into both
    levels of ``pair`` (flat, ``h x w`` cells of two values), only its cells in the map's
    columns and in rows ``b0 .. b1 - 1``: the free walk and, for a hit, ``l_end`` at its end cell.

    Its cells in the map's columns and the band's rows are one stretch of its walk
    (:func:`_stretch`, whether the ray starts or ends inside the map or not); only the stretch's
    crossing parameters are computed (:func:`_stretch_crossings`), the same divisions as the
    whole walk's, and the stretch is walked by :func:`_walk_free_impl`'s steps: every cell gets
    the updates the whole walk gives it, and no step is taken outside the map (a ray far from it
    costs a few tests, not a walk)."""
    c0x = math.floor(gx0)
    c0y = math.floor(gy0)
    c1x = math.floor(ex)
    c1y = math.floor(ey)
    r0 = max(b0, 0)
    r1 = min(b1, h)
    if max(c0y, c1y) < r0 or min(c0y, c1y) >= r1 or max(c0x, c1x) < 0 or min(c0x, c1x) >= w:
        return
    nx = abs(c1x - c0x)
    ny = abs(c1y - c0y)
    sx = 1 if c1x > c0x else -1
    sy = 1 if c1y > c0y else -1
    dx = ex - gx0
    dy = ey - gy0
    tie_x = sx == sy or sx > 0
    tie_y = sx == sy or sx < 0
    i0, j0, i1, j1 = _stretch(c0x, c0y, nx, ny, sx, sy, gx0, gy0, dx, dy, w, r0, r1, tie_x, tie_y)
    if i0 <= i1 and j0 <= j1:
        _stretch_crossings(
            txs, tys, ramp, c0x, c0y, nx, ny, sx, sy, gx0, gy0, dx, dy, i0, j0, i1, j1
        )
        _walk_free2(
            pair,
            (c0y + sy * j0) * w + (c0x + sx * i0),
            sx,
            sy * w,
            txs,
            tys,
            (i1 - i0) + (j1 - j0),
            tie_x,
            tie_y,
            hk and i1 == nx and j1 == ny,
            la[0],
            la[3],
            la[4],
            lb[0],
            lb[3],
            lb[4],
        )
    if hk and 0 <= c1x < w and r0 <= c1y < r1:
        _add2(pair, c1y * w + c1x, la[1], la, lb[1], lb)


_pair_ray: Callable[..., None] = numba.njit(cache=True, nogil=True, inline="always")(_pair_ray_impl)


def _walk_scratch_impl(h: int, w: int) -> tuple[F64, F64, F64]:
    """Room for a ray's crossing parameters (x, y) and ``ramp[i] = i``."""
    txs = np.empty(w + 1, np.float64)
    tys = np.empty(h + 1, np.float64)
    ramp = np.arange(max(w, h)).astype(np.float64)
    return txs, tys, ramp


_walk_scratch: Callable[..., tuple[F64, F64, F64]] = numba.njit(
    cache=True, nogil=True, inline="always"
)(_walk_scratch_impl)


def _pair_rays_impl(
    pair: NDArray[np.int16],
    h: int,
    w: int,
    gx0: float,
    gy0: float,
    g1x: F64,
    g1y: F64,
    hit: NDArray[np.bool_],
    la: NDArray[np.int64],
    lb: NDArray[np.int64],
    r0: int,
    r1: int,
    txs: F64,
    tys: F64,
    ramp: F64,
) -> None:
    """The rays of one scan (:func:`_pair_ray`, in order), then its hits' ``l_occ``: what
    :func:`insert_rays` does to the cells of rows ``r0 .. r1 - 1``, into both levels."""
    n = g1x.shape[0]
    for k in range(n):
        _pair_ray(pair, h, w, gx0, gy0, g1x[k], g1y[k], hit[k], r0, r1, txs, tys, ramp, la, lb)
    for k in range(n):
        if hit[k]:
            cx = math.floor(g1x[k])
            cy = math.floor(g1y[k])
            if 0 <= cx < w and r0 <= cy < r1:
                _add2(pair, cy * w + cx, la[2], la, lb[2], lb)


_pair_rays: Callable[..., None] = numba.njit(cache=True, nogil=True, inline="always")(
    _pair_rays_impl
)


def _insert_rays_pair_py(
    pair: NDArray[np.int16],
    gx0: float,
    gy0: float,
    g1x: F64,
    g1y: F64,
    hit: NDArray[np.bool_],
    la: NDArray[np.int64],
    lb: NDArray[np.int64],
    r0: int,
    r1: int,
) -> None:
    """:func:`insert_rays` of one scan's rays (grid units) into the cells of rows ``r0 .. r1 -
    1`` of both maps of ``pair`` (``(h, w, 2)``): what :func:`insert_pair_batch` does per scan."""
    h = pair.shape[0]
    w = pair.shape[1]
    txs, tys, ramp = _walk_scratch(h, w)
    _pair_rays(
        pair.reshape(h * w * 2), h, w, gx0, gy0, g1x, g1y, hit, la, lb, r0, r1, txs, tys, ramp
    )


insert_rays_pair: Callable[..., None] = _jit(_insert_rays_pair_py)


def _insert_pair_batch_py(
    pair: NDArray[np.int16],
    poses: F64,
    ranges: F64,
    r_off: NDArray[np.int64],
    angles: F64,
    a_off: NDArray[np.int64],
    max_ranges: F64,
    n: int,
    ox: float,
    oy: float,
    half: float,
    cpm: float,
    stride: int,
    hit_offset: float,
    la: NDArray[np.int64],
    lb: NDArray[np.int64],
    r0: int,
    r1: int,
    boxes: NDArray[np.int64],
    status: NDArray[np.int64],
) -> None:
    """:func:`insert_batch` (no copies) into the two interleaved maps ``pair`` (``(h, w, 2)``
    int16; ``la`` / ``lb`` the two maps' levels ``[free, end, occ, lo, hi]``), the cells of rows
    ``r0 .. r1 - 1`` only; ``boxes`` and ``status`` as :func:`insert_batch` gives them.

    First the endpoints and boxes of the scans (up to the first refused one), then the scans in
    order, each its rays in order (:func:`_pair_ray`), then its hits' ``l_occ``. A cell gets its
    updates in the order of the whole batch, so calls on disjoint bands covering the map (on
    threads of their own) give :func:`insert_batch`'s maps, each with its levels."""
    h = pair.shape[0]
    w = pair.shape[1]
    flat = pair.reshape(h * w * 2)
    m_off = np.zeros(n + 1, np.int64)
    for i in range(n):
        m_off[i + 1] = m_off[i] + (r_off[i + 1] - r_off[i] + stride - 1) // stride
    g1x = np.empty(m_off[n], np.float64)
    g1y = np.empty(m_off[n], np.float64)
    hit = np.empty(m_off[n], np.bool_)
    start = np.empty((n, 2), np.float64)
    done = n
    code = 0
    for i in range(n):
        q0 = r_off[i]
        m = r_off[i + 1] - q0
        a0 = a_off[i]
        rs = ranges[q0 : q0 + m]
        an = angles[a0 : a0 + m]
        code = _scan_code(rs, an)
        if code != 0:
            done = i
            break
        x = poses[i, 0]
        y = poses[i, 1]
        ex, ey, hh = scan_endpoints(
            x, y, poses[i, 2], ox, oy, half, cpm, rs, an, max_ranges[i], stride, hit_offset
        )
        k0 = m_off[i]
        for k in range(ex.shape[0]):
            g1x[k0 + k] = ex[k]
            g1y[k0 + k] = ey[k]
            hit[k0 + k] = hh[k]
        start[i, 0] = ((x - ox) + half) * cpm
        start[i, 1] = ((y - oy) + half) * cpm
        _scan_box(start[i, 0], start[i, 1], ex, ey, h, w, boxes[i])
    txs, tys, ramp = _walk_scratch(h, w)
    for i in range(done):
        if boxes[i, 1] <= r0 or boxes[i, 0] >= r1:
            continue  # no ray of scan i has a cell in the band
        k0 = m_off[i]
        k1 = m_off[i + 1]
        _pair_rays(
            flat,
            h,
            w,
            start[i, 0],
            start[i, 1],
            g1x[k0:k1],
            g1y[k0:k1],
            hit[k0:k1],
            la,
            lb,
            r0,
            r1,
            txs,
            tys,
            ramp,
        )
    status[0] = done
    status[1] = code


insert_pair_batch: Callable[..., None] = _jit(_insert_pair_batch_py)


def _usable_rays_py(
    ranges: F64,
    angles: F64,
    range_min: float,
    range_max: float,
    flipped: bool,
    counts: NDArray[np.int64],
) -> tuple[F64, F64]:
    """REP 117 in one pass: the rays to insert (NaN, ``-inf`` and ranges below ``range_min``
    skipped; ranges above ``range_max`` become ``+inf``, no-returns) and their angles
    (negated when ``flipped``); ``counts`` receives (used, no-return, NaN, too close, below the
    minimum)."""
    n = ranges.shape[0]
    rk = np.empty(n, np.float64)
    ak = np.empty(n, np.float64)
    m = 0
    nan = 0
    close = 0
    below = 0
    no_ret = 0
    for k in range(n):
        r = ranges[k]
        if r != r:
            nan += 1
        elif r == -math.inf:
            close += 1
        elif r < range_min:
            below += 1
        else:
            if r > range_max:
                r = math.inf
                no_ret += 1
            rk[m] = r
            ak[m] = -angles[k] if flipped else angles[k]
            m += 1
    counts[0] = m
    counts[1] = no_ret
    counts[2] = nan
    counts[3] = close
    counts[4] = below
    return rk[:m].copy(), ak[:m].copy()


usable_rays: Callable[..., tuple[F64, F64]] = _jit(_usable_rays_py)


def _tile_counts_py(
    logged: NDArray[np.int16],
    replayed: NDArray[np.int16],
    occ: NDArray[np.bool_],
    reach: NDArray[np.bool_],
    has_truth: bool,
    table: F64,
    ty0: int,
    ty1: int,
    tx0: int,
    tx1: int,
    tile: int,
    counts: NDArray[np.int64],
    maxdp: F64,
) -> None:
    """Per tile ``[ty, tx]`` of ``tile`` x ``tile`` cells (tiles ``ty0..ty1``, ``tx0..tx1``):
    the counts of a logged-vs-replayed comparison (``counts[ty, tx, :]``, the columns of
    :mod:`youbot_logs.replay.tally`) and the largest ``|table[a] - table[b]|`` (``maxdp``).

    Columns: 0 class differs, 1 both occupied, 2 either occupied, 3-7 the diff classes 1-5 of
    :func:`youbot_logs.metrics.diff_classes`, then for the logged (8-12) and the replayed map
    (13-17): reachable and free, (unused), known, known and matching the truth, free on a
    truth-occupied cell. A class is the sign of the level (-1 free, 0 unknown, 1 occupied)."""
    # The counts of a tile are kept in locals (registers), stored once per tile.
    h, w = logged.shape
    for ty in range(ty0, ty1):
        for tx in range(tx0, tx1):
            n0 = n1 = n2 = n3 = n4 = n5 = n6 = n7 = 0
            rf_a = kn_a = ok_a = fo_a = 0
            rf_b = kn_b = ok_b = fo_b = 0
            best = 0.0
            for y in range(ty * tile, min((ty + 1) * tile, h)):
                for x in range(tx * tile, min((tx + 1) * tile, w)):
                    la = logged[y, x]
                    lb = replayed[y, x]
                    a = 1 if la > 0 else (-1 if la < 0 else 0)
                    b = 1 if lb > 0 else (-1 if lb < 0 else 0)
                    if a != b:
                        n0 += 1
                        if a == -1 and b == 1:
                            n3 += 1
                        elif a == 1 and b == -1:
                            n4 += 1
                        elif a == 0 and b == 1:
                            n5 += 1
                        elif a == 0 and b == -1:
                            n6 += 1
                        elif b == 0:
                            n7 += 1
                        d = abs(table[la + 32768] - table[lb + 32768])
                        if d > best:
                            best = d
                    elif la != lb:
                        d = abs(table[la + 32768] - table[lb + 32768])
                        if d > best:
                            best = d
                    if a == 1 and b == 1:
                        n1 += 1
                    if a == 1 or b == 1:
                        n2 += 1
                    if has_truth:
                        # the logged map's cell, then the replayed one's, against the truth
                        o = occ[y, x]
                        r = reach[y, x]
                        if a != 0:
                            kn_a += 1
                            if (a == 1) == o:
                                ok_a += 1
                            if a == -1:
                                if r:
                                    rf_a += 1
                                if o:
                                    fo_a += 1
                        if b != 0:
                            kn_b += 1
                            if (b == 1) == o:
                                ok_b += 1
                            if b == -1:
                                if r:
                                    rf_b += 1
                                if o:
                                    fo_b += 1
            # the columns in order (9 and 14 unused)
            vals = (
                n0,
                n1,
                n2,
                n3,
                n4,
                n5,
                n6,
                n7,
                rf_a,
                0,
                kn_a,
                ok_a,
                fo_a,
                rf_b,
                0,
                kn_b,
                ok_b,
                fo_b,
            )
            c = counts[ty, tx]
            for k in range(c.shape[0]):
                c[k] = vals[k]
            maxdp[ty, tx] = best


tile_counts: Callable[..., None] = _jit(_tile_counts_py)


def _changed_box_py(a: NDArray[np.int16], b: NDArray[np.int16]) -> tuple[bool, int, int, int, int]:
    """``(found, y0, y1, x0, x1)``: the bounding box (half-open) of the cells where ``a`` and
    ``b`` (the same shape) differ; ``found`` False and zeros where none does. The rows are
    tested from the top and from the bottom until one differs, then the columns over the rows
    between them; each test is a loop without an exit, which vectorizes."""
    h, w = a.shape
    y0 = 0
    while y0 < h:
        d = False
        for j in range(w):
            d |= a[y0, j] != b[y0, j]
        if d:
            break
        y0 += 1
    if y0 == h:
        return False, 0, 0, 0, 0
    y1 = h
    while True:  # row y0 differs: this stops there at the latest
        d = False
        for j in range(w):
            d |= a[y1 - 1, j] != b[y1 - 1, j]
        if d:
            break
        y1 -= 1
    cols = np.zeros(w, dtype=np.bool_)
    for i in range(y0, y1):
        for j in range(w):
            cols[j] |= a[i, j] != b[i, j]
    x0 = 0
    while not cols[x0]:
        x0 += 1
    x1 = w
    while not cols[x1 - 1]:
        x1 -= 1
    return True, y0, y1, x0, x1


changed_box: Callable[..., tuple[bool, int, int, int, int]] = _jit(_changed_box_py)


def _disk_max_py(p: F64, out: F64, r: int, y0: int, y1: int, x0: int, x1: int) -> None:
    """``out[y, x]`` for the window ``[y0, y1) x [x0, x1)``: the maximum of ``p`` over the
    cells of the map within the disk ``dx^2 + dy^2 <= r^2`` round ``(y, x)`` (a grey-scale
    dilation; cells off the map contribute nothing)."""
    h, w = p.shape
    half = np.zeros(2 * r + 1, dtype=np.int64)
    for dy in range(-r, r + 1):
        k = 0
        while (k + 1) * (k + 1) + dy * dy <= r * r:
            k += 1
        half[dy + r] = k
    for y in range(y0, y1):
        for x in range(x0, x1):
            best = -np.inf
            for dy in range(-r, r + 1):
                yy = y + dy
                if yy < 0 or yy >= h:
                    continue
                k = half[dy + r]
                for xx in range(max(x - k, 0), min(x + k + 1, w)):
                    v = p[yy, xx]
                    if v > best:
                        best = v
            out[y, x] = best


disk_max: Callable[..., None] = _jit(_disk_max_py)

__all__ = [
    "changed_box",
    "disk_max",
    "fill_region",
    "insert_batch",
    "insert_rays",
    "insert_scan",
    "scan_endpoints",
    "tile_counts",
    "traversable_window",
    "usable_rays",
]


def _hits_to_gps_py(
    poses: F64,
    ranges: F64,
    r_off: NDArray[np.int64],
    angles: F64,
    a_off: NDArray[np.int64],
    n: int,
    out: NDArray[np.float32],
    p_off: NDArray[np.int64],
) -> None:
    """:func:`youbot_logs.frames.scan_hits_to_gps` of scans ``0 .. n-1`` of a batch (the
    layout of :func:`insert_batch`), bit for bit, then rounded to ``out``'s float32 (to
    nearest, as numpy casts): scan ``i``'s points are
    ``out[p_off[i]:p_off[i + 1]]``, one per finite range in ray order,
    ``((qx c - qy s) + x, (qx s + qy c) + y)`` with ``(qx, qy) = (r cos a, r sin a)`` and
    ``(s, c)`` the pose yaw's :func:`youbot_logs.pmath.sincos`; the ray's sine and cosine are
    :func:`_sincos_bf`'s, the branch-free form of the same function, taken once for a run of
    scans that share their angles (the same offset and count: every scan of a replay's batch
    but after a change of geometry)."""
    k = 0
    sins = np.empty(0, dtype=np.float64)
    coss = np.empty(0, dtype=np.float64)
    t0 = -1  # the angles the table holds: offset t0, tm of them
    tm = -1
    for i in range(n):
        x = poses[i, 0]
        y = poses[i, 1]
        sy, cy = _pm.sincos(poses[i, 2])
        r0 = r_off[i]
        m = r_off[i + 1] - r0
        a0 = a_off[i]
        p_off[i] = k
        if a0 != t0 or m != tm:
            sins = np.empty(m, dtype=np.float64)
            coss = np.empty(m, dtype=np.float64)
            for j in range(m):
                sn, cs = _sincos_bf(angles[a0 + j])
                sins[j] = sn
                coss[j] = cs
            t0 = a0
            tm = m
        for j in range(m):
            r = ranges[r0 + j]
            if not math.isfinite(r):
                continue
            qx = r * coss[j]
            qy = r * sins[j]
            out[k, 0] = (qx * cy - qy * sy) + x
            out[k, 1] = (qx * sy + qy * cy) + y
            k += 1
    p_off[n] = k


hits_to_gps: Callable[..., None] = _jit(_hits_to_gps_py)
