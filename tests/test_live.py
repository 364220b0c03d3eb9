"""Watching a recording live (issue 30): ``record --connect/--serve``, ``--realtime``,
``--foxglove``, and a log followed while a real recorder process writes it.

Everything is real: a headless Rerun sink (``rerun --serve-grpc --save``) that a real
``youbot-logs record`` process streams to, read back from its ``.rrd``; a WebSocket client
speaking the Foxglove protocol to ``record --foxglove``; ``info``/``view --follow`` on a file
that another process is writing. Ports are free ones found here (never 9876 or 8765), and every
process a test starts is ended in a ``finally``.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import pytest

from youbot_logs.log import cdr, live
from youbot_logs.log.follow import Follower
from youbot_logs.log.messages import LaserScan, OccupancyGrid
from youbot_logs.log.reader import LogReader
from youbot_logs.log.writer import LogWriter
from youbot_logs.recorder.observe import Throttle

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "youbot_logs.cli"]
TIMEOUT_S = 120.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _answers(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.3)
        return s.connect_ex(("127.0.0.1", port)) == 0


def _stop(proc: subprocess.Popen[bytes] | subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _kill_group(proc: subprocess.Popen[bytes], sig: int = signal.SIGKILL) -> None:
    """``sig`` to the sink's process group: the ``rerun`` on PATH may be a launcher whose child
    is the server."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, sig)
    proc.wait()


def _rerun() -> str:
    local = Path(sys.executable).parent / "rerun"
    return str(local) if local.exists() else "rerun"


