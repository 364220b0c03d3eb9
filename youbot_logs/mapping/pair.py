"""Two maps of one geometry made in one pass: A vs B on the same scans.

Two configurations that differ only in their levels (``p_free``, ``p_occ``, ``p_end``, the
saturation limits) walk the same cells for every ray, so one walk can update both maps.
:class:`MapPair` keeps their log-odds interleaved cell by cell in one ``(h, w, 2)`` array (one
cache line serves both; ``a.logodds`` and ``b.logodds`` are views of it while it lives) and
:class:`PairBatch` inserts a batch of scans into both, split in row bands: each band is one call
of :func:`youbot_logs.mapping.kernels.pair.insert_pair_batch`, which releases the GIL, so the
bands run on threads of their own. Every cell lies in one band and keeps the order of its
updates, so the maps end exactly as each configuration alone would leave them
(:meth:`~youbot_logs.mapping.batch.ScanBatch.run` scan by scan), whatever the split.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from youbot_logs.mapping.batch import MapCopy, Mark, ScanBatch, ScanDone
from youbot_logs.mapping.grid import OccupancyGrid
from youbot_logs.mapping.kernels import pair as kernel

I64 = NDArray[np.int64]


def pairable(a: OccupancyGrid, b: OccupancyGrid) -> bool:
    """``a`` and ``b`` walk the same cells for every scan and the pair kernel covers their
    update: one geometry, the same ray selection, endpoints and reach (``scan_stride``,
    ``hit_offset_m``, ``dropout_max_rays``, ``max_laser_range_m``, ``smooth_rays``),
    ``per_ray`` updates without a minimum chord, and ``lo <= hi`` levels."""
    ca, cb = a.cfg, b.cfg
    return (
        a.spec == b.spec
        and ca.scan_stride == cb.scan_stride
        and ca.dropout_max_rays == cb.dropout_max_rays
        and ca.max_laser_range_m == cb.max_laser_range_m
        and ca.hit_offset_m == cb.hit_offset_m
        and ca.smooth_rays == cb.smooth_rays
        and (ca.smooth_rays == 0 or ca.smooth_tol_m == cb.smooth_tol_m)
        and ca.update == cb.update == "per_ray"
        and ca.min_chord_m == cb.min_chord_m == 0.0
        and a.levels.lo <= a.levels.hi
        and b.levels.lo <= b.levels.hi
    )


class MapPair:
    """The log-odds of ``a`` and ``b`` interleaved in :attr:`cells` (``(h, w, 2)`` int16);
    until :meth:`release`, ``a.logodds`` / ``b.logodds`` are (strided) views of it, which the
    grids' own insertions refuse."""

    def __init__(self, a: OccupancyGrid, b: OccupancyGrid) -> None:
        if not pairable(a, b):
            raise ValueError("MapPair: the two grids do not walk the same cells")
        self.a, self.b = a, b
        h, w = a.spec.shape
        self.cells = np.empty((h, w, 2), dtype=np.int16)
        self.cells[:, :, 0] = a.logodds
        self.cells[:, :, 1] = b.logodds
        a.logodds = self.cells[:, :, 0]
        b.logodds = self.cells[:, :, 1]
        self.levels = (
            np.array(tuple(a.levels), dtype=np.int64),
            np.array(tuple(b.levels), dtype=np.int64),
        )

    @property
    def rows(self) -> int:
        return int(self.cells.shape[0])

    def release(self) -> None:
        """Give each grid its own C-contiguous array again (the pair is not used after)."""
        self.a.logodds = np.ascontiguousarray(self.cells[:, :, 0])
        self.b.logodds = np.ascontiguousarray(self.cells[:, :, 1])


class PairBatch(ScanBatch):
    """A :class:`~youbot_logs.mapping.batch.ScanBatch` (its scans checked against ``maps.a``)
    inserted into both maps of a :class:`MapPair`: :meth:`run_band` per row band (any split of
    ``0 .. rows`` into disjoint bands, each band once), then :meth:`finish` and
    :meth:`apply` (which bring both grids' counts and boxes up to date). No copy points
    (:meth:`snapshot`) and no GPS points; marks are kept."""

    def __init__(self, maps: MapPair, capacity: int = 128) -> None:
        super().__init__(maps.a, capacity)
        self.maps = maps

    def snapshot(self, tag: object) -> None:
        raise NotImplementedError("PairBatch keeps no copies: read the maps after a drain")

    def run_band(self, r0: int, r1: int, points: bool = False) -> tuple[I64, I64]:
        """Insert the batch's scans into rows ``r0 .. r1 - 1`` of both maps (GIL released);
        returns the scans' boxes and the ``(scans done, code)`` status of the kernel."""
        del points  # a pair batch has none
        self.seal()
        n = len(self)
        boxes = np.zeros((n, 4), dtype=np.int64)
        status = np.zeros(2, dtype=np.int64)
        la, lb = self.maps.levels
        args = self._args
        assert args is not None
        # one tuple of the kernel's arguments: mypy gives a starred tuple every parameter left
        call: tuple[Any, ...] = (self.maps.cells, *args, la, lb, int(r0), int(r1), boxes, status)
        kernel.insert_pair_batch(*call)
        return boxes, status

    def apply(self) -> list[ScanDone | MapCopy | Mark]:
        before = self.maps.a.scans_inserted
        out = super().apply()
        b = self.maps.b
        b.scans_inserted += self.maps.a.scans_inserted - before
        b.last_box = self.maps.a.last_box
        return out


__all__ = ["MapPair", "PairBatch", "pairable"]
