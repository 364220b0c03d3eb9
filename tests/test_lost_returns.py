"""Lost returns (``mapping.dropout_max_rays``): short runs of no-return rays between returns are
left out of the map update, in the grid, the batch feed, the pair check and the reference
alike; bad rays are named as without it; the default keeps every ray (the seed's maps)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_insertions_agree

from youbot_logs import stack
from youbot_logs.config import Config, MappingConfig
from youbot_logs.errors import ConfigError, InputError
from youbot_logs.frames import GridSpec
from youbot_logs.log.logged import logged_config
from youbot_logs.log.reader import LogReader
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.mapping.pair import pairable
from youbot_logs.mapping.reference import insert_scan_reference
from youbot_logs.mapping.returns import kept_rays, lost_returns
from youbot_logs.replay.run import replay_file

INF = math.inf


def _mask(r: list[float], run: int, max_range: float = 5.0) -> list[int]:
    m = lost_returns(np.asarray(r, dtype=np.float64), max_range, run)
    return [0] * len(r) if m is None else m.astype(int).tolist()


def test_runs_between_returns_up_to_the_limit_are_lost() -> None:
    r = [1.0, INF, 2.0, INF, INF, 3.0, INF, INF, INF, INF, 4.0]
    assert _mask(r, 1) == [0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    assert _mask(r, 2) == [0, 1, 0, 1, 1, 0, 0, 0, 0, 0, 0]
    assert _mask(r, 4) == [0, 1, 0, 1, 1, 0, 1, 1, 1, 1, 0]
    assert _mask(r, 0) == [0] * len(r)


def test_runs_at_the_ends_of_the_scan_are_open_space() -> None:
    assert _mask([INF, 1.0, INF, INF, 2.0, INF], 3) == [0, 0, 1, 1, 0, 0]
    assert _mask([INF, INF], 3) == [0, 0]
    assert _mask([], 3) == []


def test_a_finite_range_beyond_the_limit_is_no_return_and_nan_is_not() -> None:
    assert _mask([1.0, 7.0, 2.0], 1, max_range=5.0) == [0, 1, 0]
    assert _mask([1.0, 5.0, 2.0], 1, max_range=5.0) == [0, 0, 0]  # at the limit: a return
    assert _mask([1.0, math.nan, 2.0], 1) == [0, 0, 0]


def test_float32_ranges_compare_in_float64() -> None:
    """float32(5.3) lies above 5.3: as float64, that range is beyond the limit (no return), as
    the map kernels widen it; compared in float32 it would be a return."""
    limit = 5.3
    above = np.float32(limit)
    assert float(above) > limit
    r32 = np.array([1.0, above, 1.0, np.float32(5.2), 1.0], dtype=np.float32)
    m = lost_returns(r32, limit, 1)
    assert m is not None and m.tolist() == [False, True, False, False, False]
    assert not np.greater(r32, np.float32(limit))[1]  # what a float32 comparison would say


def test_kept_rays_with_a_stride_are_the_strided_rays_less_the_lost() -> None:
    r = np.array([1.0, 9.0, INF, 9.0, INF, 9.0, INF, 9.0, 2.0, 9.0])
    a = np.arange(10.0)
    kr, ka, stride = kept_rays(r, a, 5.0, 3, 2)
    assert stride == 1
    assert kr.tolist() == [1.0, 2.0] and ka.tolist() == [0.0, 8.0]
    same = kept_rays(r, a, 5.0, 0, 2)
    assert same[0] is r and same[1] is a and same[2] == 2


SPEC = GridSpec((0.0, 0.0), 20.0, 10)


def _cfg(**kw: object) -> MappingConfig:
    return MappingConfig(size_m=20.0, cells_per_m=10, **kw)  # type: ignore[arg-type]


def _wall_scan() -> tuple[np.ndarray, np.ndarray]:
    """A wall 2 m ahead; rays 40 and 41 lost on it (no return)."""
    a = np.linspace(-0.5, 0.5, 81)
    r = 2.0 / np.cos(a)
    r[40:42] = INF
    return r, a


@pytest.mark.parametrize("update", ["per_ray", "per_cell"])
def test_a_lost_return_frees_nothing_behind_the_wall(update: str) -> None:
    r, a = _wall_scan()
    seed = OccupancyGrid(_cfg(update=update), SPEC)
    seed.insert_scan((0.0, 0.0, 0.0), r, a, 5.0)
    kept = OccupancyGrid(_cfg(update=update, dropout_max_rays=3), SPEC)
    kept.insert_scan((0.0, 0.0, 0.0), r, a, 5.0)
    behind = np.s_[100, 125:150]  # the row of the robot, 2.5 .. 5 m ahead: behind the wall
    assert (seed.logodds[behind] < 0).any()  # the seed's update frees through the wall
    assert (kept.logodds[behind] == 0).all()
    # and the update is the one of the scan without the lost rays
    other = OccupancyGrid(_cfg(update=update), SPEC)
    keep = np.ones(r.size, dtype=bool)
    keep[40:42] = False
    other.insert_scan((0.0, 0.0, 0.0), r[keep], a[keep], 5.0)
    assert np.array_equal(kept.logodds, other.logodds)


def _noisy_scans(n: int, seed: int) -> list[tuple[tuple[float, float, float], np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        pose = (float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), float(rng.uniform(-3, 3)))
        r = rng.uniform(0.2, 6.0, 120)
        r[rng.random(120) < 0.08] = INF  # lost returns, mostly alone
        start = int(rng.integers(0, 100))
        r[start : start + int(rng.integers(0, 15))] = INF  # and an open sector
        out.append((pose, r))
    return out


@pytest.mark.parametrize(
    "mapping",
    [
        {"dropout_max_rays": 2},
        {"dropout_max_rays": 3, "update": "per_cell", "min_chord_m": 0.05},
        {"dropout_max_rays": 1, "scan_stride": 3, "hit_offset_m": 0.001},
    ],
)
def test_kernel_feed_and_reference_agree(mapping: dict[str, object]) -> None:
    cfg = dataclasses.replace(Config(), mapping=_cfg(**mapping))
    a = np.linspace(-2.0, 2.0, 120)
    assert_insertions_agree(cfg, _noisy_scans(60, 3), a, 5.6, {"dropout_max_rays": 0}, widen=True)


@pytest.mark.parametrize("run", [0, 3])
def test_bad_rays_are_named_as_without_the_key(run: int) -> None:
    a = np.linspace(-1.0, 1.0, 9)
    cases = {
        "nan": (np.array([1.0, INF, np.nan, 2.0, INF, 1.0, 1.0, 1.0, 1.0]), a),
        "negative": (np.array([1.0, INF, 1.0, 2.0, -1.0, 1.0, INF, 1.0, 1.0]), a),
        "angle": (np.array([1.0, INF, 1.0, 2.0, 1.0, 1.0, 1.0, 1.0, 1.0]), a.copy()),
    }
    cases["angle"][1][1] = np.nan  # on the lost ray: still refused
    words = {}
    for name, (r, ang) in cases.items():
        g = OccupancyGrid(_cfg(dropout_max_rays=run), SPEC)
        with pytest.raises(InputError) as exc:
            g.insert_scan((0.0, 0.0, 0.0), r, ang, 5.0)
        words[name] = str(exc.value)
        assert np.all(g.logodds == 0) and g.scans_inserted == 0
    assert words == {
        "nan": "scan ranges contain NaN (first at ray 2)",
        "negative": "scan ranges must be >= 0 (ray 4 has -1.0)",
        "angle": "scan angles must be finite",
    }


def test_the_batch_names_a_bad_ray_as_the_grid_does() -> None:
    cfg = dataclasses.replace(Config(), mapping=_cfg(dropout_max_rays=3))
    a = np.linspace(-1.0, 1.0, 9)
    bad = np.array([1.0, INF, 1.0, np.nan, 1.0, 1.0, 1.0, 1.0, 1.0])
    grid = stack.new_map(cfg, (0.0, 0.0))
    feed = stack.MapFeed(grid, background=False)
    with pytest.raises(InputError, match=r"scan ranges contain NaN \(first at ray 3\)"):
        feed.add((0.0, 0.0, 0.0), bad, a, 5.0, "t")
        feed.drain()
    feed.close()


def test_the_key_is_checked_and_pairs_need_the_same_value() -> None:
    with pytest.raises(ConfigError, match="dropout_max_rays"):
        Config().with_overrides(["mapping.dropout_max_rays=-1"])
    a = OccupancyGrid(_cfg(dropout_max_rays=3), SPEC)
    b = OccupancyGrid(_cfg(dropout_max_rays=3, p_free=0.4), SPEC)
    c = OccupancyGrid(_cfg(p_free=0.4), SPEC)
    assert pairable(a, b) and not pairable(a, c)


def test_the_default_keeps_every_ray() -> None:
    assert MappingConfig().dropout_max_rays == 0
    r, a = _wall_scan()
    g = OccupancyGrid(_cfg(), SPEC)
    g.insert_scan((0.0, 0.0, 0.0), r, a, 5.0)
    ref = insert_scan_reference(np.zeros(SPEC.shape, np.int16), _cfg(), SPEC, (0, 0, 0), r, a, 5.0)
    assert np.array_equal(g.logodds, ref)


def test_a_realistic_robust_log_replays_exactly_and_the_key_changes_its_maps(
    realistic_robust_log: Path,
) -> None:
    """The robust preset sets the key; the realistic scanner loses returns; the log replays with
    no difference, and with the key at 0 the replayed maps differ."""
    log = realistic_robust_log
    with LogReader(log) as r:
        assert logged_config(r, log).mapping.dropout_max_rays == 3
        lost = 0
        for row in r.iter_rows(["/scan"]):
            _amin, _inc, rmax, ranges = r.scan_values(row)
            m = lost_returns(ranges, rmax, 3)
            lost += 0 if m is None else int(m.sum())
    assert lost > 50  # the dropouts the filter is for
    same = replay_file(log, background=False).summary
    assert same.cells_changed_max == 0 and same.plans_changed == 0 and same.poses_changed == 0
    off = replay_file(log, ["mapping.dropout_max_rays=0"], background=False).summary
    assert off.cells_changed_max > 0
