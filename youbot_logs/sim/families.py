"""Scene families to measure exploration on: ``office:N``, ``maze:N``, ``warehouse:N``.

Each family is a generator seeded through :mod:`youbot_logs.rng` (one purpose per family), so
``office:3`` is the same floor in every process and on every CPU. Every floor

* is **connected**: each free cell inside the outer walls is reachable from the start (checked on
  a 0.1 m grid, :func:`~youbot_logs.sim.procedural.is_connected`; a failed draw is redrawn from the
  same generator);
* **fits the 50 m map from the start**: the map is centred on the first GPS reading, and every
  obstacle lies within :data:`MAP_FIT_M` of the start on both axes;
* keeps every passage at least as wide as the family promises and every obstacle either against a
  wall or at least :data:`CLEARANCE` from the others, so no free pocket is narrower than the robot
  (what the lidar cannot reach would count against coverage for no fault of the explorer); all
  obstacles stand taller than the 0.174 m scan plane.

Families (sizes between wall centre lines, walls 0.1 m thick, 0.4 m tall):

* ``office:N`` — a 25-40 m x 17-28 m floor: a corridor ring (1.6-2.4 m wide) at 4-5.5 m from the
  outer walls, 0-2 cross corridors through the core (more loops), rooms 3-5 m wide on both sides of
  the corridors (the outer strip and the core), each with one door of 1.0-1.2 m to a corridor;
  desks and round tables in the larger rooms. Start in the lower corridor leg.
* ``maze:N`` — 6-9 x 6-9 cells of 2.5-3.5 m: a perfect maze (randomized depth-first search, so
  it has dead ends) plus a few extra openings (loops), openings 1.4-1.8 m wide at a random place
  in their wall. Start in the middle cell.
* ``warehouse:N`` — a 30-40 m x 20-28 m hall: rows of shelves 0.4-0.6 m deep (1.2-2.2 m tall) in
  one or two blocks, aisles 1.5-2.0 m between rows, cross aisles of 2.5-3.5 m (some rows reach the
  wall: dead-end aisles), a staging area with pallets (0.3-1.2 m tall). Start in a cross aisle.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from youbot_logs.errors import SceneError
from youbot_logs.rng import generator
from youbot_logs.sim.procedural import is_connected
from youbot_logs.sim.scene import (
    WALL_HEIGHT,
    WALL_THICKNESS,
    Box,
    Cylinder,
    Pose,
    Scene,
    obstacle_bounds,
)

FAMILIES: tuple[str, ...] = ("office", "maze", "warehouse")
"""The family names (``<family>:N`` scene specs)."""
MAP_FIT_M = 24.0
"""Every obstacle lies within this distance of the start on both axes (the map's half side is
25 m; a metre stays for the inflation at the edge)."""
CLEARANCE = 1.0
"""Free gap kept between furniture (desks, tables, pallets) and walls or other furniture, m."""
DOOR_MIN = 1.0
DOOR_MAX = 1.2
"""Office door widths, m."""
OPENING_MIN = 1.4
OPENING_MAX = 1.8
"""Maze opening widths, m."""
AISLE_MIN = 1.5
AISLE_MAX = 2.0
"""Warehouse aisle widths (between shelf rows), m."""
MAX_ATTEMPTS = 50

_T = WALL_THICKNESS
_H = WALL_HEIGHT
_END = 0.3
"""A door or opening stays this far from the ends of its wall, m."""


def family_scene(family: str, n: int) -> Scene:
    """The scene ``<family>:<n>``."""
    if family not in FAMILIES:
        raise SceneError(f"unknown scene family {family!r} (expected one of {', '.join(FAMILIES)})")
    if n < 0:
        raise SceneError(f"scene {family}:{n}: the number must be non-negative")
    rng = generator(n, f"{family}_scene")
    make = _GENERATORS[family]
    name = f"{family}:{n}"
    for _ in range(MAX_ATTEMPTS):
        scene = make(rng, name)
        if scene is not None and fits_map(scene) and is_connected(scene):
            return scene
    raise SceneError(  # pragma: no cover - never seen; guards the generators' promise
        f"scene {name}: no connected floor after {MAX_ATTEMPTS} attempts"
    )


def fits_map(scene: Scene, half_m: float = MAP_FIT_M) -> bool:
    """Whether every obstacle lies within ``half_m`` of the start on both axes."""
    x0, y0, x1, y1 = scene.bounds
    sx, sy = scene.start[0], scene.start[1]
    return max(sx - x0, x1 - sx, sy - y0, y1 - sy) <= half_m


# -- shared helpers -----------------------------------------------------------------------------


@dataclass(frozen=True)
class _Rect:
    x0: float
    y0: float
    x1: float
    y1: float


def _r2(v: float) -> float:
    """Round to 0.01 m (scene coordinates stay short decimals)."""
    return round(v, 2)


def _hwall(y: float, x0: float, x1: float, gaps: list[tuple[float, float]]) -> list[Box]:
    """Wall boxes along x at ``y`` from ``x0`` to ``x1`` (centre-line ends) with door gaps."""
    return _wall(False, y, x0, x1, gaps)


def _vwall(x: float, y0: float, y1: float, gaps: list[tuple[float, float]]) -> list[Box]:
    """Wall boxes along y at ``x`` from ``y0`` to ``y1`` with door gaps."""
    return _wall(True, x, y0, y1, gaps)


def _wall(
    vertical: bool, at: float, a0: float, a1: float, gaps: list[tuple[float, float]]
) -> list[Box]:
    """Solid parts of the wall ``[a0, a1]`` minus ``gaps``; the wall's own ends reach half a
    thickness past the centre lines (closed corners and T-junctions), door edges do not."""
    out: list[Box] = []
    lo = a0 - _T / 2.0
    for g0, g1 in sorted(gaps):
        if g0 - lo > 1e-9:
            out.append(_segment(vertical, at, lo, g0))
        lo = g1
    hi = a1 + _T / 2.0
    if hi - lo > 1e-9:
        out.append(_segment(vertical, at, lo, hi))
    return out


def _segment(vertical: bool, at: float, s0: float, s1: float) -> Box:
    mid, length = round((s0 + s1) / 2.0, 4), round(s1 - s0, 4)
    return (at, mid, _T, length, _H) if vertical else (mid, at, length, _T, _H)


def _door(
    rng: np.random.Generator, a0: float, a1: float, w_min: float, w_max: float
) -> tuple[float, float]:
    """A gap ``(lo, hi)`` of width in ``[w_min, w_max]`` inside ``[a0, a1]`` (centre lines),
    at least ``_END`` from both ends (plus half a wall: the gap is measured between faces)."""
    w = _r2(float(rng.uniform(w_min, w_max)))
    lo_min = a0 + _T / 2.0 + _END
    lo_max = a1 - _T / 2.0 - _END - w
    if lo_max < lo_min:
        lo_max = lo_min
    lo = _r2(float(rng.uniform(lo_min, lo_max)))
    return (lo, _r2(lo + w))


def _splits(
    rng: np.random.Generator, a0: float, a1: float, w_min: float, w_max: float
) -> list[float]:
    """Cut ``[a0, a1]`` into pieces of ``w_min..w_max`` (the last one absorbs the rest; a span
    shorter than ``2 * w_min`` stays whole). Returns the inner cut positions."""
    cuts: list[float] = []
    pos = a0
    while a1 - pos >= 2.0 * w_min:
        w = float(rng.uniform(w_min, w_max))
        if a1 - (pos + w) < w_min:
            break
        pos = _r2(pos + w)
        cuts.append(pos)
    return cuts


def _outer_walls(w: float, d: float) -> list[Box]:
    hw, hd = w / 2.0, d / 2.0
    return [
        (0.0, -hd, w + _T, _T, _H),
        (0.0, hd, w + _T, _T, _H),
        (-hw, 0.0, _T, d + _T, _H),
        (hw, 0.0, _T, d + _T, _H),
    ]


def _furnish(
    rng: np.random.Generator, rooms: list[_Rect], count: tuple[int, int]
) -> tuple[list[Box], list[Cylinder]]:
    """Desks (boxes) and round tables standing free in ``rooms``, :data:`CLEARANCE` from the
    walls (centre lines, plus half a wall) and from each other."""
    boxes: list[Box] = []
    cylinders: list[Cylinder] = []
    m = CLEARANCE + _T / 2.0
    for room in rooms:
        placed: list[tuple[float, float, float, float]] = []
        for _ in range(int(rng.integers(count[0], count[1] + 1))):
            for _try in range(10):
                if rng.random() < 0.6:
                    hx, hy = 0.5 * float(rng.uniform(0.6, 1.6)), 0.5 * float(rng.uniform(0.6, 0.9))
                    if rng.random() < 0.5:
                        hx, hy = hy, hx
                    height = _r2(float(rng.uniform(0.7, 0.8)))
                    cyl = False
                else:
                    hx = hy = _r2(float(rng.uniform(0.3, 0.5)))
                    height = _r2(float(rng.uniform(0.45, 0.75)))
                    cyl = True
                x_lo, x_hi = room.x0 + m + hx, room.x1 - m - hx
                y_lo, y_hi = room.y0 + m + hy, room.y1 - m - hy
                if x_lo >= x_hi or y_lo >= y_hi:
                    break
                cx = _r2(float(rng.uniform(x_lo, x_hi)))
                cy = _r2(float(rng.uniform(y_lo, y_hi)))
                box = (cx - hx, cy - hy, cx + hx, cy + hy)
                if any(_gap(box, o) < CLEARANCE for o in placed):
                    continue
                placed.append(box)
                if cyl:
                    cylinders.append((cx, cy, hx, height))
                else:
                    boxes.append((cx, cy, _r2(2.0 * hx), _r2(2.0 * hy), height))
                break
    return boxes, cylinders


def _gap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> float:
    """Chebyshev-style gap between two AABBs (negative when they overlap)."""
    return max(b[0] - a[2], a[0] - b[2], b[1] - a[3], a[1] - b[3])


def _scene(name: str, boxes: list[Box], cylinders: list[Cylinder], start: Pose) -> Scene:
    b, c = tuple(boxes), tuple(cylinders)
    return Scene(name=name, boxes=b, cylinders=c, start=start, bounds=obstacle_bounds(b, c, start))


# -- office -------------------------------------------------------------------------------------


def _office(rng: np.random.Generator, name: str) -> Scene | None:
    w = 0.5 * float(rng.integers(50, 81))  # 25-40 m
    d = 0.5 * float(rng.integers(34, 57))  # 17-28 m
    depth = _r2(float(rng.uniform(4.0, 5.5)))  # outer rooms
    corridor = _r2(float(rng.uniform(1.6, 2.4)))
    hw, hd = w / 2.0, d / 2.0
    # ring: outer boundary at `depth` from the outer walls, inner boundary (the core) inside it
    rx0, rx1, ry0, ry1 = -hw + depth, hw - depth, -hd + depth, hd - depth
    cx0, cx1, cy0, cy1 = rx0 + corridor, rx1 - corridor, ry0 + corridor, ry1 - corridor
    if cx1 - cx0 < 6.0 or cy1 - cy0 < 3.0:
        return None
    boxes = _outer_walls(w, d)
    rooms: list[_Rect] = []
    door = (DOOR_MIN, DOOR_MAX)

    # top and bottom strips: full width; the corner rooms reach the corridor with >= 2 m of wall
    reach = 2.0
    for bottom in (True, False):
        y_in = ry0 if bottom else ry1
        y_out = -hd if bottom else hd
        cuts = [c for c in _splits(rng, -hw, hw, 3.0, 5.0) if rx0 + reach <= c <= rx1 - reach]
        edges = [-hw, *cuts, hw]
        gaps = []
        for a, b in itertools.pairwise(edges):
            lo, hi = max(a, rx0), min(b, rx1)
            gaps.append(_door(rng, lo, hi, *door))
            rooms.append(_Rect(a, min(y_in, y_out), b, max(y_in, y_out)))
        boxes += _hwall(y_in, -hw, hw, gaps)
        for c in cuts:
            boxes += _vwall(c, min(y_in, y_out), max(y_in, y_out), [])
    # left and right strips, between the top and bottom strips
    for left in (True, False):
        x_in = rx0 if left else rx1
        x_out = -hw if left else hw
        cuts = _splits(rng, ry0, ry1, 3.0, 5.0)
        edges = [ry0, *cuts, ry1]
        gaps = []
        for a, b in itertools.pairwise(edges):
            gaps.append(_door(rng, a, b, *door))
            rooms.append(_Rect(min(x_in, x_out), a, max(x_in, x_out), b))
        boxes += _vwall(x_in, ry0, ry1, gaps)
        for c in cuts:
            boxes += _hwall(c, min(x_in, x_out), max(x_in, x_out), [])

    # the core: cut by 0-2 cross corridors into blocks of rooms facing the ring
    n_cross = int(rng.integers(0, 3))
    blocks: list[tuple[float, float]] = [(cx0, cx1)]
    for _ in range(n_cross):
        widest = max(range(len(blocks)), key=lambda i: blocks[i][1] - blocks[i][0])
        b0, b1 = blocks[widest]
        if b1 - b0 < 2 * 6.0 + corridor:
            break
        at = _r2(float(rng.uniform(b0 + 6.0, b1 - 6.0 - corridor)))
        blocks[widest : widest + 1] = [(b0, at), (at + corridor, b1)]
    two_rows = cy1 - cy0 >= 7.0
    mid = _r2((cy0 + cy1) / 2.0 + float(rng.uniform(-0.5, 0.5))) if two_rows else cy1
    for b0, b1 in blocks:
        cuts = _splits(rng, b0, b1, 3.0, 5.0)
        edges = [b0, *cuts, b1]
        bottom_gaps, top_gaps = [], []
        for a, b in itertools.pairwise(edges):
            if two_rows:
                bottom_gaps.append(_door(rng, a, b, *door))
                top_gaps.append(_door(rng, a, b, *door))
                rooms += [_Rect(a, cy0, b, mid), _Rect(a, mid, b, cy1)]
            else:
                (bottom_gaps if rng.random() < 0.5 else top_gaps).append(_door(rng, a, b, *door))
                rooms.append(_Rect(a, cy0, b, cy1))
        boxes += _hwall(cy0, b0, b1, bottom_gaps)
        boxes += _hwall(cy1, b0, b1, top_gaps)
        boxes += _vwall(b0, cy0, cy1, [])
        boxes += _vwall(b1, cy0, cy1, [])
        if two_rows:
            boxes += _hwall(mid, b0, b1, [])
        for c in cuts:
            boxes += _vwall(c, cy0, cy1, [])

    big = [r for r in rooms if (r.x1 - r.x0) * (r.y1 - r.y0) >= 14.0]
    fb, fc = _furnish(rng, big, (0, 2))
    sx = _r2(float(rng.uniform(-3.0, 3.0)))
    sy = round((ry0 + cy0) / 2.0 + float(rng.uniform(-0.2, 0.2)), 3)
    start: Pose = (sx + round(float(rng.uniform(0.0, 0.1)), 3), sy, _yaw(rng))
    return _scene(name, boxes + fb, fc, start)


def _yaw(rng: np.random.Generator) -> float:
    return round(float(rng.uniform(-math.pi, math.pi)), 4)


# -- maze ---------------------------------------------------------------------------------------


def _maze(rng: np.random.Generator, name: str) -> Scene | None:
    cell = 0.05 * float(rng.integers(50, 71))  # 2.5-3.5 m
    rows = int(rng.integers(6, 10))
    cols = int(rng.integers(6, 10))
    w, d = cols * cell, rows * cell
    x0, y0 = -w / 2.0, -d / 2.0
    # open[(r, c, k)]: the wall on side k (0 east, 1 north) of cell (r, c) has an opening
    visited = np.zeros((rows, cols), dtype=np.bool_)
    openings: set[tuple[int, int, int]] = set()
    stack = [(rows // 2, cols // 2)]
    visited[rows // 2, cols // 2] = True
    while stack:
        r, c = stack[-1]
        nbrs = [
            (r + dr, c + dc)
            for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0))
            if 0 <= r + dr < rows and 0 <= c + dc < cols and not visited[r + dr, c + dc]
        ]
        if not nbrs:
            stack.pop()
            continue
        nr, nc = nbrs[int(rng.integers(len(nbrs)))]
        visited[nr, nc] = True
        openings.add(_edge(r, c, nr, nc))
        stack.append((nr, nc))
    # a few loops: extra openings in walls that are still closed
    closed = [
        e
        for e in sorted(
            {(r, c, 0) for r in range(rows) for c in range(cols - 1)}
            | {(r, c, 1) for r in range(rows - 1) for c in range(cols)}
        )
        if e not in openings
    ]
    for _ in range(max(1, (rows * cols) // 20)):
        if not closed:
            break
        openings.add(closed.pop(int(rng.integers(len(closed)))))

    boxes = _outer_walls(w, d)
    # vertical walls at x = x0 + (c + 1) * cell between columns c and c + 1
    for c in range(cols - 1):
        x = _r2(x0 + (c + 1) * cell)
        gaps = []
        for r in range(rows):
            if (r, c, 0) in openings:
                a0 = y0 + r * cell
                gaps.append(_door(rng, a0, a0 + cell, OPENING_MIN, OPENING_MAX))
        boxes += _vwall(x, -d / 2.0, d / 2.0, gaps)
    for r in range(rows - 1):
        y = _r2(y0 + (r + 1) * cell)
        gaps = []
        for c in range(cols):
            if (r, c, 1) in openings:
                a0 = x0 + c * cell
                gaps.append(_door(rng, a0, a0 + cell, OPENING_MIN, OPENING_MAX))
        boxes += _hwall(y, -w / 2.0, w / 2.0, gaps)
    r0, c0 = rows // 2, cols // 2
    start: Pose = (
        round(x0 + (c0 + 0.5) * cell + float(rng.uniform(-0.3, 0.3)), 3),
        round(y0 + (r0 + 0.5) * cell + float(rng.uniform(-0.3, 0.3)), 3),
        _yaw(rng),
    )
    return _scene(name, boxes, [], start)


def _edge(r: int, c: int, nr: int, nc: int) -> tuple[int, int, int]:
    """The wall between two adjacent cells as ``(r, c, side)`` of the lower / left cell."""
    if nr == r:
        return (r, min(c, nc), 0)
    return (min(r, nr), c, 1)


# -- warehouse ----------------------------------------------------------------------------------


def _warehouse(rng: np.random.Generator, name: str) -> Scene | None:
    w = 0.5 * float(rng.integers(60, 81))  # 30-40 m
    d = 0.5 * float(rng.integers(40, 57))  # 20-28 m
    hw, hd = w / 2.0, d / 2.0
    inner = _T / 2.0
    depth = _r2(float(rng.uniform(0.4, 0.6)))
    aisle = _r2(float(rng.uniform(AISLE_MIN, AISLE_MAX)))
    cross = _r2(float(rng.uniform(2.5, 3.5)))
    staging = _r2(float(rng.uniform(5.0, 8.0)))
    two_blocks = d >= 22.0 and bool(rng.random() < 0.7)
    # rows along y; the staging area on the left or the right
    left_staging = bool(rng.random() < 0.5)
    side = _r2(float(rng.uniform(2.0, 3.0)))  # aisle between the outer wall and the first row
    if left_staging:
        xa, xb = -hw + inner + staging, hw - inner - side
    else:
        xa, xb = -hw + inner + side, hw - inner - staging
    n_rows = int((xb - xa + aisle) // (depth + aisle))
    if n_rows < 4:
        return None
    # blocks along y: the rows' y extents; a dead-end side touches the wall
    end_gap = _r2(float(rng.uniform(2.5, 3.5)))
    dead_top = bool(rng.random() < 0.35)
    dead_bottom = (not dead_top) and bool(rng.random() < 0.35)
    y_lo = -hd + inner - 0.05 if dead_bottom else -hd + inner + end_gap
    y_hi = hd - inner + 0.05 if dead_top else hd - inner - end_gap
    if two_blocks:
        c0 = _r2((y_lo + y_hi) / 2.0 - cross / 2.0 + float(rng.uniform(-1.0, 1.0)))
        spans = [(y_lo, c0), (c0 + cross, y_hi)]
        aisle_y = c0 + cross / 2.0
    else:
        spans = [(y_lo, y_hi)]
        aisle_y = (y_lo - hd + inner) / 2.0 if not dead_bottom else (y_hi + hd - inner) / 2.0
    if any(b - a < 5.0 for a, b in spans):
        return None
    boxes = _outer_walls(w, d)
    for i in range(n_rows):
        x = _r2(xa + i * (depth + aisle) + depth / 2.0)
        height = _r2(float(rng.uniform(1.2, 2.2)))
        for a, b in spans:
            boxes.append((x, _r2((a + b) / 2.0), depth, _r2(b - a), height))
    # pallets in the staging area, CLEARANCE from everything (the walls' centre lines and the
    # faces of the first / last row, each padded by half a wall for the margin below)
    last_face = xa + (n_rows - 1) * (depth + aisle) + depth
    if left_staging:
        area = _Rect(-hw, -hd, xa - _T / 2.0, hd)
    else:
        area = _Rect(last_face + _T / 2.0, -hd, hw, hd)
    pallets: list[Box] = []
    placed: list[tuple[float, float, float, float]] = []
    m = CLEARANCE + _T / 2.0
    for _ in range(int(rng.integers(3, 9))):
        for _try in range(10):
            hx, hy = (0.6, 0.4) if rng.random() < 0.5 else (0.4, 0.6)
            x_lo, x_hi = area.x0 + m + hx, area.x1 - m - hx
            y_lo2, y_hi2 = area.y0 + m + hy, area.y1 - m - hy
            if x_lo >= x_hi or y_lo2 >= y_hi2:
                break
            cx = _r2(float(rng.uniform(x_lo, x_hi)))
            cy = _r2(float(rng.uniform(y_lo2, y_hi2)))
            box = (cx - hx, cy - hy, cx + hx, cy + hy)
            if any(_gap(box, o) < CLEARANCE for o in placed):
                continue
            placed.append(box)
            pallets.append((cx, cy, 2 * hx, 2 * hy, _r2(float(rng.uniform(0.3, 1.2)))))
            break
    start: Pose = (
        round(float(rng.uniform(-3.0, 3.0)) + 0.013, 3),
        round(aisle_y + float(rng.uniform(-0.2, 0.2)), 3),
        _yaw(rng),
    )
    return _scene(name, boxes + pallets, [], start)


_GENERATORS: dict[str, Callable[[np.random.Generator, str], Scene | None]] = {
    "office": _office,
    "maze": _maze,
    "warehouse": _warehouse,
}


__all__ = [
    "CLEARANCE",
    "DOOR_MAX",
    "DOOR_MIN",
    "FAMILIES",
    "MAP_FIT_M",
    "OPENING_MAX",
    "OPENING_MIN",
    "family_scene",
    "fits_map",
]
