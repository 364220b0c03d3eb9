"""Slow, obviously-correct pure-Python scan insertion: the baseline the compiled kernel must match.

Written independently of :mod:`youbot_logs.mapping.kernels`, from the definitions in
:mod:`youbot_logs.mapping.grid`: plain loops over Python floats and ints, Python sets for the
per-cell mode, no numpy in the algorithm.

Traversal, stated geometrically: the cells of a segment are the cells (floor convention, cells
half-open) containing at least one of its points, in the order the segment meets them. The
reference lists every crossing of a vertical grid line ``X`` (parameter ``(X - gx0) / (gx1 -
gx0)``) and of a horizontal line ``Y``, sorts them by parameter, and walks them; a vertical and a
horizontal crossing at the same parameter are a corner ``(X, Y)``, whose own cell
``(X, Y)`` is visited between the cell before and the cell after when it differs from both.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import pmath
from youbot_logs.config import MappingConfig
from youbot_logs.frames import GridSpec
from youbot_logs.mapping.levels import Levels, levels_for
from youbot_logs.mapping.returns import kept_rays
from youbot_logs.mapping.smoothing import smoothed

Cell = tuple[int, int]


def segment_cells(gx0: float, gy0: float, gx1: float, gy1: float) -> list[Cell]:
    """Cells ``(ix, iy)`` met by the segment from ``(gx0, gy0)`` to ``(gx1, gy1)`` (grid units).

    The first is the start cell ``floor(g0)``, the last the endpoint cell ``floor(g1)``; each cell
    appears once (a straight segment meets a convex cell in one piece).
    """
    c0x, c0y = math.floor(gx0), math.floor(gy0)
    c1x, c1y = math.floor(gx1), math.floor(gy1)
    # (t, axis, line): axis 0 = vertical line x = line, axis 1 = horizontal line y = line.
    events: list[tuple[float, int, int]] = []
    if c1x > c0x:
        events += [((X - gx0) / (gx1 - gx0), 0, X) for X in range(c0x + 1, c1x + 1)]
    elif c1x < c0x:
        events += [((X - gx0) / (gx1 - gx0), 0, X) for X in range(c0x, c1x, -1)]
    if c1y > c0y:
        events += [((Y - gy0) / (gy1 - gy0), 1, Y) for Y in range(c0y + 1, c1y + 1)]
    elif c1y < c0y:
        events += [((Y - gy0) / (gy1 - gy0), 1, Y) for Y in range(c0y, c1y, -1)]
    events.sort(key=lambda e: e[0])
    sx = 1 if c1x > c0x else -1
    sy = 1 if c1y > c0y else -1
    cells: list[Cell] = [(c0x, c0y)]
    cx, cy = c0x, c0y
    i = 0
    while i < len(events):
        j = i
        while j < len(events) and events[j][0] == events[i][0]:
            j += 1
        group = events[i:j]
        xs = [e[2] for e in group if e[1] == 0]
        ys = [e[2] for e in group if e[1] == 1]
        if len(xs) == 1 and len(ys) == 1:
            corner = (xs[0], ys[0])
            after = (cx + sx, cy + sy)
            if corner not in ((cx, cy), after):
                cells.append(corner)
            cx, cy = after
            cells.append(after)
        elif len(xs) == 1 and not ys:
            cx += sx
            cells.append((cx, cy))
        elif len(ys) == 1 and not xs:
            cy += sy
            cells.append((cx, cy))
        else:  # pragma: no cover - needs coordinates near 2**52, rejected by validation
            raise AssertionError(f"degenerate crossing group {group}")
        i = j
    if (cx, cy) != (c1x, c1y):  # pragma: no cover - a bug, not an input
        raise AssertionError(f"walk ended in {(cx, cy)}, endpoint cell is {(c1x, c1y)}")
    return cells


def scan_segments(
    spec: GridSpec,
    pose: tuple[float, float, float],
    ranges: list[float],
    angles: list[float],
    max_range: float,
    stride: int,
    hit_offset: float = 0.0,
) -> tuple[tuple[float, float], list[tuple[float, float, bool]]]:
    """Grid-unit start ``(gx0, gy0)`` and ``(gx1, gy1, hit)`` per kept ray (0, stride, ...); a
    hit ends ``hit_offset`` past its range (a negative offset: nearer, down to the laser)."""
    x, y, yaw = pose
    ox, oy = spec.origin_pos
    half = spec.size_m / 2.0
    cpm = float(spec.cells_per_m)
    start = (((x - ox) + half) * cpm, ((y - oy) + half) * cpm)
    rays: list[tuple[float, float, bool]] = []
    for k in range(0, len(ranges), stride):
        r = ranges[k]
        hit = r <= max_range
        length = max(r + hit_offset, 0.0) if hit else max_range
        theta = yaw + angles[k]
        s, c = pmath.sincos(theta)
        ex = x + length * c
        ey = y + length * s
        rays.append((((ex - ox) + half) * cpm, ((ey - oy) + half) * cpm, hit))
    return start, rays


def crossed(
    cells: list[Cell], start: tuple[float, float], end: tuple[float, float], min_chord: float
) -> list[Cell]:
    """The ``cells`` of the segment ``start -> end`` (grid units) it crosses over at least
    ``min_chord``: per cell, ``(t_out - t_in) * length`` where ``t_in`` / ``t_out`` are where the
    segment enters / leaves the cell's square (``max(0, ...)`` and ``min(1, ...)`` of the
    crossing parameters ``(X - x0) / dx`` of its sides). All of them when ``min_chord <= 0``."""
    if min_chord <= 0.0:
        return cells
    x0, y0 = start
    dx, dy = end[0] - x0, end[1] - y0
    length = math.sqrt(dx * dx + dy * dy)
    out = []
    for ix, iy in cells:
        t_in, t_out = 0.0, 1.0
        for lo_edge, d, o in ((ix, dx, x0), (iy, dy, y0)):
            if d > 0.0:
                t_in = max(t_in, (lo_edge - o) / d)
                t_out = min(t_out, (lo_edge + 1 - o) / d)
            elif d < 0.0:
                t_in = max(t_in, (lo_edge + 1 - o) / d)
                t_out = min(t_out, (lo_edge - o) / d)
        if (t_out - t_in) * length >= min_chord:
            out.append((ix, iy))
    return out


def insert_segments_reference(
    logodds: ArrayLike,
    levels: Levels,
    update: str,
    start: tuple[float, float],
    rays: list[tuple[float, float, bool]],
    min_chord: float = 0.0,
) -> NDArray[np.int16]:
    """A new level array: ``logodds`` after integrating ``rays`` (grid units) from ``start``;
    only the cells a ray crosses over ``min_chord`` or more get its free update."""
    grid: list[list[int]] = np.asarray(logodds, dtype=np.int64).tolist()
    h = len(grid)
    w = len(grid[0]) if h else 0

    def inside(c: Cell) -> bool:
        return 0 <= c[0] < w and 0 <= c[1] < h

    def add(c: Cell, delta: int) -> None:
        v = grid[c[1]][c[0]] + delta
        grid[c[1]][c[0]] = min(max(v, levels.lo), levels.hi)

    gx0, gy0 = start
    if update == "per_ray":
        for gx1, gy1, hit in rays:
            cells = segment_cells(gx0, gy0, gx1, gy1)
            free = crossed(cells[:-1] if hit else cells, start, (gx1, gy1), min_chord)
            for c in free:
                if inside(c):
                    add(c, levels.free)
            if hit and inside(cells[-1]):
                add(cells[-1], levels.end)
        for gx1, gy1, hit in rays:
            end = (math.floor(gx1), math.floor(gy1))
            if hit and inside(end):
                add(end, levels.occ)
    elif update == "per_cell":
        hit_cells: set[Cell] = set()
        free_cells: set[Cell] = set()
        for gx1, gy1, hit in rays:
            cells = segment_cells(gx0, gy0, gx1, gy1)
            free = crossed(cells[:-1] if hit else cells, start, (gx1, gy1), min_chord)
            free_cells.update(c for c in free if inside(c))
            if hit and inside(cells[-1]):
                hit_cells.add(cells[-1])
        for c in hit_cells:
            add(c, levels.end)
            add(c, levels.occ)
        for c in free_cells - hit_cells:
            add(c, levels.free)
    else:
        raise ValueError(f"unknown update mode {update!r}")
    return np.array(grid, dtype=np.int16).reshape(h, w)


def insert_scan_reference(
    logodds: ArrayLike,
    cfg: MappingConfig,
    spec: GridSpec,
    pose: ArrayLike,
    ranges: ArrayLike,
    angles: ArrayLike,
    max_range: float,
) -> NDArray[np.int16]:
    """A new level array: ``logodds`` after one scan, per ``cfg.update``, ``cfg.scan_stride`` and
    ``cfg.dropout_max_rays`` (:func:`~youbot_logs.mapping.returns.kept_rays`) and
    ``cfg.max_laser_range_m`` (:meth:`~youbot_logs.config.MappingConfig.mapped_range`).

    Same semantics as :meth:`OccupancyGrid.insert_scan`; expects already valid input.
    """
    p = [float(v) for v in np.asarray(pose, dtype=np.float64).tolist()]
    r, a, stride = kept_rays(
        np.asarray(ranges, dtype=np.float64),
        np.asarray(angles, dtype=np.float64),
        float(max_range),
        cfg.dropout_max_rays,
        cfg.scan_stride,
    )
    if cfg.smooth_rays > 0:
        r = smoothed(r, a, float(max_range), cfg.smooth_rays, cfg.smooth_tol_m, stride)
    start, rays = scan_segments(
        spec,
        (p[0], p[1], p[2]),
        [float(v) for v in r.tolist()],
        [float(v) for v in a.tolist()],
        cfg.mapped_range(float(max_range)),
        stride,
        float(cfg.hit_offset_m),
    )
    return insert_segments_reference(
        logodds, levels_for(cfg), cfg.update, start, rays, cfg.min_chord_m * spec.cells_per_m
    )


__all__ = [
    "insert_scan_reference",
    "insert_segments_reference",
    "scan_segments",
    "segment_cells",
]
