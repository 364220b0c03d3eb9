"""Re-mapping ROS 2 bags written by rosbags (an independent writer) of a world the project does
not otherwise know (tests/bag_world.py): poses against an independent interpolation, the map
against the world's ground truth, split bags, Humble and Jazzy, a pose topic instead of TF."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bag_world import LASER_X, bag, odom_samples, tf_samples, truth_occupied

from youbot_logs import metrics
from youbot_logs.bag import RemapOptions, open_bag, remap
from youbot_logs.bag.remap import usable_rays
from youbot_logs.config import Config
from youbot_logs.log.messages import Header, LaserScan, Time

CFG = Config().with_values({"mapping.cells_per_m": 20, "mapping.size_m": 20.0})


def _interpolated(
    samples: list[tuple[int, tuple[float, float, float]]], stamps: np.ndarray
) -> np.ndarray:
    """Base poses at ``stamps``: x, y and (unwrapped) yaw linear between the two samples around
    each stamp, written without the library (a pure-yaw slerp is linear in yaw)."""
    t = np.array([s for s, _p in samples], dtype=np.int64)
    p = np.array([q for _s, q in samples], dtype=np.float64)
    out = np.empty((stamps.size, 3))
    for k, s in enumerate(stamps.tolist()):
        i = int(np.searchsorted(t, s, side="right")) - 1
        f = (s - t[i]) / (t[i + 1] - t[i])
        out[k] = p[i] + (p[i + 1] - p[i]) * f
    return out


def _laser(base: np.ndarray) -> np.ndarray:
    out = base.copy()
    out[:, 0] += LASER_X * np.cos(base[:, 2])
    out[:, 1] += LASER_X * np.sin(base[:, 2])
    return out


def _yaw_err(a: np.ndarray, b: np.ndarray) -> float:
    d = (a - b + math.pi) % (2 * math.pi) - math.pi
    return float(np.abs(d).max())


@pytest.fixture(scope="module")
def split_result():  # type: ignore[no-untyped-def]
    b = open_bag(bag("world", splits=2))
    return b, remap(b, [CFG])


def test_split_bag_has_two_files_read_in_order(split_result) -> None:  # type: ignore[no-untyped-def]
    b, r = split_result
    assert len(b.files) == 2 and b.files[0].name.endswith("_0.mcap")
    assert b.topics["/scan"].count == r.scans
    assert np.all(np.diff(r.log_times_ns) > 0)
    assert r.placement.fixed_frame == "odom"
    assert r.placement.base_frame == "base_footprint"
    assert r.placement.laser_frame == "base_scan"


def test_rosbags_reads_the_joined_split_bag() -> None:
    from rosbags.highlevel import AnyReader

    path = bag("world", splits=2)
    with AnyReader([path]) as reader:
        assert sum(1 for _ in reader.messages()) == open_bag(path).message_count


def test_poses_equal_an_independent_tf_interpolation(split_result) -> None:  # type: ignore[no-untyped-def]
    _b, r = split_result
    base = _interpolated(tf_samples(), r.stamps_ns)
    assert np.abs(r.base_poses[:, :2] - base[:, :2]).max() < 1e-3
    assert _yaw_err(r.base_poses[:, 2], base[:, 2]) < 1e-3
    laser = _laser(base)
    assert np.abs(r.laser_poses[:, :2] - laser[:, :2]).max() < 1e-3
    # scans are stamped between TF samples, never on one
    tf_t = {s for s, _p in tf_samples()}
    assert not tf_t.intersection(r.stamps_ns.tolist())


def test_map_matches_the_ground_truth_at_20_cells_per_m(split_result) -> None:  # type: ignore[no-untyped-def]
    _b, r = split_result
    g = r.grids[0]
    s = g.spec
    assert s.cells_per_m == 20
    occ = truth_occupied(s.corner, s.cells, s.cells_per_m)
    c = g.classes()
    assert metrics.accuracy(c, occ) >= 0.98
    assert np.count_nonzero(c != -1) > 20_000
    # the REP 117 rays were skipped, the no-returns kept
    assert r.rays.nan > 0 and r.rays.too_close > 0 and r.rays.below_min > 0
    assert r.rays.no_return > 0


def test_pose_topic_instead_of_tf() -> None:
    b = open_bag(bag("world", splits=2))
    r = remap(b, [CFG], RemapOptions(pose_topic="/odom"))
    base = _interpolated(odom_samples(), r.stamps_ns)
    assert np.abs(r.base_poses[:, :2] - base[:, :2]).max() < 1e-3
    assert np.abs(r.laser_poses[:, :2] - _laser(base)[:, :2]).max() < 1e-3
    s = r.grids[0].spec
    assert metrics.accuracy(r.grids[0].classes(), truth_occupied(s.corner, s.cells, 20)) >= 0.98


def test_humble_and_jazzy_bags_give_the_same_map() -> None:
    jazzy = open_bag(bag("short_jazzy", duration_s=6.0))
    humble_dir = bag("short_humble", duration_s=6.0, distro="humble")
    humble = open_bag(humble_dir / "short_humble_0.mcap")  # a bare .mcap file opens too
    a = remap(jazzy, [CFG])
    h = remap(humble, [CFG])
    assert np.array_equal(a.grids[0].logodds, h.grids[0].logodds)
    assert np.array_equal(a.laser_poses, h.laser_poses)


def test_two_configurations_in_one_pass_and_trajectory_extent() -> None:
    b = open_bag(bag("short_jazzy", duration_s=6.0))
    other = CFG.with_values({"mapping.p_free": 0.4})
    r = remap(b, [CFG, other])
    assert len(r.grids) == 2
    assert not np.array_equal(r.grids[0].logodds, r.grids[1].logodds)
    t = remap(b, [CFG], RemapOptions(extent="trajectory"))
    spec = t.grids[0].spec
    lo = t.base_poses[:, :2].min(axis=0) - 12.0
    hi = t.base_poses[:, :2].max(axis=0) + 12.0
    assert spec.size_m >= float(max(hi - lo))
    assert spec.corner[0] <= lo[0] and spec.corner[1] <= lo[1]
    # the trajectory-sized map holds every ray (the doorway's no-returns leave the 20 m map)
    assert np.count_nonzero(t.grids[0].classes() != -1) > np.count_nonzero(
        r.grids[0].classes() != -1
    )


def _scan(ranges: list[float]) -> LaserScan:
    n = len(ranges)
    return LaserScan(
        header=Header(stamp=Time(0, 0), frame_id="l"),
        angle_min=-1.0,
        angle_max=-1.0 + 0.1 * (n - 1),
        angle_increment=0.1,
        range_min=0.2,
        range_max=10.0,
        ranges=np.array(ranges, dtype=np.float32),
    )


def test_rep117_rays() -> None:
    r, a, counts = usable_rays(_scan([1.0, math.nan, -math.inf, 0.1, math.inf, 11.0, 10.0, 0.2]))
    assert counts.used == 5 and counts.nan == 1 and counts.too_close == 1
    assert counts.below_min == 1 and counts.no_return == 2  # +inf and 11 m
    assert r.tolist() == [1.0, math.inf, math.inf, 10.0, pytest.approx(0.2)]
    assert a.tolist() == pytest.approx([-1.0, -0.6, -0.5, -0.4, -0.3], abs=1e-6)
    _r, flipped, _c = usable_rays(_scan([1.0, 2.0]), flipped=True)
    assert flipped.tolist() == pytest.approx([1.0, 0.9], abs=1e-6)


def test_an_own_log_read_as_a_foreign_bag_remaps_bit_for_bit() -> None:
    """The project's own log through the foreign path (TF world -> base_link -> laser, the
    logged configuration): the same map as the last logged /map/state."""
    from pathlib import Path

    from youbot_logs.log.logged import logged_config
    from youbot_logs.log.reader import LogReader

    p = Path(__file__).parent / "data" / "house_seed0_10s.mcap"
    b = open_bag(p)
    cfg = logged_config(LogReader(p), p)
    last = None
    for m in b.messages(["/map/state"]):
        last = m.value
    assert isinstance(last, dict)
    r = remap(b, [cfg])
    assert r.placement.fixed_frame == "world" and r.placement.base_frame == "base_link"
    assert r.scans == last["scans_inserted"]
    assert np.array_equal(
        np.asarray(last["logodds"]).reshape(r.grids[0].spec.shape), r.grids[0].logodds
    )
