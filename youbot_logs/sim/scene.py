"""A scene: the obstacles of a world as plain data, independent of the simulator.

A :class:`Scene` is what :class:`~youbot_logs.sim.world.World` builds its pybullet world from (in
the order stored here, so two worlds built from equal scenes are identical) and what
:func:`~youbot_logs.sim.groundtruth.ground_truth` rasterizes. It serializes to JSON exactly
(:meth:`Scene.to_json` / :meth:`Scene.from_json`); the recorder attaches that JSON to the log, so a
replay never needs the original floor plan.

:func:`youbot_logs.sim.scenes.load_scene` names one from a string.

Importing this module does not import pybullet.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from youbot_logs.errors import SceneError

Box = tuple[float, float, float, float, float]
"""``(cx, cy, sx, sy, height)``: an axis-aligned box standing on the floor (centre, full sizes)."""
Cylinder = tuple[float, float, float, float]
"""``(cx, cy, radius, height)``: an upright cylinder standing on the floor."""
Pose = tuple[float, float, float]
"""``(x, y, yaw)`` in the world frame, REP-103."""
Bounds = tuple[float, float, float, float]
"""``(xmin, ymin, xmax, ymax)``."""

SCENE_FORMAT = "youbot-logs/scene"
SCENE_VERSION = 1

WALL_THICKNESS = 0.1
"""Thickness of the TRS walls (and of the generated ones), m."""
WALL_HEIGHT = 0.4
"""Height of the TRS walls, of generated walls and of floor-plan obstacles, m."""
TABLE_RADIUS = 0.4
TABLE_HEIGHT = 0.185

# The TRS house: centre lines of the inner walls.
_HOUSE_HALF = 7.5
_HOUSE_OUTER = 7.45
_HOUSE_INNER_H: tuple[tuple[float, float, float], ...] = (
    # (y, x0, x1)
    (-3.5, -7.5, -3.5),
    (-3.5, -1.5, 0.5),
    (-3.5, 2.5, 7.5),
    (0.5, -1.5, 5.5),
    (3.5, 0.5, 7.5),
)
_HOUSE_INNER_V: tuple[tuple[float, float, float], ...] = (
    # (x, y0, y1)
    (-1.5, -3.5, 5.5),
)
_HOUSE_TABLES: tuple[tuple[float, float], ...] = ((-3.0, -6.0), (-1.0, -6.0), (-4.5, 2.0))
HOUSE_START: Pose = (-2.125, -4.975, -math.pi / 2.0)
"""Start of the TRS house: facing world -y."""


@dataclass(frozen=True)
class Scene:
    """Static obstacles, start pose and extent of a world.

    ``boxes`` are axis-aligned; ``bounds`` enclose every obstacle (and the start). The obstacles are
    built in the stored order: boxes first, then cylinders.
    """

    name: str
    boxes: tuple[Box, ...]
    cylinders: tuple[Cylinder, ...]
    start: Pose
    bounds: Bounds

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise SceneError(f"scene name must be a string, got {self.name!r}")
        where = f"scene {self.name!r}"
        boxes = tuple(_numbers(b, 5, f"{where}: box {i}") for i, b in enumerate(self.boxes))
        cylinders = tuple(
            _numbers(c, 4, f"{where}: cylinder {i}") for i, c in enumerate(self.cylinders)
        )
        for i, b in enumerate(boxes):
            if not (b[2] > 0 and b[3] > 0 and b[4] > 0):
                raise SceneError(f"{where}: box {i} has a non-positive size {b}")
        for i, c in enumerate(cylinders):
            if not (c[2] > 0 and c[3] > 0):
                raise SceneError(f"{where}: cylinder {i} has a non-positive size {c}")
        start = _numbers(self.start, 3, f"{where}: start")
        bounds = _numbers(self.bounds, 4, f"{where}: bounds")
        if not (bounds[0] < bounds[2] and bounds[1] < bounds[3]):
            raise SceneError(f"{where}: empty bounds {bounds}")
        # Normalize to tuples of floats, so equal scenes compare (and serialize) equal.
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "cylinders", cylinders)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "bounds", bounds)

    def to_json(self) -> str:
        """The scene as one line of JSON (sorted keys); :meth:`from_json` reads it back equal."""
        doc = {
            "format": SCENE_FORMAT,
            "version": SCENE_VERSION,
            "name": self.name,
            "boxes": [list(b) for b in self.boxes],
            "cylinders": [list(c) for c in self.cylinders],
            "start": list(self.start),
            "bounds": list(self.bounds),
        }
        return json.dumps(doc, sort_keys=True, allow_nan=False, separators=(",", ":"))

    @classmethod
    def from_json(cls, text: str | bytes, source: str = "scene JSON") -> Scene:
        """Parse :meth:`to_json` output; anything else raises :class:`SceneError`."""
        try:
            doc = json.loads(text)
        except (ValueError, UnicodeDecodeError) as exc:
            raise SceneError(f"{source}: not valid JSON ({one_line(exc)})") from None
        if not isinstance(doc, dict):
            raise SceneError(f"{source}: expected a JSON object")
        if doc.get("format") != SCENE_FORMAT:
            raise SceneError(f"{source}: not a scene file (format {doc.get('format')!r})")
        if doc.get("version") != SCENE_VERSION:
            raise SceneError(f"{source}: unsupported scene version {doc.get('version')!r}")
        missing = [k for k in ("name", "boxes", "cylinders", "start", "bounds") if k not in doc]
        if missing:
            raise SceneError(f"{source}: missing key(s) {', '.join(missing)}")
        for key in ("boxes", "cylinders"):
            if not isinstance(doc[key], list):
                raise SceneError(f"{source}: {key} must be a list")
        try:
            return cls(
                name=doc["name"],
                boxes=tuple(doc["boxes"]),
                cylinders=tuple(doc["cylinders"]),
                start=doc["start"],
                bounds=doc["bounds"],
            )
        except SceneError as exc:
            raise SceneError(f"{source}: {exc}") from None


def obstacle_bounds(boxes: tuple[Box, ...], cylinders: tuple[Cylinder, ...], start: Pose) -> Bounds:
    """Smallest ``(xmin, ymin, xmax, ymax)`` holding every obstacle and the start point."""
    xs = [start[0]]
    ys = [start[1]]
    for cx, cy, sx, sy, _ in boxes:
        xs += [cx - sx / 2.0, cx + sx / 2.0]
        ys += [cy - sy / 2.0, cy + sy / 2.0]
    for cx, cy, r, _ in cylinders:
        xs += [cx - r, cx + r]
        ys += [cy - r, cy + r]
    if min(xs) == max(xs) or min(ys) == max(ys):
        return (min(xs) - 1.0, min(ys) - 1.0, max(xs) + 1.0, max(ys) + 1.0)
    return (min(xs), min(ys), max(xs), max(ys))


def house_scene() -> Scene:
    """The TRS house (outer walls, inner walls, three tables; no doors)."""
    t, h = WALL_THICKNESS, WALL_HEIGHT
    full = 2.0 * _HOUSE_HALF
    boxes: list[Box] = [
        (0.0, -_HOUSE_OUTER, full, t, h),
        (0.0, _HOUSE_OUTER, full, t, h),
        (-_HOUSE_OUTER, 0.0, t, full, h),
        (_HOUSE_OUTER, 0.0, t, full, h),
    ]
    for y, x0, x1 in _HOUSE_INNER_H:
        boxes.append(((x0 + x1) / 2.0, y, x1 - x0, t, h))
    for x, y0, y1 in _HOUSE_INNER_V:
        boxes.append((x, (y0 + y1) / 2.0, t, y1 - y0, h))
    cylinders = tuple((x, y, TABLE_RADIUS, TABLE_HEIGHT) for x, y in _HOUSE_TABLES)
    return Scene(
        name="house",
        boxes=tuple(boxes),
        cylinders=cylinders,
        start=HOUSE_START,
        bounds=(-_HOUSE_HALF, -_HOUSE_HALF, _HOUSE_HALF, _HOUSE_HALF),
    )


_NUMBER = (float, int, np.floating, np.integer)


def _numbers(values: Any, n: int, where: str) -> Any:
    """``values`` as a tuple of ``n`` finite floats, else :class:`SceneError`."""
    if isinstance(values, str | bytes | dict) or not hasattr(values, "__len__"):
        raise SceneError(f"{where}: expected {n} numbers, got {values!r}")
    if len(values) != n:
        raise SceneError(f"{where}: expected {n} numbers, got {values!r}")
    out = []
    for v in values:
        if isinstance(v, bool | np.bool_) or not isinstance(
            v, float | int | np.floating | np.integer
        ):
            raise SceneError(f"{where}: {v!r} is not a number")
        f = float(v)
        if not math.isfinite(f):
            raise SceneError(f"{where}: {v!r} is not a finite number")
        out.append(f)
    return tuple(out)


def one_line(exc: BaseException) -> str:
    """An exception's text on one line."""
    return " ".join(str(exc).split())


__all__ = [
    "HOUSE_START",
    "SCENE_FORMAT",
    "SCENE_VERSION",
    "TABLE_HEIGHT",
    "TABLE_RADIUS",
    "WALL_HEIGHT",
    "WALL_THICKNESS",
    "Bounds",
    "Box",
    "Cylinder",
    "Pose",
    "Scene",
    "house_scene",
    "obstacle_bounds",
]
