"""A scan's ranges smoothed along the scan, compiled (see :mod:`youbot_logs.mapping.smoothing`).

Each hit is replaced by the range at which its ray meets the straight line fitted to a window of
neighbouring hits. In the laser frame a line at distance ``d`` with normal angle ``phi`` is
``1 / r = A cos(a) + B sin(a)`` (``A = cos(phi) / d``, ``B = sin(phi) / d``), so the fit is
linear: weighted least squares of ``1 / r_j`` on ``(cos a_j, sin a_j)`` with weights ``r_j^4``
(a range error ``e`` moves ``1 / r`` by ``e / r^2``, so these weights make it least squares in
the ranges). Three windows of ``2 h + 1`` rays are tried for each ray, centred and ending at it
on either side. Each is scored by its mean squared range residual, the centred one's halved (it
predicts its middle ray best, so it stays unless a side window fits clearly better), and the
lowest score wins: an edge-preserving choice, since at a corner or the end of a wall one of the
side windows lies on one surface only.
Plain scalar arithmetic in a fixed order (no ``fastmath``): the same bits on every CPU.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from youbot_logs import _pmath_nb  # noqa: F401  (registers pmath's kernels with numba)
from youbot_logs import pmath as _pm
from youbot_logs.mapping.kernels._jit import jit

F64 = NDArray[np.float64]


@jit
def smooth_into(ranges: F64, angles: F64, max_range: float, half: int, tol: float, out: F64) -> int:
    """Write the smoothed ``ranges`` into ``out`` (same length); return how many changed.

    A ray is smoothed when it is a hit (``0 < r <= max_range``), some window of ``2 half + 1``
    consecutive rays around it holds hits only, the winning window's score (module docstring)
    is at most ``(tol * max(1, r))^2`` (an RMS residual up to ``tol * max(1, r)`` for a side
    window, ``sqrt(2)`` times that for the centred one), and the fitted line meets the ray in
    front of the laser and within ``max_range``, at most twice ``tol * max(1, r)`` from the
    measured range; every other value is copied unchanged (NaN and negative ranges too, for the
    map kernels to refuse).
    """
    n = ranges.shape[0]
    c = np.empty(n)
    s = np.empty(n)
    good = np.empty(n, dtype=np.bool_)
    for j in range(n):
        rj = ranges[j]
        s[j], c[j] = _pm.sincos(angles[j])
        good[j] = rj > 0.0 and rj <= max_range and math.isfinite(s[j])
    # runs[j]: how many consecutive good rays end at j
    run = np.zeros(n, dtype=np.int64)
    for j in range(n):
        if good[j]:
            run[j] = (run[j - 1] + 1) if j > 0 else 1
    width = 2 * half + 1
    changed = 0
    for k in range(n):
        rk = ranges[k]
        out[k] = rk
        if not good[k] or half <= 0:
            continue
        best_ms = math.inf
        best_r = rk
        for w in range(3):
            lo = k - half if w == 0 else (k - 2 * half if w == 1 else k)
            hi = lo + width - 1
            if lo < 0 or hi >= n or run[hi] < width:
                continue
            scc = 0.0
            scs = 0.0
            sss = 0.0
            scy = 0.0
            ssy = 0.0
            for j in range(lo, hi + 1):
                rj = ranges[j]
                r2 = rj * rj
                wj = r2 * r2
                yj = 1.0 / rj
                cj = c[j]
                sj = s[j]
                scc += wj * cj * cj
                scs += wj * cj * sj
                sss += wj * sj * sj
                scy += wj * cj * yj
                ssy += wj * sj * yj
            det = scc * sss - scs * scs
            if not det > 0.0:
                continue
            a = (scy * sss - ssy * scs) / det
            b = (ssy * scc - scy * scs) / det
            ms = 0.0
            for j in range(lo, hi + 1):
                q = a * c[j] + b * s[j]
                if not q > 0.0:
                    ms = math.inf
                    break
                e = ranges[j] - 1.0 / q
                ms += e * e
            ms = ms / width
            qk = a * c[k] + b * s[k]
            if w == 0:
                # the centred window predicts its middle ray best: it stays unless a side
                # window fits clearly better (a corner or an edge inside it)
                ms = ms * 0.5
            if ms < best_ms and qk > 0.0:
                best_ms = ms
                best_r = 1.0 / qk
        lim = tol * (rk if rk > 1.0 else 1.0)
        if best_ms <= lim * lim and abs(best_r - rk) <= 2.0 * lim and best_r <= max_range:
            out[k] = best_r
            if best_r != rk:
                changed += 1
    return changed


__all__ = ["smooth_into"]