def _sink(port: int, rrd: Path) -> subprocess.Popen[bytes]:
    """A headless Rerun sink: a gRPC proxy on ``port`` that saves what it receives."""
    proc = subprocess.Popen(
        [_rerun(), "--serve-grpc", "--port", str(port), "--bind", "127.0.0.1", "--save", str(rrd)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 30
    while not _answers(port):
        if proc.poll() is not None or time.monotonic() > deadline:
            _kill_group(proc)
            pytest.skip("the headless Rerun sink did not start")
        time.sleep(0.1)
    return proc


def _record(out: Path, *extra: str, duration: float = 20.0) -> subprocess.CompletedProcess[str]:
    argv = [*CLI, "record", "-o", str(out), "--duration", str(duration), "--force", "--quiet"]
    return subprocess.run(
        [*argv, *extra], cwd=ROOT, capture_output=True, text=True, timeout=TIMEOUT_S
    )


def _entities(rrd: Path) -> Counter[str]:
    """Rows per entity path of an ``.rrd`` (a sink's file has no footer: stream it)."""
    import warnings

    import rerun as rr

    rows: Counter[str] = Counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "RRD file has no footer/manifest": a stream's file
        for chunk in rr.chunk.RrdReader(rrd).stream():
            if not chunk.is_static:
                rows[str(chunk.entity_path).lstrip("/")] += chunk.num_rows
    return rows


@pytest.fixture(scope="module")
def plain_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 20 s recording without any live output (the reference for byte identity)."""
    out = tmp_path_factory.mktemp("live") / "plain.mcap"
    done = _record(out)
    assert done.returncode == 0, done.stderr
    return out


# ------------------------------------------------------------------------- the Rerun stream


def test_connect_streams_the_view_and_leaves_the_log_byte_identical(
    tmp_path: Path, plain_log: Path
) -> None:
    port = _free_port()
    rrd = tmp_path / "live.rrd"
    sink = _sink(port, rrd)
    try:
        out = tmp_path / "live.mcap"
        done = _record(out, "--connect", f"rerun+http://127.0.0.1:{port}/proxy")
        assert done.returncode == 0, done.stderr
        assert "streaming live to" in done.stderr
        assert "warn" not in done.stderr.lower() and "went away" not in done.stderr
    finally:
        time.sleep(0.5)  # the last rows on their way to the file
        _kill_group(sink, signal.SIGTERM)
    assert out.read_bytes() == plain_log.read_bytes()
    rows = _entities(rrd)
    for entity in ("world/logged/map", "world/scan", "world/robot", "world/logged/plan"):
        assert rows[entity] > 0, rows
    assert rows["metrics/coverage"] > 0 and rows["metrics/distance"] > 0
    assert rows["events"] > 0 and rows["world/goal"] > 0
    # Rate-limited: far fewer scans than the 201 logged, but some every few seconds
    assert 3 <= rows["world/scan"] <= 201


def test_connect_to_nothing_warns_and_records(tmp_path: Path, plain_log: Path) -> None:
    port = _free_port()  # nothing listens there
    out = tmp_path / "alone.mcap"
    done = _record(out, "--connect", f"rerun+http://127.0.0.1:{port}/proxy")
    assert done.returncode == 0, done.stderr
    lines = [ln for ln in done.stderr.splitlines() if "--connect" in ln]
    assert len(lines) == 1 and "nothing answers" in lines[0], done.stderr
    assert out.read_bytes() == plain_log.read_bytes()


def test_a_viewer_killed_mid_session_never_stops_the_recording(tmp_path: Path) -> None:
    port = _free_port()
    rrd = tmp_path / "killed.rrd"
    sink = _sink(port, rrd)
    out = tmp_path / "killed.mcap"
    argv = [*CLI, "record", "-o", str(out), "--duration", "20", "--realtime", "4", "--force"]
    proc = subprocess.Popen(
        [*argv, "--quiet", "--connect", f"rerun+http://127.0.0.1:{port}/proxy"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while not out.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(1.5)  # streaming
        _kill_group(sink)  # the viewer dies
        _, stderr = proc.communicate(timeout=TIMEOUT_S)
    finally:
        _kill_group(sink)
        _stop(proc)
    assert proc.returncode == 0, stderr
    gone = [ln for ln in stderr.splitlines() if "went away" in ln]
    assert len(gone) == 1, stderr
    assert not any(w in stderr for w in ("Traceback", "ERROR", "WARN "))
    reader = LogReader(out)
    assert not reader.damaged
    assert reader.summary.end_ns == 20 * 10**9  # the whole session


def test_serve_on_a_port_in_use_is_one_line(tmp_path: Path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = int(taken.getsockname()[1])
        done = _record(tmp_path / "x.mcap", "--serve", "--port", str(port))
        fox = _record(tmp_path / "y.mcap", "--foxglove", str(port))
    for d in (done, fox):
        assert d.returncode == 1
        lines = d.stderr.strip().splitlines()
        assert len(lines) == 1 and "in use" in lines[0], d.stderr
    assert not (tmp_path / "x.mcap").exists() and not (tmp_path / "y.mcap").exists()


# ------------------------------------------------------------------------- pacing


def test_realtime_paces_sim_time_to_wall_time(tmp_path: Path) -> None:
    """Sim time against wall time at every progress instant of a session at 2x: the slope
    within 5 % (what the start-up and the file's finish cost is not pacing)."""
    from youbot_logs.recorder.record import prepare_session, resolve_config, warm_up

    seen: list[tuple[float, float]] = []
    cfg = resolve_config()
    session = prepare_session(
        tmp_path / "paced.mcap",
        cfg,
        duration=20.0,
        progress=lambda p: seen.append((p.sim_time, time.monotonic())),
    )
    session.realtime = 2.0
    warm_up(cfg)  # as `record` does: no kernel compiles in the loop
    session.run()
    # from the second instant on: the pacer keeps to its schedule from step 0, and catches up
    # after a slow first step (a busy machine) rather than falling behind for good
    (s0, w0), (s1, w1) = seen[1], seen[-1]
    assert s1 - s0 >= 14.0
    expected = (s1 - s0) / 2.0
    assert abs((w1 - w0) - expected) <= 0.05 * expected, (w1 - w0, expected)


def test_realtime_rejects_a_bad_factor(tmp_path: Path) -> None:
    done = _record(tmp_path / "z.mcap", "--realtime", "0")
    assert done.returncode == 2 and "positive factor" in done.stderr


def test_throttle_limits_by_wall_and_keeps_a_sim_floor() -> None:
    now = [0.0]
    th = Throttle({"/scan": 10.0}, {"/scan": 1.0}, clock=lambda: now[0])
    sent = []
    for k in range(400):  # 40 s of scans at 10 Hz, arriving at 100 per wall second
        now[0] = k * 0.01
        if th.due("/scan", k * 100_000_000):
            sent.append(k)
    # at most 10 per wall second (4 s: 40) and at least one per sim second (40)
    assert 40 <= len(sent) <= 41
    assert th.due("/events", 0) and not th.limited("/events")


# ------------------------------------------------------------------------- being written


def test_a_log_being_written_is_not_damaged(tmp_path: Path) -> None:
    path = tmp_path / "open.mcap"
    writer = LogWriter(path, chunk_max_s=0.5)
    try:
        from youbot_logs.log import messages as msg

        for k in range(30):
            t = k * 100_000_000
            writer.write("/pose", t, msg.PoseStamped.planar(t, "world", 0.1 * k, 0.0, 0.0))
        assert live.being_written(path)
        reader = LogReader(path)
        s = reader.summary
        assert s.being_written and not s.damaged and s.damage is None
        assert s.topics["/pose"].count > 0
    finally:
        writer.close()
    assert not live.being_written(path)
    assert not LogReader(path).summary.being_written


def test_a_killed_writer_leaves_an_unfinished_file_not_one_being_written(
    tmp_path: Path,
) -> None:
    path = tmp_path / "killed.mcap"
    pid = os.fork()
    if pid == 0:  # the writer: writes some chunks and dies without finishing
        try:
            from youbot_logs.log import messages as msg

            w = LogWriter(path, chunk_max_s=0.5)
            for k in range(30):
                t = k * 100_000_000
                w.write("/pose", t, msg.PoseStamped.planar(t, "world", 0.1 * k, 0.0, 0.0))
        finally:
            os._exit(0)
    os.waitpid(pid, 0)
    assert not live.being_written(path)
    s = LogReader(path).summary
    assert s.damaged and not s.being_written


def _wait_for_chunks(path: Path, proc: subprocess.Popen[str]) -> None:
    """Until the recorder has flushed a few chunks (and is still at it)."""
    deadline = time.monotonic() + TIMEOUT_S
    while time.monotonic() < deadline:
        if path.exists() and path.stat().st_size > 60_000:
            return
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.1)
    raise AssertionError("the recorder wrote nothing")


@pytest.fixture
def recorder(tmp_path: Path) -> Iterator[tuple[Path, subprocess.Popen[str]]]:
    """A real recorder process writing a 60 s session at 2x real time (30 s)."""
    out = tmp_path / "growing.mcap"
    argv = [*CLI, "record", "-o", str(out), "--duration", "60", "--realtime", "2", "--quiet"]
    proc = subprocess.Popen(
        argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        yield out, proc
    finally:
        _stop(proc)


def test_commands_on_a_recording_in_progress_say_being_written(
    recorder: tuple[Path, subprocess.Popen[str]], tmp_path: Path
) -> None:
    out, proc = recorder
    _wait_for_chunks(out, proc)
    runs = {
        "info": [*CLI, "info", str(out)],
        "info --json": [*CLI, "info", str(out), "--json"],
        "export": [*CLI, "export", str(out), "-o", str(tmp_path / "tables")],
        "view": [*CLI, "view", str(out), "--rrd", str(tmp_path / "now.rrd")],
    }
    started = {
        k: subprocess.Popen(v, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for k, v in runs.items()
    }
    done = {}
    for k, p in started.items():
        stdout, stderr = p.communicate(timeout=TIMEOUT_S)
        done[k] = subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr)
    assert proc.poll() is None, "the recorder finished before the commands were done"
    for name, d in done.items():
        assert d.returncode == 0, (name, d.stderr)
        assert "DAMAGED" not in d.stdout + d.stderr and "damaged" not in d.stderr, (name, d)
        assert "recover" not in d.stdout + d.stderr, name
    info = json.loads(done["info --json"].stdout)
    assert info["being_written"] and not info["damaged"]
    text = done["info"].stdout + done["info"].stderr
    lines = [ln for ln in text.splitlines() if "being written (last chunk at" in ln]
    assert len(lines) == 1, text
    for name in ("export", "view"):
        assert "being written (last chunk at" in done[name].stderr, name
    # and another recorder may not replace it, even with --force
    again = _record(out, duration=1.0)
    assert again.returncode == 1 and "another recorder is writing it" in again.stderr
    proc.wait(timeout=TIMEOUT_S)
    assert proc.returncode == 0


def test_view_follow_draws_the_growing_log_and_ends_with_the_recorder(
    recorder: tuple[Path, subprocess.Popen[str]], tmp_path: Path
) -> None:
    out, proc = recorder
    _wait_for_chunks(out, proc)
    rrd = tmp_path / "followed.rrd"
    follow = subprocess.run(
        [*CLI, "view", str(out), "--follow", "--rrd", str(rrd)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert follow.returncode == 0, follow.stderr
    assert proc.wait(timeout=TIMEOUT_S) == 0
    assert "being written; following it" in follow.stderr
    # It ended with the recorder, and drew everything: the whole file's view
    whole = tmp_path / "whole.rrd"
    done = subprocess.run(
        [*CLI, "view", str(out), "--rrd", str(whole)], cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    sent = int(follow.stderr.split("wrote ")[1].split(" messages")[0].split()[-1].replace(",", ""))
    total = int(done.stdout.split("(")[1].split(", ")[1].split(" messages")[0].replace(",", ""))
    assert sent == total
    assert _entities(rrd)["world/logged/map"] == _entities(whole)["world/logged/map"]


def test_follower_reads_a_finished_file_to_its_end(plain_log: Path) -> None:
    f = Follower(plain_log)
    got = list(f.messages(["/map", "/scan"]))
    assert f.finished and not f.unfinished
    counts = Counter(t for t, _, _ in got)
    s = LogReader(plain_log).summary
    assert counts["/scan"] == s.topics["/scan"].count
    assert counts["/map"] == s.topics["/map"].count


# ------------------------------------------------------------------------- Foxglove


def _foxglove_client(port: int, topics: tuple[str, ...], seconds: float) -> dict[str, list[bytes]]:
    """Subscribe to ``topics`` over the Foxglove WebSocket protocol and collect payloads."""
    websockets = pytest.importorskip("websockets")

    async def run() -> dict[str, list[bytes]]:
        got: dict[str, list[bytes]] = {t: [] for t in topics}
        subs: dict[int, str] = {}
        deadline = time.monotonic() + TIMEOUT_S
        while True:
            try:
                ws = await websockets.connect(
                    f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]
                )
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                await asyncio.sleep(0.1)
        async with ws:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                try:
                    m = await asyncio.wait_for(ws.recv(), timeout=max(0.1, end - time.monotonic()))
                except TimeoutError:
                    break
                except websockets.ConnectionClosed:
                    break
                if isinstance(m, str):
                    d = json.loads(m)
                    if d["op"] == "advertise":
                        req = []
                        for ch in d["channels"]:
                            if ch["topic"] in topics:
                                assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg"
                                sid = len(subs) + 1
                                subs[sid] = ch["topic"]
                                req.append({"id": sid, "channelId": ch["id"]})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": req}))
                elif m[0] == 1:
                    sid, _ = struct.unpack_from("<IQ", m, 1)
                    got[subs[sid]].append(bytes(m[13:]))
        return got

    return asyncio.run(run())


def test_foxglove_serves_scans_and_maps_that_decode(tmp_path: Path) -> None:
    pytest.importorskip("foxglove")
    port = _free_port()
    out = tmp_path / "fox.mcap"
    argv = [*CLI, "record", "-o", str(out), "--duration", "30", "--quiet", "--force"]
    proc = subprocess.Popen(
        [*argv, "--foxglove", str(port)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        got = _foxglove_client(port, ("/scan", "/map"), seconds=TIMEOUT_S)
        proc.wait(timeout=TIMEOUT_S)
    finally:
        _stop(proc)
    assert proc.returncode == 0
    scans = [cdr.decode("sensor_msgs/msg/LaserScan", b) for b in got["/scan"]]
    maps = [cdr.decode("nav_msgs/msg/OccupancyGrid", b) for b in got["/map"]]
    assert all(isinstance(s, LaserScan) and s.ranges.size == 684 for s in scans)
    assert maps and all(isinstance(g, OccupancyGrid) for g in maps)
    stamps = sorted(s.header.stamp.to_ns() for s in scans)
    span_s = (stamps[-1] - stamps[0]) / 1e9
    assert span_s > 10 and len(scans) >= span_s, (len(scans), span_s)


def test_foxglove_without_the_extra_names_it(tmp_path: Path) -> None:
    shadow = tmp_path / "shadow" / "foxglove"
    shadow.mkdir(parents=True)
    (shadow / "__init__.py").write_text("raise ImportError('not installed here')\n")
    env = dict(
        os.environ, PYTHONPATH=f"{shadow.parent}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"
    )
    done = subprocess.run(
        [*CLI, "record", "-o", str(tmp_path / "f.mcap"), "--duration", "1", "--foxglove"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
    )
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "youbot-logs[foxglove]" in lines[0], done.stderr


def test_the_recorder_core_loads_no_viewer() -> None:
    code = (
        "import sys, youbot_logs, youbot_logs.recorder.session, youbot_logs.recorder.observe;"
        "bad = ('rerun', 'pybullet', 'argparse', 'rich', 'foxglove');"
        "print(','.join(m for m in bad if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == ""


def test_sigint_still_exits_130_with_a_live_stream(tmp_path: Path) -> None:
    port = _free_port()
    sink = _sink(port, tmp_path / "int.rrd")
    out = tmp_path / "int.mcap"
    argv = [*CLI, "record", "-o", str(out), "--duration", "60", "--realtime", "2", "--quiet"]
    proc = subprocess.Popen(
        [*argv, "--connect", f"rerun+http://127.0.0.1:{port}/proxy"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while not out.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=TIMEOUT_S)
    finally:
        _stop(proc)
        _kill_group(sink)
    # 130 in a shell: the console script ends itself by SIGINT (youbot_logs.cli.main.run)
    assert proc.returncode in (130, -signal.SIGINT)
    assert not LogReader(out).damaged
