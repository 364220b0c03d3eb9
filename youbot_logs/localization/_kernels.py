"""Compiled kernels of the scan matcher (numba, cached, no fastmath): the look-up table and the
exhaustive search; and the structure heading of a scan (:func:`_heading_py`). Coordinates are
continuous grid units of the table (cell ``(ix, iy)`` covers
``[ix, ix + 1) x [iy, iy + 1)``); arrays are indexed ``[iy, ix]``."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numba.extending import register_jitable
from numpy.typing import NDArray

from youbot_logs import _pmath_nb as pmath
from youbot_logs._jitcache import njit

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


def _stamp_one(table: F64, oy: int, ox: int, kernel: F64, radius: int) -> None:
    """``table[c] = max(table[c], kernel[c - o])`` for every cell ``c`` of the table within
    ``radius`` of ``o = (oy, ox)``: one occupied cell's share of the grey dilation."""
    h, w = table.shape
    for ky in range(-radius, radius + 1):
        y = oy + ky
        if y < 0 or y >= h:
            continue
        for kx in range(-radius, radius + 1):
            x = ox + kx
            if x < 0 or x >= w:
                continue
            v = kernel[ky + radius, kx + radius]
            if v > table[y, x]:
                table[y, x] = v


def _stamp_py(occupied: NDArray[np.bool_], kernel: F64, radius: int) -> F64:
    """``table[c] = max over occupied o with |c - o| <= radius of kernel[c - o]`` (a grey
    dilation of the occupied cells by ``kernel``, which is ``(2r+1) x (2r+1)``)."""
    h, w = occupied.shape
    out = np.zeros((h, w), dtype=np.float64)
    for oy in range(h):
        for ox in range(w):
            if not occupied[oy, ox]:
                continue
            _stamp_one(out, oy, ox, kernel, radius)
    return out


def _stamp_cells_py(table: F64, iy: I64, ix: I64, kernel: F64, radius: int) -> None:
    """Add occupied cells ``(iy[k], ix[k])`` to a table :func:`_stamp_py` made: the same grey
    dilation, in place (a maximum does not depend on the order its terms come in)."""
    for k in range(iy.shape[0]):
        _stamp_one(table, iy[k], ix[k], kernel, radius)


def _value(table: F64, gx: float, gy: float) -> float:
    """Bilinear value of the table at ``(gx, gy)`` (cell centres at ``i + 0.5``); 0 outside."""
    h, w = table.shape
    fx = gx - 0.5
    fy = gy - 0.5
    ix = math.floor(fx)
    iy = math.floor(fy)
    ax = fx - ix
    ay = fy - iy
    v00 = table[iy, ix] if 0 <= ix < w and 0 <= iy < h else 0.0
    v10 = table[iy, ix + 1] if 0 <= ix + 1 < w and 0 <= iy < h else 0.0
    v01 = table[iy + 1, ix] if 0 <= ix < w and 0 <= iy + 1 < h else 0.0
    v11 = table[iy + 1, ix + 1] if 0 <= ix + 1 < w and 0 <= iy + 1 < h else 0.0
    return (v00 * (1.0 - ax) + v10 * ax) * (1.0 - ay) + (v01 * (1.0 - ax) + v11 * ax) * ay


def _search_py(
    table: F64,
    px: F64,
    py: F64,
    gx: float,
    gy: float,
    yaw: float,
    cells_per_m: float,
    steps_xy: int,
    step_m: float,
    steps_yaw: int,
    step_rad: float,
) -> tuple[float, float, float, float]:
    """The best ``(dx, dy, dyaw, score)`` over the window ``k * step`` for ``k`` in
    ``[-steps, steps]`` around the pose (``gx, gy`` in table units, ``yaw``): the score is the
    mean table value at the points ``(px, py)`` (base frame, metres) placed at the candidate. The
    unmoved pose is scored first, and another candidate wins only with a strictly higher score
    (so ties keep the prediction, then the first in a fixed order)."""
    n = px.shape[0]
    sx = np.empty(n, dtype=np.float64)
    sy = np.empty(n, dtype=np.float64)
    best = (0.0, 0.0, 0.0, -1.0)
    for pass_ in range(2):
        for ka in range(-steps_yaw, steps_yaw + 1):
            if pass_ == 0 and ka != 0:
                continue
            da = ka * step_rad
            s, c = pmath.sincos(yaw + da)
            for i in range(n):
                sx[i] = (c * px[i] - s * py[i]) * cells_per_m
                sy[i] = (s * px[i] + c * py[i]) * cells_per_m
            for ky in range(-steps_xy, steps_xy + 1):
                for kx in range(-steps_xy, steps_xy + 1):
                    if pass_ == 0 and (kx != 0 or ky != 0):
                        continue
                    if pass_ == 1 and ka == 0 and kx == 0 and ky == 0:
                        continue
                    dx = kx * step_m
                    dy = ky * step_m
                    ox = gx + dx * cells_per_m
                    oy = gy + dy * cells_per_m
                    total = 0.0
                    for i in range(n):
                        total += _value(table, ox + sx[i], oy + sy[i])
                    score = total / n if n > 0 else 0.0
                    if score > best[3]:
                        best = (dx, dy, da, score)
    return best


