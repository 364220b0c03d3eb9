"""What a foreign replay compares: the re-made map against another map of the same place.

Both sides are sampled on the cells of the re-made map (``GridSpec``): the other map's class at
each cell centre (nearest pixel; ``UNKNOWN`` outside it). The other map is

* a map topic of the bag (``nav_msgs/OccupancyGrid``, e.g. slam_toolbox's or map_server's
  ``/map``): 0..``free_max`` free, ``occupied_min``..100 occupied, -1 unknown (map_server's
  thresholds 0.25 / 0.65 by default);
* a map_server ground truth (:func:`youbot_logs.bag.mapfile.load_map`): accuracy, false-free
  rate and coverage as :mod:`youbot_logs.metrics` defines them for own logs (coverage over the
  truth's free cells connected to the cell of the first pose).

A map topic in another frame than the fixed frame (slam_toolbox's ``map`` while the re-mapping
runs in ``odom``) is placed in the fixed frame first (:func:`ros_classes` with ``pose``: the
pose of the map's frame in the fixed frame, from TF at the map's stamp); a map_server ground
truth is taken to be in the fixed frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from youbot_logs import metrics, pmath
from youbot_logs.bag.mapfile import MapFile
from youbot_logs.frames import GridSpec, compose, quaternion_to_yaw
from youbot_logs.log.messages import OccupancyGrid as RosGrid
from youbot_logs.mapping import FREE, OCCUPIED, UNKNOWN
from youbot_logs.sim.groundtruth import reachable_free

Classes = NDArray[np.int8]


def cell_centres(spec: GridSpec) -> NDArray[np.float64]:
    """``(rows * cols, 2)`` fixed-frame centres of the cells of ``spec``, row-major ``[iy, ix]``."""
    n = spec.cells
    c = (np.arange(n, dtype=np.float64) + 0.5) / spec.cells_per_m
    xs = spec.corner[0] + c
    ys = spec.corner[1] + c
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def ros_classes(
    grid: RosGrid,
    free_max: int = 25,
    occupied_min: int = 65,
    pose: tuple[float, float, float] | None = None,
) -> MapFile:
    """A ``nav_msgs/OccupancyGrid`` as classes in the fixed frame.

    ``pose``: ``(x, y, yaw)`` of the map's ``header.frame_id`` in the fixed frame (None: the
    same frame). The map's own ``info.origin`` (position and yaw) is composed with it; when the
    result turns the grid (a yaw other than 0) the map is resampled onto an axis-aligned grid of
    its resolution covering it (nearest pixel), else only its origin moves."""
    data = np.asarray(grid.grid, dtype=np.int16)
    out = np.full(data.shape, UNKNOWN, dtype=np.int8)
    out[(data >= 0) & (data <= free_max)] = FREE
    out[data >= occupied_min] = OCCUPIED
    o = grid.info.origin
    q = o.orientation
    origin = (float(o.position.x), float(o.position.y), quaternion_to_yaw(q.x, q.y, q.z, q.w))
    x, y, yaw = origin if pose is None else compose(pose, origin)
    res = float(grid.info.resolution)
    if yaw == 0.0:
        return MapFile(_name(grid), out, res, (x, y))
    return _turned(_name(grid), out, res, (x, y, yaw))


def _turned(name: Path, classes: Classes, res: float, pose: tuple[float, float, float]) -> MapFile:
    """``classes`` (pixel ``(0, 0)``'s corner at ``pose``, its rows along the pose's y axis)
    resampled onto an axis-aligned grid of pitch ``res`` (nearest pixel, UNKNOWN outside)."""
    h, w = classes.shape
    x, y, yaw = pose
    s, c = pmath.sincos(yaw)
    lx = np.array([0.0, w * res, 0.0, w * res])
    ly = np.array([0.0, 0.0, h * res, h * res])
    cx, cy = x + c * lx - s * ly, y + s * lx + c * ly
    x0, y0 = float(cx.min()), float(cy.min())
    nw = max(int(np.ceil((float(cx.max()) - x0) / res)), 1)
    nh = max(int(np.ceil((float(cy.max()) - y0) / res)), 1)
    gx, gy = np.meshgrid(x0 + (np.arange(nw) + 0.5) * res, y0 + (np.arange(nh) + 0.5) * res)
    dx, dy = gx - x, gy - y
    ix = np.floor((c * dx + s * dy) / res).astype(np.int64)
    iy = np.floor((-s * dx + c * dy) / res).astype(np.int64)
    inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
    out = np.full((nh, nw), UNKNOWN, dtype=np.int8)
    out[inside] = classes[iy[inside], ix[inside]]
    return MapFile(name, out, res, (x0, y0))


def _name(grid: RosGrid) -> Path:
    return Path(grid.header.frame_id or "map")


def resample(other: MapFile, spec: GridSpec) -> Classes:
    """``other``'s classes on the cells of ``spec`` (shape ``spec.shape``)."""
    return other.class_at(cell_centres(spec)).reshape(spec.shape)


