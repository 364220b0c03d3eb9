"""The flood fill of a region of a boolean grid (4-connectivity), compiled."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from youbot_logs.mapping.kernels._jit import jit


@jit
def fill_region(free: NDArray[np.bool_], iy: int, ix: int) -> NDArray[np.bool_]:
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


__all__ = ["fill_region"]
