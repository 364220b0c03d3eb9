"""ROS ``map_server`` floor plans (YAML + PGM/PNG) turned into scenes.

Standard ``map_server`` semantics: ``image`` (relative to the YAML file), ``resolution`` (m per
pixel), ``origin`` ``[x, y, yaw]`` (the lower-left pixel's corner; yaw must be 0 here),
``negate``, ``occupied_thresh``, ``free_thresh`` and an optional ``mode`` (``trinary`` default,
``scale``, ``raw``). A pixel's occupancy is ``(255 - v) / 255`` (``v / 255`` with ``negate``);
above ``occupied_thresh`` it is occupied, below ``free_thresh`` free, otherwise unknown. Image row
0 is the top of the map (the largest y). Colour images use the mean of their colour channels;
in ``scale`` mode a transparent pixel is unknown.

Occupied pixels become :data:`~youbot_logs.sim.scenes.WALL_HEIGHT` tall boxes, merged into
rectangles (horizontal runs, then identical runs of consecutive rows), never one body per pixel.
Unknown pixels are not obstacles. An optional ``start: [x, y, yaw]`` key sets the start pose,
else the free pixel nearest the image centre with room for the robot is used (yaw 0).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from youbot_logs.cells import FREE, OCCUPIED, UNKNOWN
from youbot_logs.config import RobotConfig
from youbot_logs.errors import SceneError
from youbot_logs.sim.scene import WALL_HEIGHT, Box, Pose, Scene
from youbot_logs.sim.scene import one_line as _one_line

_MODES = ("trinary", "scale", "raw")


def load_floorplan(path: Path, robot_radius: float | None = None) -> Scene:
    """The scene of the floor plan ``path`` (a map_server YAML file)."""
    radius = RobotConfig().radius if robot_radius is None else robot_radius
    meta = _read_yaml(path)
    where = str(path)
    resolution = _number(meta, "resolution", where)
    if not resolution > 0:
        raise SceneError(f"{where}: resolution must be positive, got {resolution}")
    origin = _origin(meta, where)
    negate = _negate(meta, where)
    occ_th = _number(meta, "occupied_thresh", where)
    free_th = _number(meta, "free_thresh", where)
    if not 0.0 <= free_th < occ_th <= 1.0:
        raise SceneError(
            f"{where}: thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1 "
            f"(got free_thresh={free_th}, occupied_thresh={occ_th})"
        )
    mode = meta.get("mode", "trinary")
    if mode not in _MODES:
        raise SceneError(f"{where}: mode {mode!r} is not one of {', '.join(_MODES)}")
    image = meta.get("image")
    if not isinstance(image, str) or not image:
        raise SceneError(f"{where}: missing key 'image' (the map image file)")
    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    shade, opaque = _read_image(image_path, where)
    classes = classify(shade, opaque, negate, occ_th, free_th, mode)
    # Flip so row 0 = lowest y (image row 0 = top).
    classes = classes[::-1]
    occupied = classes == OCCUPIED
    free = classes == FREE
    if not free.any():
        raise SceneError(f"{where}: the map has no free pixel")
    ox, oy = origin
    height_px, width_px = classes.shape
    if "start" in meta:
        start = _start(meta["start"], where)
        if not _clear(occupied, start, ox, oy, resolution, radius):
            raise SceneError(
                f"{where}: start {list(start)} is not free with {radius} m of clearance"
            )
    else:
        found = free_spot(occupied, free, resolution, radius)
        if found is None:
            raise SceneError(
                f"{where}: no free spot with room for the robot (radius {radius} m) in the map"
            )
        ix, iy = found
        start = (ox + (ix + 0.5) * resolution, oy + (iy + 0.5) * resolution, 0.0)
    boxes = rectangles_to_boxes(merge_rectangles(occupied), ox, oy, resolution, WALL_HEIGHT)
    bounds = (ox, oy, ox + width_px * resolution, oy + height_px * resolution)
    return Scene(name=path.name, boxes=boxes, cylinders=(), start=start, bounds=bounds)


def classify(
    shade: NDArray[np.float64],
    opaque: NDArray[np.bool_],
    negate: bool,
    occupied_thresh: float,
    free_thresh: float,
    mode: str = "trinary",
) -> NDArray[np.int8]:
    """``OCCUPIED`` / ``FREE`` / ``UNKNOWN`` per pixel from shades in [0, 1] (image row order)."""
    out = np.full(shade.shape, UNKNOWN, dtype=np.int8)
    if mode == "raw":
        value = np.rint(shade * 255.0)
        known = value <= 100.0
        occ = value / 100.0
    else:
        occ = shade if negate else 1.0 - shade
        known = opaque if mode == "scale" else np.ones(shade.shape, dtype=np.bool_)
    out[known & (occ > occupied_thresh)] = OCCUPIED
    out[known & (occ < free_thresh)] = FREE
    return out


def merge_rectangles(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Cover the True cells of ``mask`` with disjoint rectangles ``(x0, y0, x1, y1)`` (exclusive).

    Greedy run-length merge: each row's maximal horizontal runs, then runs with the same extent in
    consecutive rows join into one rectangle. Vectorized; sorted by ``(y0, x0)``.
    """
    m = np.asarray(mask, dtype=np.bool_)
    rows, cols = m.shape
    if not m.any():
        return np.zeros((0, 4), dtype=np.int64)
    padded = np.zeros((rows, cols + 2), dtype=np.int8)
    padded[:, 1:-1] = m
    edges = np.diff(padded, axis=1)
    run_row, run_x0 = np.nonzero(edges == 1)
    _, run_x1 = np.nonzero(edges == -1)
    order = np.lexsort((run_row, run_x1, run_x0))
    r, a, b = run_row[order], run_x0[order], run_x1[order]
    new = np.ones(r.size, dtype=np.bool_)
    new[1:] = (a[1:] != a[:-1]) | (b[1:] != b[:-1]) | (r[1:] != r[:-1] + 1)
    first = np.flatnonzero(new)
    last = np.append(first[1:], r.size) - 1
    rect = np.stack([a[first], r[first], b[first], r[last] + 1], axis=1).astype(np.int64)
    rect = rect[np.lexsort((rect[:, 0], rect[:, 1]))]
    return rect


