"""The map's range limit (``mapping.max_laser_range_m``): rays are mapped up to ``L`` only, a
return beyond it frees up to ``L`` and marks nothing, the same in the grid, the batch feed, the
pair check and the reference; lost returns are still found with the scan's own limit; 0 (the
default) maps every ray to the scan's limit (the seed's maps)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_insertions_agree

from youbot_logs.config import Config, MappingConfig
from youbot_logs.errors import ConfigError
from youbot_logs.frames import GridSpec
from youbot_logs.log.logged import logged_config
from youbot_logs.log.reader import LogReader
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.mapping.pair import pairable
from youbot_logs.presets import preset_config
from youbot_logs.replay.run import replay_file

INF = math.inf
SPEC = GridSpec((0.0, 0.0), 20.0, 10)
POSE = (0.05, 0.05, 0.0)  # the laser in the middle of a cell


def _cfg(**kw: object) -> MappingConfig:
    return MappingConfig(size_m=20.0, cells_per_m=10, **kw)  # type: ignore[arg-type]


def _row(g: OccupancyGrid, x0: float, x1: float) -> np.ndarray:
    """The levels of the laser's row from ``x0`` to ``x1`` metres ahead (cell centres)."""
    iy = 100
    return g.logodds[iy, 100 + round(x0 * 10) : 100 + round(x1 * 10)]


def test_the_mapped_range_is_the_shorter_positive_one() -> None:
    assert _cfg().mapped_range(5.0) == 5.0
    assert _cfg(max_laser_range_m=2.0).mapped_range(5.0) == 2.0
    assert _cfg(max_laser_range_m=5.0).mapped_range(5.0) == 5.0
    assert _cfg(max_laser_range_m=7.5).mapped_range(5.0) == 5.0
    assert _cfg(max_laser_range_m=-1.0).mapped_range(4.0) == 4.0  # refused by the config check


def test_the_information_gain_reaches_as_far_as_the_map() -> None:
    from youbot_logs.explore.params import FrontierParams

    assert FrontierParams.from_config(preset_config("best")).gain_range_m == 5.0
    assert FrontierParams.from_config(preset_config("robust")).gain_range_m == 1.75


def test_a_return_beyond_the_limit_frees_up_to_it_and_marks_nothing() -> None:
    a = np.array([0.0])
    far = OccupancyGrid(_cfg(max_laser_range_m=2.0), SPEC)
    far.insert_scan(POSE, np.array([3.0]), a, 5.0)
    assert (_row(far, 0.0, 2.0) < 0).all()  # free up to the limit
    assert (_row(far, 2.1, 5.0) == 0).all()  # the hit at 3 m is not marked, nor is 2..3 m freed
    # exactly a no-return ray of a scanner whose limit is 2 m
    short = OccupancyGrid(_cfg(), SPEC)
    short.insert_scan(POSE, np.array([INF]), a, 2.0)
    assert np.array_equal(far.logodds, short.logodds)
    # a return within the limit is mapped as without it
    near = OccupancyGrid(_cfg(max_laser_range_m=2.0), SPEC)
    near.insert_scan(POSE, np.array([1.5]), a, 5.0)
    plain = OccupancyGrid(_cfg(), SPEC)
    plain.insert_scan(POSE, np.array([1.5]), a, 5.0)
    assert np.array_equal(near.logodds, plain.logodds)
    assert _row(near, 1.5, 1.6)[0] > 0


@pytest.mark.parametrize("limit", [0.0, 5.0, 9.0])
def test_a_limit_at_or_beyond_the_scans_changes_nothing(limit: float) -> None:
    a = np.linspace(-1.0, 1.0, 31)
    r = np.linspace(0.5, 6.0, 31)
    r[::7] = INF
    g = OccupancyGrid(_cfg(max_laser_range_m=limit), SPEC)
    g.insert_scan(POSE, r, a, 5.0)
    plain = OccupancyGrid(_cfg(), SPEC)
    plain.insert_scan(POSE, r, a, 5.0)
    assert np.array_equal(g.logodds, plain.logodds)


