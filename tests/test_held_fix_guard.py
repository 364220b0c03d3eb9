"""With ``localization.kind = gps`` and a fix slower than the control loop, the estimate is the
fix held between readings, and the base drives on from it: the safety layers check their sweeps
from the held fix moved on by the odometry since it came (Localizer.ahead)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import record

from youbot_logs.config import Config
from youbot_logs.frames import GridSpec, body_increment, compose, wrap_angle
from youbot_logs.localization.localizer import Localizer
from youbot_logs.log.reader import LogReader

SPEC = GridSpec((0.0, 0.0), 20.0, 5)


def localizer(kind: str) -> Localizer:
    cfg = Config().with_values({"localization.kind": kind})
    return Localizer(cfg.localization, SPEC, 0.05, 0.02)


def test_gps_ahead_is_the_held_fix_moved_on_by_the_odometry() -> None:
    loc = localizer("gps")
    fix = (1.0, 2.0, 0.5)
    odom0 = (10.0, -3.0, -1.0)
    loc.step(odom0, fix)
    assert loc.ahead(odom0) == loc.pose == fix
    odom1 = (10.1, -3.05, -0.9)
    loc.step(odom1, None)
    assert loc.pose == fix  # the estimate holds the fix
    x, y, yaw = compose(fix, body_increment(odom0, odom1))
    assert loc.ahead(odom1) == (x, y, wrap_angle(yaw))
    assert loc.ahead(odom1)[0] != fix[0]
    # a new fix: the increments count from the odometry it came with
    fix2 = (1.2, 2.1, 0.6)
    loc.step(odom1, fix2)
    assert loc.ahead(odom1) == fix2
    assert loc.ahead(None) == fix2


@pytest.mark.parametrize("kind", ["ekf", "scan_match"])
def test_the_filters_predict_with_every_increment_already(kind: str) -> None:
    loc = localizer(kind)
    loc.step((0.0, 0.0, 0.0), (1.0, 2.0, 0.5))
    loc.step((0.1, 0.0, 0.1), None)
    assert loc.ahead((0.3, 0.1, 0.2)) == loc.pose


def test_the_checkpoint_holds_the_odometry_of_the_fix() -> None:
    loc = localizer("gps")
    loc.step((0.0, 0.0, 0.0), (1.0, 2.0, 0.5))
    loc.step((0.2, 0.1, 0.05), None)
    again = localizer("gps")
    again.load(loc.save())
    assert again.ahead((0.3, 0.1, 0.1)) == loc.ahead((0.3, 0.1, 0.1))


def test_a_held_5hz_fix_no_longer_runs_the_guard_into_a_wall(tmp_path: Path) -> None:
    """office:4, realistic world, robust with the held fix: at 87 s the guard, checking from a
    fix 0.15 s old, let the base clip a wall (a ``collision`` event); from the pose moved on by
    the odometry it does not."""
    log = record(
        tmp_path / "gps.mcap",
        "--scene",
        "office:4",
        "--preset",
        "robust",
        "--set",
        "world.profile=realistic",
        "--set",
        "localization.kind=gps",
        duration=95.0,
    )
    with LogReader(log) as r:
        names = [rec.name for _t, _n, rec in r.iter_messages(["/events"])]
    assert "collision" not in names
    assert names.count("target_chosen") > 20  # it explored, it did not stand still
