"""A foreign replay (A vs B on one bag, against its /map and a ground truth), the export
tables and the info summary of a foreign bag."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from bag_world import bag

from youbot_logs.bag import RemapOptions, open_bag
from youbot_logs.bag.info import describe
from youbot_logs.bag.session import INSTANT_COLUMNS, replay_bag, summary
from youbot_logs.bag.tables import export_bag, plan, tables
from youbot_logs.config import Config
from youbot_logs.errors import BagError, OutputError

BASE = Config().with_values({"mapping.cells_per_m": 20, "mapping.size_m": 20.0})


@pytest.fixture(scope="module")
def mapped() -> Path:
    return bag("with_map", duration_s=12.0, map_every_s=4.0)


def test_same_config_gives_zero_differences(mapped: Path) -> None:
    r = replay_bag(open_bag(mapped), BASE, BASE, every_s=2.0)
    assert not r.differs and not r.changes
    assert len(r.instants) >= 5
    assert all(i.cells_changed == 0 and i.max_abs_dp == 0.0 for i in r.instants)
    assert r.instants[-1].scans == r.scans
    assert r.trajectory.shape == (r.scans, 4) and r.trajectory[0, 0] >= 0.0


@pytest.mark.parametrize("fixed", ["odom", None])
def test_a_map_topic_in_another_frame_is_placed_in_the_fixed_frame(fixed: str | None) -> None:
    """slam_toolbox's /map is in ``map``; re-mapped in ``odom`` it is brought there through TF
    (map -> odom shifted 2.5 m, -1.5 m and turned 0.7 rad); by default the fixed frame is
    ``map`` and the re-made map is drawn there. Either way the two maps agree."""
    path = bag("map_frame", duration_s=9.0, map_every_s=4.0, map_frame="map",
               map_offset=(2.5, -1.5, 0.7))  # fmt: skip
    opts = RemapOptions(fixed_frame=fixed)
    r = replay_bag(open_bag(path), BASE, BASE, opts, map_topic="/map")
    assert r.placement.fixed_frame == (fixed or "map")
    for i in r.instants[:2]:  # not placed: agreement 0.91, occupied IoU 0.01
        assert i.map_agreement_a is not None and i.map_agreement_a > 0.95, i
        assert i.map_iou_a is not None and i.map_iou_a > 0.1, i


def test_a_map_topic_whose_frame_tf_does_not_reach_is_one_line() -> None:
    path = bag("map_frame_lost", duration_s=5.0, map_every_s=4.0, map_frame="map")
    with pytest.raises(BagError) as err:
        replay_bag(open_bag(path), BASE, BASE, map_topic="/map")
    msg = str(err.value)
    assert "\n" not in msg and "/map is in frame 'map'" in msg and "fixed frame 'odom'" in msg


def test_a_vs_b_against_the_map_topic(mapped: Path) -> None:
    b_cfg = BASE.with_values({"mapping.p_free": 0.45})
    r = replay_bag(open_bag(mapped), BASE, b_cfg, map_topic="/map")
    assert r.differs
    assert [k for k, _a, _b in r.changes] == ["mapping.p_free"]
    # one instant per /map message (at 4 and 8 s; 12 s is past the last scan) and the end
    assert [round(i.t, 3) for i in r.instants[:2]] == [4.0, 8.0]
    for i in r.instants[:2]:
        assert i.map_agreement_a is not None and i.map_agreement_a > 0.95
        assert i.map_agreement_b is not None
        assert i.cells_changed > 0
    s = summary(r)
    assert s["plans"].startswith("skipped") and s["scans"] == r.scans  # type: ignore[union-attr]
    assert set(INSTANT_COLUMNS) - {"t"} <= set(s)


def test_different_grids_are_compared_by_resampling(mapped: Path) -> None:
    coarse = BASE.with_values({"mapping.cells_per_m": 10})
    r = replay_bag(open_bag(mapped), BASE, coarse, RemapOptions(), every_s=5.0)
    assert r.final.max_abs_dp is None and r.final.cells_changed > 0


def test_a_finer_b_is_gathered_onto_a_coarser_a(mapped: Path) -> None:
    """B at 20 cells/m against A at 5: B's one-cell walls gathered onto A's cells (any occupied
    cell in an A cell makes it occupied), not sampled at A's cell centres, where they vanish."""
    coarse = BASE.with_values({"mapping.cells_per_m": 5})
    r = replay_bag(open_bag(mapped), coarse, BASE, RemapOptions(), every_s=5.0)
    assert r.final.max_abs_dp is None
    assert r.final.occupied_iou > 0.5


def test_export_tables_and_skipped_topics(mapped: Path, tmp_path: Path) -> None:
    b = open_bag(mapped)
    keep, skipped = plan(b)
    assert set(keep) == {"/scan", "/tf", "/tf_static", "/odom", "/map"} and not skipped
    t = tables(b)
    odom = t["/odom"]
    assert len(odom) == b.topics["/odom"].count
    assert odom["child"].iloc[0] == "base_footprint" and odom["stamp"].iloc[0] > 1.7e9
    scan = t["/scan"]
    assert (scan["n"] == 360).all() and (scan["n_invalid"] > 0).all()
    assert t["/tf"]["parent"].iloc[0] == "odom"
    files, skipped = export_bag(b, tmp_path / "out", "csv")
    assert sorted(f.name for f in files) == sorted(
        ["scan.csv", "tf.csv", "tf_static.csv", "odom.csv", "map.csv"]
    )
    assert len(pd.read_csv(tmp_path / "out" / "odom.csv")) == len(odom)
    with pytest.raises(OutputError):
        export_bag(b, tmp_path / "out", "csv")


def test_info_of_a_foreign_bag(mapped: Path) -> None:
    info = describe(open_bag(mapped))
    assert info.scan_topics == ("/scan",)
    assert ("base_footprint", "base_scan") in info.static_links
    assert info.dynamic_links[0][:2] == ("odom", "base_footprint")
    rows = {r.topic: r for r in info.topics}
    assert rows["/scan"].rate_hz == pytest.approx(15.0, rel=1e-3)
    assert rows["/tf"].rate_hz == pytest.approx(30.0, rel=1e-3)
    assert info.duration_s == pytest.approx(12.0, abs=0.1)
    assert np.isclose(rows["/tf_static"].first_s or 0.0, 0.0)


def test_tiles_equal_the_whole_grid_figures(mapped: Path) -> None:
    from youbot_logs import metrics

    b_cfg = BASE.with_values({"mapping.update": "per_cell"})
    r = replay_bag(open_bag(mapped), BASE, b_cfg, every_s=3.0)
    ca, cb = r.a.classes(), r.b.classes()
    f = r.final
    assert f.cells_changed == metrics.cells_changed(ca, cb) > 0
    assert f.occupied_iou == metrics.occupied_iou(ca, cb)
    assert f.max_abs_dp == metrics.max_abs_dp(r.a.probabilities(), r.b.probabilities())


def test_trajectory_extent_in_a_replay(mapped: Path) -> None:
    r = replay_bag(open_bag(mapped), BASE, BASE, RemapOptions(extent="trajectory"), every_s=6.0)
    assert r.a.spec == r.b.spec and r.a.spec.size_m > 24.0  # 12 m rays each side
    lo = r.trajectory[:, 1:3].min(axis=0) - 12.0
    assert r.a.spec.corner[0] <= lo[0] and r.a.spec.corner[1] <= lo[1]
    assert not r.differs
