"""Operations over the disc of cells round every cell of a window, compiled: the traversable
window (no blocking cell within the robot's radius) and the disc maximum (a grey-scale dilation)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from youbot_logs.mapping.kernels._jit import inline, jit

F64 = NDArray[np.float64]


@inline
def disk_rows(r: int) -> NDArray[np.int64]:
    """``half[dy + r]``: the largest ``k`` with ``k^2 + dy^2 <= r^2``, for ``dy = -r .. r``: the
    disc ``dx^2 + dy^2 <= r^2`` row by row, ``|dx| <= half[dy + r]``."""
    half = np.zeros(2 * r + 1, dtype=np.int64)
    for dy in range(-r, r + 1):
        k = 0
        while (k + 1) * (k + 1) + dy * dy <= r * r:
            k += 1
        half[dy + r] = k
    return half


@jit
def traversable_window(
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
    half = disk_rows(r)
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


@jit
def disk_max(p: F64, out: F64, r: int, y0: int, y1: int, x0: int, x1: int) -> None:
    """``out[y, x]`` for the window ``[y0, y1) x [x0, x1)``: the maximum of ``p`` over the
    cells of the map within the disk ``dx^2 + dy^2 <= r^2`` round ``(y, x)`` (a grey-scale
    dilation; cells off the map contribute nothing)."""
    h, w = p.shape
    half = disk_rows(r)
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


__all__ = ["disk_max", "disk_rows", "traversable_window"]
