"""Procedurally generated houses (``random:N``), seeded through :mod:`youbot_logs.rng`.

A rectangular house (10-16 m per side, 0.1 m outer walls) is split recursively (binary space
partition) into rooms of at least :data:`MIN_ROOM` metres; every split wall gets one door gap
(1.2-2.0 m wide), and a later split never lands in front of an existing door. Each half of a
split is connected by induction and the door joins them, so the house is connected. A few boxes
and cylinders stand in the rooms at least :data:`OBSTACLE_MARGIN` from the walls and from each
other (so a corridor runs round every room and no door is blocked); the start is the centre of a
random room with at least a metre of clearance.

Each candidate is checked on a 0.1 m ground-truth grid (every interior free cell reachable from
the start, start cell free); a failed candidate is redrawn from the same generator, so
``random:N`` is the same house everywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from youbot_logs import pmath
from youbot_logs.errors import SceneError
from youbot_logs.frames import GridSpec
from youbot_logs.rng import generator
from youbot_logs.sim.scene import (
    WALL_HEIGHT,
    WALL_THICKNESS,
    Box,
    Cylinder,
    Pose,
    Scene,
    obstacle_bounds,
)

MIN_ROOM = 3.0
"""Smallest room side (between wall centre lines), m."""
DOOR_MIN = 1.2
"""Narrowest door, m: with the 0.35 m inflation radius (2 cells) it leaves 2 free cells."""
DOOR_MAX = 2.0
DOOR_END_MARGIN = 0.3
"""A door stays this far from the ends of its wall, m."""
DOOR_SIDE_MARGIN = 0.5
"""A later perpendicular wall stays this far from a door's edges, m."""
OBSTACLE_MARGIN = 0.8
"""Free gap kept between an obstacle and the walls or another obstacle, m (> robot diameter)."""
START_CLEARANCE = 1.0
"""Free gap kept round the start point, m."""
MAX_ATTEMPTS = 50
_CHECK_CELLS_PER_M = 10


@dataclass(frozen=True)
class _Door:
    horizontal: bool
    """True for a door in a wall along x (at y = ``at``)."""
    at: float
    lo: float
    hi: float


@dataclass(frozen=True)
class _Room:
    x0: float
    y0: float
    x1: float
    y1: float
    """Wall centre lines round the room."""


def random_scene(seed: int) -> Scene:
    """The house ``random:<seed>``."""
    if seed < 0:
        raise SceneError(f"scene random:{seed}: the seed must be non-negative")
    rng = generator(seed, "scene")
    for _ in range(MAX_ATTEMPTS):
        scene = _generate(rng, f"random:{seed}")
        if is_connected(scene):
            return scene
    raise SceneError(  # pragma: no cover - never seen; guards the generator's promise
        f"scene random:{seed}: no connected house after {MAX_ATTEMPTS} attempts"
    )


def is_connected(scene: Scene, cells_per_m: int = _CHECK_CELLS_PER_M) -> bool:
    """Whether every free interior cell is reachable from the start (0.1 m grid by default).

    The interior is the bounds shrunk by one wall thickness (the outer walls).
    """
    from youbot_logs.sim.groundtruth import reachable_free

    occ, interior, spec = interior_grid(scene, cells_per_m)
    ix, iy = (int(v) for v in spec.gps_to_cell(np.array(scene.start[:2])))
    if occ[iy, ix]:
        return False
    reach = reachable_free(occ, (ix, iy))
    return bool(np.array_equal(reach, ~occ & interior))


