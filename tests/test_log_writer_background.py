"""LogWriter(background=True): a writer process encodes and writes; the same calls give the same
bytes as in process, its errors come back to the caller, a killed caller leaves a file to
recover."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from youbot_logs.config import Config
from youbot_logs.errors import InputError, LogError
from youbot_logs.log import LogReader, LogWriter
from youbot_logs.log.messages import Header, LaserScan, PoseStamped, String
from youbot_logs.log.recover import recover
from youbot_logs.log.sample import sample_messages

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="no os.fork here")


def _write_all(path: Path, background: bool, deferred: bool) -> int:
    cfg = Config()
    with LogWriter(path, chunk_max_s=0.5, background=background) as w:
        assert w.background == background
        w.add_metadata("youbot_logs", {"scene": "sample", "seed": "7"})
        w.add_attachment("config.toml", "application/toml", cfg.to_toml().encode(), 0)
        w.write_encoded("/extra", "std_msgs/msg/String", "ros2msg", b"string data", "cdr", b"", 0)
        for k, (topic, t, rec) in enumerate(sample_messages(6.0, seed=7)):
            if deferred and topic == "/pose" and isinstance(rec, PoseStamped):
                p = rec.pose
                w.write_deferred(
                    topic,
                    t,
                    PoseStamped.planar,
                    rec.header.stamp.to_ns(),
                    rec.header.frame_id,
                    p.position.x,
                    p.position.y,
                    p.orientation.yaw(),
                )
            else:
                w.write(topic, t, rec)
            if k == 40:
                w.flush()
        n = w.messages_written
    assert w.closed
    return n


@pytest.mark.parametrize("deferred", [False, True])
def test_background_gives_the_same_bytes(tmp_path: Path, deferred: bool) -> None:
    a, b = tmp_path / "fg.mcap", tmp_path / "bg.mcap"
    na = _write_all(a, background=False, deferred=deferred)
    nb = _write_all(b, background=True, deferred=deferred)
    assert na == nb > 100
    assert a.read_bytes() == b.read_bytes()
    with LogReader(b) as r:
        assert r.indexed and not r.damaged


def test_a_mutated_array_after_write_is_logged_as_it_was(tmp_path: Path) -> None:
    """``write`` hands the record over at once: changing its array later changes nothing."""
    path = tmp_path / "m.mcap"
    ranges = np.ones(11, dtype=np.float32)
    with LogWriter(path, background=True) as w:
        scan = LaserScan(Header.at(0, "laser"), -1.0, 1.0, 0.2, 0.0, 0.1, 0.0, 5.0, ranges)
        w.write("/scan", 0, scan)
        ranges[:] = 2.0  # the record holds a view of it
    with LogReader(path) as r:
        (_, _, got), *_ = list(r.iter_messages(["/scan"]))
    assert np.all(np.asarray(got.ranges) == 1.0)


def test_checks_stay_at_the_call(tmp_path: Path) -> None:
    with LogWriter(tmp_path / "e.mcap", background=True) as w:
        with pytest.raises(LogError, match="did you mean /scan"):
            w.write_deferred("/scna", 0, String, "x")
        with pytest.raises(LogError, match="log time"):
            w.write_deferred("/events", -1, String, "x")
        with pytest.raises(LogError, match="LaserScan"):
            w.write("/scan", 0, PoseStamped())
        with pytest.raises(LogError, match="str"):
            w.add_metadata("bad", {"seed": 3})  # type: ignore[dict-item]
    with pytest.raises(LogError, match="closed"):
        w.write_deferred("/pose", 0, PoseStamped.planar, 0, "world", 0.0, 0.0, 0.0)


def _bad_record(x: float) -> PoseStamped:
    raise InputError(f"cannot make a pose of {x}")


def test_an_error_of_the_writer_process_comes_back(tmp_path: Path) -> None:
    path = tmp_path / "err.mcap"
    w = LogWriter(path, background=True)
    w.write("/pose", 0, PoseStamped.planar(0, "world", 1.0, 2.0, 0.0))
    w.write_deferred("/pose", 1, _bad_record, 3.0)
    with pytest.raises(InputError, match=r"cannot make a pose of 3\.0"):
        for k in range(2, 20_000):  # the error shows at a later call, or at close
            w.write("/pose", k, PoseStamped.planar(k, "world", 1.0, 2.0, 0.0))
        w.close()
    w.close()
    with LogReader(path) as r:  # what came before the error is finished and readable
        assert r.indexed and not r.damaged
        assert r.summary.message_count == 1


_CALLER = """
import sys, time
from youbot_logs.log import LogWriter
from youbot_logs.log.messages import PoseStamped
w = LogWriter(sys.argv[1], chunk_max_s=0.5, background=True)
for k in range(10**7):
    t = k * 50_000_000
    w.write_deferred("/pose", t, PoseStamped.planar, t, "world", 0.0, 0.0, 0.0)
    if k == 400:
        open(sys.argv[2], "w").close()
    time.sleep(0.0005)
"""


def test_a_killed_caller_leaves_a_file_to_recover(tmp_path: Path) -> None:
    path, ready = tmp_path / "killed.mcap", tmp_path / "ready"
    proc = subprocess.Popen([sys.executable, "-c", _CALLER, str(path), str(ready)])
    try:
        deadline = time.monotonic() + 30
        while not ready.exists():
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.02)
        time.sleep(0.3)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    # the writer process sees the pipe end and stops without finishing the file
    deadline = time.monotonic() + 10
    size = -1
    while path.stat().st_size != size:
        size = path.stat().st_size
        time.sleep(0.3)
        assert time.monotonic() < deadline
    with LogReader(path) as r:
        assert r.damaged
    rep = recover(path, tmp_path / "fixed.mcap")
    assert rep.messages_kept >= 300


def test_an_exception_inside_with_still_finishes_the_file(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    with pytest.raises(KeyboardInterrupt), LogWriter(path, background=True) as w:
        for k in range(500):
            t = k * 50_000_000
            w.write_deferred("/pose", t, PoseStamped.planar, t, "world", 0.0, 0.0, 0.0)
        raise KeyboardInterrupt
    with LogReader(path) as r:
        assert r.indexed and not r.damaged and r.summary.message_count == 500
