"""Scan smoothing: each hit's range from the line its neighbours fit (``mapping.smooth_rays``).

A laser scanner's range noise is independent from ray to ray (the URG-04LX: 30 mm below 1 m,
3 % beyond), while the surfaces it sees indoors are mostly straight over many rays: a wall 1 m
away spans some 160 rays of 0.35 deg per metre of wall. With ``mapping.smooth_rays = n > 0``
each hit is replaced by the range at which its ray meets the straight line fitted to ``2 n + 1``
consecutive hits around it — the window centred on it, unless one of the two that end at it
fits clearly better (a mean squared range residual under half the centred one's), so a corner,
a wall's end or a jump to a farther surface stays where it is (the side window that lies on one
surface only wins). A hit keeps its measured range where the chosen window's RMS residual
exceeds ``mapping.smooth_tol_m`` (times the range beyond 1 m; ``sqrt(2)`` times that for the
centred window) or the correction twice that: a table leg, clutter, a lost return in the
window. On a wall the smoothed hits scatter a few times less than the measured ones (3-4
times at ``n = 10``; ``sqrt(2 n + 1)`` at best), so far fewer of them land in the free cell in
front of the wall face, and the map need not trade doors for wall faces.

The smoothing is applied to the rays the update uses (after the stride and the lost returns of
:mod:`~youbot_logs.mapping.returns`), in every insertion path alike (:class:`OccupancyGrid`,
:class:`~youbot_logs.mapping.batch.ScanBatch`, the reference). The logged scans stay as
measured: a replay with ``--set mapping.smooth_rays=0`` maps the raw ranges. Compiled scalar
arithmetic without ``fastmath`` (:mod:`~youbot_logs.mapping.kernels.smooth`), so the same bits
on every CPU.
"""

from __future__ import annotations

from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from youbot_logs.mapping.kernels.smooth import smooth_into

F64 = NDArray[np.float64]
R = TypeVar("R", bound=NDArray[np.floating[Any]])


def smoothed(
    ranges: NDArray[np.floating[Any]],
    angles: NDArray[np.float64],
    max_range: float,
    half: int,
    tol: float,
    stride: int = 1,
) -> NDArray[np.float64]:
    """``ranges`` (float64) with the rays ``0, stride, 2 stride, ...`` smoothed over those rays
    (module docstring); the other rays are copied. ``half <= 0``: a float64 copy."""
    r = np.array(ranges, dtype=np.float64)
    if half <= 0 or r.size == 0:
        return r
    a = np.ascontiguousarray(angles, dtype=np.float64)
    if stride > 1:
        sub = np.ascontiguousarray(r[::stride])
        out = np.empty_like(sub)
        sa = np.ascontiguousarray(a[::stride])
        smooth_into(sub, sa, float(max_range), int(half), float(tol), out)
        r[::stride] = out
        return r
    out = np.empty_like(r)
    smooth_into(r, a, float(max_range), int(half), float(tol), out)
    return out


__all__ = ["smoothed"]
