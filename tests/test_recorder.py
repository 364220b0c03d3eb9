"""The recorder: real closed-loop sessions in pybullet written to real MCAP files."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_golden, foxglove_check_tool, message_digest, record, run_json
from PIL import Image

from youbot_logs.cli import main
from youbot_logs.log import live
from youbot_logs.log.reader import LogReader
from youbot_logs.log.topics import TOPICS

ROOT = Path(__file__).resolve().parents[1]
FOXGLOVE_CHECK = foxglove_check_tool()


def test_log_has_every_topic_metadata_and_attachments(house_log: Path) -> None:
    with LogReader(house_log) as r:
        s = r.summary
        assert s.indexed and not s.damaged
        present = {t for t, info in s.topics.items() if info.count}
        # the estimate's covariance comes with localization.kind ekf or scan_match only; the
        # ideal world's odometry and fix are its /ground_truth/pose
        optional = {"/pose/covariance", "/odom", "/gps"}
        assert set(TOPICS) - optional <= present, set(TOPICS) - present
        meta = r.metadata()
        assert meta["youbot_logs"]["scene"] == "house"
        assert meta["youbot_logs"]["strategy"] == "seed"
        assert meta["youbot_logs"]["seed"] == "0"
        assert meta["config"]["mapping.p_free"] == "0.3"
        att = r.attachments()
        assert {"config.toml", "scene.json"} <= set(att)
        scans = s.topics["/scan"]
        assert scans.rate_hz is not None and abs(scans.rate_hz - 10.0) < 0.01
        poses = s.topics["/pose"]
        assert poses.rate_hz is not None and abs(poses.rate_hz - 20.0) < 0.01


def test_session_end_and_events(house_log: Path) -> None:
    with LogReader(house_log) as r:
        events = [(t, m.name, m.details()) for _, t, m in r.iter_messages(["/events"])]
    kinds = {k for _, k, _ in events}
    assert {"target_chosen", "plan_ok", "waypoint_reached", "session_end"} <= kinds
    end = events[-1]
    assert end[1] == "session_end"
    assert end[2]["reason"] == "duration" and end[2]["collisions"] == 0
    for _, kind, d in events:
        if kind in ("plan_ok", "plan_failed"):
            assert {"start", "goal", "seed", "counter", "scans", "waypoints"} <= set(d)


def test_same_seed_same_bytes(tmp_path: Path) -> None:
    a = record(tmp_path / "a.mcap", duration=10.0)
    b = record(tmp_path / "b.mcap", duration=10.0)
    assert message_digest(a) == message_digest(b)
    c = record(tmp_path / "c.mcap", duration=10.0, seed=1)
    assert message_digest(c) != message_digest(a)


def test_golden_hash(tmp_path: Path) -> None:
    """Guards the whole stack's determinism (sim, mapping, planning, control, codec) against
    the reference session recorded once (tests/data, digests in tests/golden); a deliberate
    change must re-record it (tests/golden/make_golden.py). tests/test_portable.py runs the
    same under other CPU variants."""
    assert_golden(record(tmp_path / "g.mcap", duration=10.0))


def test_refuses_to_overwrite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "x.mcap"
    out.write_bytes(b"keep me")
    rc = main(["record", "-o", str(out), "--duration", "1", "--quiet"])
    assert rc == 1
    assert "already exists" in capsys.readouterr().err
    assert out.read_bytes() == b"keep me"


def test_record_session_refuses_to_overwrite_unless_forced(tmp_path: Path) -> None:
    """From Python as on the command line: an existing file stays unless ``force=True``."""
    from youbot_logs.errors import OutputError
    from youbot_logs.recorder import record_session

    out = tmp_path / "x.mcap"
    out.write_bytes(b"keep me")
    with pytest.raises(OutputError, match="already exists"):
        record_session(out, duration=0.5)
    assert out.read_bytes() == b"keep me"
    with pytest.raises(OutputError, match="does not exist"):
        record_session(tmp_path / "no" / "x.mcap", duration=0.5)
    summary = record_session(out, duration=0.5, force=True)
    assert summary.sim_time == 0.5
    with LogReader(out) as reader:
        assert reader.summary.damaged is False


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--set", "mapping.pfree=0.2"], "did you mean mapping.p_free?"),
        (["--scene", "castle"], "castle"),
        (["--start", "1,2"], "X,Y,YAW"),
        (["--start", "nan,0,0"], "finite"),
        (["--start", "100,100,0"], "lies outside scene 'house'"),
        (["--start=-3,-6,0"], "collides"),
        (["--until-coverage", "1.5"], "--until-coverage"),
        (["--duration", "-3"], "--duration"),
    ],
)
def test_bad_options_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], needle: str
) -> None:
    rc = main(["record", "-o", str(tmp_path / "y.mcap"), "--quiet", *argv])
    err = capsys.readouterr().err
    assert rc == 1
    assert needle in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_json_summary_and_until_coverage(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cov.mcap"
    rc, s = run_json(
        ["record", "-o", str(out), "--duration", "120", "--until-coverage", "0.2", "--json"],
        capsys,
    )
    assert rc == 0
    assert s["reason"] == "coverage"
    assert s["coverage"] >= 0.2
    assert s["sim_time"] < 120
    assert s["file_size"] == out.stat().st_size


def test_random_scene_session(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, s = run_json(
        [
            "record",
            "-o",
            str(tmp_path / "r.mcap"),
            "--scene",
            "random:3",
            "--duration",
            "15",
            "--json",
        ],
        capsys,
    )
    assert rc == 0 and s["collisions"] == 0 and s["scans"] > 100


@pytest.mark.parametrize("reachable_only", [True, False])
def test_seed_targets_behind_a_wall(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], reachable_only: bool
) -> None:
    """random:7 starts beside a wall whose far side is the only known-free ground 3-4 m ahead:
    the seed's rule draws it again and again; explore.reachable_only draws where a path goes."""
    argv = ["record", "-o", str(tmp_path / "w.mcap"), "--scene", "random:7", "--duration", "10"]
    argv += ["--set", f"explore.reachable_only={str(reachable_only).lower()}", "--json"]
    rc, s = run_json(argv, capsys)
    assert rc == 0 and s["collisions"] == 0
    if reachable_only:
        assert s["reason"] == "duration" and s["plans_ok"] > 0 and s["distance"] > 3.0
    else:
        assert s["reason"] == "no_reachable_target" and s["plans_ok"] == 0
        assert s["plans_failed"] == 25 and s["distance"] == 0.0


