"""A foreign bag whose TF is drifting wheel odometry, re-mapped with
``localization.kind=scan_match``: the scans correct the poses, and the map gets closer to the
world's truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from bag_world import bag, true_pose, write_truth

from youbot_logs.bag import open_bag
from youbot_logs.bag.mapfile import load_map
from youbot_logs.bag.session import replay_bag, summary
from youbot_logs.cli.main import main
from youbot_logs.config import Config
from youbot_logs.errors import ConfigError
from youbot_logs.localization import trajectory_error

BASE = Config().with_values({"mapping.cells_per_m": 20, "mapping.size_m": 20.0})
MATCH = BASE.with_values({"localization.kind": "scan_match"})
DRIFT = (0.02, 0.02, 0.01)
"""Odometry reading 2 % too far and turns 2 % too large, plus 0.01 rad of heading per metre."""
SCAN_LAG_S = 0.005
"""A scan's log time is its stamp + 5 ms (bag_world)."""


@pytest.fixture(scope="module")
def drifting() -> Path:
    return bag("drifting", drift=DRIFT)


def _truth_of(traj: np.ndarray) -> np.ndarray:
    return np.array([true_pose(float(t) - SCAN_LAG_S) for t in traj[:, 0]])


def test_scan_matching_corrects_drifting_odometry(drifting: Path, tmp_path: Path) -> None:
    truth = load_map(write_truth(tmp_path))
    r = replay_bag(open_bag(drifting), BASE, MATCH, truth=truth, every_s=10.0)
    f = r.final
    assert f.accuracy_a is not None and f.accuracy_b is not None
    assert f.false_free_a is not None and f.false_free_b is not None
    # measured: accuracy 0.896 -> 0.958, false-free 0.545 -> 0.203
    assert f.accuracy_b > f.accuracy_a + 0.04, f
    assert f.false_free_b < f.false_free_a / 2, f
    assert r.trajectory_b is not None and r.localization is not None
    assert r.localization[1]["matches"] > 0.9 * r.scans
    # APE against the true drive: 0.59 -> 0.057 m (translation RMSE), 0.18 -> 0.021 rad
    true = _truth_of(r.trajectory)
    ape_a = trajectory_error(r.trajectory[:, 1:], true)
    ape_b = trajectory_error(r.trajectory_b[:, 1:], true)
    assert ape_a.ape_rmse_m > 0.4 and ape_b.ape_rmse_m < 0.1, (ape_a, ape_b)
    assert ape_b.ape_yaw_rmse_rad < ape_a.ape_yaw_rmse_rad / 4
    s = summary(r)
    assert s["localization_a"] == "gps" and s["localization_b"] == "scan_match"
    assert s["scan_matches_b"] == r.localization[1]["matches"]


def test_scan_matching_is_deterministic_and_gps_is_as_logged(drifting: Path) -> None:
    """Twice the same corrected map; with gps on both sides nothing is corrected (no
    localization figures, A's poses are TF's)."""
    b = open_bag(drifting)
    one = replay_bag(b, BASE, MATCH, every_s=100.0)
    two = replay_bag(b, BASE, MATCH, every_s=100.0)
    assert np.array_equal(one.b.logodds, two.b.logodds)
    assert one.trajectory_b is not None and two.trajectory_b is not None
    assert np.array_equal(one.trajectory_b, two.trajectory_b)
    plain = replay_bag(b, BASE, BASE, every_s=100.0)
    assert plain.localization is None and plain.trajectory_b is None
    assert "localization_b" not in summary(plain)
    assert np.array_equal(plain.trajectory, one.trajectory)
    assert np.array_equal(plain.a.logodds, one.a.logodds)


def test_ekf_on_a_foreign_bag_is_one_line(drifting: Path) -> None:
    with pytest.raises(ConfigError) as err:
        replay_bag(open_bag(drifting), BASE, BASE.with_values({"localization.kind": "ekf"}))
    msg = str(err.value)
    assert "\n" not in msg and "absolute fix" in msg


def test_the_command(drifting: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fine = ["--base-set", "mapping.cells_per_m=20", "--base-set", "mapping.size_m=20"]
    truth = str(write_truth(tmp_path))
    capsys.readouterr()
    args = ["replay", str(drifting), *fine, "--truth", truth, "--every", "100", "--json"]
    rc = main([*args, "--set", "localization.kind=scan_match"])
    s = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert s["localization_b"] == "scan_match" and s["accuracy_b"] > s["accuracy_a"] + 0.04
    rc = main(["replay", str(drifting), "--set", "localization.kind=ekf"])
    err = capsys.readouterr().err
    assert rc == 1 and "absolute fix" in err and "Traceback" not in err


def test_both_sides_matching_alike_share_one_localizer(drifting: Path) -> None:
    """A and B both scan_match with the same keys (``compare BAG --set ...``, or B changing
    only the mapping): one localizer, and the maps and poses of B matching alone."""
    b = open_bag(drifting)
    alone = replay_bag(b, BASE, MATCH, every_s=100.0)
    both = replay_bag(b, MATCH, MATCH, every_s=100.0)
    assert alone.trajectory_b is not None and both.trajectory_b is not None
    assert np.array_equal(both.trajectory, alone.trajectory_b)
    assert np.array_equal(both.trajectory_b, alone.trajectory_b)
    assert np.array_equal(both.a.logodds, alone.b.logodds)
    assert np.array_equal(both.b.logodds, alone.b.logodds)
    assert not both.differs
    levels = replay_bag(b, MATCH, MATCH.with_values({"mapping.p_free": 0.45}), every_s=100.0)
    assert np.array_equal(levels.a.logodds, alone.b.logodds) and levels.differs


def test_the_walls_heading_corrects_the_yaw_of_a_drifting_bag(
    drifting: Path, tmp_path: Path
) -> None:
    """The fixture's walls run along the map's axes: with ``structure_heading`` the scans'
    walls hold the matched yaw to them (measured: 21 -> 0.5 mrad, APE 5.7 -> 4.0 cm, accuracy
    95.8 -> 96.6 %)."""
    truth = load_map(write_truth(tmp_path))
    heading = MATCH.with_values({"localization.structure_heading": True})
    plain = replay_bag(open_bag(drifting), BASE, MATCH, truth=truth, every_s=10.0)
    walls = replay_bag(open_bag(drifting), BASE, heading, truth=truth, every_s=10.0)
    assert plain.trajectory_b is not None and walls.trajectory_b is not None
    e_plain = trajectory_error(plain.trajectory_b[:, 1:], _truth_of(plain.trajectory))
    e_walls = trajectory_error(walls.trajectory_b[:, 1:], _truth_of(walls.trajectory))
    assert e_walls.ape_yaw_rmse_rad < e_plain.ape_yaw_rmse_rad / 10, (e_plain, e_walls)
    assert e_walls.ape_rmse_m < 0.8 * e_plain.ape_rmse_m, (e_plain, e_walls)
    assert walls.final.accuracy_b is not None and plain.final.accuracy_b is not None
    assert walls.final.accuracy_b > plain.final.accuracy_b
