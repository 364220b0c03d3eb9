"""One map in row bands (mapping.batch.ScanBatch.run_band, stack.MapFeed(bands=2)): every cell
lies in one band and gets its updates in order, so a batch mapped in two bands, at any split,
gives the map, the copies, the boxes and the points of the batch mapped in one, byte for byte;
a refused scan stops every band at the same scan."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from youbot_logs import stack
from youbot_logs.config import Config
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.mapping.batch import BatchScanError, MapCopy, Mark, ScanBatch, ScanDone

CFG = Config()
MAPPINGS = [
    {},
    {"update": "per_cell"},
    {"min_chord_m": 0.05},
    {"update": "per_cell", "min_chord_m": 0.05},
    {"scan_stride": 3, "hit_offset_m": 0.05},
    {"update": "per_cell", "scan_stride": 2, "min_chord_m": 0.02},
]


def _cfg(mapping: dict[str, object], size_m: float = 4.0) -> Config:
    return dataclasses.replace(
        CFG, mapping=dataclasses.replace(CFG.mapping, size_m=size_m, **mapping)
    )


def _grid(cfg: Config) -> OccupancyGrid:
    return stack.new_map(cfg, (0.25, -0.5))


def _scans(
    seed: int, n: int, rays: int = 90, spread: float = 3.0
) -> list[tuple[tuple[float, float, float], np.ndarray]]:
    """Laser poses within ``spread`` m of the map centre (a 4 m map: many outside it) and
    ranges up to 6 m: rays that start outside the map, cross its edges and every band
    boundary; some without return, some ending on a cell corner."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x = 0.25 + float(rng.uniform(-spread, spread))
        y = -0.5 + float(rng.uniform(-spread, spread))
        pose = (x, y, float(rng.uniform(-4, 4)))
        r = rng.uniform(0.1, 6.0, rays)
        r[rng.random(rays) < 0.15] = np.inf
        out.append((pose, r))
    out.append(((0.25, -0.5, 0.0), np.full(rays, 1.0)))  # from a cell corner, on cell lines
    return out


def _angles(rays: int = 90) -> np.ndarray:
    return np.linspace(-2.0, 2.0, rays)


def _batch(
    grid: OccupancyGrid, scans: list[tuple[tuple[float, float, float], np.ndarray]]
) -> ScanBatch:
    batch = ScanBatch(grid, len(scans), points=True)
    batch.snapshot(("copy", 0))
    for i, (pose, r) in enumerate(scans):
        batch.add(pose, r, _angles(r.shape[0]), 5.0, i)
        if i % 7 == 3:
            batch.snapshot(("copy", i + 1))
            batch.mark(("mark", i + 1))
    return batch


def _same_items(got: list[object], want: list[object]) -> None:
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert type(g) is type(w)
        if isinstance(g, ScanDone):
            assert isinstance(w, ScanDone)
            assert (g.tag, g.box) == (w.tag, w.box)
            assert (g.points is None) == (w.points is None)
            if g.points is not None and w.points is not None:
                assert g.points.tobytes() == w.points.tobytes()
        elif isinstance(g, MapCopy):
            assert isinstance(w, MapCopy)
            assert g.tag == w.tag and g.grid.scans_inserted == w.grid.scans_inserted
            assert g.grid.last_box == w.grid.last_box
            assert g.grid.logodds.tobytes() == w.grid.logodds.tobytes()
        elif isinstance(g, Mark):
            assert g == w
        else:
            assert isinstance(g, BatchScanError) and isinstance(w, BatchScanError)
            assert (g.tag, str(g)) == (w.tag, str(w))


@pytest.mark.parametrize("mapping", MAPPINGS)
def test_a_batch_in_two_bands_at_every_split_is_the_batch_in_one(
    mapping: dict[str, object],
) -> None:
    cfg = _cfg(mapping)
    scans = _scans(11, 40)
    first = _scans(12, 10)  # a map that is not empty to start with
    ref = _grid(cfg)
    pre = _batch(ref, first)
    pre.run()
    pre.apply()
    start, count, box = ref.logodds.copy(), ref.scans_inserted, ref.last_box
    one = _batch(ref, scans)
    one.run()
    want = one.apply()
    assert any(isinstance(it, MapCopy) for it in want)
    rows = ref.spec.shape[0]
    for split in range(rows + 1):
        grid = _grid(cfg)
        grid.logodds[:] = start
        grid.scans_inserted, grid.last_box = count, box
        batch = _batch(grid, scans)
        batch.seal()
        # the second band first: the bands are independent
        b1, s1 = batch.run_band(split, rows, True)
        b0, s0 = batch.run_band(0, split)
        assert b0.tobytes() == b1.tobytes() and s0.tobytes() == s1.tobytes()
        batch.finish(b0, s0)
        assert grid.logodds.tobytes() == ref.logodds.tobytes(), split
        _same_items(list(batch.apply()), list(want))
        assert grid.last_box == ref.last_box and grid.scans_inserted == ref.scans_inserted


