"""The probabilistic occupancy grid of the seed (MATLAB ``occupancyMap`` + ``insertRay``).

Storage
    ``logodds``: int16 levels (see :mod:`youbot_logs.mapping.levels`), shape ``spec.shape``,
    indexed ``[iy, ix]``, row 0 = lowest y. 0 = untouched = p 0.5 exactly.

Geometry of a scan
    The laser sits at the pose ``(x, y, yaw)`` (GPS). Ray ``k`` has direction ``yaw + angles[k]``
    and length ``r = ranges[k]`` if ``ranges[k] <= max_range`` (a *hit*), else ``max_range``
    (*no return*: ``+inf``, or a finite range beyond ``max_range``, as REP-117 readers treat it).
    Its endpoint is ``(x + r*cos(yaw + angle), y + r*sin(yaw + angle))`` (a hit's ``r`` plus
    ``cfg.hit_offset_m``, 0 by default). Points go to grid units
    with the :class:`GridSpec` formula ``g = ((gps - origin) + size_m/2) * cells_per_m``; the cell
    of a point is ``floor(g)``: cells are half-open ``[i, i+1)``, so an endpoint exactly on a cell
    edge belongs to the cell above / to the right of that edge, whatever the ray's direction.
    Only rays ``0, n, 2n, ...`` are used (``n = cfg.scan_stride``), less those
    :mod:`~youbot_logs.mapping.returns` takes for lost returns (``cfg.dropout_max_rays``).
    With ``cfg.max_laser_range_m = L > 0`` the kernels take ``min(L, max_range)`` for
    ``max_range`` (after the lost returns are found with the scan's own limit).

Traversal (Amanatides–Woo, exact)
    The cells of a ray are the cells containing at least one point of the closed segment from
    the laser to the endpoint, in the order the segment meets them; the first is the laser cell,
    the last the *endpoint cell*. Where the segment passes exactly through a cell corner it
    touches, besides the cells before and after the corner, only the cell owning the corner point
    (the one whose lower-left corner it is): going up-right or down-left the walk steps
    diagonally; going right-down it visits the right neighbour first; going left-up the upper
    neighbour first. "Exactly" is decided on the computed crossing parameters ``(X - gx0) /
    (gx1 - gx0)`` and ``(Y - gy0) / (gy1 - gy0)`` (equal floats). Cells outside the map are
    skipped (the traversal is clipped at the boundary; a ray may leave and, from a laser outside
    the map, enter it); an endpoint cell outside the map gets no update.

``update = "per_ray"`` (MATLAB ``insertRay`` then ``updateOccupancy``; repeats count)
    For each ray in order: add ``level(p_free)`` to each of its cells in traversal order — all of
    them for a no-return ray, all but the endpoint cell for a hit — then, for a hit, add
    ``level(p_end)`` to the endpoint cell. After all rays, for each hit in ray order, add
    ``level(p_occ)`` to its endpoint cell. ``k`` rays through a cell give it ``k`` updates.

``update = "per_cell"`` (each cell at most once per scan)
    Let *H* be the endpoint cells of the hits and *F* every other cell of any ray (as above: a
    no-return ray's cells all count, a hit's endpoint cell does not). Each cell of *H* gets
    ``level(p_end)`` then ``level(p_occ)``; each cell of *F* not in *H* gets one
    ``level(p_free)``. The result does not depend on the ray order.

Saturation
    Every single addition is followed by a clamp to ``[level(p_min), level(p_max)]``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs.cells import FREE, OCCUPIED, UNKNOWN
from youbot_logs.config import MappingConfig
from youbot_logs.errors import ConfigError, InputError
from youbot_logs.frames import GridSpec
from youbot_logs.mapping.inflation import inflate, inflation_radius_cells, traversable
from youbot_logs.mapping.kernels import single
from youbot_logs.mapping.levels import Levels, levels_for, probability_table, ros_table
from youbot_logs.mapping.returns import ANGLES_NOT_FINITE, kept_rays, nan_range, negative_range
from youbot_logs.mapping.smoothing import smoothed

UPDATE_MODES: tuple[str, ...] = ("per_ray", "per_cell")

MAX_OFFSET_M: float = 1e6
"""The laser must lie within this distance (per axis) of the map centre."""
MAX_RANGE_LIMIT_M: float = 1e5
"""Largest accepted ``max_range``."""


class OccupancyGrid:
    """Log-odds occupancy grid over ``spec``, updated by scans per ``cfg`` (module docstring)."""

    spec: GridSpec
    cfg: MappingConfig
    logodds: NDArray[np.int16]
    scans_inserted: int

    def __init__(self, cfg: MappingConfig, spec: GridSpec) -> None:
        if cfg.update not in UPDATE_MODES:
            raise ConfigError(
                f"mapping.update = {cfg.update!r} is not one of {', '.join(UPDATE_MODES)}"
            )
        if isinstance(cfg.scan_stride, bool) or not (
            isinstance(cfg.scan_stride, int) and cfg.scan_stride >= 1
        ):
            raise ConfigError(f"mapping.scan_stride = {cfg.scan_stride!r} must be an int >= 1")
        if spec.size_m != float(cfg.size_m) or spec.cells_per_m != cfg.cells_per_m:
            raise ConfigError(
                f"grid spec ({spec.size_m} m, {spec.cells_per_m} cells/m) does not match "
                f"mapping.size_m = {cfg.size_m}, mapping.cells_per_m = {cfg.cells_per_m}"
            )
        self._levels = levels_for(cfg)
        self.cfg = cfg
        self.spec = spec
        self.logodds = np.zeros(spec.shape, dtype=np.int16)
        self.scans_inserted = 0
        self.last_box: tuple[int, int, int, int] = (0, spec.shape[0], 0, spec.shape[1])
        """``(y0, y1, x0, x1)``: the cells the last insertion can have changed lie in this box
        (the whole grid until a scan is inserted)."""

    @property
    def levels(self) -> Levels:
        """The integer updates and saturation limits of ``cfg``."""
        return self._levels

    @classmethod
    def from_state(
        cls, cfg: MappingConfig, spec: GridSpec, logodds: ArrayLike, scans_inserted: int
    ) -> OccupancyGrid:
        """A grid holding a logged state (``logodds`` of ``spec.shape`` or flat row-major)."""
        grid = cls(cfg, spec)
        arr = np.asarray(logodds)
        if arr.dtype.kind not in "iu":
            raise InputError(f"map state log-odds must be integers, got dtype {arr.dtype}")
        if arr.ndim == 1 and arr.size == spec.shape[0] * spec.shape[1]:
            arr = arr.reshape(spec.shape)
        if arr.shape != spec.shape:
            raise InputError(f"map state has shape {arr.shape}, the grid is {spec.shape}")
        if arr.size and (arr.min() < -32768 or arr.max() > 32767):
            raise InputError("map state log-odds exceed the int16 range")
        if isinstance(scans_inserted, bool) or int(scans_inserted) < 0:
            raise InputError(f"scans_inserted = {scans_inserted!r} must be a non-negative int")
        grid.logodds = np.ascontiguousarray(arr, dtype=np.int16).copy()
        grid.scans_inserted = int(scans_inserted)
        return grid

    def copy(self) -> OccupancyGrid:
        """An independent grid with the same state."""
        return OccupancyGrid.from_state(self.cfg, self.spec, self.logodds, self.scans_inserted)

    # -- updates ------------------------------------------------------------------------------

    def insert_scan(
        self, pose: ArrayLike, ranges: ArrayLike, angles: ArrayLike, max_range: float
    ) -> None:
        """Integrate one laser scan taken at ``pose`` (GPS ``(x, y, yaw)``).

        ``ranges[k]`` along ``yaw + angles[k]``; ``+inf`` = no return within ``max_range`` (so is
        a finite range beyond ``max_range``): free along ``max_range``, no endpoint update.
        Raises :class:`InputError` for NaN or negative ranges, non-finite angles or pose,
        mismatched shapes, or a non-positive ``max_range``. Honours ``cfg.update`` and
        ``cfg.scan_stride`` (module docstring).
        """
        x, y, yaw, r, a, mr = self.checked_scan(pose, ranges, angles, max_range)
        r, a, stride = kept_rays(r, a, mr, self.cfg.dropout_max_rays, self.cfg.scan_stride)
        if self.cfg.smooth_rays > 0:
            r = smoothed(r, a, mr, self.cfg.smooth_rays, self.cfg.smooth_tol_m, stride)
        mr = self.cfg.mapped_range(mr)
        ox, oy = self.spec.origin_pos
        half = self.spec.size_m / 2.0
        cpm = float(self.spec.cells_per_m)
        lo = self._checked_logodds()
        lv = self._levels
        box = np.empty(4, dtype=np.int64)
        status = single.insert_scan(
            lo,
            x,
            y,
            yaw,
            ox,
            oy,
            half,
            cpm,
            r,
            a,
            mr,
            int(stride),
            float(self.cfg.hit_offset_m),
            lv.free,
            lv.end,
            lv.occ,
            lv.lo,
            lv.hi,
            self.cfg.update == "per_cell",
            float(self.cfg.min_chord_m * self.spec.cells_per_m),
            box,
        )
        if status:
            _raise_scan_problem(status, r)
        self.scans_inserted += 1
        self.last_box = (int(box[0]), int(box[1]), int(box[2]), int(box[3]))

    def checked_scan(
        self, pose: ArrayLike, ranges: ArrayLike, angles: ArrayLike, max_range: float
    ) -> tuple[float, float, float, NDArray[np.float64], NDArray[np.float64], float]:
        """The checks of :meth:`insert_scan` that come before the kernel (pose, shapes, range
        limit, distance from the map centre): ``(x, y, yaw, ranges, angles, max_range)`` as
        the kernel takes them. The kernel itself refuses NaN / negative ranges and bad angles."""
        x, y, yaw = _check_pose(pose)
        r, a = _scan_arrays(ranges, angles)
        mr = _check_max_range(max_range)
        ox, oy = self.spec.origin_pos
        _check_offset(x - ox, y - oy)
        return x, y, yaw, r, a, mr

    def checked_pose(self, pose: ArrayLike, max_range: float) -> tuple[float, float, float, float]:
        """:meth:`checked_scan`'s checks but those of the ranges and angles arrays: ``(x, y,
        yaw, max_range)`` (for a caller whose arrays were checked already)."""
        x, y, yaw = _check_pose(pose)
        mr = _check_max_range(max_range)
        ox, oy = self.spec.origin_pos
        _check_offset(x - ox, y - oy)
        return x, y, yaw, mr

    def insert_segments(
        self, start: ArrayLike, endpoints: ArrayLike, hits: ArrayLike | None = None
    ) -> None:
        """Integrate segments from ``start`` (GPS ``(x, y)``) to ``endpoints`` (GPS ``(N, 2)``).

        MATLAB's ``insertRay(map, startpt, endpoints)``: the same update as
        :meth:`insert_scan` with the given endpoints; ``hits[k] = False`` makes segment ``k`` a
        no-return ray (free to its end, endpoint not updated). Default: all hits. No stride.
        """
        s = _finite_array(start, "segment start")
        e = _finite_array(endpoints, "segment endpoints")
        if s.shape != (2,):
            raise InputError(f"segment start must be (x, y), got shape {s.shape}")
        if e.ndim != 2 or e.shape[1] != 2:
            raise InputError(f"segment endpoints must have shape (N, 2), got {e.shape}")
        if hits is None:
            h = np.ones(e.shape[0], dtype=np.bool_)
        else:
            h = np.asarray(hits)
            if h.dtype != np.bool_ or h.shape != (e.shape[0],):
                raise InputError(
                    f"hits must be a bool array of shape ({e.shape[0]},), got {h.dtype} {h.shape}"
                )
            h = np.ascontiguousarray(h)
        ox, oy = self.spec.origin_pos
        half = self.spec.size_m / 2.0
        cpm = float(self.spec.cells_per_m)
        sx, sy = float(s[0]), float(s[1])
        _check_offset(sx - ox, sy - oy)
        lim = MAX_OFFSET_M + MAX_RANGE_LIMIT_M
        if e.size and np.abs(e - np.array([ox, oy])).max() > lim:
            raise InputError(f"segment endpoints lie more than {lim:g} m from the map centre")
        g1x = np.ascontiguousarray(((e[:, 0] - ox) + half) * cpm)
        g1y = np.ascontiguousarray(((e[:, 1] - oy) + half) * cpm)
        self._insert(((sx - ox) + half) * cpm, ((sy - oy) + half) * cpm, g1x, g1y, h)

    def _insert(
        self,
        gx0: float,
        gy0: float,
        g1x: NDArray[np.float64],
        g1y: NDArray[np.float64],
        hit: NDArray[np.bool_],
    ) -> None:
        lo = self._checked_logodds()
        lv = self._levels
        box = np.empty(4, dtype=np.int64)
        single.insert_rays(
            lo,
            float(gx0),
            float(gy0),
            g1x,
            g1y,
            hit,
            lv.free,
            lv.end,
            lv.occ,
            lv.lo,
            lv.hi,
            self.cfg.update == "per_cell",
            float(self.cfg.min_chord_m * self.spec.cells_per_m),
            box,
            0,
            lo.shape[0],
        )
        self.scans_inserted += 1
        # every cell a ray touches lies in the box of its start and end points
        self.last_box = (int(box[0]), int(box[1]), int(box[2]), int(box[3]))

    def _checked_logodds(self) -> NDArray[np.int16]:
        lo = self.logodds
        if lo.dtype != np.int16 or lo.shape != self.spec.shape or not lo.flags.c_contiguous:
            raise InputError("OccupancyGrid.logodds must stay a C-contiguous int16 array")
        return lo

    # -- views --------------------------------------------------------------------------------

    def probabilities(self) -> NDArray[np.float64]:
        """``1 / (1 + exp(-level * LOGODDS_SCALE))`` per cell (0.5 exactly where level is 0).

        Looked up in :func:`~youbot_logs.mapping.levels.probability_table` (portable ``exp``,
        the same bits on every CPU).
        """
        out: NDArray[np.float64] = probability_table()[self.logodds.astype(np.int32) + 32768]
        return out

    def classes(self) -> NDArray[np.int8]:
        """:data:`FREE` where level < 0, :data:`OCCUPIED` where > 0, :data:`UNKNOWN` at 0."""
        lo = self.logodds
        # (lo > 0) - (lo == 0): 1 occupied, -1 unknown, 0 free (FREE 0, OCCUPIED 1, UNKNOWN -1)
        out: NDArray[np.int8] = (lo > 0).view(np.int8) - (lo == 0).view(np.int8)
        return out

    def to_ros(self) -> NDArray[np.int8]:
        """``nav_msgs/OccupancyGrid`` data, shape ``spec.shape``: ``round(p * 100)``, -1 unknown.

        Rounded half to even (``np.rint``); a free cell is capped at 49 and an occupied one
        raised to at least 51, so the ROS value always tells the same class as :meth:`classes`;
        -1 exactly where the level is 0.
        """
        out: NDArray[np.int8] = ros_table()[self.logodds.astype(np.int32) + 32768]
        return out

    def inflated(self, radius_m: float) -> NDArray[np.float64]:
        """Probabilities after :func:`inflate` by ``inflation_radius_cells(radius_m, ...)``."""
        return inflate(
            self.probabilities(), inflation_radius_cells(radius_m, self.spec.cells_per_m)
        )

    def traversable(self, radius_m: float, unknown_is_free: bool = False) -> NDArray[np.bool_]:
        """Cells where ``inflated(radius_m)`` is below 0.5 (``<= 0.5`` with
        ``unknown_is_free``), computed fast (:func:`~youbot_logs.mapping.traversable`)."""
        return traversable(
            self.logodds,
            inflation_radius_cells(radius_m, self.spec.cells_per_m),
            unknown_is_free,
        )

    def __repr__(self) -> str:
        return (
            f"OccupancyGrid(spec={self.spec!r}, update={self.cfg.update!r}, "
            f"scans_inserted={self.scans_inserted})"
        )


def _finite_array(v: ArrayLike, what: str) -> NDArray[np.float64]:
    try:
        a = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{what}: not numeric ({exc})") from None
    if not np.isfinite(a).all():
        raise InputError(f"{what}: contains NaN or infinity")
    return a


def _check_offset(dx: float, dy: float) -> None:
    if abs(dx) > MAX_OFFSET_M or abs(dy) > MAX_OFFSET_M:
        raise InputError(
            f"laser position lies more than {MAX_OFFSET_M:g} m from the map centre "
            f"(offset {dx:g}, {dy:g})"
        )


def _check_pose(pose: ArrayLike) -> tuple[float, float, float]:
    if isinstance(pose, tuple) and len(pose) == 3:
        x, y, yaw = pose  # the replay's and the recorder's poses: no array needed
        if (
            type(x) is float
            and type(y) is float
            and type(yaw) is float
            and math.isfinite(x)
            and math.isfinite(y)
            and math.isfinite(yaw)
        ):
            return x, y, yaw
    try:
        p = np.asarray(pose, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"scan pose: not numeric ({exc})") from None
    if p.shape != (3,):
        raise InputError(f"scan pose must be (x, y, yaw), got shape {p.shape}")
    if not np.isfinite(p).all():
        raise InputError(f"scan pose must be finite, got {p.tolist()}")
    return float(p[0]), float(p[1]), float(p[2])


def _scan_arrays(
    ranges: ArrayLike, angles: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """C-contiguous float64 1-D ``ranges`` and ``angles`` of equal length (the values are
    checked by the kernel: :func:`_raise_scan_problem`)."""
    try:
        r = np.ascontiguousarray(ranges, dtype=np.float64)
        a = np.ascontiguousarray(angles, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"scan ranges/angles: not numeric ({exc})") from None
    if r.ndim != 1 or a.ndim != 1 or r.shape != a.shape:
        raise InputError(
            f"scan ranges and angles must be 1-D of equal length, got {r.shape} and {a.shape}"
        )
    return r, a


def _raise_scan_problem(status: int, r: NDArray[np.float64]) -> None:
    """The :class:`InputError` for a non-zero status of :func:`.kernels.single.insert_scan`."""
    n = r.shape[0]
    if status <= n:
        raise InputError(nan_range(status - 1))
    if status <= 2 * n:
        k = status - n - 1
        raise InputError(negative_range(k, r[k]))
    raise InputError(ANGLES_NOT_FINITE)


def _check_max_range(max_range: float) -> float:
    try:
        mr = float(max_range)
    except (TypeError, ValueError) as exc:
        raise InputError(f"max_range: not a number ({exc})") from None
    if not (math.isfinite(mr) and 0.0 < mr <= MAX_RANGE_LIMIT_M):
        raise InputError(
            f"max_range = {max_range} must be finite, > 0 and <= {MAX_RANGE_LIMIT_M:g}"
        )
    return mr


__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "UPDATE_MODES", "OccupancyGrid"]
