"""Ground-truth occupancy of a scene on a map grid (numpy and scipy only, no simulator).

A cell is occupied when any obstacle overlaps its square with a positive area — so a 0.1 m wall
is never lost between 0.2 m cell centres, and an obstacle that only touches a cell's edge does not
mark it. Overlaps are computed analytically: box rectangles against the cell squares by index
arithmetic, cylinder discs by the distance from the disc centre to each square. Tables count
(the 0.174 m scan plane sees them). Arrays are indexed ``[iy, ix]``, row 0 = lowest y.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from youbot_logs.errors import InputError
from youbot_logs.frames import GridSpec
from youbot_logs.sim.scene import Scene

Mask = NDArray[np.bool_]

OVERLAP_EPS = 1e-6
"""Overlaps thinner than this (m) do not count: edges that coincide up to rounding only touch."""


def ground_truth(scene: Scene, spec: GridSpec) -> Mask:
    """Occupied cells (True) of ``scene`` on the grid ``spec``, shape ``spec.shape``."""
    n = spec.cells
    cx0, cy0 = spec.corner
    cpm = float(spec.cells_per_m)
    occ = np.zeros((n, n), dtype=np.bool_)
    if scene.boxes:
        b = np.asarray(scene.boxes, dtype=np.float64)
        x0 = b[:, 0] - b[:, 2] / 2.0
        x1 = b[:, 0] + b[:, 2] / 2.0
        y0 = b[:, 1] - b[:, 3] / 2.0
        y1 = b[:, 1] + b[:, 3] / 2.0
        ix0, ix1 = _index_range(x0, x1, cx0, cpm)
        iy0, iy1 = _index_range(y0, y1, cy0, cpm)
        occ |= _paint_rectangles(n, ix0, ix1, iy0, iy1)
    for cx, cy, r, _height in scene.cylinders:
        _paint_disc(occ, cx, cy, r, cx0, cy0, cpm)
    return occ


def reachable_free(occupied: Mask, start_cell: tuple[int, int]) -> Mask:
    """Free cells 4-connected to ``start_cell = (ix, iy)`` through free cells.

    Empty when the start cell is occupied; :class:`InputError` when it lies outside the grid.
    """
    occ = np.asarray(occupied, dtype=np.bool_)
    if occ.ndim != 2:
        raise InputError(f"occupied must be a 2-D array, got shape {occ.shape}")
    ix, iy = int(start_cell[0]), int(start_cell[1])
    rows, cols = occ.shape
    if not (0 <= ix < cols and 0 <= iy < rows):
        raise InputError(f"start cell {(ix, iy)} lies outside the {cols} x {rows} grid")
    if occ[iy, ix]:
        return np.zeros_like(occ)
    from youbot_logs.mapping.regions import connected_region

    return connected_region(~occ, iy, ix)


def _index_range(
    lo: NDArray[np.float64], hi: NDArray[np.float64], corner: float, cpm: float
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """First and last (inclusive) cell indices whose interval overlaps ``[lo, hi]`` by > eps."""
    first = np.floor((lo + OVERLAP_EPS - corner) * cpm).astype(np.int64)
    last = np.ceil((hi - OVERLAP_EPS - corner) * cpm).astype(np.int64) - 1
    return first, last


def _paint_rectangles(
    n: int,
    ix0: NDArray[np.int64],
    ix1: NDArray[np.int64],
    iy0: NDArray[np.int64],
    iy1: NDArray[np.int64],
) -> Mask:
    """Union of inclusive index rectangles, clipped to ``n x n``, via a 2-D difference array."""
    ix0, iy0 = np.maximum(ix0, 0), np.maximum(iy0, 0)
    ix1, iy1 = np.minimum(ix1, n - 1), np.minimum(iy1, n - 1)
    keep = (ix0 <= ix1) & (iy0 <= iy1)
    ix0, ix1, iy0, iy1 = ix0[keep], ix1[keep], iy0[keep], iy1[keep]
    diff = np.zeros((n + 1, n + 1), dtype=np.int32)
    np.add.at(diff, (iy0, ix0), 1)
    np.add.at(diff, (iy0, ix1 + 1), -1)
    np.add.at(diff, (iy1 + 1, ix0), -1)
    np.add.at(diff, (iy1 + 1, ix1 + 1), 1)
    count = diff.cumsum(axis=0).cumsum(axis=1)
    out: Mask = count[:n, :n] > 0
    return out


def _cells_between(lo: float, hi: float, corner: float, cpm: float, n: int) -> tuple[int, int]:
    """First and last (inclusive) cell indices, clipped to ``[0, n)``, of the cells an interval
    ``[lo, hi]`` may touch (empty when the first exceeds the last)."""
    return max(math.floor((lo - corner) * cpm), 0), min(math.ceil((hi - corner) * cpm) - 1, n - 1)


def _paint_disc(
    occ: Mask, cx: float, cy: float, r: float, corner_x: float, corner_y: float, cpm: float
) -> None:
    """Mark the cells whose square overlaps the disc (distance from centre to square < r)."""
    n = occ.shape[0]
    ix0, ix1 = _cells_between(cx - r, cx + r, corner_x, cpm, n)
    iy0, iy1 = _cells_between(cy - r, cy + r, corner_y, cpm, n)
    if ix0 > ix1 or iy0 > iy1:
        return
    res = 1.0 / cpm
    xs = np.arange(ix0, ix1 + 1, dtype=np.float64)
    ys = np.arange(iy0, iy1 + 1, dtype=np.float64)
    # Nearest point of each cell square to the disc centre, per axis.
    left, bottom = corner_x + xs * res, corner_y + ys * res
    dx = np.clip(cx, left, left + res) - cx
    dy = np.clip(cy, bottom, bottom + res) - cy
    rr = r - OVERLAP_EPS  # r * r, not r ** 2: Python's float power calls the C library's pow
    inside = dx[np.newaxis, :] ** 2 + dy[:, np.newaxis] ** 2 < rr * rr
    occ[iy0 : iy1 + 1, ix0 : ix1 + 1] |= inside


DISC_SAMPLES = 8
"""A cell a disc overlaps has its share counted on this many points a side (8 x 8)."""
SOLID = 0.1
"""The share of a cell an obstacle must fill for :func:`solid_truth` to call it solid."""


def solid_share(scene: Scene, spec: GridSpec) -> NDArray[np.float64]:
    """The share of each cell's area that obstacles fill (0-1), shape ``spec.shape``.

    A box's share of a cell is exact: the product of its overlaps with the cell along x and y
    over the cell's area (an overlap of at most :data:`OVERLAP_EPS` is none, as in
    :func:`ground_truth`). Boxes that overlap each other inside a cell count twice there (the
    sum is capped at 1), which happens where walls meet, in cells that are solid anyway. A
    disc's share is the fraction of ``DISC_SAMPLES`` x ``DISC_SAMPLES`` points of the cell
    inside it. Every cell with a positive share is occupied in :func:`ground_truth`; a cell
    an obstacle only clips (a wall face lying a millimetre past the cell's edge) is occupied
    there with a share near 0."""
    n = spec.cells
    cx0, cy0 = spec.corner
    cpm = float(spec.cells_per_m)
    res = 1.0 / cpm
    share = np.zeros((n, n), dtype=np.float64)
    for bx, by, bw, bh, *_ in scene.boxes:
        x0, x1 = bx - bw / 2.0, bx + bw / 2.0
        y0, y1 = by - bh / 2.0, by + bh / 2.0
        ix0, ix1 = _cells_between(x0, x1, cx0, cpm, n)
        iy0, iy1 = _cells_between(y0, y1, cy0, cpm, n)
        if ix0 > ix1 or iy0 > iy1:
            continue
        left = cx0 + np.arange(ix0, ix1 + 1, dtype=np.float64) * res
        bottom = cy0 + np.arange(iy0, iy1 + 1, dtype=np.float64) * res
        lx = np.minimum(x1, left + res) - np.maximum(x0, left)
        ly = np.minimum(y1, bottom + res) - np.maximum(y0, bottom)
        # overlaps of at most OVERLAP_EPS are rounding, as ground_truth takes them
        ox = np.where(lx > OVERLAP_EPS, np.minimum(lx, res), 0.0) * cpm
        oy = np.where(ly > OVERLAP_EPS, np.minimum(ly, res), 0.0) * cpm
        share[iy0 : iy1 + 1, ix0 : ix1 + 1] += oy[:, np.newaxis] * ox[np.newaxis, :]
    k = (np.arange(DISC_SAMPLES, dtype=np.float64) + 0.5) / DISC_SAMPLES * res
    for dcx, dcy, r, _height in scene.cylinders:
        ix0, ix1 = _cells_between(dcx - r, dcx + r, cx0, cpm, n)
        iy0, iy1 = _cells_between(dcy - r, dcy + r, cy0, cpm, n)
        if ix0 > ix1 or iy0 > iy1:
            continue
        xs = cx0 + np.arange(ix0, ix1 + 1, dtype=np.float64)[:, np.newaxis] * res + k  # (nx, k)
        ys = cy0 + np.arange(iy0, iy1 + 1, dtype=np.float64)[:, np.newaxis] * res + k  # (ny, k)
        dx2 = (xs - dcx) * (xs - dcx)
        dy2 = (ys - dcy) * (ys - dcy)
        inside = dy2[:, np.newaxis, :, np.newaxis] + dx2[np.newaxis, :, np.newaxis, :] < r * r
        share[iy0 : iy1 + 1, ix0 : ix1 + 1] += inside.mean(axis=(2, 3))
    out: NDArray[np.float64] = np.minimum(share, 1.0)
    return out


def solid_cells(scene: Scene, spec: GridSpec, solid: float = SOLID) -> Mask:
    """The cells that obstacles fill by at least ``solid`` of their area (all of them occupied
    in :func:`ground_truth`)."""
    out: Mask = solid_share(scene, spec) >= solid
    return out


def solid_truth(scene: Scene, spec: GridSpec, solid: float = SOLID) -> Mask:
    """The occupied cells of :func:`ground_truth` that obstacles fill by at least ``solid`` of
    their area: the truth against which a false-free rate counts holes in walls, not the cells
    a wall face only clips (which sensor and pose noise of a few millimetres decide)."""
    occ: Mask = ground_truth(scene, spec) & solid_cells(scene, spec, solid)
    return occ


__all__ = [
    "DISC_SAMPLES",
    "OVERLAP_EPS",
    "SOLID",
    "ground_truth",
    "reachable_free",
    "solid_cells",
    "solid_share",
    "solid_truth",
]
