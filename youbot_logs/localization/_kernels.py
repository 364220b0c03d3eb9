"""Compiled kernels of the scan matcher (numba, cached, no fastmath): the look-up table and the
exhaustive search. Coordinates are continuous grid units of the table (cell ``(ix, iy)`` covers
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


register_jitable(_value)  # callable from the search, the same source
register_jitable(_stamp_one)  # one cell's stamp, shared by the three table builders
_jit: Callable[..., Any] = njit()
stamp: Callable[[NDArray[np.bool_], F64, int], F64] = _jit(_stamp_py)
stamp_cells: Callable[[F64, I64, I64, F64, int], None] = _jit(_stamp_cells_py)
add_hits: Callable[..., bool] = _jit(_add_hits_py)
search: Callable[..., tuple[float, float, float, float]] = _jit(_search_py)
coarse: Callable[..., tuple[int, int, int, float]] = _jit(_coarse_py)

__all__ = ["add_hits", "coarse", "search", "stamp", "stamp_cells"]
