"""Two maps in one walk (mapping.pair, stack.PairFeed, the A vs B of a foreign replay): in any
split into row bands, the same maps, bit for bit, as each configuration's own batches
(mapping.batch.ScanBatch, the kernel every replay uses), the same boxes, the same refusals."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from bag_world import bag, cast

from youbot_logs import stack
from youbot_logs.bag import open_bag
from youbot_logs.bag import session as bag_session
from youbot_logs.config import Config
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.mapping.batch import BatchScanError, Mark, ScanBatch, ScanDone
from youbot_logs.mapping.kernels import pair as pair_kernel
from youbot_logs.mapping.kernels import single
from youbot_logs.mapping.pair import MapPair, PairBatch, pairable

A = Config().with_values({"mapping.cells_per_m": 20, "mapping.size_m": 20.0})
B = A.with_values(
    {
        "mapping.p_free": 0.35,
        "mapping.p_occ": 0.8,
        "mapping.p_end": 0.55,
        "mapping.p_min": 0.02,
        "mapping.p_max": 0.97,
    }
)


def _grid(cfg: Config) -> OccupancyGrid:
    return stack.new_map(cfg, (0.3, -0.2))


def _levels(g: OccupancyGrid) -> np.ndarray:
    return np.array(tuple(g.levels), dtype=np.int64)


def _bands(rng: np.random.Generator, rows: int) -> list[tuple[int, int]]:
    """A random split of ``0 .. rows`` into bands (some one row high, some empty)."""
    cuts = sorted(int(c) for c in rng.integers(0, rows + 1, int(rng.integers(0, 6))))
    edges = [0, *cuts, rows]
    return list(itertools.pairwise(edges))


def _rays_with_ties() -> list[tuple[float, float, np.ndarray, np.ndarray, np.ndarray]]:
    """Scans in grid units where the walk meets every tie: starts on a cell centre and on a cell
    corner, exact diagonals in the four quadrants (every crossing a tie), axis-parallel rays,
    short and zero-length rays, rays leaving the map on every side, hits and no-returns."""
    out = []
    rng = np.random.default_rng(3)
    for gx0, gy0 in ((200.5, 200.5), (200.0, 200.0), (203.25, 197.75), (12.5, 390.5)):
        ends = []
        for d in (37.0, 180.0, 1.0, 0.0, 0.5):
            for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (0, 1), (-1, 0), (0, -1)):
                ends.append((gx0 + sx * d, gy0 + sy * d))
            ends.append((gx0 + 2 * d, gy0 - d))  # a corner at every other x crossing
            ends.append((gx0 - d, gy0 + 3 * d))
        for _ in range(60):
            r = rng.uniform(0.0, 260.0)
            th = rng.uniform(-math.pi, math.pi)
            ends.append((gx0 + r * math.cos(th), gy0 + r * math.sin(th)))
        e = np.array(ends, dtype=np.float64)
        hit = rng.random(len(ends)) < 0.6
        order = rng.permutation(len(ends))
        out.append((gx0, gy0, e[order, 0].copy(), e[order, 1].copy(), hit[order].copy()))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rays_in_bands_give_each_map_its_own_insert_rays(seed: int) -> None:
    """The band walk against the single-map kernel on rays that hit every tie rule and leave the
    map; the scans go in several times so that both maps saturate at their own limits."""
    rng = np.random.default_rng(seed)
    a, b = _grid(A), _grid(B)
    assert a.spec.shape == (400, 400)
    pair = np.zeros((400, 400, 2), dtype=np.int16)
    la, lb = _levels(a), _levels(b)
    box = np.empty(4, dtype=np.int64)
    for _ in range(3):
        for gx0, gy0, g1x, g1y, hit in _rays_with_ties():
            for g in (a, b):
                lv = g.levels
                single.insert_rays(
                    g.logodds, gx0, gy0, g1x, g1y, hit, lv.free, lv.end, lv.occ, lv.lo, lv.hi,
                    False, 0.0, box, 0, g.logodds.shape[0],
                )  # fmt: skip
            for r0, r1 in _bands(rng, 400):
                pair_kernel.insert_rays_pair(pair, gx0, gy0, g1x, g1y, hit, la, lb, r0, r1)
            assert np.array_equal(pair[:, :, 0], a.logodds)
            assert np.array_equal(pair[:, :, 1], b.logodds)
    assert (a.logodds == a.levels.lo).any() and (a.logodds > 0).any()
    assert (b.logodds == b.levels.lo).any() and (b.logodds == b.levels.hi).any()


def _rays_from_outside(h: int, w: int, seed: int) -> list[tuple[float, float, np.ndarray, ...]]:
    """Scans (grid units) on an ``h x w`` map whose rays start outside it on every side and at
    its corners, on its edges and just inside: exact diagonals (every crossing a tie, the map's
    edges included), rays through the map's corners (a tie where they enter or leave it), along
    its edge lines, missing it, clipping a corner cell, and random ones; hits and no-returns."""
    rng = np.random.default_rng(seed)
    starts = [
        (-30.0, h / 2), (w + 20.5, h / 2 + 0.5), (w / 2 + 0.25, -17.75), (w / 2, h + 9.0),
        (-12.0, -12.0), (w + 10.0, h + 15.0), (-5.5, h + 3.5), (w + 7.25, -4.0),
        (0.0, -10.0), (float(w), h / 2), (w - 0.5, h - 0.5), (0.0, 0.0),
    ]  # fmt: skip
    out = []
    for gx0, gy0 in starts:
        corners = [(0.0, 0.0), (float(w), 0.0), (0.0, float(h)), (float(w), float(h))]
        ends = []
        for d in (7.0, 31.0, 1.0, 0.0, 80.0):
            for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (0, 1), (-1, 0), (0, -1)):
                ends.append((gx0 + sx * d, gy0 + sy * d))
            ends.append((gx0 + 2 * d, gy0 - d))
            ends.append((gx0 - d, gy0 + 3 * d))
        for r in (h // 3, h // 2):  # through where a band's edge meets the map's edges
            corners += [(0.0, float(r)), (float(w), float(r))]
        for cx, cy in corners:  # through a corner of the map: 2 (c - s) is exact
            ends.append((gx0 + 2.0 * (cx - gx0), gy0 + 2.0 * (cy - gy0)))
            ends.append((cx, cy))
        for _ in range(80):
            r = rng.uniform(0.0, 2.0 * (h + w))
            th = rng.uniform(-math.pi, math.pi)
            ends.append((gx0 + r * math.cos(th), gy0 + r * math.sin(th)))
        for _ in range(20):  # into the map
            ends.append((rng.uniform(-3.0, w + 3.0), rng.uniform(-3.0, h + 3.0)))
        e = np.array(ends, dtype=np.float64)
        hit = rng.random(len(ends)) < 0.6
        order = rng.permutation(len(ends))
        out.append((gx0, gy0, e[order, 0].copy(), e[order, 1].copy(), hit[order].copy()))
    return out


@pytest.mark.parametrize("shape", [(400, 400), (37, 53), (61, 24)])
def test_rays_from_outside_the_map_in_bands_give_insert_rays(shape: tuple[int, int]) -> None:
    """Rays starting outside the map, leaving and re-entering nowhere: only their stretch inside
    the map and the band is walked; each map still gets exactly the single-map kernel's cells."""
    h, w = shape
    rng = np.random.default_rng(h * w)
    maps = [np.zeros(shape, dtype=np.int16) for _ in range(2)]
    guarded = np.zeros((h + 2, w, 2), dtype=np.int16)  # a row each side: no write outside
    pair = guarded[1 : h + 1]
    la = np.array([-3, 5, 11, -40, 60], dtype=np.int64)
    lb = np.array([-7, -2, 9, -25, 30], dtype=np.int64)
    box = np.empty(4, dtype=np.int64)
    for _ in range(3):
        for gx0, gy0, g1x, g1y, hit in _rays_from_outside(h, w, h + w):
            for g, lv in zip(maps, (la, lb), strict=True):
                single.insert_rays(
                    g, gx0, gy0, g1x, g1y, hit, *(int(v) for v in lv), False, 0.0, box, 0, h
                )
            cuts = [(0, h // 3), (h // 3, h // 2), (h // 2, h)]
            for r0, r1 in _bands(rng, h) if rng.random() < 0.5 else cuts:
                pair_kernel.insert_rays_pair(pair, gx0, gy0, g1x, g1y, hit, la, lb, r0, r1)
            assert np.array_equal(pair[:, :, 0], maps[0])
            assert np.array_equal(pair[:, :, 1], maps[1])
            assert not guarded[0].any() and not guarded[h + 1].any()
    for g, lv in zip(maps, (la, lb), strict=True):
        assert (g == lv[3]).any() and (g > 0).any()


def _room_scans(seed: int, n: int, rays: int = 360) -> list[tuple[tuple[float, ...], np.ndarray]]:
    """Scans of the test world (walls 0.15 m, a pillar) from poses inside it, 12 m range, with
    no-returns, some rays into the open and poses near the map's edge."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x, y = float(rng.uniform(-1.0, 7.0)), float(rng.uniform(-1.0, 4.0))
        pose = (x, y, float(rng.uniform(-math.pi, math.pi)))
        r = cast(x, y, pose[2]).astype(np.float64)
        if r.size != rays:
            r = np.resize(r, rays)
        r[rng.random(rays) < 0.1] = np.inf
        out.append((pose, r))
    return out


def _angles(rays: int = 360) -> np.ndarray:
    return np.linspace(-3 * math.pi / 4, 3 * math.pi / 4, rays)


@pytest.mark.parametrize("mapping", [{}, {"scan_stride": 3, "hit_offset_m": 0.05}, {"size_m": 8.0}])
def test_a_pair_batch_in_any_bands_gives_each_configurations_batch(
    mapping: dict[str, object],
) -> None:
    rng = np.random.default_rng(7)
    ca = dataclasses.replace(A, mapping=dataclasses.replace(A.mapping, **mapping))
    cb = dataclasses.replace(B, mapping=dataclasses.replace(B.mapping, **mapping))
    a, b, pa, pb = _grid(ca), _grid(cb), _grid(ca), _grid(cb)
    maps = MapPair(pa, pb)
    ang = _angles()
    scans = _room_scans(11, 150)
    for k in range(0, len(scans), 50):
        sa, sb, pbatch = ScanBatch(a, 50), ScanBatch(b, 50), PairBatch(maps, 50)
        for j, (pose, r) in enumerate(scans[k : k + 50]):
            for bt in (sa, sb, pbatch):
                bt.add(pose, r, ang, 12.0, k + j)
        sa.run()
        sb.run()
        got = [pbatch.run_band(r0, r1) for r0, r1 in _bands(rng, maps.rows)]
        for boxes, status in got[1:]:
            assert np.array_equal(boxes, got[0][0]) and np.array_equal(status, got[0][1])
        pbatch.finish(*got[0])
        da, db, dp = sa.apply(), sb.apply(), pbatch.apply()
        assert [(d.tag, d.box) for d in dp] == [(d.tag, d.box) for d in da]  # type: ignore[union-attr]
        assert [(d.tag, d.box) for d in db] == [(d.tag, d.box) for d in da]  # type: ignore[union-attr]
        assert np.array_equal(pa.logodds, a.logodds) and np.array_equal(pb.logodds, b.logodds)
        assert (pa.scans_inserted, pb.scans_inserted) == (a.scans_inserted, b.scans_inserted)
        assert pb.last_box == b.last_box
    maps.release()
    assert pa.logodds.flags.c_contiguous and np.array_equal(pa.logodds, a.logodds)
    assert np.array_equal(pb.logodds, b.logodds)


def test_a_refused_scan_stops_every_band_at_the_same_scan() -> None:
    a, pa, pb = _grid(A), _grid(A), _grid(B)
    maps = MapPair(pa, pb)
    ang = _angles()
    scans = _room_scans(5, 12)
    bad = scans[7][1].copy()
    bad[40] = np.nan
    scans[7] = (scans[7][0], bad)
    sa, pbatch = ScanBatch(a, 16), PairBatch(maps, 16)
    for j, (pose, r) in enumerate(scans):
        sa.add(pose, r, ang, 12.0, j)
        pbatch.add(pose, r, ang, 12.0, j)
    sa.run()
    got = [pbatch.run_band(r0, r1) for r0, r1 in ((0, 150), (150, 151), (151, 400))]
    assert all(int(s[0]) == 7 and int(s[1]) == 41 for _, s in got)
    pbatch.finish(*got[0])
    assert [d.tag for d in pbatch.apply()] == [d.tag for d in sa.apply()] == list(range(7))  # type: ignore[union-attr]
    assert pbatch.error is not None and sa.error is not None
    assert str(pbatch.error) == str(sa.error) and pbatch.error.tag == 7
    assert np.array_equal(pa.logodds, a.logodds)


@pytest.mark.parametrize("bands, caller", [(1, False), (1, True), (2, False), (2, True)])
def test_a_pair_feed_gives_what_two_feeds_give(bands: int, caller: bool) -> None:
    ang = _angles()
    scans = _room_scans(2, 700)
    a, b, pa, pb = _grid(A), _grid(B), _grid(A), _grid(B)
    maps = MapPair(pa, pb)
    fa, fb = stack.MapFeed(a, capacity=64), stack.MapFeed(b, capacity=64)
    fp = stack.PairFeed(maps, capacity=64, bands=bands, caller=caller)
    got: dict[str, list[object]] = {"a": [], "b": [], "p": []}
    try:
        for j, (pose, r) in enumerate(scans):
            for name, f in (("a", fa), ("b", fb), ("p", fp)):
                got[name] += f.add(pose, r, ang, 12.0, j)
                if j % 97 == 0:
                    got[name] += f.mark(("mark", j))
            if j % 250 == 0:  # an instant: both brought up to date
                for name, f in (("a", fa), ("b", fb), ("p", fp)):
                    got[name] += f.drain()
                assert np.array_equal(pa.logodds, a.logodds)
                assert np.array_equal(pb.logodds, b.logodds)
        for name, f in (("a", fa), ("b", fb), ("p", fp)):
            got[name] += f.drain()
    finally:
        for f in (fa, fb, fp):
            f.close()

    def seq(items: list[object]) -> list[object]:
        return [(i.tag, i.box) if isinstance(i, ScanDone) else ("mark", i.tag) for i in items]  # type: ignore[attr-defined]

    assert all(isinstance(i, ScanDone | Mark) for i in got["p"])
    assert seq(got["p"]) == seq(got["a"]) == seq(got["b"])
    assert np.array_equal(pa.logodds, a.logodds) and np.array_equal(pb.logodds, b.logodds)
    assert pa.scans_inserted == pb.scans_inserted == len(scans)


@pytest.mark.parametrize("bands, caller", [(2, False), (2, True)])
def test_a_pair_feed_stops_after_a_refused_scan(bands: int, caller: bool) -> None:
    """Every scan before the refused one is mapped and reported, whichever band of its batch
    finishes first (a race once dropped the whole batch); nothing after it."""
    ang = _angles(90)
    base = [(pose, r[::4].copy()) for pose, r in _room_scans(4, 120)]
    for at in (0, 31, 32, 45, 63, 64, 100, 119):
        scans = list(base)
        bad = scans[at][1].copy()
        bad[3] = -1.0
        scans[at] = (scans[at][0], bad)
        a, pa, pb = _grid(A), _grid(A), _grid(B)
        fa = stack.MapFeed(a, capacity=32)
        fp = stack.PairFeed(MapPair(pa, pb), capacity=32, bands=bands, caller=caller)
        ia: list[object] = []
        ip: list[object] = []
        try:
            for j, (pose, r) in enumerate(scans):
                ia += fa.add(pose, r, ang, 12.0, j)
                ip += fp.add(pose, r, ang, 12.0, j)
            ia += fa.drain()
            ip += fp.drain()
        finally:
            fa.close()
            fp.close()
        assert isinstance(ip[-1], BatchScanError) and ip[-1].tag == at
        assert [getattr(i, "tag", None) for i in ip] == [getattr(i, "tag", None) for i in ia]
        assert np.array_equal(pa.logodds, a.logodds)


def test_only_grids_that_walk_the_same_cells_pair() -> None:
    a = _grid(A)
    assert pairable(a, _grid(B))
    for change in (
        {"mapping.cells_per_m": 10},
        {"mapping.size_m": 30.0},
        {"mapping.update": "per_cell"},
        {"mapping.min_chord_m": 0.01},
        {"mapping.scan_stride": 2},
        {"mapping.hit_offset_m": 0.02},
    ):
        assert not pairable(a, _grid(A.with_values(change))), change
    with pytest.raises(ValueError):
        MapPair(a, _grid(A.with_values({"mapping.update": "per_cell"})))


def test_a_foreign_a_vs_b_is_the_same_with_one_walk_or_two(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """replay_bag on a bag written by rosbags: the paired maps (the default for a p_free change)
    against a thread per map, the same maps and the same figures at every instant."""
    path = bag("pair_walk", duration_s=10.0)
    cfg = A.with_values({"mapping.p_free": 0.4, "mapping.p_occ": 0.75})
    one = bag_session.replay_bag(open_bag(path), A, cfg, every_s=1.0)
    monkeypatch.setattr(bag_session, "pairable", lambda a, b: False)
    two = bag_session.replay_bag(open_bag(path), A, cfg, every_s=1.0)
    assert one.differs and len(one.instants) >= 9
    assert [i.row() for i in one.instants] == [i.row() for i in two.instants]
    for g1, g2 in ((one.a, two.a), (one.b, two.b)):
        assert g1.logodds.flags.c_contiguous and np.array_equal(g1.logodds, g2.logodds)
        assert g1.scans_inserted == g2.scans_inserted == one.scans


def test_remap_of_two_configurations_pairs_them_and_gives_each_its_own_map() -> None:
    """remap(bag, [A, B]) (levels only differ): one walk in bands; each map equal to remap with
    that configuration alone (a thread of its own)."""
    from youbot_logs.bag import remap

    path = bag("pair_remap", duration_s=6.0)
    cfg = A.with_values({"mapping.p_free": 0.4})
    both = remap(open_bag(path), [A, cfg])
    alone = [remap(open_bag(path), [c]).grids[0] for c in (A, cfg)]
    for g, ref in zip(both.grids, alone, strict=True):
        assert g.logodds.flags.c_contiguous and np.array_equal(g.logodds, ref.logodds)
        assert g.scans_inserted == ref.scans_inserted == both.scans
    assert not np.array_equal(both.grids[0].logodds, both.grids[1].logodds)
