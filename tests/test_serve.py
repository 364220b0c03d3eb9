"""``--serve``: Rerun's web viewer on 127.0.0.1 (no browser here: the HTTP server must answer,
within a bounded time, and stop on Ctrl-C)."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from youbot_logs.replay.display import rerun_out as ro
from youbot_logs.replay.display import viewer

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 60.0


def _free_pair() -> int:
    """A port N with N + 1 free too (never Rerun's 9876, where another viewer may listen)."""
    for _ in range(50):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = int(s.getsockname()[1])
        if port < 65000 and viewer.port_free(port) and viewer.port_free(port + 1):
            return port
    pytest.skip("no two free neighbouring ports")


def _wait_for_line(proc: subprocess.Popen[str], needle: str) -> str:
    assert proc.stderr is not None
    deadline = time.monotonic() + TIMEOUT_S
    seen = []
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            if proc.poll() is not None:
                break
            continue
        seen.append(line)
        if needle in line:
            return line
    raise AssertionError(f"no {needle!r} within {TIMEOUT_S:.0f} s; stderr: {''.join(seen)}")


def test_replay_serve_answers_on_loopback_and_stops_on_ctrl_c(house_log: Path) -> None:
    port = _free_pair()
    argv = [sys.executable, "-m", "youbot_logs.cli", "replay", str(house_log)]
    argv += ["--serve", "--port", str(port), "--quiet"]
    proc = subprocess.Popen(
        argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        first = _wait_for_line(proc, "Rerun web viewer: ")
        url = first.split("Rerun web viewer: ", 1)[1].strip()
        assert url.startswith(
            f"http://127.0.0.1:{port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{port + 1}"
        )
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
            assert r.status == 200
            assert b"<html" in r.read(4096).lower()
        _wait_for_line(proc, "Ctrl-C to stop")  # the replay is done, the viewer stays up
        # Bound to the loopback address only.
        out = subprocess.run(["ss", "-ltn"], capture_output=True, text=True, check=False)
        if out.returncode == 0:
            listening = [ln for ln in out.stdout.splitlines() if f":{port} " in ln]
            assert listening and all("127.0.0.1" in ln for ln in listening)
        proc.send_signal(signal.SIGINT)
        # an interruption like every command's: the process ends by SIGINT (130 in a shell)
        assert proc.wait(timeout=TIMEOUT_S) == -signal.SIGINT
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not viewer.port_answers(port) and not viewer.port_answers(port + 1)  # it went with it


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_serve_stops_its_server_on_sigterm(house_log: Path, sig: int) -> None:
    port = _free_pair()
    argv = [sys.executable, "-m", "youbot_logs.cli", "view", str(house_log)]
    argv += ["--serve", "--port", str(port)]
    proc = subprocess.Popen(
        argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        _wait_for_line(proc, "Ctrl-C to stop")
        assert viewer.port_answers(port)
        proc.send_signal(sig)
        assert proc.wait(timeout=TIMEOUT_S) == -sig  # 128 + sig in a shell (143, 129)
        assert proc.stderr is not None
        assert f"stopped by {signal.Signals(sig).name}" in proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    deadline = time.monotonic() + 10
    while viewer.port_answers(port) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not viewer.port_answers(port) and not viewer.port_answers(port + 1)


def test_serve_refuses_a_taken_port() -> None:
    port = _free_pair()
    with socket.socket() as s:
        s.bind(("127.0.0.1", port + 1))
        s.listen()
        with pytest.raises(ro.ViewerUnavailable, match=f"port {port + 1} .* in use"):
            ro.WebViewer(port).start()
