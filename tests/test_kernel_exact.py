"""The compiled scan insertion equals the pure-Python reference bit for bit, on adversarial rays.

Seeded ``numpy`` generators draw many small scenes whose rays hit every special case of the walk:
start and end points on integer and half-integer grid coordinates (cell corners, so crossing
parameters tie), just below or above a grid line, axis-aligned and 45-degree rays in all four
sign combinations (the tie rules), zero-length rays, rays leaving the map or starting outside it,
``min_chord > 0`` and both update modes, non-square maps, tight saturation limits and initial
states outside them. The endpoints (the portable sine and cosine) are compared bit for bit with
the reference's too, on angles at multiples of pi/4, signed zeros and huge yaws.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from youbot_logs.frames import GridSpec
from youbot_logs.mapping.kernels import rays as scan_rays
from youbot_logs.mapping.kernels import single
from youbot_logs.mapping.levels import Levels
from youbot_logs.mapping.reference import (
    insert_segments_reference,
    scan_segments,
    segment_cells,
)

F64 = NDArray[np.float64]


def _coord(rng: np.random.Generator, lo: float, hi: float) -> float:
    """A coordinate in ``[lo, hi]``, often on or next to a grid line or a cell centre."""
    kind = int(rng.integers(0, 7))
    v = float(rng.uniform(lo, hi))
    if kind == 0:
        return float(round(v))
    if kind == 1:
        return math.floor(v) + 0.5
    if kind == 2:
        return float(np.nextafter(float(round(v)), -math.inf))
    if kind == 3:
        return float(np.nextafter(float(round(v)), math.inf))
    if kind == 4:
        return round(v * 4) / 4
    return v


def _ray_ends(
    rng: np.random.Generator, gx0: float, gy0: float, h: int, w: int, n: int
) -> tuple[F64, F64]:
    ex = np.empty(n)
    ey = np.empty(n)
    for k in range(n):
        kind = int(rng.integers(0, 8))
        if kind == 0:  # zero length (same cell, or the very start point)
            ex[k], ey[k] = (gx0, gy0) if rng.random() < 0.5 else (gx0 + 0.3, gy0 - 0.2)
        elif kind == 1:  # axis-aligned
            d = float(rng.uniform(-8, 8))
            ex[k], ey[k] = (gx0 + d, gy0) if rng.random() < 0.5 else (gx0, gy0 + d)
        elif kind == 2:  # 45 degrees, any of the four sign combinations: corner ties
            d = float(rng.integers(-9, 10)) + (0.0 if rng.random() < 0.5 else 0.5)
            ex[k], ey[k] = gx0 + d, gy0 + d * (1.0 if rng.random() < 0.5 else -1.0)
        elif kind == 3:  # slope p/q with small integers: ties at lattice starts
            p, q = (int(v) for v in rng.integers(-4, 5, 2))
            s = float(rng.integers(1, 4))
            ex[k], ey[k] = gx0 + q * s, gy0 + p * s
        elif kind == 4:  # far outside the map
            a = float(rng.uniform(-math.pi, math.pi))
            r = float(rng.uniform(1.0, 3.0)) * (w + h)
            ex[k], ey[k] = gx0 + r * math.cos(a), gy0 + r * math.sin(a)
        else:
            ex[k] = _coord(rng, -3.0, w + 3.0)
            ey[k] = _coord(rng, -3.0, h + 3.0)
    return ex, ey


def _expected_box(
    gx0: float, gy0: float, ex: F64, ey: F64, h: int, w: int
) -> tuple[int, int, int, int]:
    if ex.size == 0:
        return (0, 0, 0, 0)
    c0x, c0y = math.floor(gx0), math.floor(gy0)
    return (
        max(min(c0y, math.floor(ey.min())), 0),
        min(max(c0y, math.floor(ey.max())) + 1, h),
        max(min(c0x, math.floor(ex.min())), 0),
        min(max(c0x, math.floor(ex.max())) + 1, w),
    )


def _scene(seed: int) -> None:
    rng = np.random.default_rng(seed)
    h, w = (int(v) for v in rng.integers(1, 24, 2))
    free = -int(rng.integers(1, 9))
    end = int(rng.integers(-2, 3))
    occ = int(rng.integers(1, 9))
    span = int(rng.integers(3, 40))
    lv = Levels(free, end, occ, -span, span + int(rng.integers(0, 5)))
    mode = "per_cell" if rng.random() < 0.4 else "per_ray"
    min_chord = 0.0 if rng.random() < 0.6 else float(rng.choice([1e-9, 0.05, 0.2, 0.5]))
    state = rng.integers(-2 * span, 2 * span + 1, size=(h, w)).astype(np.int16)
    kernel = state.copy()
    ref = state
    box = np.empty(4, np.int64)
    for _ in range(int(rng.integers(1, 4))):
        inside = rng.random() < 0.85
        gx0 = _coord(rng, 0.0, w - 1e-9) if inside else _coord(rng, -4.0, w + 4.0)
        gy0 = _coord(rng, 0.0, h - 1e-9) if inside else _coord(rng, -4.0, h + 4.0)
        n = int(rng.integers(0, 40))
        ex, ey = _ray_ends(rng, gx0, gy0, h, w, n)
        hit = rng.random(n) < 0.7
        single.insert_rays(
            kernel,
            gx0,
            gy0,
            ex,
            ey,
            hit,
            lv.free,
            lv.end,
            lv.occ,
            lv.lo,
            lv.hi,
            mode == "per_cell",
            min_chord,
            box,
            0,
            h,
        )
        rays = [(float(a), float(b), bool(c)) for a, b, c in zip(ex, ey, hit, strict=True)]
        ref = insert_segments_reference(ref, lv, mode, (gx0, gy0), rays, min_chord)
        np.testing.assert_array_equal(kernel, ref, err_msg=f"seed {seed}")
        assert tuple(int(v) for v in box) == _expected_box(gx0, gy0, ex, ey, h, w)


@pytest.mark.parametrize("block", range(12))
def test_insert_rays_equals_reference_on_adversarial_rays(block: int) -> None:
    for seed in range(block * 50, (block + 1) * 50):
        _scene(seed)


@pytest.mark.parametrize("min_chord", [0.0, 0.3])
def test_ties_in_every_direction_and_on_the_map_border(min_chord: float) -> None:
    """Every 45-degree and lattice-slope ray from every half-integer start of a small map."""
    h, w = 7, 9
    lv = Levels(-3, 1, 5, -40, 40)
    ends = [(dx, dy) for dx in range(-10, 11) for dy in range(-10, 11)]
    for mode in ("per_ray", "per_cell"):
        for sx2 in range(-2, 2 * w + 3):
            for sy2 in range(-2, 2 * h + 3, 3):
                gx0, gy0 = sx2 / 2, sy2 / 2
                ex = np.array([gx0 + d for d, _ in ends], dtype=np.float64)
                ey = np.array([gy0 + d for _, d in ends], dtype=np.float64)
                hit = np.arange(ex.size) % 3 != 0
                kernel = np.zeros((h, w), np.int16)
                box = np.empty(4, np.int64)
                single.insert_rays(
                    kernel, gx0, gy0, ex, ey, hit, *lv, mode == "per_cell", min_chord, box, 0, h
                )
                rays = [(float(a), float(b), bool(c)) for a, b, c in zip(ex, ey, hit, strict=True)]
                ref = insert_segments_reference(
                    np.zeros((h, w), np.int16), lv, mode, (gx0, gy0), rays, min_chord
                )
                np.testing.assert_array_equal(kernel, ref, err_msg=f"{mode} start {(gx0, gy0)}")


@pytest.mark.parametrize("seed", range(8))
def test_scan_endpoints_equal_the_reference_bit_for_bit(seed: int) -> None:
    rng = np.random.default_rng(1000 + seed)
    spec = GridSpec((float(rng.uniform(-30, 30)), float(rng.uniform(-30, 30))), 20.0, 5)
    ox, oy = spec.origin_pos
    half = spec.size_m / 2.0
    cpm = float(spec.cells_per_m)
    yaws = [float(rng.uniform(-10, 10)), 0.0, -0.0, math.pi / 4, -math.pi, 1e14, 9.99e14, 2e15]
    for yaw in yaws:
        n = int(rng.integers(0, 300))
        angles = rng.uniform(-4, 4, n)
        special = np.array([0.0, -0.0, 5e-324, -1e-300] + [k * math.pi / 4 for k in range(-12, 13)])
        angles[: min(n, special.size)] = special[: min(n, special.size)]
        max_range = float(rng.choice([1.0, 5.0, 30.0]))
        ranges = rng.uniform(0, 1.3 * max_range, n)
        ranges[rng.random(n) < 0.15] = np.inf
        ranges[rng.random(n) < 0.1] = max_range
        ranges[rng.random(n) < 0.05] = 0.0
        pose = (float(rng.uniform(-30, 30)), float(rng.uniform(-30, 30)), yaw)
        for stride in (1, 2, 3):
            for hit_offset in (0.0, 0.0123, -0.0123):
                g1x, g1y, hit = scan_rays.scan_endpoints(
                    pose[0], pose[1], yaw, ox, oy, half, cpm, ranges, angles, max_range,
                    stride, hit_offset,
                )  # fmt: skip
                _, rays = scan_segments(
                    spec, pose, ranges.tolist(), angles.tolist(), max_range, stride, hit_offset
                )
                assert g1x.tobytes() == np.array([r[0] for r in rays], np.float64).tobytes()
                assert g1y.tobytes() == np.array([r[1] for r in rays], np.float64).tobytes()
                assert hit.tolist() == [r[2] for r in rays]


@pytest.mark.parametrize("seed", range(6))
def test_insert_scan_status_names_the_first_problem(seed: int) -> None:
    """0, or ``k + 1`` for the first NaN range, ``n + k + 1`` for the first negative one (no NaN),
    ``2 n + 1`` for a non-finite angle; nothing is inserted then."""
    rng = np.random.default_rng(2000 + seed)
    for _ in range(40):
        n = int(rng.integers(1, 30))
        ranges = rng.uniform(0.0, 3.0, n)
        angles = rng.uniform(-3.0, 3.0, n)
        nan_at = [int(k) for k in rng.choice(n, min(n, int(rng.integers(0, 3))), replace=False)]
        neg_at = [int(k) for k in rng.choice(n, min(n, int(rng.integers(0, 3))), replace=False)]
        bad_angle = [int(k) for k in rng.choice(n, min(n, int(rng.integers(0, 2))), replace=False)]
        ranges[neg_at] = -rng.uniform(1e-300, 1.0, len(neg_at))
        ranges[nan_at] = np.nan
        angles[bad_angle] = rng.choice(np.array([np.inf, -np.inf, np.nan]), len(bad_angle))
        if rng.random() < 0.2:
            ranges[0] = -0.0  # not negative
        nans = [k for k in range(n) if ranges[k] != ranges[k]]
        negs = [k for k in range(n) if ranges[k] < 0.0]
        if nans:
            want = nans[0] + 1
        elif negs:
            want = n + negs[0] + 1
        elif not np.isfinite(angles).all():
            want = 2 * n + 1
        else:
            want = 0
        lo = np.zeros((20, 20), np.int16)
        box = np.zeros(4, np.int64)
        status = single.insert_scan(
            lo, 1.0, 1.0, 0.3, 0.0, 0.0, 2.0, 5.0, ranges, angles, 2.5, 1, 0.0,
            -3, 0, 5, -50, 50, False, 0.0, box,
        )  # fmt: skip
        assert status == want
        assert lo.any() == (want == 0)


def _clamp_as_reference(v: int, lo: int, hi: int) -> int:
    return min(max(v, lo), hi)


@pytest.mark.parametrize("seed", range(4))
def test_inverted_limits_clamp_as_the_reference(seed: int) -> None:
    """``lo > hi`` (no config gives it): each addition is still clamped as the reference clamps,
    ``min(max(v, lo), hi)`` (so ``hi``), on the in-map fast path's rays too."""
    rng = np.random.default_rng(3000 + seed)
    h, w = 12, 15
    free, end, occ, lo, hi = -3, 1, 4, 5, -5
    state = rng.integers(-9, 10, size=(h, w)).astype(np.int16)
    gx0, gy0 = float(rng.uniform(1, w - 1)), float(rng.uniform(1, h - 1))
    n = 30
    ex = rng.uniform(-2, w + 2, n)
    ey = rng.uniform(-2, h + 2, n)
    hit = rng.random(n) < 0.6
    kernel = state.copy()
    box = np.empty(4, np.int64)
    single.insert_rays(kernel, gx0, gy0, ex, ey, hit, free, end, occ, lo, hi, False, 0.0, box, 0, h)
    grid = state.astype(np.int64)
    for x1, y1, hk in zip(ex, ey, hit, strict=True):
        cells = segment_cells(gx0, gy0, float(x1), float(y1))
        for cx, cy in cells[:-1] if hk else cells:
            if 0 <= cx < w and 0 <= cy < h:
                grid[cy, cx] = _clamp_as_reference(int(grid[cy, cx]) + free, lo, hi)
        cx, cy = cells[-1]
        if hk and 0 <= cx < w and 0 <= cy < h:
            grid[cy, cx] = _clamp_as_reference(int(grid[cy, cx]) + end, lo, hi)
    for x1, y1, hk in zip(ex, ey, hit, strict=True):
        cx, cy = math.floor(x1), math.floor(y1)
        if hk and 0 <= cx < w and 0 <= cy < h:
            grid[cy, cx] = _clamp_as_reference(int(grid[cy, cx]) + occ, lo, hi)
    np.testing.assert_array_equal(kernel, grid)