def _coarse_py(
    table: F64,
    px: F64,
    py: F64,
    gx: float,
    gy: float,
    yaw: float,
    cells_per_m: float,
    steps_xy: int,
    step_cells: int,
    steps_yaw: int,
    step_rad: float,
) -> tuple[int, int, int, float]:
    """The coarse level: translations by whole cells (``k * step_cells``), each point scored by
    the table value of the cell it falls in. Returns the best ``(kx, ky, ka, score)``; the unmoved
    pose is scored first and wins ties, then the first candidate in a fixed order."""
    h, w = table.shape
    n = px.shape[0]
    cx = np.empty(n, dtype=np.int64)
    cy = np.empty(n, dtype=np.int64)
    best_kx, best_ky, best_ka, best = 0, 0, 0, -1.0
    for pass_ in range(2):
        for ka in range(-steps_yaw, steps_yaw + 1):
            if pass_ == 0 and ka != 0:
                continue
            s, c = pmath.sincos(yaw + ka * step_rad)
            for i in range(n):
                cx[i] = math.floor(gx + (c * px[i] - s * py[i]) * cells_per_m)
                cy[i] = math.floor(gy + (s * px[i] + c * py[i]) * cells_per_m)
            for ky in range(-steps_xy, steps_xy + 1):
                oy = ky * step_cells
                for kx in range(-steps_xy, steps_xy + 1):
                    if pass_ == 0 and (kx != 0 or ky != 0):
                        continue
                    if pass_ == 1 and ka == 0 and kx == 0 and ky == 0:
                        continue
                    ox = kx * step_cells
                    total = 0.0
                    for i in range(n):
                        x = cx[i] + ox
                        y = cy[i] + oy
                        if 0 <= x < w and 0 <= y < h:
                            total += table[y, x]
                    score = total / n if n > 0 else 0.0
                    if score > best:
                        best_kx, best_ky, best_ka, best = kx, ky, ka, score
    return best_kx, best_ky, best_ka, best


def _add_hits_py(
    hits: NDArray[np.bool_],
    table: F64,
    kernel: F64,
    radius: int,
    ranges: F64,
    cos_a: F64,
    sin_a: F64,
    range_m: float,
    pose: tuple[float, float, float, float, float],
    corner: tuple[float, float, float],
) -> bool:
    """The returns of a scan (``ranges``, finite and within ``range_m``; the rays' cos / sin)
    seen from ``pose`` = ``(x, y, sin yaw, cos yaw)`` marked in ``hits`` (cell ``(ix, iy)`` of
    a grid whose corner is ``corner[:2]`` and resolution ``corner[2]`` cells per metre), and
    each cell newly marked stamped into ``table`` (:func:`_stamp_cells_py`). True when a cell
    was new. The arithmetic is numpy's elementwise one (``x + (c px - s py)``, no FMA)."""
    h, w = hits.shape
    x, y, s, c = pose[0], pose[1], pose[2], pose[3]
    cx, cy, n = corner
    fresh = False
    for i in range(ranges.shape[0]):
        r = ranges[i]
        if not (math.isfinite(r) and r <= range_m):
            continue
        px = r * cos_a[i]
        py = r * sin_a[i]
        wx = x + (c * px - s * py)
        wy = y + (s * px + c * py)
        ix = math.floor((wx - cx) * n)
        iy = math.floor((wy - cy) * n)
        if ix < 0 or ix >= w or iy < 0 or iy >= h or hits[iy, ix]:
            continue
        hits[iy, ix] = True
        fresh = True
        _stamp_one(table, iy, ix, kernel, radius)
    return fresh


