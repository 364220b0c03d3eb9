"""Batched mapping (mapping.batch.ScanBatch, stack.MapFeed): the same map, bit for bit, as
inserting the scans one by one, copies of the map as it was at their points, and a refused
scan stops everything after it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from youbot_logs import stack
from youbot_logs.config import Config
from youbot_logs.errors import InputError
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.mapping.batch import BatchScanError, MapCopy, Mark, ScanBatch, ScanDone

CFG = Config()


def _scans(
    seed: int, n: int, rays: int = 90
) -> list[tuple[tuple[float, float, float], np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        pose = (float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)), float(rng.uniform(-4, 4)))
        r = rng.uniform(0.1, 6.0, rays)
        r[rng.random(rays) < 0.15] = np.inf
        out.append((pose, r))
    return out


def _angles(rays: int = 90) -> np.ndarray:
    return np.linspace(-2.0, 2.0, rays)


def _grid(cfg: Config = CFG) -> OccupancyGrid:
    return stack.new_map(cfg, (0.25, -0.5))


@pytest.mark.parametrize(
    "mapping",
    [
        {},
        {"update": "per_cell"},
        {"cells_per_m": 20},
        {"min_chord_m": 0.02, "scan_stride": 3, "hit_offset_m": 0.05},
    ],
)
@pytest.mark.parametrize("background", [True, False])
def test_a_feed_maps_as_scan_by_scan_insertion(
    mapping: dict[str, object], background: bool
) -> None:
    cfg = dataclasses.replace(CFG, mapping=dataclasses.replace(CFG.mapping, **mapping))
    a = _angles()
    scans = _scans(1, 300)
    one = _grid(cfg)
    states = {0: one.logodds.copy()}
    boxes = []
    for i, (pose, r) in enumerate(scans):
        one.insert_scan(pose, r, a, 5.0)
        boxes.append(one.last_box)
        states[i + 1] = one.logodds.copy()

    grid = _grid(cfg)
    feed = stack.MapFeed(grid, background=background, capacity=37)
    items = feed.snapshot(("copy", 0))
    for i, (pose, r) in enumerate(scans):
        items += feed.add(pose, r, a, 5.0, i)
        if i % 11 == 0:
            items += feed.snapshot(("copy", i + 1))
            items += feed.mark(("mark", i + 1))
            items += feed.snapshot(("again", i + 1))
    items += feed.drain()
    feed.close()

    assert np.array_equal(grid.logodds, one.logodds)
    assert grid.scans_inserted == len(scans) and grid.last_box == one.last_box
    done = [it for it in items if isinstance(it, ScanDone)]
    assert [d.tag for d in done] == list(range(len(scans)))
    assert [d.box for d in done] == boxes
    seen = 0
    for it in items:  # every item comes in feeding order
        if isinstance(it, ScanDone):
            seen = it.tag + 1
        elif isinstance(it, MapCopy):
            assert it.tag[1] == seen
            assert np.array_equal(it.grid.logodds, states[seen])
            assert it.grid.scans_inserted == seen
        else:
            assert isinstance(it, Mark) and it.tag == ("mark", seen)
    copies = [it for it in items if isinstance(it, MapCopy)]
    assert len(copies) == 1 + 2 * len(range(0, len(scans), 11))


@pytest.mark.parametrize("background", [True, False])
def test_a_refused_scan_ends_the_feed_after_what_came_before(background: bool) -> None:
    a = _angles()
    scans = _scans(2, 120)
    bad = 70
    scans[bad][1][5] = np.nan
    one = _grid()
    for pose, r in scans[:bad]:
        one.insert_scan(pose, r, a, 5.0)
    grid = _grid()
    feed = stack.MapFeed(grid, background=background, capacity=16)
    items = []
    for i, (pose, r) in enumerate(scans):
        items += feed.add(pose, r, a, 5.0, i)
    items += feed.drain()
    feed.close()
    assert isinstance(items[-1], BatchScanError)
    assert items[-1].tag == bad and "NaN (first at ray 5)" in str(items[-1])
    assert [it.tag for it in items[:-1]] == list(range(bad))
    assert np.array_equal(grid.logodds, one.logodds) and grid.scans_inserted == bad


def test_a_batch_checks_what_it_can_at_once_and_holds_capacity_scans() -> None:
    grid = _grid()
    b = ScanBatch(grid, capacity=2)
    a = _angles()
    r = np.full(90, 2.0)
    assert b.empty and not b.full
    b.add((0.0, 0.0, 0.0), r, a, 5.0, 0)
    with pytest.raises(InputError, match="finite"):
        b.add((0.0, np.nan, 0.0), r, a, 5.0, 1)
    with pytest.raises(InputError, match="max_range"):
        b.add((0.0, 0.0, 0.0), r, a, -1.0, 1)
    with pytest.raises(InputError, match="equal length"):
        b.add((0.0, 0.0, 0.0), r[:5], a, 5.0, 1)
    b.add((0.0, 0.0, 0.0), r, a, 5.0, 1)
    assert b.full
    with pytest.raises(ValueError, match="full"):
        b.add((0.0, 0.0, 0.0), r, a, 5.0, 2)


@pytest.mark.parametrize("background", [True, False])
def test_float32_ranges_map_as_their_float64_values(background: bool) -> None:
    """A replay hands the logged float32 ranges over as they are: the batch widens them as it
    copies them in (exactly), whether the scan shares the angles of the one before or not."""
    a = _angles()
    scans = [(pose, r.astype(np.float32)) for pose, r in _scans(4, 150)]
    one, grid = _grid(), _grid()
    feed = stack.MapFeed(grid, background=background, capacity=32)
    items = []
    for i, (pose, r32) in enumerate(scans):
        one.insert_scan(pose, r32.astype(np.float64), a, 5.0)
        items += feed.add(pose, r32, a if i % 7 else a.copy(), 5.0, i)
    items += feed.drain()
    feed.close()
    assert np.array_equal(grid.logodds, one.logodds)
    assert [it.tag for it in items] == list(range(len(scans)))


def test_a_scan_sharing_the_angles_before_is_checked_as_any_other() -> None:
    grid = _grid()
    b = ScanBatch(grid, capacity=8)
    a = _angles()
    b.add((0.0, 0.0, 0.0), np.full(90, 2.0), a, 5.0, 0)
    with pytest.raises(InputError, match="finite"):
        b.add((0.0, 0.0, np.inf), np.full(90, 2.0, np.float32), a, 5.0, 1)
    with pytest.raises(InputError, match="map centre"):
        b.add((1e9, 0.0, 0.0), np.full(90, 2.0), a, 5.0, 1)
    with pytest.raises(InputError, match="max_range"):
        b.add((0.0, 0.0, 0.0), np.full(90, 2.0), a, float("nan"), 1)
    with pytest.raises(InputError, match="1-D of equal length"):
        b.add((0.0, 0.0, 0.0), np.full((90, 1), 2.0), a, 5.0, 1)
    b.add((0.0, 0.0, 0.0), np.full(90, 2, dtype=np.int64), a, 5.0, 1)  # integers: converted
    assert len(b) == 2


def test_a_batch_takes_scans_of_any_geometry() -> None:
    """Foreign scans keep only their usable rays: every scan its own length and angles."""
    wide = _angles(90)
    scans = _scans(3, 200)
    rng = np.random.default_rng(7)
    one, grid = _grid(), _grid()
    feed = stack.MapFeed(grid, background=True, capacity=64)
    items = []
    for i, (pose, r) in enumerate(scans):
        if i % 3:
            a, rr = wide, r  # the same angles array as the scan before: shared in the batch
        else:
            keep = rng.random(90) < 0.8
            a, rr = np.ascontiguousarray(wide[keep]), np.ascontiguousarray(r[keep])
        one.insert_scan(pose, rr, a, 5.0)
        items += feed.add(pose, rr, a, 5.0, i)
    items += feed.drain()
    feed.close()
    assert np.array_equal(grid.logodds, one.logodds)
    assert [it.tag for it in items] == list(range(len(scans)))


@pytest.mark.parametrize("background", [True, False])
def test_a_feed_with_points_gives_each_scan_its_gps_points_bit_for_bit(background: bool) -> None:
    """The points a replay's sink draws, computed on the mapping thread: exactly
    frames.scan_hits_to_gps of each scan at its pose rounded to float32 as numpy rounds it
    (returns only, in ray order), also for
    yaws and ray angles past +-pi, all-returns and no-return scans, and two geometries."""
    from youbot_logs.frames import scan_hits_to_gps

    rng = np.random.default_rng(7)
    wide = np.linspace(-4.5, 4.5, 361)  # ray angles past +-pi
    scans = [(p, r, _angles()) for p, r in _scans(3, 200)]
    scans += [(p, r, wide) for p, r in _scans(4, 60, rays=361)]
    scans.append(((0.1, 0.2, -7.5), np.full(90, np.inf), _angles()))  # nothing returned
    scans.append(((-0.3, 0.4, 9.25), rng.uniform(0.2, 5.0, 90), _angles()))  # every ray did
    order = rng.permutation(len(scans))
    feed = stack.MapFeed(_grid(), background=background, capacity=16, points=True)
    got: dict[int, np.ndarray] = {}
    try:
        items = []
        for k in order:
            pose, r, a = scans[k]
            items += feed.add(pose, r, a, 5.0, int(k))
        items += feed.drain()
    finally:
        feed.close()
    for it in items:
        assert isinstance(it, ScanDone) and it.points is not None
        got[it.tag] = it.points
    assert sorted(got) == list(range(len(scans)))
    for k, (pose, r, a) in enumerate(scans):
        want = scan_hits_to_gps(r, a, pose).astype(np.float32)  # what Rerun stores
        assert got[k].dtype == np.float32 and got[k].shape == want.shape
        assert got[k].tobytes() == want.tobytes(), k
    plain = stack.MapFeed(_grid(), background=False)
    try:
        done = plain.add(*scans[0][:1], scans[0][1], scans[0][2], 5.0, 0) + plain.drain()
    finally:
        plain.close()
    assert all(it.points is None for it in done if isinstance(it, ScanDone))
