"""An imperfect world: world profiles, the truth and raw inputs in the log, localization in the
stack and in the replay.

Real recordings (pybullet DIRECT) under the realistic profile, kept short: one with
``scan_match`` (the EKF inside it too), one with the GPS pose. Their replays with the logged
configuration reproduce every pose, map and plan bit for bit, also in a process whose libm runs
without FMA; a branch resumes them exactly (the odometry's and the estimator's state are in the
checkpoints); a replay with ``scan_match`` on the GPS-pose log re-estimates and re-maps.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import record
from test_branch import DT_NS, assert_same_from

from youbot_logs.cli import main
from youbot_logs.log.reader import LogReader
from youbot_logs.log.topics import CHECKPOINT_TOPIC
from youbot_logs.log.writer import LogWriter
from youbot_logs.recorder import checkpoint
from youbot_logs.recorder.branch import branch_log
from youbot_logs.replay.run import replay_file
from youbot_logs.sim import noise

REALISTIC = ("--world", "realistic")


@pytest.fixture(scope="module")
def matched_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """12 s of the seed stack on the house, realistic profile, scan matching."""
    out = tmp_path_factory.mktemp("noise") / "matched.mcap"
    return record(out, *REALISTIC, "--set", "localization.kind=scan_match", duration=12.0)


@pytest.fixture(scope="module")
def gps_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """10 s of the seed stack on the house, realistic profile, the GPS pose (5 Hz fix)."""
    out = tmp_path_factory.mktemp("noise") / "gps.mcap"
    return record(out, *REALISTIC, duration=10.0, seed=1)


def _counts(path: Path) -> dict[str, int]:
    with LogReader(path) as r:
        return {t: i.count for t, i in r.summary.topics.items()}


def test_profiles_and_their_figures() -> None:
    real, x2 = noise.profile("realistic"), noise.profile("realistic_x2")
    assert noise.profile("ideal").ideal and noise.profile("ideal").odometry_exact
    assert x2.fix_xy_m == 2 * real.fix_xy_m and x2.odom_lat_per_m == 2 * real.odom_lat_per_m
    assert x2.range_noise == 2.0 and x2.fix_rate_hz == real.fix_rate_hz
    assert noise.fix_every(real, 0.05) == 4 and noise.fix_every(noise.profile("ideal"), 0.05) == 1
    rng = np.random.default_rng(3)
    r = np.full(20000, 2.0)
    lost = np.isinf(noise.dropouts(r, None, real, rng)).mean()
    assert 0.001 < lost < 0.004
    oblique = np.isinf(noise.dropouts(r, np.full(20000, 0.1), real, rng)).mean()
    assert 0.08 < oblique < 0.13
    bias = noise.odometry_bias(real, np.random.default_rng(0))
    a = noise.odometry_step((0.04, 0.0, 0.01), bias, real, np.random.default_rng(1))
    assert a == noise.odometry_step((0.04, 0.0, 0.01), bias, real, np.random.default_rng(1))
    assert a != (0.04, 0.0, 0.01)


def test_unknown_profile_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "x.mcap"
    rc = main(["record", "-o", str(out), "--duration", "1", "--world", "foggy", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "\n" not in err and "foggy" in err and "realistic" in err
    rc = main(
        ["record", "-o", str(out), "--duration", "1", *REALISTIC, "--set", "gps.noise_xy=0.1"]
    )
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "\n" not in err and "gps.noise_xy" in err


def test_truth_and_raw_inputs_are_logged(matched_log: Path, gps_log: Path) -> None:
    c = _counts(matched_log)
    steps = c["/pose"]
    assert c["/ground_truth/pose"] == c["/odom"] == c["/pose/covariance"] == steps
    assert c["/gps"] == (steps - 1) // 4 + 1  # 5 Hz at 20 Hz
    assert "/pose/covariance" not in _counts(gps_log)
    with LogReader(matched_log) as r:
        tree = [checkpoint.peek(rec) for _t, _n, rec in r.iter_messages([CHECKPOINT_TOPIC])]
        odom = [rec.pose.pose.xy_yaw() for _t, _n, rec in r.iter_messages(["/odom"])]
        truth = [rec.pose.xy_yaw() for _t, _n, rec in r.iter_messages(["/ground_truth/pose"])]
    assert tree and all("loc" in t for t in tree)
    drift = np.hypot(*(np.array(odom)[-1, :2] - np.array(truth)[-1, :2]))
    assert drift > 1e-3, "the realistic odometry drifts from the truth"


def test_noisy_logs_replay_exactly(matched_log: Path, gps_log: Path) -> None:
    for log, kind in ((matched_log, "scan_match"), (gps_log, "gps")):
        res = replay_file(log, background=False)
        s = res.summary
        ape = res.maps["ape_rmse_m_replayed"].to_numpy()
        assert np.array_equal(ape, res.maps["ape_rmse_m_logged"].to_numpy(), equal_nan=True)
        assert s.localization == kind
        assert s.poses_compared > 100 and s.poses_changed == 0
        assert s.cells_changed_max == 0 and s.plans_changed == 0 and not s.differs
        assert s.trajectory == "against /ground_truth/pose"
        assert s.ape_rmse_m_replayed == s.ape_rmse_m_logged > 0.0
        assert s.ape_max_m_logged >= s.ape_rmse_m_logged
        assert np.isfinite(s.ape_yaw_rmse_rad_logged) and np.isfinite(s.rpe_rmse_m_logged)


REPLAY_FMA = """
import json, sys
from youbot_logs.recorder.branch import branch_log
from youbot_logs.replay.run import replay_file
s = replay_file(sys.argv[1], background=False).summary
print(json.dumps([s.poses_changed, s.cells_changed_max, s.plans_changed, s.ape_rmse_m_logged]))
res = branch_log(sys.argv[1], "7.3", sys.argv[1] + ".fma.mcap")
print(res.at_step)
"""


def assert_exact_without_fma(log: Path) -> None:
    """The replay and a branch (at 7.3 s) of ``log`` in a process without FMA: no pose, cell or
    plan changed, and the branch is the parent."""
    env = dict(os.environ, GLIBC_TUNABLES="glibc.cpu.hwcaps=-FMA")
    proc = subprocess.run(
        [sys.executable, "-c", REPLAY_FMA, str(log)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    first, step = proc.stdout.split("\n")[:2]
    changed, cells, plans, ape = json.loads(first)
    assert (changed, cells, plans) == (0, 0, 0) and ape > 0
    child = Path(f"{log}.fma.mcap")
    assert_same_from(log, child, int(step) * DT_NS)
    child.unlink()


def assert_exact_and_branches(log: Path, kind: str, at: str, out: Path) -> Any:
    """``log`` replays with its own configuration (localization ``kind``) with no difference,
    and a branch at ``at`` written to ``out`` is the parent; the replay's summary."""
    s = replay_file(log, background=False).summary
    assert s.localization == kind and not s.differs
    assert s.poses_compared > 150 and s.poses_changed == 0
    assert s.ape_rmse_m_replayed == s.ape_rmse_m_logged
    res = branch_log(log, at, out)
    assert_same_from(log, out, res.at_step * DT_NS)
    return s


