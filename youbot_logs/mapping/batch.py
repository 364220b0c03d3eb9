"""Scans gathered for one compiled call, with copies of the map between them.

A :class:`ScanBatch` collects scans for one :class:`~youbot_logs.mapping.OccupancyGrid` (each
checked as it is added, as :meth:`OccupancyGrid.insert_scan` checks it) and the points between
them where a copy of the map is wanted; :meth:`ScanBatch.run` then inserts them all in one call
of the compiled kernel (which releases the GIL) and :meth:`ScanBatch.apply` hands the copies
over in order. The map ends exactly as the same scans inserted one by one would leave it, and
each copy is the map as it was at its point.

A batch holds at most ``capacity`` scans, of any geometry (scans that share one ``angles``
array share its copy in the batch).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs.errors import InputError
from youbot_logs.mapping.grid import (
    OccupancyGrid,
    _raise_scan_problem,
)
from youbot_logs.mapping.kernels import rays, single
from youbot_logs.mapping.returns import kept_rays
from youbot_logs.mapping.smoothing import smoothed

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
Box = tuple[int, int, int, int]


class BatchScanError(InputError):
    """A scan of a batch was refused by the kernel (NaN or negative ranges, bad angles);
    :attr:`tag` is what the scan was added with."""

    def __init__(self, message: str, tag: Any) -> None:
        super().__init__(message)
        self.tag = tag


@dataclass(frozen=True)
class ScanDone:
    """Scan ``tag`` was inserted; ``box`` is its :attr:`OccupancyGrid.last_box`; ``points``
    (for a batch made with ``points=True``, else None) the GPS points of its returns,
    :func:`youbot_logs.frames.scan_hits_to_gps` at the pose it was added with, rounded to
    float32 (what a Rerun ``Points2D`` stores: the same rounding as its own cast)."""

    tag: Any
    box: Box
    points: NDArray[np.float32] | None = None


@dataclass(frozen=True)
class Mark:
    """A point in the sequence of scans, asked for with :meth:`ScanBatch.mark` (no copy)."""

    tag: Any


@dataclass(frozen=True)
class MapCopy:
    """The map as it was at the point ``tag`` was asked for (its own copy)."""

    tag: Any
    grid: OccupancyGrid


class ScanBatch:
    """Scans and copy points for one compiled call on ``grid`` (module docstring)."""

    def __init__(self, grid: OccupancyGrid, capacity: int = 128, points: bool = False) -> None:
        self.grid = grid
        self.capacity = max(int(capacity), 1)
        self.points = points
        self._hits = np.zeros((0, 2), dtype=np.float32)
        self._p_off = np.zeros(self.capacity + 1, dtype=np.int64)
        # per scan, as Python values (cheaper to append than numpy items to set), the arrays
        # built from them when the kernels run (_scan_args)
        self._poses: list[float] = []  # x, y, yaw of each scan in turn
        self._limits: list[float] = []
        self._r_off: list[int] = [0]  # scan i's ranges: _ranges[_r_off[i] : _r_off[i + 1]]
        self._a_off: list[int] = []  # scan i's angles: _angles[_a_off[i] :] (as many)
        self._ranges = np.empty(0, dtype=np.float64)
        self._angles = np.empty(0, dtype=np.float64)
        self._a_used = 0
        self._last_angles: tuple[object, int, int] | None = None  # (array, offset, size)
        self._tags: list[Any] = []
        self._snaps: list[tuple[int, Any, bool]] = []  # (scans before it, tag, copy?)
        self._boxes = np.zeros((0, 4), dtype=np.int64)
        self._copies: NDArray[np.int16] | None = None
        self._status = np.zeros(2, dtype=np.int64)
        self._args: tuple[Any, ...] | None = None  # the kernels' arrays, once sealed
        self._hits_of = -1  # the scans whose GPS points _hits holds (-1: not computed)
        self._ran = False
        cfg = grid.cfg
        self._drop = int(cfg.dropout_max_rays)  # lost returns left out as each scan is added
        self._reach = cfg.mapped_range  # rays are mapped up to it (mapping.max_laser_range_m)
        self._stride = 1 if self._drop > 0 else int(cfg.scan_stride)
        self._smooth = int(cfg.smooth_rays)  # hits smoothed along the scan as it is added
        self._tol = float(cfg.smooth_tol_m)

    def __len__(self) -> int:
        return len(self._tags)

    @property
    def empty(self) -> bool:
        """Neither a scan nor a copy or mark point was added."""
        return not self._tags and not self._snaps

    @property
    def full(self) -> bool:
        """No further scan fits."""
        return self._ran or self._args is not None or len(self._tags) >= self.capacity

    @property
    def refused(self) -> bool:
        """After :meth:`run`: the kernel refused a scan."""
        return bool(self._status[1] != 0)

    def add(
        self,
        pose: ArrayLike,
        ranges: ArrayLike,
        angles: ArrayLike,
        max_range: float,
        tag: Any,
    ) -> None:
        """Add a scan, checked now as :meth:`OccupancyGrid.insert_scan` checks it but for the
        range and angle values, which the kernel checks (:attr:`error` after :meth:`apply`).
        The batch must not be :attr:`full`. Successive scans with the same ``angles`` object
        share one copy of it: do not change an angles array in place while it is in a batch.
        ``ranges`` may be float32 (widened exactly as it is copied in)."""
        last = self._last_angles
        shared = self._drop <= 0 and last is not None and last[0] is angles
        r: ArrayLike
        if (
            shared
            and last is not None
            and type(ranges) is np.ndarray
            and ranges.ndim == 1
            and ranges.shape[0] == last[2]
            and ranges.dtype.kind == "f"
        ):
            # The angles of the scan before (checked as it was added) and 1-D float ranges of
            # their length: only the pose and the range limit are left to check.
            x, y, yaw, mr = self.grid.checked_pose(pose, max_range)
            r, m = ranges, last[2]
            a = self._angles[last[1] : last[1] + m]
        else:
            x, y, yaw, r, a, mr = self.grid.checked_scan(pose, ranges, angles, max_range)
            if self._drop > 0:
                g = self.grid.cfg
                r, a, _ = kept_rays(r, a, mr, self._drop, int(g.scan_stride))
            m = r.shape[0]
        if self._smooth > 0:
            r = smoothed(np.asarray(r), a, mr, self._smooth, self._tol, self._stride)
        i = len(self._tags)
        if self.full:
            raise ValueError("ScanBatch.add: the batch is full")
        r0 = self._r_off[i]
        if r0 + m > self._ranges.shape[0]:
            self._ranges = _room(self._ranges, r0 + m, m * (self.capacity - i))
        self._ranges[r0 : r0 + m] = r
        self._r_off.append(r0 + m)
        if shared and last is not None and last[2] == m:
            self._a_off.append(last[1])
        else:
            a0 = self._a_used
            self._angles = _room(self._angles, a0 + m, m)
            self._angles[a0 : a0 + m] = a
            self._a_off.append(a0)
            self._a_used = a0 + m
            self._last_angles = (angles, a0, m)
        self._poses += (x, y, yaw)
        self._limits.append(self._reach(mr))
        self._tags.append(tag)

    def snapshot(self, tag: Any) -> None:
        """Ask for a copy of the map as it is after the scans added so far."""
        if self._args is not None:
            raise ValueError("ScanBatch.snapshot: the batch is sealed")
        self._snaps.append((len(self._tags), tag, True))

    def mark(self, tag: Any) -> None:
        """Put ``tag`` in the sequence after the scans added so far (:class:`Mark`, no copy)."""
        self._snaps.append((len(self._tags), tag, False))

    def _points(self) -> list[int]:
        return sorted({p for p, _, want in self._snaps if want})

    @property
    def rows(self) -> int:
        """The map's rows (the bands of :meth:`run_band` split ``0 .. rows``)."""
        return int(self.grid.spec.shape[0])

    def split(self) -> int:
        """A row that splits the batch's work in two: the mean row of its laser positions."""
        n = len(self)
        spec = self.grid.spec
        if n == 0:
            return self.rows // 2
        y = float(self.pose_array()[:, 1].mean())
        row = int(((y - float(spec.origin_pos[1])) + spec.size_m / 2.0) * float(spec.cells_per_m))
        return min(max(row, 0), self.rows)

    def rows_spanned(self) -> tuple[int, int]:
        """Rows from the lowest to the highest laser position of the batch, grown by the longest
        range limit (where its rays can reach)."""
        n = len(self)
        spec = self.grid.spec
        if n == 0:
            return 0, self.rows
        cpm = float(spec.cells_per_m)
        y = self.pose_array()[:, 1]
        reach = float(np.minimum(self.limit_array(), spec.size_m).max())
        oy = float(spec.origin_pos[1]) - spec.size_m / 2.0
        lo = int((float(y.min()) - reach - oy) * cpm)
        hi = int((float(y.max()) + reach - oy) * cpm) + 1
        return max(lo, 0), min(max(hi, 0), self.rows)

    def seal(self) -> None:
        """No scan or copy point is added after this: the kernels' arrays are made once, for
        every band (:meth:`run_band`). Call it before bands run on threads of their own; the
        first :meth:`run_band` calls it otherwise."""
        if self._args is not None:
            return
        self._args = self._scan_args()
        # Copies asked for at the same point share one array.
        self._copies = np.empty((len(self._points()), *self.grid.spec.shape), dtype=np.int16)

    def run_band(self, r0: int, r1: int, points: bool = False) -> tuple[I64, I64]:
        """Insert the scans into rows ``r0 .. r1 - 1`` of the grid's array and take those rows
        of the copies (one compiled call that releases the GIL, so bands may run on threads of
        their own while the caller goes on, as long as nothing else touches the grid; any split
        of ``0 .. rows`` into disjoint bands, each band once). Returns the scans' boxes and the
        kernel's ``(scans done, code)``, the same from every band: hand one band's to
        :meth:`finish`. ``points`` (for a batch made with ``points``): the scans' GPS points
        too (from one band)."""
        self.seal()
        args = self._args
        assert args is not None and self._copies is not None
        g = self.grid
        lo = g._checked_logodds()
        lv = g.levels
        boxes = np.zeros((len(self._tags), 4), dtype=np.int64)
        status = np.zeros(2, dtype=np.int64)
        # one tuple of the kernel's arguments: mypy gives a starred tuple every parameter left
        call: tuple[Any, ...] = (
            lo,
            *args,
            lv.free,
            lv.end,
            lv.occ,
            lv.lo,
            lv.hi,
            g.cfg.update == "per_cell",
            float(g.cfg.min_chord_m * g.spec.cells_per_m),
            int(r0),
            int(r1),
            np.asarray(self._points(), dtype=np.int64),
            self._copies,
            boxes,
            status,
        )
        single.insert_batch(*call)
        if points:
            self._gps_points(int(status[0]))
        return boxes, status

    def _gps_points(self, done: int) -> None:
        if not self.points or self._hits_of >= 0:
            return
        args = self._args
        assert args is not None
        self._hits = np.empty((self._r_off[done], 2), dtype=np.float32)
        poses, ranges, r_off, angles, a_off = args[:5]
        rays.hits_to_gps(poses, ranges, r_off, angles, a_off, done, self._hits, self._p_off)
        self._hits_of = done

    def finish(self, boxes: I64, status: I64) -> None:
        """Record the boxes and status of a band (:meth:`run_band`; every band gives the same)
        once every band is done, and, with ``points``, the GPS points if no band took them; then
        :meth:`apply`."""
        if self._ran:
            raise RuntimeError(f"{type(self).__name__} finished twice")
        self._ran = True
        self._boxes = boxes
        self._status = status
        self._gps_points(int(status[0]))

    def run(self) -> None:
        """Insert the scans into the grid's array and take the copies, in one band on this
        thread (:meth:`run_band` then :meth:`finish`; the GIL is released, so this may run on
        another thread while the caller goes on, as long as nothing else touches the grid),
        with ``points`` the scans' GPS points too. Call once."""
        if self._ran:
            raise RuntimeError(f"{type(self).__name__}.run called twice")
        self.finish(*self.run_band(0, self.rows, True))

    def pose_array(self) -> F64:
        """The laser poses of the scans added so far, ``(n, 3)``."""
        return np.array(self._poses, dtype=np.float64).reshape(len(self._tags), 3)

    def limit_array(self) -> F64:
        """The range limits of the scans added so far, ``(n,)``."""
        return np.array(self._limits, dtype=np.float64)

    def _scan_args(self) -> tuple[Any, ...]:
        """The scans and the grid geometry as the batch kernels take them: poses, ranges and
        their offsets, angles and their offsets, range limits, count, origin, half size,
        cells per metre, stride, hit offset."""
        g = self.grid
        n = len(self._tags)
        return (
            self.pose_array(),
            self._ranges,
            np.array(self._r_off, dtype=np.int64),
            self._angles,
            np.array(self._a_off, dtype=np.int64),
            self.limit_array(),
            n,
            float(g.spec.origin_pos[0]),
            float(g.spec.origin_pos[1]),
            g.spec.size_m / 2.0,
            float(g.spec.cells_per_m),
            self._stride,
            float(g.cfg.hit_offset_m),
        )

    def apply(self) -> list[ScanDone | MapCopy | Mark]:
        """After :meth:`run`, on the caller's thread: bring the grid's count and
        :attr:`~OccupancyGrid.last_box` up to date and return, in the order they were added, a
        :class:`ScanDone` per scan inserted, a :class:`MapCopy` per copy point and a
        :class:`Mark` per mark. When the kernel refused a scan, the items up to it are returned
        and :attr:`error` says why."""
        if not self._ran or self._copies is None:
            raise RuntimeError("ScanBatch.apply before run")
        g = self.grid
        done, code = int(self._status[0]), int(self._status[1])
        index = {p: k for k, p in enumerate(self._points())}
        out: list[ScanDone | MapCopy | Mark] = []
        snaps, tags = self._snaps, self._tags
        boxes = [tuple(b) for b in self._boxes[:done].tolist()]
        base, last = g.scans_inserted, g.last_box
        s = 0
        for i in range(done + 1):  # i scans inserted so far
            if s < len(snaps) and snaps[s][0] == i:
                g.scans_inserted, g.last_box = base + i, last  # what a copy holds
                while s < len(snaps) and snaps[s][0] == i:
                    _, tag, want = snaps[s]
                    if want:
                        c = copy.copy(g)
                        c.logodds = self._copies[index[i]]
                        out.append(MapCopy(tag, c))
                    else:
                        out.append(Mark(tag))
                    s += 1
            if i == done:
                break
            last = boxes[i]
            pts = self._hits[self._p_off[i] : self._p_off[i + 1]] if self.points else None
            out.append(ScanDone(tags[i], last, pts))
        g.scans_inserted, g.last_box = base + done, last
        if code != 0:
            try:
                _raise_scan_problem(code, self._ranges[self._r_off[done] : self._r_off[done + 1]])
            except InputError as exc:
                self.error = BatchScanError(str(exc), self._tags[done])
        return out

    error: BatchScanError | None = None
    """After :meth:`apply`: the refusal of a scan by the kernel, if any (the items before it
    were returned by :meth:`apply`; nothing of it or after it was inserted)."""


def _room(buf: F64, need: int, more: int) -> F64:
    """``buf``, or a larger copy of it holding at least ``need`` values (and ``more`` besides
    when it grows, so that a batch of similar scans grows once)."""
    if need <= buf.shape[0]:
        return buf
    out = np.empty(max(need + more, 2 * buf.shape[0]), dtype=np.float64)
    out[: buf.shape[0]] = buf
    return out


__all__ = ["BatchScanError", "MapCopy", "Mark", "ScanBatch", "ScanDone"]
