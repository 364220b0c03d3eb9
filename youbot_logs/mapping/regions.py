"""Connected regions of a boolean grid (4-connectivity), compiled: no scipy on the replay path."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def connected_region(mask: NDArray[np.bool_], iy: int, ix: int) -> NDArray[np.bool_]:
    """The cells of ``mask`` 4-connected to ``(iy, ix)`` through True cells; all False when that
    cell is False. The same cells as ``labels == labels[iy, ix]`` of ``scipy.ndimage.label`` (its
    default structure), for a True start cell."""
    from youbot_logs.mapping.kernels.fill import fill_region

    m = np.ascontiguousarray(mask, dtype=np.bool_)
    h, w = m.shape
    if not (0 <= iy < h and 0 <= ix < w):
        raise IndexError(f"cell {(iy, ix)} lies outside the {h} x {w} grid")
    out: NDArray[np.bool_] = fill_region(m, int(iy), int(ix))
    return out


__all__ = ["connected_region"]