def pooled(other: MapFile, spec: GridSpec) -> Classes:
    """``other``'s classes gathered onto the cells of ``spec``: a cell is occupied when any
    ``other`` cell whose centre lies in it is occupied, else free when any is free, else
    unknown. For a finer ``other`` (sampling it at ``spec``'s cell centres would miss most of
    its one-cell-thick walls); a coarser or equal one goes through :func:`resample`."""
    if other.resolution >= spec.resolution:
        return resample(other, spec)
    h, w = other.classes.shape
    cx = other.origin[0] + (np.arange(w) + 0.5) * other.resolution
    cy = other.origin[1] + (np.arange(h) + 0.5) * other.resolution
    ix = np.floor((cx - spec.corner[0]) * spec.cells_per_m).astype(np.int64)
    iy = np.floor((cy - spec.corner[1]) * spec.cells_per_m).astype(np.int64)
    gx, gy = np.meshgrid(ix, iy)
    n = spec.cells
    inside = (gx >= 0) & (gx < n) & (gy >= 0) & (gy < n)
    rank = np.where(other.classes == OCCUPIED, 2, np.where(other.classes == FREE, 1, 0))
    out = np.zeros(n * n, dtype=np.int8)
    np.maximum.at(out, (gy[inside] * n + gx[inside]), rank[inside].astype(np.int8))
    classes = np.where(out == 2, OCCUPIED, np.where(out == 1, FREE, UNKNOWN)).astype(np.int8)
    return classes.reshape(spec.shape)


@dataclass(frozen=True)
class MapAgreement:
    """A re-made map against another map of the same place, cell by cell."""

    known_both: int
    """Cells both maps call free or occupied."""
    agreement: float
    """Share of ``known_both`` with the same class (1.0 when none)."""
    occupied_iou: float
    only_replayed: int
    """Cells known in the re-made map, unknown in the other."""
    only_other: int


def agreement(replayed: Classes, other: Classes) -> MapAgreement:
    """Cell-by-cell agreement of two class arrays of one shape."""
    kr, ko = replayed != UNKNOWN, other != UNKNOWN
    both = kr & ko
    n = int(np.count_nonzero(both))
    same = int(np.count_nonzero(both & (replayed == other)))
    return MapAgreement(
        n,
        same / n if n else 1.0,
        metrics.occupied_iou(replayed, other),
        int(np.count_nonzero(kr & ~ko)),
        int(np.count_nonzero(ko & ~kr)),
    )


@dataclass(frozen=True)
class TruthFigures:
    """A re-made map against a ground truth (the definitions of docs/design.md §6)."""

    accuracy: float
    false_free: float
    coverage: float
    known_cells: int


def truth_figures(
    replayed: Classes, spec: GridSpec, truth: MapFile, start_xy: tuple[float, float]
) -> TruthFigures:
    """Accuracy, false-free rate and coverage of ``replayed`` (on ``spec``) against ``truth``.

    Only cells the truth knows count (an unknown truth pixel is neither free nor occupied);
    coverage is over the truth's free cells connected to the cell of ``start_xy``.
    """
    gt = resample(truth, spec)
    judged = gt != UNKNOWN
    occ = gt == OCCUPIED
    masked = np.where(judged, replayed, np.int8(UNKNOWN)).astype(np.int8)
    ix, iy = (int(v) for v in spec.gps_to_cell(np.asarray(start_xy, dtype=np.float64)))
    reach = np.zeros(spec.shape, dtype=np.bool_)
    if 0 <= ix < spec.cells and 0 <= iy < spec.cells and gt[iy, ix] == FREE:
        reach = reachable_free(~(gt == FREE), (ix, iy))
    return TruthFigures(
        metrics.accuracy(masked, occ),
        metrics.false_free_rate(masked, occ),
        metrics.coverage(replayed, reach),
        int(np.count_nonzero(masked != UNKNOWN)),
    )


__all__ = [
    "MapAgreement",
    "TruthFigures",
    "agreement",
    "cell_centres",
    "pooled",
    "resample",
    "ros_classes",
    "truth_figures",
]