def _sharpness(px: F64, py: F64, n: int, s: float, c: float, bin_m: float, hist: I64) -> int:
    """How sharply the points ``(px[:n], py[:n])`` pile up in bins of ``bin_m`` along the
    direction at angle ``phi`` (``s, c`` its sine and cosine) and along the normal to it: the
    sum over both axes of ``h_b² + h_b h_{b+1}`` for the bin counts ``h`` (integers, so the
    sum is exact in any order). Walls along either axis fill few bins; ``hist`` is a scratch
    array wide enough for every bin (its middle is bin 0)."""
    mid = hist.shape[0] // 2
    total = 0
    for axis in range(2):
        for b in range(hist.shape[0]):
            hist[b] = 0
        for i in range(n):
            u = c * px[i] + s * py[i] if axis == 0 else c * py[i] - s * px[i]
            hist[mid + math.floor(u / bin_m)] += 1
        for b in range(hist.shape[0] - 1):
            h = hist[b]
            total += h * h + h * hist[b + 1]
        h = hist[hist.shape[0] - 1]
        total += h * h
    return total


def _kept(
    u: float, t: float, u0: float, band_m: float, line: tuple[float, float, float], cut: float
) -> bool:
    """Whether the point at offset ``u``, position ``t`` lies within ``band_m`` of offset ``u0``
    and, with ``cut >= 0``, its squared residual from ``line = (mean offset, mean position,
    slope)`` is at most ``cut``."""
    if not abs(u - u0) < band_m:
        return False
    if cut < 0.0:
        return True
    e = (u - line[0]) - line[2] * (t - line[1])
    return e * e <= cut


def _wall_fit(
    u: F64, t: F64, n: int, u0: float, band_m: float, line: tuple[float, float, float], cut: float
) -> tuple[int, float, float, float, float, float]:
    """The line fitted to the points :func:`_kept` selects of the first ``n`` offsets ``u``
    and positions ``t`` along an axis. Returns the points' count, mean offset and position,
    ``Σ (t - t̄)²``, the slope of the offset on the position (least squares; 0 for points at one
    position) and the sum of the squared residuals."""
    m = 0
    su = 0.0
    st = 0.0
    for i in range(n):
        if _kept(u[i], t[i], u0, band_m, line, cut):
            m += 1
            su += u[i]
            st += t[i]
    if m == 0:
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0
    um = su / m
    tm = st / m
    stt = 0.0
    stu = 0.0
    for i in range(n):
        if _kept(u[i], t[i], u0, band_m, line, cut):
            dt = t[i] - tm
            stt += dt * dt
            stu += dt * (u[i] - um)
    slope = stu / stt if stt > 0.0 else 0.0
    ss = 0.0
    for i in range(n):
        if _kept(u[i], t[i], u0, band_m, line, cut):
            e = (u[i] - um) - slope * (t[i] - tm)
            ss += e * e
    return m, um, tm, stt, slope, ss


