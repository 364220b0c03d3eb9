"""Inflation for navigation: a grey-scale max filter over a disk (MATLAB ``inflate``)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs.errors import InputError

_RADIUS_TOLERANCE = 1e-9


def inflation_radius_cells(radius_m: float, cells_per_m: int) -> int:
    """``ceil(radius_m * cells_per_m)``: the disk radius in cells.

    The product is rounded to 9 decimals first so that binary noise does not add a cell
    (``0.6 * 5 == 3.0000000000000004`` gives 3, not 4).
    """
    if not math.isfinite(radius_m) or radius_m < 0:
        raise InputError(f"inflation radius {radius_m} m must be finite and non-negative")
    if cells_per_m <= 0:
        raise InputError(f"cells_per_m = {cells_per_m} must be positive")
    x = radius_m * cells_per_m
    return math.ceil(x - _RADIUS_TOLERANCE * max(1.0, x))


def disk(radius_cells: int) -> NDArray[np.bool_]:
    """Footprint ``(2r+1, 2r+1)``: cells whose centre lies within ``r`` cells of the centre."""
    r = int(radius_cells)
    d = np.arange(-r, r + 1)
    return (d[:, None] ** 2 + d[None, :] ** 2) <= r * r


def inflate(prob: ArrayLike, radius_cells: int) -> NDArray[np.float64]:
    """Grey-scale dilation of a probability grid: each cell takes the maximum over the disk.

    Higher probabilities spread by ``radius_cells`` (a cell ``(dx, dy)`` away is in the disk iff
    ``dx**2 + dy**2 <= radius_cells**2``); cells outside the map contribute nothing. Returns a
    new float64 array; ``radius_cells = 0`` is a copy.
    """
    p = np.asarray(prob, dtype=np.float64)
    if p.ndim != 2:
        raise InputError(f"inflate expects a 2-D probability grid, got shape {p.shape}")
    if isinstance(radius_cells, bool) or not isinstance(radius_cells, int | np.integer):
        raise InputError(f"inflation radius must be an integer number of cells: {radius_cells!r}")
    if radius_cells < 0:
        raise InputError(f"inflation radius {radius_cells} cells must be non-negative")
    if np.isnan(p).any():
        raise InputError("inflate: the probability grid contains NaN")
    if radius_cells == 0 or p.size == 0:
        return p.copy()
    r = int(radius_cells)
    # Where every cell of a disk is exactly 0.5 (untouched map) the maximum is 0.5: filter only
    # the box round the other cells (grown by r; the disks reach r further into the map).
    # The same values as filtering the whole grid, many times faster on a mostly unknown map.
    touched = p != 0.5
    rows = np.flatnonzero(touched.any(axis=1))
    if rows.size == 0:
        return p.copy()
    cols = np.flatnonzero(touched.any(axis=0))
    h, w = p.shape
    y0, y1 = max(int(rows[0]) - r, 0), min(int(rows[-1]) + r + 1, h)
    x0, x1 = max(int(cols[0]) - r, 0), min(int(cols[-1]) + r + 1, w)
    from youbot_logs.mapping.kernels.disk import disk_max

    out = np.full(p.shape, 0.5, dtype=np.float64)
    disk_max(np.ascontiguousarray(p), out, r, y0, y1, x0, x1)  # compiled: no scipy
    return out


__all__ = ["disk", "inflate", "inflation_radius_cells"]


def traversable(
    logodds: NDArray[np.int16], radius_cells: int, unknown_is_free: bool = False
) -> NDArray[np.bool_]:
    """Cells whose inflated probability is below 0.5 (``<= 0.5`` with ``unknown_is_free``).

    Exactly ``inflate(p, r) < 0.5`` (resp. ``<= 0.5``), computed from the log-odds levels by a
    binary dilation of the blocking cells (the compiled :func:`traversable_window` kernel),
    restricted to the bounding box of the cells that can come out traversable: many times
    faster than the grey-scale filter on a mostly unknown map.
    """
    lo = np.asarray(logodds)
    blocking = lo > 0 if unknown_is_free else lo >= 0
    out = np.zeros(lo.shape, dtype=np.bool_)
    candidates = ~blocking
    rows = np.flatnonzero(candidates.any(axis=1))
    if rows.size == 0:
        return out
    cols = np.flatnonzero(candidates.any(axis=0))
    r = int(radius_cells)
    if r <= 0:
        return candidates
    # Outside the box every cell blocks (False there); the kernel itself reads the blocking
    # cells up to r outside the box.
    box = (int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1)
    traversable_window(lo, out, r, unknown_is_free, box)
    return out


def traversable_window(
    logodds: NDArray[np.int16],
    out: NDArray[np.bool_],
    radius_cells: int,
    unknown_is_free: bool,
    window: tuple[int, int, int, int],
) -> None:
    """Rewrite ``out[y0:y1, x0:x1]`` with :func:`traversable` of ``logodds`` there.

    The same cells as :func:`traversable` of the whole grid (a cell is traversable when neither
    it nor any cell of the disk round it blocks; cells off the map do not block), computed from
    the blocking cells within ``radius_cells`` of the window only (compiled, row prefix sums).
    """
    from youbot_logs.mapping.kernels.disk import traversable_window as kernel

    y0, y1, x0, x1 = window
    if y0 >= y1 or x0 >= x1:
        return
    kernel(
        np.ascontiguousarray(logodds),
        out,
        int(radius_cells),
        bool(unknown_is_free),
        int(y0),
        int(y1),
        int(x0),
        int(x1),
    )