def test_a_band_outside_the_rows_or_empty_changes_nothing() -> None:
    cfg = _cfg({"update": "per_cell"})
    grid = _grid(cfg)
    rows = grid.spec.shape[0]
    batch = _batch(grid, _scans(13, 20))
    for r0, r1 in ((0, 0), (rows, rows), (rows, rows + 5), (-5, 0), (7, 7)):
        batch.run_band(r0, r1)
    assert not grid.logodds.any()


def test_a_refused_scan_stops_both_bands_at_the_same_scan() -> None:
    cfg = _cfg({})
    scans = _scans(14, 30)
    bad = 17
    scans[bad][1][4] = np.nan
    ref = _grid(cfg)
    one = _batch(ref, scans)
    one.run()
    want = one.apply()
    assert one.error is not None and one.error.tag == bad
    rows = ref.spec.shape[0]
    for split in (0, 1, rows // 2, rows - 1, rows):
        grid = _grid(cfg)
        batch = _batch(grid, scans)
        b0, s0 = batch.run_band(0, split)
        b1, s1 = batch.run_band(split, rows, True)
        assert b0.tobytes() == b1.tobytes() and list(s0) == list(s1) == [bad, 5]
        batch.finish(b1, s1)
        _same_items(list(batch.apply()), list(want))
        assert batch.error is not None and str(batch.error) == str(one.error)
        assert grid.logodds.tobytes() == ref.logodds.tobytes()
        assert grid.scans_inserted == bad


def _feed_items(
    grid: OccupancyGrid,
    scans: list[tuple[tuple[float, float, float], np.ndarray]],
    **kw: object,
) -> list[object]:
    feed = stack.MapFeed(grid, capacity=13, points=True, **kw)  # type: ignore[arg-type]
    items: list[object] = []
    try:
        items += feed.snapshot(("copy", 0))
        for i, (pose, r) in enumerate(scans):
            items += feed.add(pose, r, _angles(r.shape[0]), 5.0, i)
            if i % 11 == 5:
                items += feed.snapshot(("copy", i + 1))
                items += feed.mark(("mark", i + 1))
        items += feed.drain()
    finally:
        feed.close()
    return items


@pytest.mark.parametrize("mapping", MAPPINGS)
@pytest.mark.parametrize("size_m", [4.0, 20.0])
def test_a_feed_in_two_bands_gives_what_one_band_gives(
    mapping: dict[str, object], size_m: float
) -> None:
    """The split follows the scans and the threads' times (it differs from run to run): the
    maps, copies, boxes and points do not."""
    cfg = _cfg(mapping, size_m)
    scans = _scans(15, 150, spread=size_m / 2.0 + 1.0)
    one, two, here = _grid(cfg), _grid(cfg), _grid(cfg)
    want = _feed_items(one, scans)
    _same_items(_feed_items(two, scans, bands=2), want)
    _same_items(_feed_items(here, scans, background=False, bands=2), want)
    for g in (two, here):
        assert g.logodds.tobytes() == one.logodds.tobytes()
        assert (g.scans_inserted, g.last_box) == (one.scans_inserted, one.last_box)


@pytest.mark.parametrize("bands", [1, 2])
def test_a_feed_in_bands_stops_after_a_refused_scan(bands: int) -> None:
    cfg = _cfg({}, 20.0)
    scans = _scans(16, 120, spread=5.0)
    bad = 70
    scans[bad][1][5] = np.nan
    one = _grid(cfg)
    for pose, r in scans[:bad]:
        one.insert_scan(pose, r, _angles(), 5.0)
    grid = _grid(cfg)
    items = _feed_items(grid, scans, bands=bands)
    last = items[-1]
    assert isinstance(last, BatchScanError)
    assert last.tag == bad and "NaN (first at ray 5)" in str(last)
    assert [it.tag for it in items if isinstance(it, ScanDone)] == list(range(bad))
    assert grid.logodds.tobytes() == one.logodds.tobytes() and grid.scans_inserted == bad
    _same_items(items, _feed_items(_grid(cfg), scans, background=False))


def test_map_bands_is_two_on_two_cpus_or_more() -> None:
    assert stack.map_bands() in (1, 2)
    with pytest.raises(ValueError, match="bands must be 1 or 2"):
        stack.MapFeed(_grid(CFG), bands=3)


def test_a_feed_with_a_band_left_out_gives_what_one_band_gives(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The split leans as far as leaving a band out (the other maps every row) where one side
    is the slower: batches split at row 0, at every row, and in between, in turn."""
    cfg = _cfg({"update": "per_cell", "min_chord_m": 0.02}, 4.0)
    scans = _scans(17, 200, spread=3.0)
    scans[150][1][3] = np.nan
    one = _grid(cfg)
    want = _feed_items(one, scans)
    rows = one.spec.shape[0]
    cuts = itertools.cycle([0, rows, 1, rows - 1, rows // 2, 0, 0, rows, rows])
    monkeypatch.setattr(stack._Feed, "_cuts", lambda self, batch: [0, next(cuts), self.rows])
    for _ in range(2):
        grid = _grid(cfg)
        got = _feed_items(grid, scans, bands=2)
        _same_items(got, want)
        assert isinstance(got[-1], BatchScanError) and got[-1].tag == 150
        assert grid.logodds.tobytes() == one.logodds.tobytes()