def rectangles_to_boxes(
    rects: NDArray[np.int64], ox: float, oy: float, resolution: float, height: float
) -> tuple[Box, ...]:
    """Scene boxes of pixel rectangles ``(x0, y0, x1, y1)`` (row 0 = lowest y)."""
    boxes: list[Box] = []
    for x0, y0, x1, y1 in rects.tolist():
        left, right = ox + x0 * resolution, ox + x1 * resolution
        bottom, top = oy + y0 * resolution, oy + y1 * resolution
        boxes.append(
            ((left + right) / 2.0, (bottom + top) / 2.0, right - left, top - bottom, height)
        )
    return tuple(boxes)


def free_spot(
    occupied: NDArray[np.bool_], free: NDArray[np.bool_], resolution: float, radius: float
) -> tuple[int, int] | None:
    """``(ix, iy)`` of the free pixel nearest the image centre whose robot disc is clear.

    Clear: the disc of ``radius`` round the pixel centre overlaps no occupied pixel and stays in
    the image. Ties go to the lowest row-major index. None when no pixel qualifies.
    """
    clearance = _clearance(occupied, resolution)
    ok = free & (clearance >= radius)
    if not ok.any():
        return None
    rows, cols = occupied.shape
    iy, ix = np.nonzero(ok)
    d2 = (ix + 0.5 - cols / 2.0) ** 2 + (iy + 0.5 - rows / 2.0) ** 2
    k = int(np.argmin(d2))
    return int(ix[k]), int(iy[k])


def _clearance(occupied: NDArray[np.bool_], resolution: float) -> NDArray[np.float64]:
    """Lower bound of the distance (m) from each pixel centre to any occupied pixel or the edge."""
    padded = np.ones((occupied.shape[0] + 2, occupied.shape[1] + 2), dtype=np.bool_)
    padded[1:-1, 1:-1] = ~occupied
    dist = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
    # Centre-to-centre distance minus the half-diagonal of the blocking pixel's square.
    out: NDArray[np.float64] = (dist - math.sqrt(0.5)) * resolution
    return out


