"""A scan's rays, compiled: its values checked, its endpoints in grid units, the REP 117 filter
of a foreign scan, and its hits in GPS (see :mod:`youbot_logs.mapping.kernels`)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from youbot_logs import _pmath_nb  # noqa: F401  (registers pmath's kernels with numba)
from youbot_logs import pmath as _pm
from youbot_logs.mapping.kernels._jit import inline, jit

F64 = NDArray[np.float64]

_INV_PIO2 = _pm._INV_PIO2
_TRIG_LIMIT = _pm._TRIG_LIMIT
_NAN = _pm._NAN


@inline
def sincos_bf(th: float) -> tuple[float, float]:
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


@jit
def endpoints_into(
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

    The sine and cosine are :func:`sincos_bf`'s (``sincos`` without branches, inlined, so
    that the loop vectorizes).
    """
    for j in range(ranges.shape[0]):
        r = ranges[j]
        h = r <= max_range
        # a negative offset stops at the laser (max: the same bits for r + offset >= 0)
        r = max(r + hit_offset, 0.0) if h else max_range
        th = yaw + angles[j]
        sn, cs = sincos_bf(th)
        ex = x + r * cs
        ey = y + r * sn
        g1x[j] = ((ex - ox) + half) * cpm
        g1y[j] = ((ey - oy) + half) * cpm
        hit[j] = h


@jit
def scan_endpoints(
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
    a hit's ``r`` is its range plus ``hit_offset``, and at least 0 (``r + 0.0`` is ``r``: the
    seed's endpoints).
    The sine and cosine are :func:`youbot_logs.pmath.sincos`'s, bit for bit.
    """
    n = ranges.shape[0]
    m = (n + stride - 1) // stride
    g1x = np.empty(m, np.float64)
    g1y = np.empty(m, np.float64)
    hit = np.empty(m, np.bool_)
    if stride == 1:
        endpoints_into(
            x, y, yaw, ox, oy, half, cpm, ranges, angles, max_range, hit_offset, g1x, g1y, hit
        )
    else:
        rs = np.empty(m, np.float64)
        an = np.empty(m, np.float64)
        for j in range(m):
            rs[j] = ranges[j * stride]
            an[j] = angles[j * stride]
        endpoints_into(x, y, yaw, ox, oy, half, cpm, rs, an, max_range, hit_offset, g1x, g1y, hit)
    return g1x, g1y, hit


@inline
def scan_code(ranges: F64, angles: F64) -> int:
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


@jit
def usable_rays(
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


@jit
def hits_to_gps(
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
    :func:`sincos_bf`'s, the branch-free form of the same function, taken once for a run of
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
                sn, cs = sincos_bf(angles[a0 + j])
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


__all__ = [
    "endpoints_into",
    "hits_to_gps",
    "scan_code",
    "scan_endpoints",
    "sincos_bf",
    "usable_rays",
]
