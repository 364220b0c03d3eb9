"""Occupancy grid: compiled kernel == pure-Python reference, hand-computed rays, inflation."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from youbot_logs.config import MappingConfig
from youbot_logs.errors import ConfigError, InputError
from youbot_logs.frames import GridSpec
from youbot_logs.mapping import (
    FREE,
    LOGODDS_SCALE,
    OCCUPIED,
    UNKNOWN,
    OccupancyGrid,
    disk,
    inflate,
    inflation_radius_cells,
    levels_for,
    logodds_level,
    traversable,
)
from youbot_logs.mapping.reference import (
    insert_scan_reference,
    insert_segments_reference,
    segment_cells,
)

MODES = ("per_ray", "per_cell")

# Hand-computed cases: 10 m x 10 m, 1 cell/m, origin (5, 5): grid units == GPS metres exactly.
SMALL = GridSpec((5.0, 5.0), 10.0, 1)


def small(update: str = "per_ray", **kw: Any) -> OccupancyGrid:
    return OccupancyGrid(MappingConfig(size_m=10.0, cells_per_m=1, update=update, **kw), SMALL)


def expected(
    cells: dict[tuple[int, int], int], shape: tuple[int, int] = (10, 10)
) -> NDArray[np.int16]:
    out = np.zeros(shape, dtype=np.int16)
    for (ix, iy), v in cells.items():
        out[iy, ix] = v
    return out


LV = levels_for(MappingConfig())
F, E, OC = LV.free, LV.end, LV.occ


# -- levels -------------------------------------------------------------------------------------


def test_levels_of_the_seed() -> None:
    assert pytest.approx(math.log(999.0) / 32767) == LOGODDS_SCALE
    assert (LV.lo, LV.hi) == (-32767, 32767)
    assert LV.end == 0
    assert LV.free == round(math.log(0.3 / 0.7) / LOGODDS_SCALE) == -LV.occ
    assert logodds_level(0.5) == 0


def test_config_checks() -> None:
    with pytest.raises(ConfigError, match="does not match"):
        OccupancyGrid(MappingConfig(), GridSpec((0, 0), 10.0, 5))
    with pytest.raises(ConfigError, match="update"):
        OccupancyGrid(MappingConfig(update="sometimes"), GridSpec((0, 0), 50.0, 5))
    with pytest.raises(ConfigError, match="scan_stride"):
        OccupancyGrid(MappingConfig(scan_stride=0), GridSpec((0, 0), 50.0, 5))


# -- hand-computed rays -------------------------------------------------------------------------


@pytest.mark.parametrize("mode", MODES)
def test_ray_along_a_row(mode: str) -> None:
    g = small(mode)
    g.insert_scan((0.5, 2.5, 0.0), [3.2], [0.0], 5.0)
    # laser cell (0,2) included, endpoint (3,2) excluded from the free update
    want = expected({(0, 2): F, (1, 2): F, (2, 2): F, (3, 2): E + OC})
    np.testing.assert_array_equal(g.logodds, want)
    assert g.scans_inserted == 1


def test_ray_along_a_grid_line_uses_the_row_above() -> None:
    g = small()
    g.insert_scan((0.5, 2.0, 0.0), [2.2], [0.0], 5.0)  # y = 2.0 exactly: row 2 (floor)
    np.testing.assert_array_equal(g.logodds, expected({(0, 2): F, (1, 2): F, (2, 2): OC}))


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(
    ("start", "end", "cells"),
    [
        # up-right through the corners (1,1) and (2,2): diagonal steps, no side cells
        ((0.5, 0.5), (2.5, 2.5), [(0, 0), (1, 1), (2, 2)]),
        # down-left: the corner point belongs to the cell being left, still diagonal
        ((2.5, 2.5), (0.5, 0.5), [(2, 2), (1, 1), (0, 0)]),
        # right-down: the corner (1,2) owns the cell to the right -> x first
        ((0.5, 2.5), (2.5, 0.5), [(0, 2), (1, 2), (1, 1), (2, 1), (2, 0)]),
        # left-up: the corner (2,1) owns the cell above -> y first
        ((2.5, 0.5), (0.5, 2.5), [(2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]),
    ],
)
def test_diagonal_ray_through_cell_corners(
    mode: str, start: tuple[float, float], end: tuple[float, float], cells: list[tuple[int, int]]
) -> None:
    assert segment_cells(*start, *end) == cells
    g = small(mode)
    g.insert_segments(start, [end])
    want = expected({c: F for c in cells[:-1]} | {cells[-1]: E + OC})
    np.testing.assert_array_equal(g.logodds, want)


@pytest.mark.parametrize("mode", MODES)
def test_ray_ending_exactly_on_a_cell_edge(mode: str) -> None:
    # Ending on x = 3.0 going right: the endpoint cell is (3, 2), which the ray only touches.
    g = small(mode)
    g.insert_scan((0.5, 2.5, 0.0), [2.5], [0.0], 5.0)
    np.testing.assert_array_equal(
        g.logodds, expected({(0, 2): F, (1, 2): F, (2, 2): F, (3, 2): E + OC})
    )
    # Ending on x = 2.0 going left: the endpoint cell is (2, 2); cell (1, 2) is not touched.
    g = small(mode)
    g.insert_scan((4.5, 2.5, math.pi), [2.5], [0.0], 5.0)
    np.testing.assert_array_equal(g.logodds, expected({(4, 2): F, (3, 2): F, (2, 2): E + OC}))


@pytest.mark.parametrize("mode", MODES)
def test_ray_leaving_the_map(mode: str) -> None:
    g = small(mode)
    g.insert_scan((8.5, 5.5, 0.0), [4.0, math.inf], [0.0, math.pi / 2], 5.0)
    # ray 0 ends at x = 12.5 (outside): free to the border, no endpoint update;
    # ray 1 (no return) goes up to y = 10.5: free to the border.
    want = {(8, 5): 2 * F, (9, 5): F} if mode == "per_ray" else {(8, 5): F, (9, 5): F}
    want |= {(8, iy): F for iy in range(6, 10)}
    np.testing.assert_array_equal(g.logodds, expected(want))


def test_ray_from_outside_the_map() -> None:
    g = small()
    g.insert_scan((-1.5, 5.5, 0.0), [3.0], [0.0], 5.0)  # cells -2, -1 skipped
    np.testing.assert_array_equal(g.logodds, expected({(0, 5): F, (1, 5): OC}))


@pytest.mark.parametrize("mode", MODES)
def test_no_return_is_free_along_the_whole_range(mode: str) -> None:
    g = small(mode)
    g.insert_scan((0.5, 2.5, 0.0), [math.inf], [0.0], 3.2)
    # free up to and including the cell of the max-range point, no endpoint / occupied update
    np.testing.assert_array_equal(g.logodds, expected({(0, 2): F, (1, 2): F, (2, 2): F, (3, 2): F}))
    h = small(mode)
    h.insert_scan((0.5, 2.5, 0.0), [7.0], [0.0], 3.2)  # finite but beyond max_range: no return
    np.testing.assert_array_equal(h.logodds, g.logodds)


@pytest.mark.parametrize("mode", MODES)
def test_zero_and_tiny_ranges(mode: str) -> None:
    g = small(mode)
    g.insert_scan((0.5, 2.5, 0.0), [0.0, 1e-12], [0.0, 1.0], 5.0)
    # endpoint in the laser cell: no free update there, two endpoint+occupied updates (per_ray)
    want = 2 * (E + OC) if mode == "per_ray" else E + OC
    np.testing.assert_array_equal(g.logodds, expected({(0, 2): want}))


def test_repeats_count_per_ray_but_not_per_cell() -> None:
    angles = np.linspace(-0.3, 0.3, 7)
    ranges = np.full(7, 3.3)
    a, b = small("per_ray"), small("per_cell")
    for grid in (a, b):
        grid.insert_scan((0.5, 5.5, 0.0), ranges, angles, 5.0)
    assert a.logodds[5, 0] == 7 * F  # the laser cell, crossed by all 7 rays
    assert b.logodds[5, 0] == F


# -- saturation ---------------------------------------------------------------------------------


def test_saturation_clamps_every_addition() -> None:
    g = small(p_min=0.1)
    lo = logodds_level(0.1)
    for k, want in enumerate([F, 2 * F, lo, lo]):
        g.insert_scan((0.5, 2.5, 0.0), [math.inf], [0.0], 1.0)
        assert g.logodds[2, 0] == max(want, lo), k


def test_saturation_order_per_ray() -> None:
    # Cell (2,5) starts saturated occupied. Ray 0 crosses it (free), ray 1 ends in it (hit).
    # per_ray: free first (hi + F), endpoint (+0), then occupied (+OC) -> hi again.
    state = np.zeros((10, 10), dtype=np.int16)
    state[5, 2] = LV.hi
    cfg = MappingConfig(size_m=10.0, cells_per_m=1)
    g = OccupancyGrid.from_state(cfg, SMALL, state, 0)
    pose, ranges, angles = (0.5, 5.5, 0.0), [4.0, 2.0], [0.0, 0.0]
    g.insert_scan(pose, ranges, angles, 5.0)
    assert g.logodds[5, 2] == LV.hi + F + OC == LV.hi
    ref = insert_scan_reference(state, cfg, SMALL, pose, ranges, angles, 5.0)
    np.testing.assert_array_equal(g.logodds, ref)
    # Had occupied come first it would have saturated and the free update would stick.
    assert min(LV.hi, LV.hi + OC) + F != g.logodds[5, 2]


def test_per_cell_hit_wins_over_free() -> None:
    state = np.zeros((10, 10), dtype=np.int16)
    cfg = MappingConfig(size_m=10.0, cells_per_m=1, update="per_cell")
    g = OccupancyGrid.from_state(cfg, SMALL, state, 0)
    g.insert_scan((0.5, 5.5, 0.0), [4.0, 2.0, 2.0], [0.0, 0.0, 0.0], 5.0)
    assert g.logodds[5, 2] == E + OC  # hit by two rays, crossed by one: a single hit update
    assert g.logodds[5, 1] == F
    assert g.logodds[5, 4] == E + OC


# -- stride, validation, state ------------------------------------------------------------------


@pytest.mark.parametrize("mode", MODES)
def test_stride_keeps_every_nth_ray(mode: str) -> None:
    rng = np.random.default_rng(3)
    angles = np.linspace(-2.0, 2.0, 31)
    ranges = rng.uniform(0.2, 4.0, 31)
    ranges[::4] = np.inf
    a = small(mode, scan_stride=3)
    b = small(mode)
    a.insert_scan((5.1, 4.9, 0.3), ranges, angles, 4.5)
    b.insert_scan((5.1, 4.9, 0.3), ranges[::3], angles[::3], 4.5)
    np.testing.assert_array_equal(a.logodds, b.logodds)


@pytest.mark.parametrize(
    ("pose", "ranges", "angles", "max_range", "match"),
    [
        ((1.0, 1.0, 0.0), [1.0, math.nan], [0.0, 0.1], 5.0, "NaN"),
        ((1.0, 1.0, 0.0), [1.0, -0.5], [0.0, 0.1], 5.0, ">= 0"),
        ((1.0, 1.0, 0.0), [1.0, -math.inf], [0.0, 0.1], 5.0, ">= 0"),
        ((1.0, 1.0, 0.0), [1.0, 2.0], [0.0], 5.0, "equal length"),
        ((1.0, 1.0, 0.0), [[1.0]], [[0.0]], 5.0, "1-D"),
        ((1.0, 1.0, 0.0), [1.0], [math.nan], 5.0, "angles"),
        ((1.0, math.nan, 0.0), [1.0], [0.0], 5.0, "pose"),
        ((1.0, 1.0, math.inf), [1.0], [0.0], 5.0, "pose"),
        ((1.0, 1.0), [1.0], [0.0], 5.0, "pose"),
        ((1.0, 1.0, 0.0), [1.0], [0.0], math.inf, "max_range"),
        ((1.0, 1.0, 0.0), [1.0], [0.0], 0.0, "max_range"),
        ((1e7, 1.0, 0.0), [1.0], [0.0], 5.0, "map centre"),
        ((1.0, 1.0, 0.0), ["a"], [0.0], 5.0, "numeric"),
    ],
)
def test_bad_input_raises(
    pose: object, ranges: object, angles: object, max_range: float, match: str
) -> None:
    g = small()
    with pytest.raises(InputError, match=match):
        g.insert_scan(pose, ranges, angles, max_range)  # type: ignore[arg-type]
    assert g.scans_inserted == 0
    assert not g.logodds.any()


def test_insert_segments_checks() -> None:
    g = small()
    with pytest.raises(InputError, match="start"):
        g.insert_segments((1.0, 2.0, 3.0), [[1.0, 1.0]])
    with pytest.raises(InputError, match=r"\(N, 2\)"):
        g.insert_segments((1.0, 2.0), [1.0, 1.0])
    with pytest.raises(InputError, match="NaN"):
        g.insert_segments((1.0, 2.0), [[math.nan, 1.0]])
    with pytest.raises(InputError, match="bool"):
        g.insert_segments((1.0, 2.0), [[1.0, 1.0]], [1])
    g.insert_segments((0.5, 0.5), [[2.5, 0.5]], [False])  # no return: free to the end
    np.testing.assert_array_equal(g.logodds, expected({(0, 0): F, (1, 0): F, (2, 0): F}))


def test_from_state_copy_and_determinism() -> None:
    rng = np.random.default_rng(7)
    spec = GridSpec((1.3, -0.7), 20.0, 5)
    cfg = MappingConfig(size_m=20.0)
    angles = np.linspace(-2 * math.pi / 3, 2 * math.pi / 3, 684)
    scans = [(rng.uniform(-3, 3, 3), rng.uniform(0.05, 6.0, 684)) for _ in range(4)]
    grids = []
    for _ in range(2):
        g = OccupancyGrid(cfg, spec)
        for pose, r in scans:
            g.insert_scan(pose, np.where(r > 5.0, np.inf, r), angles, 5.0)
        grids.append(g)
    np.testing.assert_array_equal(grids[0].logodds, grids[1].logodds)
    assert grids[0].scans_inserted == 4
    c = grids[0].copy()
    assert c.scans_inserted == 4
    c.logodds[:] = 5
    np.testing.assert_array_equal(grids[0].logodds, grids[1].logodds)
    assert grids[0].logodds.any() and not (grids[0].logodds == 5).all()
    s = OccupancyGrid.from_state(cfg, spec, grids[0].logodds.ravel(), 4)
    np.testing.assert_array_equal(s.logodds, grids[0].logodds)
    with pytest.raises(InputError, match="shape"):
        OccupancyGrid.from_state(cfg, spec, np.zeros((3, 3), np.int16), 0)
    with pytest.raises(InputError, match="integers"):
        OccupancyGrid.from_state(cfg, spec, np.zeros(spec.shape), 0)


# -- views --------------------------------------------------------------------------------------


def test_probabilities_classes_and_ros_agree() -> None:
    spec = GridSpec((0.0, 0.0), 10.0, 5)
    cfg = MappingConfig(size_m=10.0)
    rng = np.random.default_rng(11)
    state = rng.integers(-32767, 32768, size=spec.shape).astype(np.int16)
    state.ravel()[:9] = [0, 1, -1, 2, -2, 32767, -32767, 4, -4]
    g = OccupancyGrid.from_state(cfg, spec, state, 0)
    p, cls, ros = g.probabilities(), g.classes(), g.to_ros()
    assert p.dtype == np.float64 and cls.dtype == np.int8 and ros.dtype == np.int8
    assert np.array_equal(p == 0.5, state == 0)
    assert np.array_equal(cls == UNKNOWN, state == 0)
    assert np.array_equal(cls == FREE, p < 0.5)
    assert np.array_equal(cls == OCCUPIED, p > 0.5)
    assert np.array_equal(ros == -1, cls == UNKNOWN)
    assert np.array_equal((ros >= 0) & (ros <= 49), cls == FREE)
    assert np.array_equal((ros >= 51) & (ros <= 100), cls == OCCUPIED)
    assert ros.ravel()[1] == 51 and ros.ravel()[2] == 49  # p = 0.5 +- 5e-5 keeps its class
    assert ros.ravel()[5] == 100 and ros.ravel()[6] == 0
    far = np.abs(p - 0.5) > 0.02
    np.testing.assert_array_equal(ros[far], np.rint(p[far] * 100))


# -- inflation ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("radius_m", "cells"), [(0.35, 2), (0.6, 3), (0.0, 0), (1.0, 5)])
@pytest.mark.parametrize("where", [(25, 25), (0, 0), (49, 3)])
def test_inflation_of_one_cell_is_a_disk(
    radius_m: float, cells: int, where: tuple[int, int]
) -> None:
    spec = GridSpec((0.0, 0.0), 10.0, 5)
    cfg = MappingConfig(size_m=10.0)
    assert inflation_radius_cells(radius_m, 5) == cells == math.ceil(round(radius_m * 5, 9))
    state = np.full(spec.shape, LV.lo, dtype=np.int16)
    ix, iy = where
    state[iy, ix] = LV.hi
    g = OccupancyGrid.from_state(cfg, spec, state, 0)
    p = g.probabilities()
    out = g.inflated(radius_m)
    yy, xx = np.mgrid[0 : spec.cells, 0 : spec.cells]
    in_disk = (xx - ix) ** 2 + (yy - iy) ** 2 <= cells * cells
    np.testing.assert_array_equal(out, np.where(in_disk, p.max(), p.min()))
    if where == (25, 25):
        assert int(in_disk.sum()) == int(disk(cells).sum())


def test_inflate_checks_and_grey_values() -> None:
    prob = np.full((5, 5), 0.2)
    prob[2, 2] = 0.5
    prob[0, 4] = 0.9
    out = inflate(prob, 1)
    assert out[2, 1] == 0.5 and out[1, 4] == 0.9 and out[0, 0] == 0.2 and out[0, 3] == 0.9
    assert out[1, 3] == 0.2  # diagonal neighbour: outside the radius-1 disk
    assert out is not prob and prob[2, 1] == 0.2
    with pytest.raises(InputError):
        inflate(prob, -1)
    with pytest.raises(InputError):
        inflate(prob[0], 1)
    with pytest.raises(InputError):
        inflation_radius_cells(-0.1, 5)


# -- kernel == reference ------------------------------------------------------------------------


@st.composite
def scan_cases(draw: st.DrawFn, lattice: bool = False) -> tuple[object, ...]:
    cpm = draw(st.sampled_from([1, 2, 5, 10]))
    size = draw(st.sampled_from([2.0, 4.0, 6.0, 10.0]))
    origin = (draw(st.floats(-20, 20)), draw(st.floats(-20, 20)))
    if lattice:
        origin = (round(origin[0] * 4) / 4, round(origin[1] * 4) / 4)
    spec = GridSpec(origin, size, cpm)
    p_min = draw(st.sampled_from([0.001, 0.001, 0.2, 0.45]))
    p_max = draw(st.sampled_from([0.999, 0.999, 0.8, 0.55]))
    cfg = MappingConfig(
        size_m=size,
        cells_per_m=cpm,
        update=draw(st.sampled_from(MODES)),
        scan_stride=draw(st.integers(1, 4)),
        p_free=draw(st.floats(0.05, 0.49)),
        p_end=draw(st.sampled_from([0.5, 0.4, 0.6])),
        p_occ=draw(st.floats(0.51, 0.95)),
        p_min=p_min,
        p_max=p_max,
        hit_offset_m=draw(st.sampled_from([0.0, 0.0, 0.001, 0.05])),
        min_chord_m=draw(st.sampled_from([0.0, 0.0, 0.03, 0.05 / cpm])),
    )
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    lv = levels_for(cfg)
    state = (
        np.zeros(spec.shape, np.int16)
        if draw(st.booleans())
        else rng.integers(lv.lo, lv.hi + 1, size=spec.shape).astype(np.int16)
    )
    max_range = float(draw(st.sampled_from([0.3, 1.0, 2.5, 4.0]))) * (1.0 if cpm < 10 else 0.5)
    scans = []
    for _ in range(draw(st.integers(1, 3))):
        # poses over the map and a margin around it (near and across the border)
        u = rng.uniform(-0.2, 1.2, 2)
        corner = np.array(spec.corner)
        xy = corner + u * size
        yaw = float(rng.uniform(-4, 4))
        n = int(rng.integers(0, 60))
        if lattice:
            step = spec.resolution / 2
            xy = corner + np.round(u * size / step) * step
            yaw = float(rng.integers(-8, 8)) * math.pi / 4
            angles = rng.integers(-8, 8, n) * (math.pi / 4)
        elif rng.random() < 0.5:
            angles = np.linspace(-2.0, 2.0, n)
        else:
            angles = rng.uniform(-math.pi, math.pi, n)
        kind = rng.integers(0, 6, n)
        ranges = rng.uniform(0.0, max_range, n)
        ranges[kind == 0] = np.inf
        ranges[kind == 1] = rng.uniform(0, 1e-6, int((kind == 1).sum()))
        ranges[kind == 2] = np.round(ranges[kind == 2] * cpm * 2) / (cpm * 2)
        ranges[kind == 3] = max_range * rng.uniform(1.0, 1.5, int((kind == 3).sum()))
        scans.append(((float(xy[0]), float(xy[1]), yaw), ranges, angles))
    return cfg, spec, state, max_range, scans


def _check_equal(case: tuple[object, ...]) -> None:
    cfg, spec, state, max_range, scans = case
    assert isinstance(cfg, MappingConfig) and isinstance(spec, GridSpec)
    assert isinstance(state, np.ndarray) and isinstance(max_range, float)
    assert isinstance(scans, list)
    g = OccupancyGrid.from_state(cfg, spec, state, 0)
    ref = state
    for pose, ranges, angles in scans:
        g.insert_scan(pose, ranges, angles, max_range)
        ref = insert_scan_reference(ref, cfg, spec, pose, ranges, angles, max_range)
        np.testing.assert_array_equal(g.logodds, ref)
    assert g.scans_inserted == len(scans)


@settings(max_examples=220, deadline=None)
@given(scan_cases())
def test_kernel_matches_reference(case: tuple[object, ...]) -> None:
    _check_equal(case)


@settings(max_examples=120, deadline=None)
@given(scan_cases(lattice=True))
def test_kernel_matches_reference_on_lattice_poses(case: tuple[object, ...]) -> None:
    _check_equal(case)


quarter = st.integers(-12, 52).map(lambda k: k / 4)


@settings(max_examples=150, deadline=None)
@given(
    st.tuples(quarter, quarter),
    st.lists(st.tuples(quarter, quarter, st.booleans()), min_size=1, max_size=12),
    st.sampled_from(MODES),
)
def test_segments_with_exact_corners_match_reference(
    start: tuple[float, float], ends: list[tuple[float, float, bool]], mode: str
) -> None:
    g = small(mode)
    pts = np.array([(x, y) for x, y, _ in ends])
    hits = np.array([h for _, _, h in ends])
    g.insert_segments(start, pts, hits)
    ref = insert_segments_reference(np.zeros((10, 10), np.int16), LV, mode, start, ends)
    np.testing.assert_array_equal(g.logodds, ref)


@settings(max_examples=150, deadline=None)
@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5))
def test_reference_traversal_is_the_segments_cells(
    x0: float, y0: float, x1: float, y1: float
) -> None:
    cells = segment_cells(x0, y0, x1, y1)
    assert cells[0] == (math.floor(x0), math.floor(y0))
    assert cells[-1] == (math.floor(x1), math.floor(y1))
    assert len(set(cells)) == len(cells)
    for (ax, ay), (bx, by) in itertools.pairwise(cells):
        assert max(abs(ax - bx), abs(ay - by)) == 1  # 8-connected, monotone
    # every densely sampled point of the segment lies in a listed cell (away from grid lines)
    listed = set(cells)
    for t in np.linspace(0.0, 1.0, 257):
        px, py = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
        near = min(abs(px - round(px)), abs(py - round(py))) < 1e-9
        assert near or (math.floor(px), math.floor(py)) in listed
    # and every listed cell is touched by the segment (closed squares, small tolerance)
    for cx, cy in cells:
        assert _touches(cx, cy, x0, y0, x1, y1)


def _touches(cx: int, cy: int, x0: float, y0: float, x1: float, y1: float) -> bool:
    lo, hi = 0.0, 1.0
    eps = 1e-9
    for p, d, a in ((x0, x1 - x0, cx), (y0, y1 - y0, cy)):
        if d == 0:
            if not a - eps <= p <= a + 1 + eps:
                return False
            continue
        t0, t1 = (a - eps - p) / d, (a + 1 + eps - p) / d
        lo, hi = max(lo, min(t0, t1)), min(hi, max(t0, t1))
    return lo <= hi


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(0, 4),
    st.booleans(),
)
def test_traversable_equals_inflate_threshold(
    seed: int, radius: int, unknown_is_free: bool
) -> None:
    """The fast mask is exactly the grey-scale inflation thresholded at 0.5."""
    rng = np.random.default_rng(seed)
    spec = GridSpec((0.0, 0.0), 10.0, 5)
    grid = OccupancyGrid(MappingConfig(size_m=10.0), spec)
    lo = np.zeros(spec.shape, dtype=np.int16)
    r0, c0 = rng.integers(0, 40, size=2)
    patch = rng.choice(np.array([-4020, -1, 0, 1, 4020], dtype=np.int16), size=(12, 15))
    lo[r0 : r0 + 12, c0 : c0 + 15] = patch[: 50 - r0, : 50 - c0]
    grid = OccupancyGrid.from_state(grid.cfg, spec, lo, 0)
    infl = inflate(grid.probabilities(), radius)
    expected = infl <= 0.5 if unknown_is_free else infl < 0.5
    np.testing.assert_array_equal(traversable(lo, radius, unknown_is_free), expected)
