"""Two maps of one geometry in one walk, split in row bands over threads, compiled.

A vs B on one bag (:class:`youbot_logs.mapping.pair.PairBatch`): two configurations that differ
only in their levels walk the same cells, so one walk updates both, their levels interleaved
cell by cell (``pair[y, x, 0]`` is A's, ``pair[y, x, 1]`` B's: one cache line serves both).
The walk of a scan is split in row bands ``[r0, r1)``, one per thread: every cell lies in one
band and its updates keep their order, so the maps end exactly as :func:`.single.insert_batch`
leaves them, one configuration at a time (tested).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from youbot_logs.mapping.kernels._jit import inline, jit
from youbot_logs.mapping.kernels.rays import scan_code, scan_endpoints
from youbot_logs.mapping.kernels.walk import PAIR, clamp, rays_of, scan_box, walk_scratch

F64 = NDArray[np.float64]

_RAYS_PAIR = rays_of(PAIR, False)
"""The ray loop of a pair (:func:`.walk.rays_of`)."""


@inline
def _add2(
    pair: NDArray[np.int16], u: int, da: int, la: NDArray[np.int64], db: int, lb: NDArray[np.int64]
) -> None:
    """``da`` / ``db`` into cell ``u``'s two levels, clamped (``la`` / ``lb``: the levels,
    ``[free, end, occ, lo, hi]``)."""
    v = np.uint64(2 * u)
    pair[v] = np.int16(clamp(int(pair[v]) + da, la[3], la[4]))
    pair[v + np.uint64(1)] = np.int16(clamp(int(pair[v + np.uint64(1)]) + db, lb[3], lb[4]))


@jit  # called once a scan and band
def _pair_rays(
    pair: NDArray[np.int16],
    h: int,
    w: int,
    gx0: float,
    gy0: float,
    g1x: F64,
    g1y: F64,
    hit: NDArray[np.bool_],
    la: NDArray[np.int64],
    lb: NDArray[np.int64],
    r0: int,
    r1: int,
    ts: F64,
    ramp: F64,
) -> None:
    """The rays of one scan (:func:`.single.insert_rays`, ``per_ray``, ``min_chord = 0``) into
    both levels of ``pair`` (flat, ``h x w`` cells of two values), only their cells in the
    map's columns and in rows ``r0 .. r1 - 1``: the free walk and a hit's ``l_end`` at its end
    cell, ray by ray (the single map's walk, :func:`.walk.rays_of`, over each ray's stretch in
    the band: every cell gets the updates the whole walk gives it, and no step is taken outside
    the band), then its hits' ``l_occ``."""
    b0 = max(r0, 0)
    b1 = min(r1, h)
    lv = (la[0], la[3], la[4], lb[0], lb[3], lb[4])
    unused = np.zeros(4, np.int64)  # the walk's marks and box: a single map's, per_cell only
    _RAYS_PAIR(
        pair, unused.view(np.uint8), unused.view(np.int32), ts, ramp, gx0, gy0, g1x, g1y,
        hit, lv, (la[1], lb[1]), h, w, b0, b1, unused, 0.0,
    )  # fmt: skip
    for k in range(g1x.shape[0]):
        if hit[k]:
            cx = math.floor(g1x[k])
            cy = math.floor(g1y[k])
            if 0 <= cx < w and b0 <= cy < b1:
                _add2(pair, cy * w + cx, la[2], la, lb[2], lb)


@jit
def insert_rays_pair(
    pair: NDArray[np.int16],
    gx0: float,
    gy0: float,
    g1x: F64,
    g1y: F64,
    hit: NDArray[np.bool_],
    la: NDArray[np.int64],
    lb: NDArray[np.int64],
    r0: int,
    r1: int,
) -> None:
    """:func:`.single.insert_rays` of one scan's rays (grid units) into the cells of rows ``r0 ..
    r1 - 1`` of both maps of ``pair`` (``(h, w, 2)``): what :func:`insert_pair_batch` does per
    scan."""
    h = pair.shape[0]
    w = pair.shape[1]
    ts, ramp = walk_scratch(h, w)
    _pair_rays(pair.reshape(h * w * 2), h, w, gx0, gy0, g1x, g1y, hit, la, lb, r0, r1, ts, ramp)


@jit
def insert_pair_batch(
    pair: NDArray[np.int16],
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
    la: NDArray[np.int64],
    lb: NDArray[np.int64],
    r0: int,
    r1: int,
    boxes: NDArray[np.int64],
    status: NDArray[np.int64],
) -> None:
    """:func:`.single.insert_batch` (no copies) into the two interleaved maps ``pair`` (``(h, w,
    2)`` int16; ``la`` / ``lb`` the two maps' levels ``[free, end, occ, lo, hi]``), the cells of
    rows ``r0 .. r1 - 1`` only; ``boxes`` and ``status`` as :func:`.single.insert_batch` gives
    them.

    First the endpoints and boxes of the scans (up to the first refused one), then the scans in
    order, each its rays in order (:func:`_pair_rays`), then its hits' ``l_occ``. A cell gets its
    updates in the order of the whole batch, so calls on disjoint bands covering the map (on
    threads of their own) give :func:`.single.insert_batch`'s maps, each with its levels."""
    h = pair.shape[0]
    w = pair.shape[1]
    flat = pair.reshape(h * w * 2)
    m_off = np.zeros(n + 1, np.int64)
    for i in range(n):
        m_off[i + 1] = m_off[i] + (r_off[i + 1] - r_off[i] + stride - 1) // stride
    g1x = np.empty(m_off[n], np.float64)
    g1y = np.empty(m_off[n], np.float64)
    hit = np.empty(m_off[n], np.bool_)
    start = np.empty((n, 2), np.float64)
    done = n
    code = 0
    for i in range(n):
        q0 = r_off[i]
        m = r_off[i + 1] - q0
        a0 = a_off[i]
        rs = ranges[q0 : q0 + m]
        an = angles[a0 : a0 + m]
        code = scan_code(rs, an)
        if code != 0:
            done = i
            break
        x = poses[i, 0]
        y = poses[i, 1]
        ex, ey, hh = scan_endpoints(
            x, y, poses[i, 2], ox, oy, half, cpm, rs, an, max_ranges[i], stride, hit_offset
        )
        k0 = m_off[i]
        for k in range(ex.shape[0]):
            g1x[k0 + k] = ex[k]
            g1y[k0 + k] = ey[k]
            hit[k0 + k] = hh[k]
        start[i, 0] = ((x - ox) + half) * cpm
        start[i, 1] = ((y - oy) + half) * cpm
        scan_box(start[i, 0], start[i, 1], ex, ey, h, w, boxes[i])
    ts, ramp = walk_scratch(h, w)
    for i in range(done):
        if boxes[i, 1] <= r0 or boxes[i, 0] >= r1:
            continue  # no ray of scan i has a cell in the band
        k0 = m_off[i]
        k1 = m_off[i + 1]
        _pair_rays(
            flat,
            h,
            w,
            start[i, 0],
            start[i, 1],
            g1x[k0:k1],
            g1y[k0:k1],
            hit[k0:k1],
            la,
            lb,
            r0,
            r1,
            ts,
            ramp,
        )
    status[0] = done
    status[1] = code


__all__ = ["insert_pair_batch", "insert_rays_pair"]
