"""The figures of a logged-vs-replayed map comparison, refreshed only where cells changed.

A replay compares the logged and the replayed map at every logged ``/map/state`` instant. Between
two instants a few scans change a few thousand cells, so :class:`MapTally` keeps every figure
of :func:`~youbot_logs.replay.engine.ReplayEngine._compare_map` per tile of ``TILE`` x ``TILE``
cells (counts, and the largest |Δp|) and recomputes only the tiles meeting the box of the cells
that changed in either map since the last instant. The sums over the tiles are the whole-grid
figures of :mod:`youbot_logs.metrics`, exactly (integer counts, the same divisions; a test
checks every row against them). A logged map of another geometry is resampled to the replayed
grid (nearest cell) once, then only over the box where it changed; its own truth figures
(:data:`LOGGED_TRUTH_KEYS`) then come from a second tally on its own grid (the engine's).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from youbot_logs import metrics
from youbot_logs.frames import GridSpec
from youbot_logs.mapping.levels import probability_table

TILE = 32
"""Side (cells) of a tile."""

Box = tuple[int, int, int, int]
"""``(y0, y1, x0, x1)``: half-open cell ranges."""

_DIFFS = tuple(cid for cid in metrics.DIFF_LABELS if cid != metrics.DIFF_SAME)
_DIFF_COLUMNS = tuple(metrics.diff_column(cid) for cid in _DIFFS)
# columns of the per-tile counts
_CHANGED, _INTER, _UNION = 0, 1, 2
_DIFF0 = 3
_TRUTH0 = _DIFF0 + len(_DIFFS)  # (reach&free, reach, known, correct, free&occ) x (logged, rep)
_N = _TRUTH0 + 10

LOGGED_TRUTH_KEYS = frozenset(
    ("coverage_logged", "accuracy_logged", "false_free_logged", "false_free_solid_logged")
)
"""The logged map's figures against the ground truth: on a logged map of another grid, the
engine takes them from a tally on that grid, not from the resampled copy."""


def union_box(a: Box | None, b: Box) -> Box | None:
    """The bounding box of ``a`` and ``b`` (an empty ``b`` leaves ``a``; None: no box)."""
    if b[1] <= b[0] or b[3] <= b[2]:
        return a
    if a is None:
        return b
    return (min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3]))


def changed_box(a: NDArray[np.int16], b: NDArray[np.int16]) -> Box | None:
    """The bounding box of the cells where ``a`` and ``b`` differ (None where none does)."""
    from youbot_logs.mapping.kernels.compare import changed_box as box_of

    if a.shape != b.shape or a.ndim != 2:
        raise ValueError(f"changed_box: shapes {a.shape} and {b.shape} (two 2-D grids of one)")
    found, y0, y1, x0, x1 = box_of(a, b)
    return (y0, y1, x0, x1) if found else None


class _Resampler:
    """Nearest-cell resampling of ``src`` arrays onto ``dst`` (``engine.resample_to``), by box."""

    def __init__(self, src: GridSpec, dst: GridSpec) -> None:
        idx = np.arange(dst.cells)
        cx = dst.cell_to_gps(np.stack([idx, np.zeros_like(idx)], axis=1))[:, 0]
        cy = dst.cell_to_gps(np.stack([np.zeros_like(idx), idx], axis=1))[:, 1]
        sx = src.gps_to_cell(np.stack([cx, np.zeros_like(cx) + src.origin_pos[1]], 1))[:, 0]
        sy = src.gps_to_cell(np.stack([np.zeros_like(cy) + src.origin_pos[0], cy], 1))[:, 1]
        self.ix = sx.astype(np.int64)
        self.iy = sy.astype(np.int64)
        self.n = src.cells

    def _range(self, s: NDArray[np.int64], lo: int, hi: int) -> tuple[int, int]:
        # destination cells whose source index lies in [lo, hi) (s is non-decreasing)
        return int(np.searchsorted(s, lo, "left")), int(np.searchsorted(s, hi, "left"))

    def box(self, src_box: Box) -> Box:
        """The destination box whose cells read from ``src_box``."""
        y0, y1 = self._range(self.iy, src_box[0], src_box[1])
        x0, x1 = self._range(self.ix, src_box[2], src_box[3])
        return (y0, y1, x0, x1)

    def fill(self, out: NDArray[np.int16], src: NDArray[np.int16], box: Box) -> None:
        """``out[box]`` resampled from ``src`` (0 where the source cell is off the map)."""
        y0, y1, x0, x1 = box
        iy, ix = self.iy[y0:y1], self.ix[x0:x1]
        oky, okx = (iy >= 0) & (iy < self.n), (ix >= 0) & (ix < self.n)
        sub = np.zeros((y1 - y0, x1 - x0), dtype=np.int16)
        sub[np.ix_(oky, okx)] = src[np.ix_(iy[oky], ix[okx])]
        out[y0:y1, x0:x1] = sub


class MapTally:
    """Logged-vs-replayed figures of one replay, per tile (module docstring).

    Call :meth:`touch` with the box every replayed scan changed (``OccupancyGrid.last_box``),
    then :meth:`compare` at each instant with the logged log-odds and the replayed grid's."""

    def __init__(
        self,
        spec: GridSpec,
        truth: tuple[NDArray[np.bool_], NDArray[np.bool_]] | None,
        solid: NDArray[np.bool_] | None = None,
    ) -> None:
        self.spec = spec
        self.truth = truth
        self._solid = (
            np.zeros(0, dtype=np.int64)
            if solid is None
            else np.flatnonzero(np.asarray(solid, dtype=np.bool_).reshape(-1))
        )
        """``solid``'s cells (flat indices): the truth's cells obstacles fill by a tenth or more
        (:func:`~youbot_logs.sim.groundtruth.solid_truth`), counted at every instant (a few
        thousand cells: a gather, not a tile refresh)."""
        self.has_solid = solid is not None
        h, w = spec.shape
        self.shape = (h, w)
        nt = (-(-h // TILE), -(-w // TILE))
        self.counts = np.zeros((*nt, _N), dtype=np.int64)
        self.maxdp = np.zeros(nt, dtype=np.float64)
        self.logged = np.zeros((h, w), dtype=np.int16)
        """The last logged log-odds, on the replayed grid."""
        self._dirty: Box | None = None
        self._first = True
        self._resamplers: dict[GridSpec, _Resampler] = {}
        self._src: tuple[GridSpec, NDArray[np.int16]] | None = None
        if truth is not None:
            occ, reach = truth
            self._occ_total = int(np.count_nonzero(occ))
            self._reach_total = int(np.count_nonzero(reach))

    def touch(self, box: Box) -> None:
        """Cells of the replayed map in ``box`` may have changed."""
        self._dirty = union_box(self._dirty, box)

    def _take_logged(self, spec: GridSpec, logodds: NDArray[np.int16]) -> None:
        """Bring :attr:`logged` up to ``logodds`` (of grid ``spec``), marking what changed."""
        h, w = self.shape
        prev = self._src
        if spec == self.spec:
            box = (0, h, 0, w) if self._first else changed_box(self.logged, logodds)
            if box is not None:
                y0, y1, x0, x1 = box
                self.logged[y0:y1, x0:x1] = logodds[y0:y1, x0:x1]
                self._dirty = union_box(self._dirty, box)
        else:
            rs = self._resamplers.get(spec)
            if rs is None:
                rs = self._resamplers[spec] = _Resampler(spec, self.spec)
            if self._first or prev is None or prev[0] != spec:
                src_box: Box | None = (0, spec.shape[0], 0, spec.shape[1])
            else:
                src_box = changed_box(prev[1], logodds)
            if src_box is not None:
                box = rs.box(src_box)
                if box[1] > box[0] and box[3] > box[2]:
                    rs.fill(self.logged, logodds, box)
                    self._dirty = union_box(self._dirty, box)
        self._src = (spec, logodds.copy()) if spec != self.spec else None
        self._first = False

    def compare(
        self, spec: GridSpec, logged: NDArray[np.int16], replayed: NDArray[np.int16]
    ) -> dict[str, float]:
        """The instant's figures: the keys of a per-instant row after ``t`` and ``scans``."""
        self._take_logged(spec, logged)
        if self._dirty is not None:
            self._refresh(self._dirty, replayed)
            self._dirty = None
        c = self.counts.reshape(-1, _N).sum(axis=0).tolist()  # Python ints
        union = c[_UNION]
        row: dict[str, float] = {
            "cells_changed": c[_CHANGED],
            "occupied_iou": c[_INTER] / union if union else 1.0,
            "max_abs_dp": float(self.maxdp.max()) if self.maxdp.size else 0.0,
        }
        for k, name in enumerate(_DIFF_COLUMNS):
            row[name] = c[_DIFF0 + k]
        if self.truth is not None:
            for j, who in enumerate(("logged", "replayed")):
                base = _TRUTH0 + 5 * j
                reach_free, known, correct, free_occ = (c[base + i] for i in (0, 2, 3, 4))
                row[f"coverage_{who}"] = (
                    reach_free / self._reach_total if self._reach_total else 0.0
                )
                row[f"accuracy_{who}"] = correct / known if known else 1.0
                row[f"false_free_{who}"] = free_occ / self._occ_total if self._occ_total else 0.0
        if self.has_solid:
            n = int(self._solid.size)
            for who, grid in (("logged", self.logged), ("replayed", replayed)):
                free = int(np.count_nonzero(grid.reshape(-1)[self._solid] < 0))
                row[f"false_free_solid_{who}"] = free / n if n else 0.0
        return row

    def _refresh(self, box: Box, replayed: NDArray[np.int16]) -> None:
        from youbot_logs.mapping.kernels.compare import tile_counts

        ty0, ty1 = box[0] // TILE, -(-box[1] // TILE)
        tx0, tx1 = box[2] // TILE, -(-box[3] // TILE)
        occ, reach = self.truth if self.truth is not None else (_NO_TRUTH, _NO_TRUTH)
        tile_counts(
            self.logged,
            np.ascontiguousarray(replayed, dtype=np.int16),
            occ,
            reach,
            self.truth is not None,
            _TABLE,
            ty0,
            ty1,
            tx0,
            tx1,
            TILE,
            self.counts,
            self.maxdp,
        )


_NO_TRUTH = np.zeros((1, 1), dtype=np.bool_)
_TABLE = probability_table()


__all__ = ["LOGGED_TRUTH_KEYS", "TILE", "Box", "MapTally", "changed_box", "union_box"]
