"""The better stack's map and navigation grid: hit offset, windowed inflation and traversable."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from youbot_logs import stack
from youbot_logs.config import Config, MappingConfig
from youbot_logs.frames import GridSpec
from youbot_logs.mapping import FREE, OCCUPIED, OccupancyGrid, inflate, traversable
from youbot_logs.mapping.inflation import disk, traversable_window


def test_a_wall_face_on_a_cell_edge_marks_the_wall_cell_with_a_hit_offset() -> None:
    """A face exactly on a cell edge: rounding of the float32 ranges puts about half of the hits
    in the free cell in front of it, which then reads occupied for good; 1 mm further along
    the ray every hit lands behind the face."""
    spec = GridSpec((0.0, 0.0), 10.0, 10)
    face = 1.0  # x = 1.0 m is a cell edge of this grid
    angles = np.linspace(-0.6, 0.6, 301)
    ranges = (face / np.cos(angles)).astype(np.float32).astype(np.float64)  # as logged
    front = spec.gps_to_cell(np.array([face - 0.05, 0.0]))[0]
    counts = {}
    for offset in (0.0, 0.001):
        cfg = MappingConfig(size_m=10.0, cells_per_m=10, update="per_cell", hit_offset_m=offset)
        g = OccupancyGrid(cfg, spec)
        g.insert_scan((0.0, 0.0, 0.0), ranges, angles, 5.0)
        cls = g.classes()
        counts[offset] = int(np.count_nonzero(cls[:, front] == OCCUPIED))
        if offset:
            assert np.all(cls[:, front + 1][cls[:, front + 1] != -1] == OCCUPIED)
            assert np.all(cls[:, front][cls[:, front] != -1] == FREE)
    assert counts[0.0] > 10 and counts[0.001] == 0


def test_a_negative_hit_offset_places_every_hit_nearer_and_stops_at_the_laser() -> None:
    """``hit_offset_m`` -0.03: hits on a face 2 cm past a cell edge land in the cell in front
    of it; a hit nearer than the offset ends at the laser, not behind it."""
    spec = GridSpec((0.0, 0.0), 10.0, 10)
    angles = np.linspace(-0.3, 0.3, 121)
    ranges = 1.02 / np.cos(angles)
    front, wall = (int(spec.gps_to_cell(np.array([x, 0.0]))[0]) for x in (0.95, 1.05))
    rows = slice(int(spec.gps_to_cell(np.array([0.0, -0.2]))[1]), None)
    for offset, hit_cell in ((0.0, wall), (-0.03, front)):
        cfg = MappingConfig(size_m=10.0, cells_per_m=10, update="per_cell", hit_offset_m=offset)
        g = OccupancyGrid(cfg, spec)
        g.insert_scan((0.0, 0.0, 0.0), ranges, angles, 5.0)
        cls = g.classes()
        band = cls[rows][:5, hit_cell]  # the cells round the x axis
        assert np.all(band == OCCUPIED), (offset, band)
        if offset:
            assert np.all(cls[rows][:5, wall] == -1)  # nothing reached the face's own cells
    # a 1 cm range with a 3 cm offset: the hit lands in the laser's own cell
    g = OccupancyGrid(MappingConfig(size_m=10.0, cells_per_m=10, hit_offset_m=-0.03), spec)
    g.insert_scan((0.05, 0.05, 0.0), np.array([0.01]), np.array([0.0]), 5.0)
    here = spec.gps_to_cell(np.array([0.05, 0.05]))
    cls = g.classes()
    assert cls[int(here[1]), int(here[0])] == OCCUPIED
    assert np.count_nonzero(cls != -1) == 1


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 5), st.integers(4, 50))
def test_inflate_of_the_touched_box_equals_the_full_filter(seed: int, r: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    p = np.full((n, n), 0.5)
    k = int(rng.integers(0, n))
    p[rng.integers(0, n, k), rng.integers(0, n, k)] = rng.choice([0.1, 0.49, 0.51, 0.9], k)
    ref = (
        p.copy()
        if r == 0
        else ndimage.maximum_filter(p, footprint=disk(r), mode="constant", cval=-np.inf)
    )
    assert np.array_equal(inflate(p, r), ref)


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 5), st.booleans())
def test_traversable_window_equals_the_whole_grid(seed: int, r: int, unknown: bool) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 60))
    lo = rng.choice(np.array([-7, 0, 9], dtype=np.int16), (n, n), p=[0.7, 0.2, 0.1])
    lo = lo.astype(np.int16)
    full = traversable(lo, r, unknown)
    out = rng.random((n, n)) < 0.5
    y0, y1 = sorted(int(v) for v in rng.integers(0, n + 1, 2))
    x0, x1 = sorted(int(v) for v in rng.integers(0, n + 1, 2))
    want = out.copy()
    want[y0:y1, x0:x1] = full[y0:y1, x0:x1]
    traversable_window(lo, out, r, unknown, (y0, y1, x0, x1))
    assert np.array_equal(out, want)


def test_navigation_grid_update_after_scans() -> None:
    cfg = Config().with_values({"mapping.cells_per_m": 10, "mapping.update": "per_cell"})
    grid = stack.new_map(cfg, (0.0, 0.0))
    amin, _amax, inc = stack.scan_geometry(cfg)
    angles = stack.scan_angles(amin, inc, cfg.sensor.rays)
    rng = np.random.default_rng(1)
    nav = stack.NavigationGrid(grid, cfg)
    for k in range(12):
        pose = (0.4 * k - 2.0, 0.1 * k, 0.5 * k)
        ranges = rng.uniform(0.3, 6.0, cfg.sensor.rays)
        ranges[ranges > 5.0] = np.inf
        stack.insert(grid, pose, ranges, angles, cfg.sensor.range_m)
        nav.update(grid, pose)
        assert np.array_equal(nav.free, stack.navigation_free(grid, cfg)), k


def test_a_ray_that_clips_a_cell_corner_does_not_free_it_with_min_chord() -> None:
    """A slanted ray touches some cells of a 10 cells/m grid only across a corner: with
    min_chord_m those get no free update, every cell it crosses over that length still does."""
    spec = GridSpec((0.0, 0.0), 4.0, 10)
    start = np.array([0.05, 0.05]) + spec.corner
    end = np.array([[0.95, 0.39]]) + spec.corner
    free = {}
    for chord in (0.0, 0.05):
        cfg = MappingConfig(size_m=4.0, cells_per_m=10, update="per_cell", min_chord_m=chord)
        g = OccupancyGrid(cfg, spec)
        g.insert_segments(start, end, np.array([False]))
        free[chord] = {(int(x), int(y)) for y, x in np.argwhere(g.logodds < 0)}
    assert free[0.05] < free[0.0]  # fewer cells, all of them among the seed's
    # every cell kept is crossed over at least 5 cm, every cell dropped over less
    d = (end[0] - start) * 10
    length = float(np.hypot(*d))
    for ix, iy in free[0.0]:
        t0 = max(0.0, (ix - 0.5) / d[0], (iy - 0.5) / d[1])
        t1 = min(1.0, (ix + 1 - 0.5) / d[0], (iy + 1 - 0.5) / d[1])
        assert ((ix, iy) in free[0.05]) == ((t1 - t0) * length >= 0.5 - 1e-9)