def _clear(
    occupied: NDArray[np.bool_], start: Pose, ox: float, oy: float, res: float, radius: float
) -> bool:
    rows, cols = occupied.shape
    x, y = start[0], start[1]
    if not (ox + radius <= x <= ox + cols * res - radius):
        return False
    if not (oy + radius <= y <= oy + rows * res - radius):
        return False
    ix0 = max(math.floor((x - radius - ox) / res), 0)
    ix1 = min(math.ceil((x + radius - ox) / res), cols)
    iy0 = max(math.floor((y - radius - oy) / res), 0)
    iy1 = min(math.ceil((y + radius - oy) / res), rows)
    window = occupied[iy0:iy1, ix0:ix1]
    if not window.any():
        return True
    jy, jx = np.nonzero(window)
    left = ox + (jx + ix0) * res
    bottom = oy + (jy + iy0) * res
    dx = np.clip(x, left, left + res) - x
    dy = np.clip(y, bottom, bottom + res) - y
    return bool(np.all(dx * dx + dy * dy >= radius * radius))


def _read_yaml(path: Path) -> dict[str, Any]:
    import yaml

    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(f"{path}: cannot read floor plan ({_one_line(exc)})") from None
    except UnicodeDecodeError:
        raise SceneError(f"{path}: floor plan is not UTF-8 text") from None
    try:
        meta = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SceneError(f"{path}: invalid YAML ({_one_line(exc)})") from None
    if not isinstance(meta, dict):
        raise SceneError(f"{path}: expected a YAML mapping with image, resolution, origin, ...")
    return meta


def _read_image(path: Path, where: str) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Shades in [0, 1] (image row order) and the opacity mask of a map image."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as opened:
            opened.load()
            img: Image.Image = opened
            mode = img.mode
            if mode == "P":
                img = img.convert("RGBA")
                mode = "RGBA"
            elif mode == "1":
                img = img.convert("L")
                mode = "L"
            arr = np.asarray(img)
    except FileNotFoundError:
        raise SceneError(f"{where}: map image {path} not found") from None
    except (OSError, UnidentifiedImageError, ValueError) as exc:
        raise SceneError(f"{where}: cannot read map image {path} ({_one_line(exc)})") from None
    if arr.ndim == 2 and mode in ("L",):
        shade = arr.astype(np.float64) / 255.0
        opaque = np.ones(arr.shape, dtype=np.bool_)
    elif arr.ndim == 2 and mode.startswith("I;16"):
        shade = arr.astype(np.float64) / 65535.0
        opaque = np.ones(arr.shape, dtype=np.bool_)
    elif arr.ndim == 3 and mode in ("LA", "RGB", "RGBA"):
        colour = arr[..., :1] if mode == "LA" else arr[..., :3]
        shade = colour.astype(np.float64).mean(axis=2) / 255.0
        opaque = arr[..., -1] == 255 if mode in ("LA", "RGBA") else np.ones(arr.shape[:2], bool)
    else:
        raise SceneError(f"{where}: unsupported image mode {mode!r} in {path}")
    if shade.size == 0:
        raise SceneError(f"{where}: map image {path} is empty")
    return shade, opaque


def _number(meta: dict[str, Any], key: str, where: str) -> float:
    if key not in meta:
        raise SceneError(f"{where}: missing key {key!r}")
    v = meta[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise SceneError(f"{where}: {key} = {v!r} is not a finite number")
    return float(v)


def _origin(meta: dict[str, Any], where: str) -> tuple[float, float]:
    v = meta.get("origin")
    if v is None:
        raise SceneError(f"{where}: missing key 'origin'")
    if not isinstance(v, list) or len(v) not in (2, 3):
        raise SceneError(f"{where}: origin must be [x, y, yaw], got {v!r}")
    vals = [_number({"origin": x}, "origin", where) for x in v]
    if len(vals) == 3 and vals[2] != 0.0:
        raise SceneError(f"{where}: a rotated map origin (yaw {vals[2]}) is not supported")
    return vals[0], vals[1]


def _negate(meta: dict[str, Any], where: str) -> bool:
    v = meta.get("negate", 0)
    if v in (0, 1) or isinstance(v, bool):
        return bool(v)
    raise SceneError(f"{where}: negate must be 0 or 1, got {v!r}")


def _start(v: Any, where: str) -> Pose:
    if not isinstance(v, list) or len(v) != 3:
        raise SceneError(f"{where}: start must be [x, y, yaw], got {v!r}")
    x, y, yaw = (_number({"start": e}, "start", where) for e in v)
    return (x, y, yaw)


__all__ = [
    "FREE",
    "OCCUPIED",
    "UNKNOWN",
    "classify",
    "free_spot",
    "load_floorplan",
    "merge_rectangles",
    "rectangles_to_boxes",
]
