"""Rerun viewers a recording can go to: a native viewer's executable and display check, and
:class:`WebViewer`, Rerun's web viewer served on 127.0.0.1 for ``--serve`` (a ``rerun
--serve-web`` process: HTTP on one port, gRPC data on the next)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
from collections.abc import Sequence
from pathlib import Path
from typing import Final, Self

from youbot_logs.errors import ViewerUnavailable


def check_display() -> None:
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ViewerUnavailable(
            "cannot start the Rerun viewer: no display (neither DISPLAY nor WAYLAND_DISPLAY is set)"
        )


def viewer_executable() -> str:
    """The ``rerun`` executable: next to this interpreter (a venv not on PATH), else on PATH."""
    name = "rerun.exe" if sys.platform == "win32" else "rerun"
    local = Path(sys.executable).parent / name
    if local.is_file():
        return str(local)
    found = shutil.which("rerun")
    if found is None:
        raise ViewerUnavailable(
            "cannot start the Rerun viewer: no `rerun` executable next to the Python interpreter "
            "or on PATH (it comes with the rerun-sdk package)"
        )
    return found


DEFAULT_WEB_PORT: Final = 9090
"""``--serve``: the web viewer's HTTP port; its gRPC data server listens on the next one."""
SERVER_MEMORY_LIMIT: Final = "50%"
"""What the served viewer's gRPC server may buffer for viewers that connect late."""


def port_free(port: int) -> bool:
    """Whether nothing listens on ``port`` of 127.0.0.1 (closed connections waiting out their
    TIME_WAIT do not count: a server rebinds over them)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def port_answers(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


class WebViewer:
    """Rerun's web viewer served on 127.0.0.1 (``--serve``): a ``rerun --serve-web`` process
    with its HTTP server on ``port`` and its gRPC data server on ``port + 1``, both bound to the
    loopback address only (reach them from another machine through an SSH port forward).

    The server keeps every message it received for viewers that connect later (up to
    :data:`SERVER_MEMORY_LIMIT`), so the URL can be opened while a replay runs or after.
    """

    def __init__(
        self, port: int = DEFAULT_WEB_PORT, files: Sequence[str | os.PathLike[str]] = ()
    ) -> None:
        """``files``: ``.rrd`` files the server loads and serves (none: a recording streams in
        through :meth:`RerunSink.serve`)."""
        if not 1024 <= port <= 65534:
            raise ViewerUnavailable(f"--port {port}: choose a port in 1024..65534")
        self.port = port
        self.grpc_port = port + 1
        self.files = [str(f) for f in files]
        self._proc: subprocess.Popen[bytes] | None = None

    @property
    def grpc_url(self) -> str:
        return f"rerun+http://127.0.0.1:{self.grpc_port}/proxy"

    @property
    def url(self) -> str:
        """The address to open in a browser (it tells the viewer where the data is)."""
        return f"http://127.0.0.1:{self.port}/?url={urllib.parse.quote(self.grpc_url, safe='')}"

    def start(self, timeout_s: float = 30.0) -> None:
        """Start the server and wait until both ports answer; a clean error when a port is
        taken (another viewer there would receive this recording) or the server does not
        come up within ``timeout_s``."""
        for p in (self.port, self.grpc_port):
            if not port_free(p):
                raise ViewerUnavailable(
                    f"cannot serve the Rerun viewer: port {p} on 127.0.0.1 is in use; "
                    "choose others with --port N (uses N and N + 1)"
                )
        cmd = [
            viewer_executable(),
            "--serve-web",
            "--bind",
            "127.0.0.1",
            "--port",
            str(self.grpc_port),
            "--web-viewer-port",
            str(self.port),
            "--server-memory-limit",
            SERVER_MEMORY_LIMIT,
            *self.files,
        ]
        try:
            # Its own process group: the `rerun` on PATH may be a launcher that starts the
            # viewer binary as a child, and stop() must end both.
            self._proc = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                start_new_session=sys.platform != "win32",
            )
        except OSError as exc:
            raise ViewerUnavailable(f"cannot start the Rerun web viewer: {exc}") from exc
        deadline = time.monotonic() + timeout_s
        while not (port_answers(self.port) and port_answers(self.grpc_port)):
            if self._proc.poll() is not None:
                err = self._proc.stderr.read().decode(errors="replace") if self._proc.stderr else ""
                last = err.strip().splitlines()[-1:] or ["no message"]
                raise ViewerUnavailable(
                    f"the Rerun web viewer exited at start (code {self._proc.returncode}): "
                    f"{last[0][-200:]}"
                )
            if time.monotonic() > deadline:
                self.stop()
                raise ViewerUnavailable(
                    f"the Rerun web viewer did not answer on ports {self.port} and "
                    f"{self.grpc_port} within {timeout_s:.0f} s"
                )
            time.sleep(0.1)
        if self._proc.stderr is not None:
            self._proc.stderr.close()  # nothing reads its log from here on: never block it

    @property
    def running(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def wait(self) -> None:
        """Block until the server ends (Ctrl-C: stop it, and the KeyboardInterrupt goes on, so
        that the command ends as every interrupted command does)."""
        if self._proc is None:
            return
        try:
            self._proc.wait()
        finally:
            self.stop()

    def stop(self) -> None:
        """End the server process (idempotent)."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        self._signal(proc, signal.SIGTERM)
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self._signal(proc, signal.SIGKILL)
            proc.wait()

    @staticmethod
    def _signal(proc: subprocess.Popen[bytes], sig: int) -> None:
        """``sig`` to the server's process group (the launcher and the viewer binary)."""
        try:
            if sys.platform == "win32":
                proc.terminate() if sig == signal.SIGTERM else proc.kill()
            else:
                os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


__all__ = [
    "DEFAULT_WEB_PORT",
    "SERVER_MEMORY_LIMIT",
    "WebViewer",
    "check_display",
    "port_answers",
    "port_free",
    "viewer_executable",
]