def test_floor_plan_session(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    img = np.full((60, 80), 254, dtype=np.uint8)  # 6 m x 8 m at 0.1 m/pixel
    img[:2, :] = img[-2:, :] = 0
    img[:, :2] = img[:, -2:] = 0
    img[:40, 39:41] = 0  # a wall with a 2 m gap
    Image.fromarray(img).save(tmp_path / "plan.pgm")
    (tmp_path / "plan.yaml").write_text(
        "image: plan.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\nstart: [2.0, 3.0, 0.0]\n"
    )
    rc, s = run_json(
        [
            "record",
            "-o",
            str(tmp_path / "f.mcap"),
            "--scene",
            str(tmp_path / "plan.yaml"),
            "--duration",
            "15",
            "--json",
        ],
        capsys,
    )
    assert rc == 0 and s["collisions"] == 0 and s["distance"] > 0.5
    # Everything a replay needs is in the file: the floor plan itself is not looked up again.
    (tmp_path / "plan.yaml").unlink()
    (tmp_path / "plan.pgm").unlink()
    rc, r = run_json(["replay", str(tmp_path / "f.mcap"), "--json", "--fail-on-diff"], capsys)
    assert rc == 0
    assert r["cells_changed_max"] == 0 and r["plans_changed"] == 0 and r["maps_compared"] > 0
    assert 0 < r["coverage_logged"] == r["coverage_replayed"] <= 1


def _spawn_record(out: Path, duration: float) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "youbot_logs.cli",
            "record",
            "-o",
            str(out),
            "--duration",
            str(duration),
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=ROOT,
    )


def _wait_for_chunks(out: Path, size: int, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if out.exists() and out.stat().st_size > size:
            return
        time.sleep(0.1)
    raise AssertionError(f"{out} did not grow past {size} bytes")


def test_sigint_leaves_a_finished_file(tmp_path: Path) -> None:
    out = tmp_path / "int.mcap"
    proc = _spawn_record(out, 600.0)
    _wait_for_chunks(out, 400_000)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGINT, err  # 130 in a shell, which then stops its loop
    with LogReader(out) as r:
        assert r.summary.indexed and not r.damaged
        events = [m for _, _, m in r.iter_messages(["/events"])]
    assert events[-1].name == "session_end"
    assert events[-1].details()["reason"] == "interrupted"


def test_sigkill_then_recover(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "kill.mcap"
    proc = _spawn_record(out, 600.0)
    _wait_for_chunks(out, 600_000)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    # Its writer process writes what it was sent, then lets go of the file (until then the
    # file is being written, not damaged: youbot_logs.log.live)
    deadline = time.monotonic() + 30
    while live.being_written(out) and time.monotonic() < deadline:
        time.sleep(0.05)
    with LogReader(out) as r:
        assert r.damaged and not r.summary.being_written
    fixed = tmp_path / "fixed.mcap"
    rc, report = run_json(["recover", str(out), "-o", str(fixed), "--json"], capsys)
    assert rc == 3 and report["lost"]  # the open chunk of a killed writer is lost
    assert report["messages_kept"] > 1000
    with LogReader(fixed) as r:
        assert r.summary.indexed and not r.damaged
        kept = r.summary.end_ns
    assert kept is not None and kept > 0
    if shutil.which("node") is None or not FOXGLOVE_CHECK.exists():
        pytest.skip("node or foxglove-check not available")
    check = subprocess.run([str(FOXGLOVE_CHECK), str(fixed)], capture_output=True, text=True)
    if check.returncode == 2:
        pytest.skip(f"foxglove-check could not install its libraries: {check.stderr.strip()}")
    assert check.returncode == 0, check.stdout[-2000:]
    assert not json.loads(check.stdout)["errors"]


def test_foxglove_check_on_a_recording(house_log: Path) -> None:
    if shutil.which("node") is None or not FOXGLOVE_CHECK.exists():
        pytest.skip("node or foxglove-check not available")
    check = subprocess.run([str(FOXGLOVE_CHECK), str(house_log)], capture_output=True, text=True)
    if check.returncode == 2:
        pytest.skip(f"foxglove-check could not install its libraries: {check.stderr.strip()}")
    assert check.returncode == 0, check.stdout[-2000:]
    report = json.loads(check.stdout)
    assert not report["errors"]