def interior_grid(
    scene: Scene, cells_per_m: int = _CHECK_CELLS_PER_M
) -> tuple[NDArray[np.bool_], NDArray[np.bool_], GridSpec]:
    """Ground truth round the scene, the mask of cells inside its outer walls, and the grid.

    The grid is centred on the bounds with a margin of at least half a metre.
    """
    from youbot_logs.sim.groundtruth import ground_truth

    xmin, ymin, xmax, ymax = scene.bounds
    size = float(math.ceil(max(xmax - xmin, ymax - ymin) + 1.0))
    spec = GridSpec(((xmin + xmax) / 2.0, (ymin + ymax) / 2.0), size, cells_per_m)
    occ = ground_truth(scene, spec)
    idx = np.arange(spec.cells, dtype=np.float64)
    xs = spec.corner[0] + (idx + 0.5) * spec.resolution
    ys = spec.corner[1] + (idx + 0.5) * spec.resolution
    t = WALL_THICKNESS
    in_x = (xs > xmin + t) & (xs < xmax - t)
    in_y = (ys > ymin + t) & (ys < ymax - t)
    interior: NDArray[np.bool_] = in_y[:, np.newaxis] & in_x[np.newaxis, :]
    return occ, interior, spec


def _generate(rng: np.random.Generator, name: str) -> Scene:
    t, h = WALL_THICKNESS, WALL_HEIGHT
    width = 0.5 * float(rng.integers(20, 33))
    depth = 0.5 * float(rng.integers(20, 33))
    hw, hd = width / 2.0, depth / 2.0
    boxes: list[Box] = [
        (0.0, -hd + t / 2.0, width, t, h),
        (0.0, hd - t / 2.0, width, t, h),
        (-hw + t / 2.0, 0.0, t, depth, h),
        (hw - t / 2.0, 0.0, t, depth, h),
    ]
    doors: list[_Door] = []
    rooms: list[_Room] = []
    stack = [(_Room(-hw + t / 2.0, -hd + t / 2.0, hw - t / 2.0, hd - t / 2.0), 0)]
    while stack:
        room, level = stack.pop()
        split = _split(rng, room, level, doors)
        if split is None:
            rooms.append(room)
            continue
        vertical, at, door = split
        doors.append(door)
        if vertical:
            lo_room = _Room(room.x0, room.y0, at, room.y1)
            hi_room = _Room(at, room.y0, room.x1, room.y1)
            boxes += _wall_segments(True, at, room.y0, room.y1, door)
        else:
            lo_room = _Room(room.x0, room.y0, room.x1, at)
            hi_room = _Room(room.x0, at, room.x1, room.y1)
            boxes += _wall_segments(False, at, room.x0, room.x1, door)
        stack.append((hi_room, level + 1))
        stack.append((lo_room, level + 1))
    start_room = rooms[int(rng.integers(len(rooms)))]
    start: Pose = (
        (start_room.x0 + start_room.x1) / 2.0,
        (start_room.y0 + start_room.y1) / 2.0,
        float(rng.uniform(-math.pi, math.pi)),
    )
    obstacles_b, obstacles_c = _obstacles(rng, rooms, start)
    all_boxes = tuple(boxes) + tuple(obstacles_b)
    cylinders = tuple(obstacles_c)
    return Scene(
        name=name,
        boxes=all_boxes,
        cylinders=cylinders,
        start=start,
        bounds=obstacle_bounds(all_boxes, cylinders, start),
    )