def _rays_from_outside(h: int, w: int, seed: int) -> list[tuple[float, float, F64, F64]]:
    """Starts (grid units) outside an ``h x w`` map on every side and at its corners, on its
    edge lines and just inside, each with ends: exact diagonals and axis rays (every crossing a
    tie, the map's edges included), rays through the map's corners and where its edge lines meet
    (a tie where they enter or leave it), rays ending on them, along the edges, missing the map,
    clipping a corner cell, random ones and ones ending inside."""
    rng = np.random.default_rng(seed)
    starts = [
        (-30.0, h / 2), (w + 20.5, h / 2 + 0.5), (w / 2 + 0.25, -17.75), (w / 2, h + 9.0),
        (-12.0, -12.0), (w + 10.0, h + 15.0), (-5.5, h + 3.5), (w + 7.25, -4.0),
        (0.0, -10.0), (float(w), h / 2), (-3.0, float(h)), (w - 0.5, h - 0.5), (0.0, 0.0),
        (-1e-9, h / 3), (w + 1e-9, -1e-9), (w / 2, float(np.nextafter(0.0, -1.0))),
    ]  # fmt: skip
    corners = [(0.0, 0.0), (float(w), 0.0), (0.0, float(h)), (float(w), float(h))]
    corners += [(float(w) / 2, 0.0), (0.0, float(h // 2)), (float(w), float(h // 3))]
    out = []
    for gx0, gy0 in starts:
        ends = []
        for d in (7.0, 31.0, 1.0, 0.0, 80.0, 0.5):
            for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (0, 1), (-1, 0), (0, -1)):
                ends.append((gx0 + sx * d, gy0 + sy * d))
            ends.append((gx0 + 2 * d, gy0 - d))
            ends.append((gx0 - d, gy0 + 3 * d))
        for cx, cy in corners:  # through a corner (2 (c - s) is exact), to it, and past it
            ends.append((gx0 + 2.0 * (cx - gx0), gy0 + 2.0 * (cy - gy0)))
            ends.append((cx, cy))
            ends.append((gx0 + 0.5 * (cx - gx0), gy0 + 0.5 * (cy - gy0)))
        for y in (0.0, float(h), 1e-9, h - 1e-9):  # along the edge lines
            ends += [(-5.0, y), (w + 5.0, y), (w / 2, y)]
        for x in (0.0, float(w), 1e-9, w - 1e-9):
            ends += [(x, -5.0), (x, h + 5.0), (x, h / 2)]
        for _ in range(60):
            r = rng.uniform(0.0, 2.0 * (h + w))
            th = rng.uniform(-math.pi, math.pi)
            ends.append((gx0 + r * math.cos(th), gy0 + r * math.sin(th)))
        for _ in range(30):  # into the map, often on a grid line
            ends.append((_coord(rng, -3.0, w + 3.0), _coord(rng, -3.0, h + 3.0)))
        e = np.array(ends, dtype=np.float64)[rng.permutation(len(ends))]
        out.append((gx0, gy0, e[:, 0].copy(), e[:, 1].copy()))
    return out


@pytest.mark.parametrize("shape", [(40, 40), (37, 53), (61, 24), (1, 9), (6, 1)])
def test_rays_from_outside_the_map_equal_the_reference(shape: tuple[int, int]) -> None:
    """``per_ray`` without a minimum chord: rays that start and / or end outside the map walk
    only their stretch inside it (the clipped fast path), and each cell still gets exactly the
    reference's updates, in order (tight limits and a random state, so the clamps tell orders
    apart); no write lands outside the map (a guard row each side must stay zero); the box is
    the scan's."""
    h, w = shape
    rng = np.random.default_rng(h * 100 + w)
    lv = Levels(-3, 1, 5, -9, 11)
    guarded = np.zeros((h + 2, w), dtype=np.int16)
    kernel = guarded[1 : h + 1]  # C-contiguous rows: the kernel's flat view of them
    kernel[:] = rng.integers(-12, 14, size=(h, w)).astype(np.int16)
    start = kernel.copy()
    ref = kernel.copy()
    box = np.empty(4, np.int64)
    for gx0, gy0, ex, ey in _rays_from_outside(h, w, h + w):
        hit = rng.random(ex.size) < 0.6
        single.insert_rays(kernel, gx0, gy0, ex, ey, hit, *lv, False, 0.0, box, 0, h)
        rays = [(float(a), float(b), bool(c)) for a, b, c in zip(ex, ey, hit, strict=True)]
        ref = insert_segments_reference(ref, lv, "per_ray", (gx0, gy0), rays, 0.0)
        np.testing.assert_array_equal(kernel, ref, err_msg=f"start {(gx0, gy0)}")
        assert not guarded[0].any() and not guarded[h + 1].any()
        assert tuple(int(v) for v in box) == _expected_box(gx0, gy0, ex, ey, h, w)
    assert (kernel == lv.lo).any() and (kernel > start).any()  # freed and hit cells