def test_lost_returns_are_found_with_the_scans_own_limit() -> None:
    """Returns at 3 m with one lost between them: with the scan's 5 m limit that ray is a lost
    return and left out; were the map's 2 m limit used, the run of 'no returns' would be open
    space and the lost ray would free its cells as well."""
    a = np.linspace(-0.6, 0.6, 7)
    r = np.full(7, 3.0)
    r[3] = INF  # straight ahead, along the laser's row
    g = OccupancyGrid(_cfg(max_laser_range_m=2.0, dropout_max_rays=3), SPEC)
    g.insert_scan(POSE, r, a, 5.0)
    assert (_row(g, 0.5, 2.0) == 0).all()  # the lost ray freed nothing
    others = OccupancyGrid(_cfg(max_laser_range_m=2.0), SPEC)
    keep = np.arange(7) != 3
    others.insert_scan(POSE, r[keep], a[keep], 5.0)
    assert np.array_equal(g.logodds, others.logodds)
    wrong = OccupancyGrid(_cfg(dropout_max_rays=3), SPEC)
    wrong.insert_scan(POSE, r, a, 2.0)  # the lost returns told from 2 m: none left out
    assert (_row(wrong, 0.5, 2.0) < 0).all()


def _scans(n: int, seed: int) -> list[tuple[tuple[float, float, float], np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        pose = (float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), float(rng.uniform(-3, 3)))
        r = rng.uniform(0.2, 6.0, 120)
        r[rng.random(120) < 0.08] = INF
        out.append((pose, r))
    return out


@pytest.mark.parametrize(
    "mapping",
    [
        {"max_laser_range_m": 2.0},
        {"max_laser_range_m": 2.5, "dropout_max_rays": 3, "hit_offset_m": 0.001},
        {"max_laser_range_m": 1.7, "update": "per_cell", "min_chord_m": 0.05, "scan_stride": 3},
    ],
)
def test_kernel_feed_and_reference_agree(mapping: dict[str, object]) -> None:
    cfg = dataclasses.replace(Config(), mapping=_cfg(**mapping))
    a = np.linspace(-2.0, 2.0, 120)
    assert_insertions_agree(cfg, _scans(60, 5), a, 5.6, {"max_laser_range_m": 0.0})


def test_the_key_is_checked_and_pairs_need_the_same_value() -> None:
    with pytest.raises(ConfigError, match="max_laser_range_m"):
        Config().with_overrides(["mapping.max_laser_range_m=-1"])
    with pytest.raises(ConfigError, match="max_laser_range_m"):
        Config().with_overrides(["mapping.max_laser_range_m=inf"])
    a = OccupancyGrid(_cfg(max_laser_range_m=2.0), SPEC)
    b = OccupancyGrid(_cfg(max_laser_range_m=2.0, p_free=0.4), SPEC)
    c = OccupancyGrid(_cfg(p_free=0.4), SPEC)
    assert pairable(a, b) and not pairable(a, c)


def test_the_default_maps_to_the_scans_limit_and_robust_sets_its_own() -> None:
    assert MappingConfig().max_laser_range_m == 0.0
    assert preset_config("best").mapping.max_laser_range_m == 0.0
    assert preset_config("robust").mapping.max_laser_range_m == 1.75


def test_a_realistic_robust_log_holds_the_key_and_the_key_changes_its_maps(
    realistic_robust_log: Path,
) -> None:
    """(The log's exact replay is tests/test_lost_returns.py's.)"""
    log = realistic_robust_log
    with LogReader(log) as r:
        assert logged_config(r, log).mapping.max_laser_range_m == 1.75
    off = replay_file(log, ["mapping.max_laser_range_m=0"], background=False).summary
    assert off.cells_changed_max > 0
