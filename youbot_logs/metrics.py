"""Map and path metrics (docs/design.md §6, the replay contract), pure numpy.

Class arrays use the mapping constants: ``FREE = 0``, ``OCCUPIED = 1``, ``UNKNOWN = -1``.

* *coverage* — share of the reachable free cells (ground-truth free, connected to the start) that
  the map classifies as free;
* *accuracy* — share of the cells the map calls free or occupied whose class matches the ground
  truth;
* *false-free rate* — share of ground-truth occupied cells that the map calls free.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray

from youbot_logs import pmath
from youbot_logs.cells import FREE, OCCUPIED, UNKNOWN
from youbot_logs.frames import polyline_length

# Classes of a logged -> replayed map difference (values of :func:`diff_classes`).
DIFF_SAME = 0
DIFF_FREE_TO_OCC = 1
DIFF_OCC_TO_FREE = 2
DIFF_UNKNOWN_TO_OCC = 3
DIFF_UNKNOWN_TO_FREE = 4
DIFF_KNOWN_TO_UNKNOWN = 5

DIFF_LABELS: dict[int, str] = {
    DIFF_SAME: "same",
    DIFF_FREE_TO_OCC: "free → occupied",
    DIFF_OCC_TO_FREE: "occupied → free",
    DIFF_UNKNOWN_TO_OCC: "unknown → occupied",
    DIFF_UNKNOWN_TO_FREE: "unknown → free",
    DIFF_KNOWN_TO_UNKNOWN: "known → unknown",
}
"""Diff class id -> label; the table columns are ``n_<label>`` with spaces as ``_``."""

Classes = NDArray[np.int8]
Mask = NDArray[np.bool_]


def diff_classes(logged: Classes, replayed: Classes) -> NDArray[np.uint8]:
    """Per-cell difference class (``DIFF_*``) from the logged to the replayed class map."""
    a, b = np.asarray(logged), np.asarray(replayed)
    if a.shape != b.shape:
        raise ValueError(f"class maps differ in shape: {a.shape} and {b.shape}")
    out = np.zeros(a.shape, dtype=np.uint8)
    out[(a == FREE) & (b == OCCUPIED)] = DIFF_FREE_TO_OCC
    out[(a == OCCUPIED) & (b == FREE)] = DIFF_OCC_TO_FREE
    out[(a == UNKNOWN) & (b == OCCUPIED)] = DIFF_UNKNOWN_TO_OCC
    out[(a == UNKNOWN) & (b == FREE)] = DIFF_UNKNOWN_TO_FREE
    out[(a != UNKNOWN) & (b == UNKNOWN)] = DIFF_KNOWN_TO_UNKNOWN
    return out


def diff_column(cid: int) -> str:
    """Name of the per-instant table column counting cells of diff class ``cid``."""
    return "n_" + DIFF_LABELS[cid].replace(" → ", "_to_").replace(" ", "_")


def cells_changed(logged: Classes, replayed: Classes) -> int:
    """Number of cells whose class differs."""
    return int(np.count_nonzero(logged != replayed))


def occupied_iou(a: Classes, b: Classes) -> float:
    """Intersection over union of the occupied cells (1.0 when neither has any)."""
    oa, ob = a == OCCUPIED, b == OCCUPIED
    union = int(np.count_nonzero(oa | ob))
    if union == 0:
        return 1.0
    return int(np.count_nonzero(oa & ob)) / union


def max_abs_dp(pa: NDArray[np.float64], pb: NDArray[np.float64]) -> float:
    """Largest absolute difference of occupancy probability over all cells."""
    return float(np.max(np.abs(pa - pb))) if pa.size else 0.0


def coverage(classes: Classes, reachable: Mask) -> float:
    """Share of the reachable free cells that the map classifies as free."""
    total = int(np.count_nonzero(reachable))
    if total == 0:
        return 0.0
    return int(np.count_nonzero(reachable & (classes == FREE))) / total


def accuracy(classes: Classes, gt_occupied: Mask) -> float:
    """Share of known cells (free or occupied in the map) whose class matches the ground truth."""
    known = classes != UNKNOWN
    n = int(np.count_nonzero(known))
    if n == 0:
        return 1.0
    correct = (known & (classes == OCCUPIED) & gt_occupied) | (
        known & (classes == FREE) & ~gt_occupied
    )
    return int(np.count_nonzero(correct)) / n


def false_free_rate(classes: Classes, gt_occupied: Mask) -> float:
    """Share of ground-truth occupied cells that the map calls free."""
    n = int(np.count_nonzero(gt_occupied))
    if n == 0:
        return 0.0
    return int(np.count_nonzero(gt_occupied & (classes == FREE))) / n


def path_length(waypoints: NDArray[np.float64]) -> float:
    """Length of a polyline ``(K, 2)``; 0 for fewer than two points."""
    return polyline_length(waypoints)


def _densify(path: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    if len(path) < 2:
        return path
    pieces = [path[:1]]
    for a, b in itertools.pairwise(path):
        n = max(1, math.ceil(pmath.hypot(float(b[0] - a[0]), float(b[1] - a[1])) / step))
        s = np.arange(1, n + 1, dtype=np.float64)[:, None] / n
        pieces.append(a + s * (b - a))
    return np.concatenate(pieces)


def hausdorff(a: NDArray[np.float64], b: NDArray[np.float64], step: float = 0.05) -> float:
    """Symmetric Hausdorff distance between two polylines, sampled every ``step`` metres.

    ``nan`` when exactly one of them is empty, 0 when both are.
    """
    if len(a) == 0 and len(b) == 0:
        return 0.0
    if len(a) == 0 or len(b) == 0:
        return math.nan
    from youbot_logs.planning._kernels import hausdorff_sq

    da, db = _densify(np.asarray(a, np.float64), step), _densify(np.asarray(b, np.float64), step)
    # compiled: the same squared distances, minima and maxima as the dense numpy matrix
    # (an N x M array of 400 x 400 points per plan), in one pass without it
    return float(math.sqrt(hausdorff_sq(np.ascontiguousarray(da), np.ascontiguousarray(db))))


__all__ = [
    "DIFF_LABELS",
    "accuracy",
    "cells_changed",
    "coverage",
    "diff_classes",
    "diff_column",
    "false_free_rate",
    "hausdorff",
    "max_abs_dp",
    "occupied_iou",
    "path_length",
]