def test_noisy_log_without_fma(matched_log: Path) -> None:
    assert_exact_without_fma(matched_log)


def test_branch_of_a_noisy_log_is_the_parent(matched_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "b.mcap"
    res = branch_log(matched_log, "4.05", out)
    assert_same_from(matched_log, out, res.at_step * DT_NS)


def test_replay_with_scan_matching_re_estimates(gps_log: Path) -> None:
    s = replay_file(gps_log, ["localization.kind=scan_match"], background=False).summary
    assert s.localization == "scan_match"
    assert s.poses_changed > 100 and s.cells_changed_max > 0
    assert s.ape_rmse_m_replayed != s.ape_rmse_m_logged
    assert np.isfinite(s.ape_rmse_m_replayed) and np.isfinite(s.rpe_rmse_m_replayed)


def _without(src: Path, dst: Path, drop: tuple[str, ...]) -> Path:
    """``src`` copied to ``dst`` without the topics ``drop`` (an older or a foreign log)."""
    with LogReader(src) as r:
        meta, atts = r.records()
        defs = r.channel_definitions()
        with LogWriter(dst) as w:
            for name, values in meta:
                w.add_metadata(name, values)
            for a in atts:
                w.add_attachment(a.name, a.media_type, bytes(a.data), a.log_time, a.create_time)
            for m in r.iter_raw():
                if m.topic in drop:
                    continue
                ch, sc = defs[m.topic]
                assert sc is not None
                w.write_encoded(
                    m.topic,
                    m.schema_name,
                    sc.encoding,
                    sc.data,
                    m.message_encoding,
                    m.data,
                    m.log_time_ns,
                    m.publish_time_ns,
                    m.sequence,
                    dict(ch.metadata),
                )
    return dst


def test_logs_without_odometry_or_truth(
    gps_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    old = _without(gps_log, tmp_path / "old.mcap", ("/odom", "/gps", "/ground_truth/pose"))
    rc = main(["replay", str(old), "--set", "localization.kind=ekf", "--json"])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "\n" not in err and "/odom" in err
    out = tmp_path / "m.csv"
    rc = main(["replay", str(old), "--json", "--metrics", str(out)])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["trajectory"].startswith("unavailable") and d["ape_rmse_m_logged"] is None
    assert d["cells_changed_max"] == 0 and d["localization"] == "logged"
    blind = _without(gps_log, tmp_path / "blind.mcap", ("/ground_truth/pose",))
    s = replay_file(blind, ["localization.kind=ekf"], background=False).summary
    assert s.trajectory.startswith("unavailable") and s.poses_changed > 0
    assert np.isnan(s.ape_rmse_m_replayed)


def test_matcher_table_grows_as_a_rebuild_would() -> None:
    """Cells added scan by scan give the look-up table a rebuild from all of them gives."""
    from youbot_logs.config import Config
    from youbot_logs.frames import GridSpec
    from youbot_logs.localization import _kernels
    from youbot_logs.localization.localizer import Localizer

    cfg = Config().with_values({"localization.kind": "scan_match"})
    loc = Localizer(cfg.localization, GridSpec((0.0, 0.0), 20.0, 5), 0.02, 0.01)
    loc.step((0.0, 0.0, 0.0), (0.1, 0.2, 0.3))
    rng = np.random.default_rng(4)
    angles = np.linspace(-2.0, 2.0, 300)
    for _ in range(6):
        ranges = rng.uniform(0.3, 4.0, 300)
        ranges[rng.random(300) < 0.2] = np.inf
        pose = (rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-3, 3))
        loc.add_scan(pose, ranges, np.cos(angles), np.sin(angles))
    full = _kernels.stamp(np.ascontiguousarray(loc.hits), loc._kernel, loc.radius)
    assert loc.mapped and np.array_equal(full, loc._table)
    saved = loc.save()
    again = Localizer(cfg.localization, GridSpec((0.0, 0.0), 20.0, 5), 0.02, 0.01)
    again.load(saved)
    assert np.array_equal(again._table, loc._table) and again.pose == loc.pose


def test_a_cut_noisy_log_replays_up_to_its_damage(matched_log: Path, tmp_path: Path) -> None:
    from conftest import cut_log

    for fraction in (0.45, 0.9):
        cut = cut_log(matched_log, tmp_path / f"cut{fraction}.mcap", fraction)
        s = replay_file(cut, background=False).summary
        assert s.damaged and s.scans > 10
        assert s.poses_changed == 0 and s.cells_changed_max == 0 and s.plans_changed == 0
