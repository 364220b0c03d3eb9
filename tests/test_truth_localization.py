"""``localization.kind = truth``: the oracle that maps and plans with the simulator's true pose.

A real realistic-profile recording with the kind (pybullet DIRECT, kept short) logs the truth as
its ``/pose`` and replays bit for bit, also from a branch; a replay of a GPS-pose log with the
kind re-maps it on the logged map's cells with an APE of zero and a better map; a log without
``/ground_truth/pose`` and a foreign bag get one line. In the ideal world the kind is the GPS
pose: the same maps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import record
from test_noise import REALISTIC, _without, assert_exact_and_branches

from youbot_logs.bag.relocalize import check_kind
from youbot_logs.cli import main
from youbot_logs.config import Config
from youbot_logs.errors import ConfigError
from youbot_logs.frames import GridSpec
from youbot_logs.localization.localizer import HOLDS_FIX, Localizer
from youbot_logs.log.reader import LogReader
from youbot_logs.replay.run import replay_file

TRUTH = ("--set", "localization.kind=truth")


@pytest.fixture(scope="module")
def truth_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """10 s of the seed stack on the house, realistic profile, the true pose."""
    out = tmp_path_factory.mktemp("truth") / "truth.mcap"
    return record(out, *REALISTIC, *TRUTH, duration=10.0, seed=1)


@pytest.fixture(scope="module")
def gps_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same session with the GPS pose (the default kind)."""
    out = tmp_path_factory.mktemp("truth") / "gps.mcap"
    return record(out, *REALISTIC, duration=10.0, seed=1)


def _poses(path: Path, topic: str) -> np.ndarray:
    with LogReader(path) as r:
        return np.array([r.pose_values(row) for row in r.iter_rows([topic])])


def test_the_localizer_holds_the_exact_fix() -> None:
    cfg = Config().with_values({"localization.kind": "truth"}).localization
    loc = Localizer(cfg, GridSpec((0.0, 0.0), 10.0, 10), 0.02, 0.057)
    assert loc.kind in HOLDS_FIX
    assert loc.step((5.0, 5.0, 0.0), (1.0, 2.0, 0.5)) == (1.0, 2.0, 0.5)
    # the odometry moves nothing: the next fix is the pose
    assert loc.step((6.0, 5.0, 0.3), (1.1, 2.0, 0.5)) == (1.1, 2.0, 0.5)
    assert loc.covariance == (0.0,) * 9
    assert loc.ahead((7.0, 5.0, 0.3)) == loc.pose


def test_the_log_holds_the_truth_as_pose(truth_log: Path) -> None:
    with LogReader(truth_log) as r:
        counts = {t: i.count for t, i in r.summary.topics.items() if i.count}
    assert "/pose/covariance" not in counts  # exact: no covariance
    assert counts["/odom"] == counts["/pose"] == counts["/ground_truth/pose"] > 150
    assert counts["/gps"] > 0  # the raw fix is still logged
    pose, truth = _poses(truth_log, "/pose"), _poses(truth_log, "/ground_truth/pose")
    assert np.array_equal(pose, truth)
    assert np.ptp(truth[:, 0]) + np.ptp(truth[:, 1]) > 0.5, "the robot drove"


def test_a_truth_log_replays_exactly_and_branches_as_its_parent(
    truth_log: Path, tmp_path: Path
) -> None:
    s = assert_exact_and_branches(truth_log, "truth", "4.05", tmp_path / "b.mcap")
    assert s.ape_rmse_m_logged == 0.0


def test_replay_with_the_truth_separates_localization_from_mapping(gps_log: Path) -> None:
    """On a GPS-pose log: the same cells (the logged map's figures do not move), the pose
    error gone, a map closer to the truth."""
    own = replay_file(gps_log, background=False).summary
    s = replay_file(gps_log, ["localization.kind=truth"], background=False).summary
    assert s.localization == "truth"
    assert s.poses_changed > 150 and s.cells_changed_max > 0
    assert own.ape_rmse_m_logged > 0.01 and s.ape_rmse_m_replayed == 0.0
    assert (s.coverage_logged, s.accuracy_logged) == (own.coverage_logged, own.accuracy_logged)
    assert s.accuracy_replayed > s.accuracy_logged


def test_the_kind_needs_the_truth(
    gps_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blind = _without(gps_log, tmp_path / "blind.mcap", ("/ground_truth/pose",))
    rc = main(["replay", str(blind), *TRUTH, "--json"])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "\n" not in err
    assert str(blind) in err and "/ground_truth/pose" in err
    with pytest.raises(ConfigError, match="truth"):
        check_kind(Config().with_values({"localization.kind": "truth"}), "bag.db3")


def test_in_the_ideal_world_the_truth_is_the_gps_pose(tmp_path: Path) -> None:
    a = record(tmp_path / "gps.mcap", duration=6.0)
    b = record(tmp_path / "truth.mcap", *TRUTH, duration=6.0)
    with LogReader(a) as ra, LogReader(b) as rb:
        for topic in ("/pose", "/map/state", "/plan", "/cmd_vel"):
            da = [(m.log_time_ns, bytes(m.data)) for m in ra.iter_raw([topic])]
            db = [(m.log_time_ns, bytes(m.data)) for m in rb.iter_raw([topic])]
            assert da and da == db, topic
