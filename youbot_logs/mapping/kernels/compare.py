"""A logged map against a replayed one, compiled: the counts of every tile and the box of the
cells that differ (for :mod:`youbot_logs.replay.tally`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from youbot_logs.mapping.kernels._jit import jit

F64 = NDArray[np.float64]


@jit
def tile_counts(
    logged: NDArray[np.int16],
    replayed: NDArray[np.int16],
    occ: NDArray[np.bool_],
    reach: NDArray[np.bool_],
    has_truth: bool,
    table: F64,
    ty0: int,
    ty1: int,
    tx0: int,
    tx1: int,
    tile: int,
    counts: NDArray[np.int64],
    maxdp: F64,
) -> None:
    """Per tile ``[ty, tx]`` of ``tile`` x ``tile`` cells (tiles ``ty0..ty1``, ``tx0..tx1``):
    the counts of a logged-vs-replayed comparison (``counts[ty, tx, :]``, the columns of
    :mod:`youbot_logs.replay.tally`) and the largest ``|table[a] - table[b]|`` (``maxdp``).

    Columns: 0 class differs, 1 both occupied, 2 either occupied, 3-7 the diff classes 1-5 of
    :func:`youbot_logs.metrics.diff_classes`, then for the logged (8-12) and the replayed map
    (13-17): reachable and free, (unused), known, known and matching the truth, free on a
    truth-occupied cell. A class is the sign of the level (-1 free, 0 unknown, 1 occupied)."""
    # The counts of a tile are kept in locals (registers), stored once per tile.
    h, w = logged.shape
    for ty in range(ty0, ty1):
        for tx in range(tx0, tx1):
            n0 = n1 = n2 = n3 = n4 = n5 = n6 = n7 = 0
            rf_a = kn_a = ok_a = fo_a = 0
            rf_b = kn_b = ok_b = fo_b = 0
            best = 0.0
            for y in range(ty * tile, min((ty + 1) * tile, h)):
                for x in range(tx * tile, min((tx + 1) * tile, w)):
                    la = logged[y, x]
                    lb = replayed[y, x]
                    a = 1 if la > 0 else (-1 if la < 0 else 0)
                    b = 1 if lb > 0 else (-1 if lb < 0 else 0)
                    if a != b:
                        n0 += 1
                        if a == -1 and b == 1:
                            n3 += 1
                        elif a == 1 and b == -1:
                            n4 += 1
                        elif a == 0 and b == 1:
                            n5 += 1
                        elif a == 0 and b == -1:
                            n6 += 1
                        elif b == 0:
                            n7 += 1
                        d = abs(table[la + 32768] - table[lb + 32768])
                        if d > best:
                            best = d
                    elif la != lb:
                        d = abs(table[la + 32768] - table[lb + 32768])
                        if d > best:
                            best = d
                    if a == 1 and b == 1:
                        n1 += 1
                    if a == 1 or b == 1:
                        n2 += 1
                    if has_truth:
                        # the logged map's cell, then the replayed one's, against the truth
                        o = occ[y, x]
                        r = reach[y, x]
                        if a != 0:
                            kn_a += 1
                            if (a == 1) == o:
                                ok_a += 1
                            if a == -1:
                                if r:
                                    rf_a += 1
                                if o:
                                    fo_a += 1
                        if b != 0:
                            kn_b += 1
                            if (b == 1) == o:
                                ok_b += 1
                            if b == -1:
                                if r:
                                    rf_b += 1
                                if o:
                                    fo_b += 1
            # the columns in order (9 and 14 unused)
            vals = (
                n0,
                n1,
                n2,
                n3,
                n4,
                n5,
                n6,
                n7,
                rf_a,
                0,
                kn_a,
                ok_a,
                fo_a,
                rf_b,
                0,
                kn_b,
                ok_b,
                fo_b,
            )
            c = counts[ty, tx]
            for k in range(c.shape[0]):
                c[k] = vals[k]
            maxdp[ty, tx] = best


@jit
def changed_box(a: NDArray[np.int16], b: NDArray[np.int16]) -> tuple[bool, int, int, int, int]:
    """``(found, y0, y1, x0, x1)``: the bounding box (half-open) of the cells where ``a`` and
    ``b`` (the same shape) differ; ``found`` False and zeros where none does. The rows are
    tested from the top and from the bottom until one differs, then the columns over the rows
    between them; each test is a loop without an exit, which vectorizes."""
    h, w = a.shape
    y0 = 0
    while y0 < h:
        d = False
        for j in range(w):
            d |= a[y0, j] != b[y0, j]
        if d:
            break
        y0 += 1
    if y0 == h:
        return False, 0, 0, 0, 0
    y1 = h
    while True:  # row y0 differs: this stops there at the latest
        d = False
        for j in range(w):
            d |= a[y1 - 1, j] != b[y1 - 1, j]
        if d:
            break
        y1 -= 1
    cols = np.zeros(w, dtype=np.bool_)
    for i in range(y0, y1):
        for j in range(w):
            cols[j] |= a[i, j] != b[i, j]
    x0 = 0
    while not cols[x0]:
        x0 += 1
    x1 = w
    while not cols[x1 - 1]:
        x1 -= 1
    return True, y0, y1, x0, x1


__all__ = ["changed_box", "tile_counts"]
