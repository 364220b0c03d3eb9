"""Rays, scans and batches of scans into one map, compiled (see
:mod:`youbot_logs.mapping.kernels`).

The update (``per_cell`` or not, a minimum chord or none) picks one of four ray loops
(:func:`youbot_logs.mapping.kernels.walk.rays_of`). Each pair has its own compiled entry points
(:func:`kernels`), where the pair is a constant of the closure and numba prunes the other
loops' calls before typing: a command compiles (and loads from the cache) the one loop its
configuration uses, not all four. :func:`insert_rays`, :func:`insert_scan` and
:func:`insert_batch` take the update as arguments and call that pair's entry point."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from youbot_logs.mapping.kernels._jit import inline, jit
from youbot_logs.mapping.kernels.rays import scan_code, scan_endpoints
from youbot_logs.mapping.kernels.walk import FREE, MARKS, clamp, rays_of, scan_box, walk_scratch

F64 = NDArray[np.float64]


# the ray loop of each update (.walk.rays_of)
_RAYS_FREE = rays_of(FREE, False)
_RAYS_MARKS = rays_of(MARKS, False)
_RAYS_FREE_CHORD = rays_of(FREE, True)
_RAYS_MARKS_CHORD = rays_of(MARKS, True)


@inline
def _insert_rays(
    logodds: NDArray[np.int16],
    gx0: float,
    gy0: float,
    g1x: F64,
    g1y: F64,
    hit: NDArray[np.bool_],
    l_free: int,
    l_end: int,
    l_occ: int,
    lo: int,
    hi: int,
    per_cell: bool,
    chord: bool,
    min_chord: float,
    box: NDArray[np.int64],
    r0: int,
    r1: int,
) -> None:
    """:func:`insert_rays`, with ``chord`` = ``min_chord > 0`` (both constants where it is
    inlined: the loops of the other updates are pruned).

    Integrate rays from ``(gx0, gy0)`` to ``(g1x[k], g1y[k])`` into ``logodds`` in place.

    ``box`` (4 int64) receives ``(y0, y1, x0, x1)``: half-open cell ranges, clipped to the map,
    holding every cell a ray can touch (the box of the start and end cells: a walk never
    leaves it); all 0 without rays. ``per_cell`` marks cells in an array of that box only, so
    its cost follows the scan's extent, not the map's size.

    ``min_chord > 0`` (grid units): a cell the ray crosses over a shorter length than that (it
    clips a corner of the cell) gets no free update from it. The length is ``(t_out - t_in) *
    L``, the ray's parameters where it leaves and entered the cell (0 at the start, 1 at the
    end, else the crossing parameters below) times its length ``L = sqrt(dx^2 + dy^2)``.

    Each ray is walked (:func:`youbot_logs.mapping.kernels.walk.rays_of`) over its stretch in the
    map only: every cell in the map gets the updates the whole walk gives it, in the same order.

    Only the cells of rows ``r0 .. r1 - 1`` are updated (each ray's stretch in those rows, the
    hits there; ``box`` is the whole scan's all the same): calls on disjoint bands that cover
    the rows leave the map as one call over all of them does.
    """
    h, w = logodds.shape
    n = g1x.shape[0]
    scan_box(gx0, gy0, g1x, g1y, h, w, box)
    b0 = max(r0, 0)
    b1 = min(r1, h)
    if box[1] <= b0 or box[0] >= b1:
        return  # no cell of the scan in the band
    mbox = box  # per_cell: the marks of the box's rows in the band
    if box[0] < b0 or box[1] > b1:
        mbox = np.empty(4, np.int64)
        mbox[0] = max(box[0], b0)
        mbox[1] = min(box[1], b1)
        mbox[2] = box[2]
        mbox[3] = box[3]
    by0 = mbox[0]
    bx0 = mbox[2]
    bh = max(mbox[1] - by0, 0)
    bw = max(mbox[3] - bx0, 0)
    size = bh * bw if per_cell else 1
    marks = np.zeros(size, np.uint8)  # per_cell: the box's cells, 2 for a hit's end
    touched = np.empty(size + 1, np.int32)  # the marked ones, in order (room for one more)
    ts, ramp = walk_scratch(h, w)
    flat = logodds.reshape(h * w)
    a = (flat, marks, touched, ts, ramp, gx0, gy0, g1x, g1y, hit)
    lv = (l_free, lo, hi, 0, 0, 0)
    ends = (l_end, 0)
    if chord:  # one branch on each constant: numba prunes on a name, not on `a and b`
        if per_cell:
            m = _RAYS_MARKS_CHORD(*a, lv, ends, h, w, b0, b1, mbox, min_chord)
        else:
            m = _RAYS_FREE_CHORD(*a, lv, ends, h, w, b0, b1, mbox, min_chord)
    elif per_cell:
        m = _RAYS_MARKS(*a, lv, ends, h, w, b0, b1, mbox, 0.0)
    else:
        m = _RAYS_FREE(*a, lv, ends, h, w, b0, b1, mbox, 0.0)
    if per_cell:
        for j in range(m):
            idx = touched[j]
            my = idx // bw
            u = np.uint64((by0 + my) * w + (bx0 + idx - my * bw))
            if marks[np.uint64(idx)] == 2:
                flat[u] = np.int16(clamp(int(flat[u]) + l_end, lo, hi))
                flat[u] = np.int16(clamp(int(flat[u]) + l_occ, lo, hi))
            else:
                flat[u] = np.int16(clamp(int(flat[u]) + l_free, lo, hi))
    else:
        for k in range(n):
            if hit[k]:
                cx = math.floor(g1x[k])
                cy = math.floor(g1y[k])
                if 0 <= cx < w and b0 <= cy < b1:
                    u = np.uint64(cy * w + cx)
                    flat[u] = np.int16(clamp(int(flat[u]) + l_occ, lo, hi))


@inline
def _insert_scan(
    logodds: NDArray[np.int16],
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
    l_free: int,
    l_end: int,
    l_occ: int,
    lo: int,
    hi: int,
    per_cell: bool,
    chord: bool,
    min_chord: float,
    box: NDArray[np.int64],
) -> int:
    """:func:`insert_scan` (``chord`` as :func:`_insert_rays` takes it).

    One scan in one call: check the ranges and angles, :func:`scan_endpoints`, then
    :func:`insert_rays` from the laser cell ``((x - ox) + half) * cpm`` (likewise y), every row.

    Returns 0, or (nothing inserted) ``k + 1`` when ray ``k`` is the first NaN range,
    ``n + k + 1`` when it is the first negative one (no NaN), ``2 n + 1`` for a non-finite
    angle (``n`` rays)."""
    code: int = scan_code(ranges, angles)
    if code != 0:
        return code
    g1x, g1y, hit = scan_endpoints(
        x, y, yaw, ox, oy, half, cpm, ranges, angles, max_range, stride, hit_offset
    )
    gx0 = ((x - ox) + half) * cpm
    gy0 = ((y - oy) + half) * cpm
    h = logodds.shape[0]
    _insert_rays(
        logodds, gx0, gy0, g1x, g1y, hit, l_free, l_end, l_occ, lo, hi, per_cell, chord,
        min_chord, box, 0, h,
    )  # fmt: skip
    return 0


@inline
def _insert_batch(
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
    chord: bool,
    min_chord: float,
    r0: int,
    r1: int,
    snap_at: NDArray[np.int64],
    snaps: NDArray[np.int16],
    boxes: NDArray[np.int64],
    status: NDArray[np.int64],
) -> None:
    """:func:`insert_batch` (``chord`` as :func:`_insert_rays` takes it).

    Insert scans ``0 .. n-1`` into ``logodds`` in place: scan ``i`` at the laser pose
    ``poses[i]`` = ``(x, y, yaw)``, its ``m = r_off[i + 1] - r_off[i]`` ranges
    ``ranges[r_off[i]:r_off[i + 1]]`` along ``angles[a_off[i]:a_off[i] + m]``, its range limit
    ``max_ranges[i]``; ``boxes[i]`` receives scan
    ``i``'s box (see :func:`insert_rays`). ``snaps[s]`` receives a copy of the grid as it
    is after the first ``snap_at[s]`` scans (``snap_at`` non-decreasing, in ``0 .. n``).

    ``status`` (2 int64) receives ``(i, code)``: the first scan ``i`` whose values are refused,
    with :func:`insert_scan`'s code (nothing of it is inserted, no later scan is
    tried and no later copy taken), else ``(n, 0)``.

    Only the cells of rows ``r0 .. r1 - 1`` are updated and copied (:func:`insert_rays`);
    ``boxes`` and ``status`` are the same for every band. A cell gets its updates in the order
    of the whole batch, so calls on disjoint bands covering the rows (on threads of their own)
    leave the map and the copies as one call over all rows does."""
    k = snap_at.shape[0]
    b0 = max(r0, 0)
    b1 = min(r1, logodds.shape[0])
    s = 0
    for i in range(n):
        while s < k and snap_at[s] == i:
            snaps[s, b0:b1, :] = logodds[b0:b1, :]
            s += 1
        q0 = r_off[i]
        m = r_off[i + 1] - q0
        a0 = a_off[i]
        rs = ranges[q0 : q0 + m]
        an = angles[a0 : a0 + m]
        code = scan_code(rs, an)  # insert_scan's steps, in the band
        if code == 0:
            x = poses[i, 0]
            y = poses[i, 1]
            g1x, g1y, hit = scan_endpoints(
                x, y, poses[i, 2], ox, oy, half, cpm, rs, an, max_ranges[i], stride, hit_offset
            )
            gx0 = ((x - ox) + half) * cpm
            gy0 = ((y - oy) + half) * cpm
            _insert_rays(
                logodds, gx0, gy0, g1x, g1y, hit, l_free, l_end, l_occ, lo, hi, per_cell, chord,
                min_chord, boxes[i], b0, b1,
            )  # fmt: skip
        if code != 0:
            status[0] = i
            status[1] = code
            return
    while s < k:
        snaps[s, b0:b1, :] = logodds[b0:b1, :]
        s += 1
    status[0] = n
    status[1] = 0


@dataclass(frozen=True)
class Kernels:
    """The compiled entry points of one update (:func:`kernels`): :func:`insert_rays`,
    :func:`insert_scan` and :func:`insert_batch` without their ``per_cell`` argument."""

    insert_rays: Callable[..., None]
    insert_scan: Callable[..., int]
    insert_batch: Callable[..., None]


@functools.cache
def kernels(per_cell: bool, chord: bool) -> Kernels:
    """The entry points of the update ``per_cell`` / ``chord`` (a minimum chord), compiled on
    their first call (and cached on disk) with only that update's ray loop."""

    @jit
    def rays(
        logodds: NDArray[np.int16],
        gx0: float,
        gy0: float,
        g1x: F64,
        g1y: F64,
        hit: NDArray[np.bool_],
        l_free: int,
        l_end: int,
        l_occ: int,
        lo: int,
        hi: int,
        min_chord: float,
        box: NDArray[np.int64],
        r0: int,
        r1: int,
    ) -> None:
        _insert_rays(
            logodds, gx0, gy0, g1x, g1y, hit, l_free, l_end, l_occ, lo, hi, per_cell, chord,
            min_chord, box, r0, r1,
        )  # fmt: skip

    @jit
    def scan(
        logodds: NDArray[np.int16],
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
        l_free: int,
        l_end: int,
        l_occ: int,
        lo: int,
        hi: int,
        min_chord: float,
        box: NDArray[np.int64],
    ) -> int:
        return _insert_scan(  # type: ignore[no-any-return]
            logodds, x, y, yaw, ox, oy, half, cpm, ranges, angles, max_range, stride,
            hit_offset, l_free, l_end, l_occ, lo, hi, per_cell, chord, min_chord, box,
        )  # fmt: skip

    @jit
    def batch(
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
        min_chord: float,
        r0: int,
        r1: int,
        snap_at: NDArray[np.int64],
        snaps: NDArray[np.int16],
        boxes: NDArray[np.int64],
        status: NDArray[np.int64],
    ) -> None:
        _insert_batch(
            logodds, poses, ranges, r_off, angles, a_off, max_ranges, n, ox, oy, half, cpm,
            stride, hit_offset, l_free, l_end, l_occ, lo, hi, per_cell, chord, min_chord, r0,
            r1, snap_at, snaps, boxes, status,
        )  # fmt: skip

    return Kernels(rays, scan, batch)