def _heading_py(
    ranges: F64,
    cos_a: F64,
    sin_a: F64,
    range_m: float,
    bin_m: float,
    band_m: float,
    min_points: int,
    min_length_m: float,
) -> tuple[float, float]:
    """The structure heading of one scan: the orientation ``phi`` in ``[-pi/4, pi/4)`` (plus the
    line fits' refinement, below) of the walls in the laser frame, modulo a right angle, and the
    information behind it (the sum of the wall fits' weights, rad⁻²; 0: no heading).

    The returns within ``range_m`` (finite) are the points. A coarse search over whole degrees,
    then four levels of quarter steps around the best, maximises :func:`_sharpness` (ties keep
    the first). Then, twice: along each of the two axes the bins whose smoothed count
    (``h_{b-1} + h_b + h_{b+1}``) reaches ``min_points`` and is a local maximum are walls; the
    points within ``band_m`` of one are fitted with a line (least squares of the offset on the
    position along the wall) when they span ``min_length_m`` or more (their spread
    ``Σ (t - t̄)²`` is at least ``n min_length_m² / 12``), and fitted again without its points
    beyond 2.5 standard deviations of that line (near a corner the wall across reaches into the
    band); each fit's angle to the axis,
    weighted by ``Σ (t - t̄)² / σ²`` (its residuals' mean square ``σ²``), moves ``phi`` by the
    weighted mean."""
    n_all = ranges.shape[0]
    px = np.empty(n_all, dtype=np.float64)
    py = np.empty(n_all, dtype=np.float64)
    n = 0
    for i in range(n_all):
        r = ranges[i]
        if math.isfinite(r) and r <= range_m:
            px[n] = r * cos_a[i]
            py[n] = r * sin_a[i]
            n += 1
    if n < 4 * min_points:
        return 0.0, 0.0
    hist = np.zeros(2 * (math.ceil(range_m / bin_m) + 2), dtype=np.int64)
    quarter = 0.25 * math.pi
    step = math.pi / 180.0
    best = -quarter
    best_score = -1
    for j in range(90):
        phi = -quarter + j * step
        s, c = pmath.sincos(phi)
        score = _sharpness(px, py, n, s, c, bin_m, hist)
        if score > best_score:
            best, best_score = phi, score
    for _level in range(4):
        step = 0.25 * step
        centre = best
        for k in range(-4, 5):
            if k == 0:
                continue
            phi = centre + k * step
            s, c = pmath.sincos(phi)
            score = _sharpness(px, py, n, s, c, bin_m, hist)
            if score > best_score:
                best, best_score = phi, score
    mid = hist.shape[0] // 2
    nb = hist.shape[0]
    smooth = np.zeros(nb, dtype=np.int64)
    pu = np.empty(n, dtype=np.float64)  # the points' offsets along the axis
    pt = np.empty(n, dtype=np.float64)  # and their positions along the wall
    info = 0.0
    for _round in range(2):
        num = 0.0
        den = 0.0
        for axis in range(2):
            base = best + axis * 2.0 * quarter
            s, c = pmath.sincos(base)
            for b in range(nb):
                hist[b] = 0
            for i in range(n):
                pu[i] = c * px[i] + s * py[i]
                pt[i] = c * py[i] - s * px[i]
                hist[mid + math.floor(pu[i] / bin_m)] += 1
            for b in range(nb):
                v = hist[b]
                if b > 0:
                    v += hist[b - 1]
                if b < nb - 1:
                    v += hist[b + 1]
                smooth[b] = v
            for b in range(nb):
                v = smooth[b]
                if v < min_points:
                    continue
                if b > 0 and v < smooth[b - 1]:
                    continue
                if b < nb - 1 and v <= smooth[b + 1]:
                    continue
                u0 = (b - mid + 0.5) * bin_m
                m, um, tm, stt, slope, ss = _wall_fit(pu, pt, n, u0, band_m, (0.0, 0.0, 0.0), -1.0)
                if m < min_points or stt < min_length_m * min_length_m * m / 12.0:
                    continue
                # once more without the points beyond 2.5 standard deviations of that line
                # (near a corner, the wall across has points in the band)
                m, um, tm, stt, slope, ss = _wall_fit(
                    pu, pt, n, u0, band_m, (um, tm, slope), 6.25 * (ss / m)
                )
                if m < min_points or stt < min_length_m * min_length_m * m / 12.0:
                    continue
                var = ss / m
                if var < 1e-6:
                    var = 1e-6
                w = stt / var
                num += w * pmath.atan2(slope, 1.0)
                den += w
        if den == 0.0:
            return 0.0, 0.0
        # a wall at angle eps to the axis has offsets that fall by sin(eps) per metre along it
        best = best - num / den
        info = den
    return best, info


register_jitable(_sharpness)  # the heading's inner loops, the same source
register_jitable(_kept)
register_jitable(_wall_fit)
register_jitable(_value)  # callable from the search, the same source
register_jitable(_stamp_one)  # one cell's stamp, shared by the three table builders
_jit: Callable[..., Any] = njit()
stamp: Callable[[NDArray[np.bool_], F64, int], F64] = _jit(_stamp_py)
stamp_cells: Callable[[F64, I64, I64, F64, int], None] = _jit(_stamp_cells_py)
add_hits: Callable[..., bool] = _jit(_add_hits_py)
search: Callable[..., tuple[float, float, float, float]] = _jit(_search_py)
coarse: Callable[..., tuple[int, int, int, float]] = _jit(_coarse_py)
heading: Callable[..., tuple[float, float]] = _jit(_heading_py)

__all__ = ["add_hits", "coarse", "heading", "search", "stamp", "stamp_cells"]