def _split(
    rng: np.random.Generator, room: _Room, level: int, doors: list[_Door]
) -> tuple[bool, float, _Door] | None:
    """``(vertical, coordinate, door)`` of a split of ``room``, or None to keep it a room."""
    w, d = room.x1 - room.x0, room.y1 - room.y0
    if max(w, d) < 2.0 * MIN_ROOM:
        return None
    area = w * d
    if level >= 2 and area < 40.0 and rng.random() < 0.5:
        return None
    vertical = w >= d
    lo, hi = (room.x0, room.x1) if vertical else (room.y0, room.y1)
    # Candidate positions on a 0.25 m lattice, away from doors in the two walls it would meet.
    candidates = np.arange(lo + MIN_ROOM, hi - MIN_ROOM + 1e-9, 0.25)
    across = (room.y0, room.y1) if vertical else (room.x0, room.x1)
    keep = np.ones(candidates.size, dtype=np.bool_)
    for door in doors:
        if door.horizontal != vertical:
            continue
        if not any(abs(door.at - a) < 1e-9 for a in across):
            continue
        keep &= (candidates < door.lo - DOOR_SIDE_MARGIN) | (
            candidates > door.hi + DOOR_SIDE_MARGIN
        )
    candidates = candidates[keep]
    if candidates.size == 0:
        return None
    at = float(candidates[int(rng.integers(candidates.size))])
    a0, a1 = across
    door_w = round(float(rng.uniform(DOOR_MIN, DOOR_MAX)), 2)
    span_lo = a0 + DOOR_END_MARGIN
    span_hi = a1 - DOOR_END_MARGIN - door_w
    d_lo = float(rng.uniform(span_lo, span_hi))
    # A vertical wall (along y at x = at) gets a door along y: it is not "horizontal".
    return vertical, at, _Door(horizontal=not vertical, at=at, lo=d_lo, hi=d_lo + door_w)


def _wall_segments(vertical: bool, at: float, a0: float, a1: float, door: _Door) -> list[Box]:
    t, h = WALL_THICKNESS, WALL_HEIGHT
    out: list[Box] = []
    for s0, s1 in ((a0, door.lo), (door.hi, a1)):
        if s1 - s0 <= 0.0:
            continue
        mid, length = (s0 + s1) / 2.0, s1 - s0
        out.append((at, mid, t, length, h) if vertical else (mid, at, length, t, h))
    return out


def _obstacles(
    rng: np.random.Generator, rooms: list[_Room], start: Pose
) -> tuple[list[Box], list[Cylinder]]:
    boxes: list[Box] = []
    cylinders: list[Cylinder] = []
    placed: list[tuple[float, float, float, float]] = []  # AABBs
    half_t = WALL_THICKNESS / 2.0
    for room in rooms:
        count = int(rng.integers(0, 3))
        for _ in range(count):
            for _try in range(10):
                is_box = bool(rng.random() < 0.5)
                if is_box:
                    hx = float(rng.uniform(0.2, 0.5))
                    hy = float(rng.uniform(0.2, 0.5))
                    height = float(rng.uniform(0.3, 0.8))
                else:
                    hx = hy = float(rng.uniform(0.2, 0.4))
                    height = float(rng.uniform(0.185, 0.8))
                x_lo = room.x0 + half_t + OBSTACLE_MARGIN + hx
                x_hi = room.x1 - half_t - OBSTACLE_MARGIN - hx
                y_lo = room.y0 + half_t + OBSTACLE_MARGIN + hy
                y_hi = room.y1 - half_t - OBSTACLE_MARGIN - hy
                if x_lo >= x_hi or y_lo >= y_hi:
                    break
                cx = float(rng.uniform(x_lo, x_hi))
                cy = float(rng.uniform(y_lo, y_hi))
                aabb = (cx - hx, cy - hy, cx + hx, cy + hy)
                if _near_start(aabb, start) or any(
                    _gap(aabb, other) < OBSTACLE_MARGIN for other in placed
                ):
                    continue
                placed.append(aabb)
                if is_box:
                    boxes.append((cx, cy, 2.0 * hx, 2.0 * hy, height))
                else:
                    cylinders.append((cx, cy, hx, height))
                break
    return boxes, cylinders


def _gap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> float:
    """Chebyshev-style gap between two AABBs (negative when they overlap)."""
    return max(b[0] - a[2], a[0] - b[2], b[1] - a[3], a[1] - b[3])


def _near_start(aabb: tuple[float, float, float, float], start: Pose) -> bool:
    x, y = start[0], start[1]
    dx = max(aabb[0] - x, 0.0, x - aabb[2])
    dy = max(aabb[1] - y, 0.0, y - aabb[3])
    return pmath.hypot(dx, dy) < START_CLEARANCE


__all__ = ["MIN_ROOM", "OBSTACLE_MARGIN", "interior_grid", "is_connected", "random_scene"]
