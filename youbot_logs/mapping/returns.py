"""Lost returns: the no-return rays a scanner's dropouts make, told apart from open space.

A laser scanner reads *no return* (``+inf``, or a range beyond its limit, as REP 117 readers
treat it) where nothing lies within its range, and the map frees the cells along the whole
range. A real one also loses returns on dark and grazing surfaces (the URG-04LX's max-range
dropouts): such a ray stops at a wall, but read as no return it frees the cells behind it, the
wall cells included, and the space beyond, where a frontier then appears that no path reaches.

Open space shows as long runs of no-return rays (a doorway seen from 5 m spans some 20 rays of
the URG-04LX), a lost return as a ray or a few between rays that returned. So with
``mapping.dropout_max_rays = n > 0`` every run of at most ``n`` consecutive no-return rays with
a ray that returned on each side is taken for lost returns and left out of the update: it
frees nothing and marks nothing. ``n = 0`` (the default, the TRS project's) keeps every ray.
Pure numpy, no floating-point arithmetic (comparisons only), so the same on every CPU.

``mapping.max_laser_range_m = L > 0`` maps the rays only up to ``L``
(:meth:`~youbot_logs.config.MappingConfig.mapped_range`): the kernels take ``min(L,
range_max)`` for the scan's limit, so a return beyond ``L`` frees the cells up to ``L`` and
marks none. Lost returns are told from the scan's own limit first: a
return at 4 m is not a lost one for a map that stops at 2 m.
"""

from __future__ import annotations

from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from youbot_logs.errors import InputError

F64 = NDArray[np.float64]
R = TypeVar("R", bound=NDArray[np.floating[Any]])
"""The ranges' array type (float64, or a batch's float32), kept through :func:`kept_rays`."""
ANGLES_NOT_FINITE = "scan angles must be finite"


def nan_range(k: int) -> str:
    """What a scan whose first bad ray ``k`` is NaN is refused with."""
    return f"scan ranges contain NaN (first at ray {k})"


def negative_range(k: int, value: float) -> str:
    """What a scan whose first bad ray ``k`` is negative is refused with."""
    return f"scan ranges must be >= 0 (ray {k} has {value})"


def check_rays(ranges: NDArray[np.floating], angles: F64, stride: int) -> None:
    """Refuse the rays ``0, stride, ...`` as the map kernels do (the first NaN or negative range,
    in ray order, then any angle that is not finite), with their words: for an update that
    leaves rays out before the kernel sees them, which would name another ray or miss it."""
    r, a = ranges[::stride], angles[::stride]
    bad = np.isnan(r) | (r < 0)
    if bad.any():
        i = int(np.argmax(bad))
        k = i * stride
        raise InputError(nan_range(k) if np.isnan(r[i]) else negative_range(k, float(r[i])))
    if not np.isfinite(a).all():
        raise InputError(ANGLES_NOT_FINITE)


def lost_returns(
    ranges: NDArray[np.floating], max_range: float, max_run: int
) -> NDArray[np.bool_] | None:
    """The rays of ``ranges`` taken for lost returns (module docstring): each run of at most
    ``max_run`` no-return rays (``> max_range``, compared in float64; NaN is not one) between two
    rays that returned. None when there is none, or ``max_run <= 0``."""
    if max_run <= 0 or ranges.size == 0:
        return None
    lost = np.greater(ranges, np.float64(max_range))
    if not lost.any():
        return None
    n = lost.size
    edge = np.diff(lost.view(np.int8), prepend=np.int8(0), append=np.int8(0))
    starts = np.flatnonzero(edge == 1)
    ends = np.flatnonzero(edge == -1)  # one past each run
    inner = (starts > 0) & (ends < n) & (ends - starts <= max_run)
    if not inner.any():
        return None
    mark = np.zeros(n + 1, dtype=np.int64)
    mark[starts[inner]] += 1  # runs are disjoint: no index twice
    mark[ends[inner]] -= 1
    out: NDArray[np.bool_] = np.cumsum(mark[:n]) > 0
    return out


def kept_rays(
    ranges: R, angles: F64, max_range: float, max_run: int, stride: int
) -> tuple[R, F64, int]:
    """``(ranges, angles, stride)`` as the map update takes them: unchanged when ``max_run <=
    0``; else the rays ``0, stride, 2 stride, ...`` less the lost returns among them, with
    stride 1 (the runs are those of the rays the update uses). The rays are checked first
    (:func:`check_rays`), so that a bad one is named as the kernel names it."""
    if max_run <= 0:
        return ranges, angles, stride
    check_rays(ranges, angles, stride)
    if stride > 1:
        ranges, angles = cast(R, ranges[::stride]), angles[::stride]
    lost = lost_returns(ranges, max_range, max_run)
    if lost is not None:
        keep = ~lost
        ranges, angles = cast(R, ranges[keep]), angles[keep]
    return ranges, angles, 1


__all__ = ["check_rays", "kept_rays", "lost_returns", "nan_range", "negative_range"]