def insert_rays(
    logodds: NDArray[np.int16],
    gx0: float,
    gy0: float,
    g1x: F64,
    g1y: F64,
    hit: NDArray[np.bool_],
    l_free: int,
    l_end: int,
    l_occ: int,
    lo: int,
    hi: int,
    per_cell: bool,
    min_chord: float,
    box: NDArray[np.int64],
    r0: int,
    r1: int,
) -> None:
    """Integrate rays (grid units) into ``logodds`` in place: :func:`_insert_rays`, compiled for
    the update ``per_cell`` / ``min_chord > 0`` (:func:`kernels`)."""
    kernels(bool(per_cell), min_chord > 0.0).insert_rays(
        logodds, gx0, gy0, g1x, g1y, hit, l_free, l_end, l_occ, lo, hi, min_chord, box, r0, r1
    )


def insert_scan(
    logodds: NDArray[np.int16],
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
    l_free: int,
    l_end: int,
    l_occ: int,
    lo: int,
    hi: int,
    per_cell: bool,
    min_chord: float,
    box: NDArray[np.int64],
) -> int:
    """One scan into ``logodds`` (:func:`_insert_scan`'s checks, endpoints, rays and status
    code), compiled for its update (:func:`kernels`)."""
    return kernels(bool(per_cell), min_chord > 0.0).insert_scan(
        logodds, x, y, yaw, ox, oy, half, cpm, ranges, angles, max_range, stride, hit_offset,
        l_free, l_end, l_occ, lo, hi, min_chord, box,
    )  # fmt: skip


def insert_batch(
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
    r0: int,
    r1: int,
    snap_at: NDArray[np.int64],
    snaps: NDArray[np.int16],
    boxes: NDArray[np.int64],
    status: NDArray[np.int64],
) -> None:
    """Scans ``0 .. n-1`` into ``logodds`` with copies and a row band (:func:`_insert_batch`),
    compiled for their update (:func:`kernels`); the GIL is released while it runs."""
    kernels(bool(per_cell), min_chord > 0.0).insert_batch(
        logodds, poses, ranges, r_off, angles, a_off, max_ranges, n, ox, oy, half, cpm, stride,
        hit_offset, l_free, l_end, l_occ, lo, hi, min_chord, r0, r1, snap_at, snaps, boxes,
        status,
    )  # fmt: skip


__all__ = ["Kernels", "insert_batch", "insert_rays", "insert_scan", "kernels"]
