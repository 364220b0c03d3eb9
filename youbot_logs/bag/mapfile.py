"""Maps as ``map_server`` files (Nav2 conventions): a YAML file and a PGM image beside it.

Written: ``image`` (the PGM's name, relative to the YAML file), ``mode: trinary``,
``resolution`` (m per pixel), ``origin: [x, y, 0.0]`` (the lower-left pixel's corner in the map
frame), ``negate: 0``, ``occupied_thresh: 0.65``, ``free_thresh: 0.196``. The PGM (binary
``P5``, 8 bits, row 0 = the top of the map = the largest y) is trinary as Nav2's ``map_saver``
writes it: occupied 0, free 254, unknown 205.

Why ``free_thresh`` 0.196 and not Nav2's old default 0.25: map_server reads a pixel as occupancy
``(255 - v) / 255`` and calls it free below ``free_thresh``; the unknown shade 205 gives 0.1961,
so with 0.25 every unknown cell would load as *free* (a known Nav2 Humble bug; ROS 1's map_saver
and Nav2 since navigation2#5278 write the fixed thresholds 0.65 / 0.196 in trinary mode). With
0.196 the three shades load back as the three classes, in map_server and in ``record --scene``
(:mod:`youbot_logs.sim.floorplan`, the same rule).

Both files are staged (``NAME.partial``) and renamed into place only when both are complete
(:mod:`youbot_logs.outputs`): a failure leaves nothing behind.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from youbot_logs.errors import BagError
from youbot_logs.mapping import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from youbot_logs.outputs import staged

OCCUPIED_THRESH = 0.65
FREE_THRESH = 0.196
PGM_OCCUPIED = 0
PGM_FREE = 254
PGM_UNKNOWN = 205


@dataclass(frozen=True)
class MapFile:
    """A map read from map_server files: classes indexed ``[iy, ix]``, row 0 = lowest y."""

    path: Path
    classes: NDArray[np.int8]
    """``FREE`` / ``OCCUPIED`` / ``UNKNOWN`` (the mapping constants)."""
    resolution: float
    origin: tuple[float, float]
    """The lower-left corner of pixel ``(0, 0)`` in the map frame."""

    def class_at(self, xy: NDArray[np.float64]) -> NDArray[np.int8]:
        """Class of the pixels holding the points ``xy (N, 2)``; ``UNKNOWN`` outside."""
        h, w = self.classes.shape
        ix = np.floor((xy[:, 0] - self.origin[0]) / self.resolution).astype(np.int64)
        iy = np.floor((xy[:, 1] - self.origin[1]) / self.resolution).astype(np.int64)
        inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        out = np.full(xy.shape[0], UNKNOWN, dtype=np.int8)
        out[inside] = self.classes[iy[inside], ix[inside]]
        return out


def pgm_bytes(classes: NDArray[np.int8]) -> bytes:
    """A binary PGM of ``classes`` (row 0 = lowest y) in Nav2's trinary shades."""
    img = np.full(classes.shape, PGM_UNKNOWN, dtype=np.uint8)
    img[classes == OCCUPIED] = PGM_OCCUPIED
    img[classes == FREE] = PGM_FREE
    img = np.ascontiguousarray(img[::-1])
    h, w = classes.shape[0], classes.shape[1]
    return f"P5\n# youbot-logs map\n{w} {h}\n255\n".encode("ascii") + img.tobytes()


def yaml_text(image: str, resolution: float, origin: tuple[float, float]) -> str:
    """The map_server YAML of a map whose PGM is ``image``."""
    return (
        f"image: {image}\n"
        "mode: trinary\n"
        f"resolution: {resolution!r}\n"
        f"origin: [{float(origin[0])!r}, {float(origin[1])!r}, 0.0]\n"
        "negate: 0\n"
        f"occupied_thresh: {OCCUPIED_THRESH}\n"
        f"free_thresh: {FREE_THRESH}\n"
    )


def save_map(path: str | os.PathLike[str], grid: OccupancyGrid) -> tuple[Path, Path]:
    """Write ``grid`` as ``path`` (YAML) and ``path`` with suffix ``.pgm``; returns both paths.

    The caller checks the outputs first (:func:`youbot_logs.outputs.check_outputs`).
    """
    yaml_path = Path(path)
    pgm_path = yaml_path.with_suffix(".pgm")
    with staged([yaml_path, pgm_path]) as tmps:
        write_map_files(tmps[0], tmps[1], grid, pgm_path.name)
    return yaml_path, pgm_path


def write_map_files(yaml_path: Path, pgm_path: Path, grid: OccupancyGrid, image: str) -> None:
    """The two files of :func:`save_map` written in place (the caller stages them); ``image``
    is the name the YAML gives the PGM."""
    spec = grid.spec
    pgm_path.write_bytes(pgm_bytes(grid.classes()))
    yaml_path.write_text(yaml_text(image, spec.resolution, spec.corner), "utf-8")


def load_map(path: str | os.PathLike[str]) -> MapFile:
    """Read a map_server YAML + image (any map_server file, e.g. a ground-truth plan).

    Uses the floor-plan reader of :mod:`youbot_logs.sim.floorplan` (the one ``record --scene``
    uses); one-line :class:`BagError` when it cannot be read.
    """
    from youbot_logs.errors import SceneError
    from youbot_logs.sim import floorplan as fp

    p = Path(path)
    try:
        meta = fp._read_yaml(p)
        resolution = fp._number(meta, "resolution", str(p))
        origin = fp._origin(meta, str(p))
        negate = fp._negate(meta, str(p))
        occ = fp._number(meta, "occupied_thresh", str(p))
        free = fp._number(meta, "free_thresh", str(p))
        image = meta.get("image")
        if not isinstance(image, str) or not image:
            raise BagError(f"{p}: missing key 'image' (the map image file)")
        ip = Path(image) if Path(image).is_absolute() else p.parent / image
        shade, opaque = fp._read_image(ip, str(p))
        classes = fp.classify(shade, opaque, negate, occ, free, str(meta.get("mode", "trinary")))
    except SceneError as exc:
        raise BagError(str(exc)) from None
    return MapFile(p, np.ascontiguousarray(classes[::-1]), float(resolution), origin)


__all__ = [
    "FREE_THRESH",
    "OCCUPIED_THRESH",
    "PGM_FREE",
    "PGM_OCCUPIED",
    "PGM_UNKNOWN",
    "MapFile",
    "load_map",
    "pgm_bytes",
    "save_map",
    "write_map_files",
    "yaml_text",
]
