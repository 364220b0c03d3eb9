"""Compiled insertion of many scans in one call (numba): :func:`insert_batch`.

One call inserts a batch of scans with :func:`youbot_logs.mapping._kernel.insert_scan`, scan
after scan, exactly as that many single calls would, and copies the grid where asked in
between. It releases the GIL for the whole batch, so a thread can map a batch while another
decodes the next one, and the call costs one dispatch, not one per scan.
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np
from numpy.typing import NDArray

from youbot_logs.mapping import _kernel

F64 = NDArray[np.float64]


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
        code = _kernel.insert_scan(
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


insert_batch: Callable[..., None] = numba.njit(cache=True, nogil=True)(_insert_batch_py)

__all__ = ["insert_batch"]
