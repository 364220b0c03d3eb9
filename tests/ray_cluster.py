"""A real Ray cluster of several nodes on this machine, for the campaign's fault tests.

Each node is ``python -m ray.scripts.scripts start --block`` (this interpreter, so the workers
import this checkout) in its own process group, with its own ports (free ones, never Ray's
defaults, which other Ray users of the machine may hold) and its own ``--temp-dir``.
:meth:`LocalRayCluster.stop` ends exactly the processes it started, by their process groups
(``ray stop`` would end every Ray process of the machine, other people's too).

Also :func:`ray_processes`: the processes of a process tree whose title is Ray's name for a
worker running a task (``ray::replay_task``), found through ``/proc``.
"""

from __future__ import annotations

import contextlib
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path


def free_port() -> int:
    """A TCP port nobody listens on now (the kernel's choice)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _node_ports() -> list[str]:
    base = random.Random(os.getpid() ^ time.time_ns()).randrange(20000, 60000, 100)
    return [
        "--node-manager-port", str(free_port()),
        "--object-manager-port", str(free_port()),
        "--min-worker-port", str(base),
        "--max-worker-port", str(base + 99),
        "--metrics-export-port", str(free_port()),
        "--dashboard-agent-listen-port", str(free_port()),
        "--dashboard-agent-grpc-port", str(free_port()),
        "--runtime-env-agent-port", str(free_port()),
    ]  # fmt: skip


@dataclass
class Node:
    """One ``ray start --block`` process and its output file."""

    proc: subprocess.Popen[bytes]
    out: Path
    head: bool

    def descendants(self) -> list[int]:
        """The pids under this node's ``ray start`` (its raylet, GCS, agents, and the workers,
        which the raylet starts in sessions of their own), or in its process group."""
        return sorted(set(_tree(self.proc.pid)) | {p for p in _pids() if _pgid(p) == self.proc.pid})

    def raylet(self) -> int:
        """The pid of this node's raylet."""
        for pid in self.descendants():
            if _cmdline(pid).split(" ", 1)[0].endswith("/raylet"):
                return pid
        raise RuntimeError(f"no raylet in the process group of node {self.proc.pid}")


@dataclass
class LocalRayCluster:
    """A head node and worker nodes on 127.0.0.1, one CPU each (``cpus``)."""

    cpus: int = 1
    port: int = field(default_factory=free_port)
    temp: Path = field(default_factory=lambda: Path(tempfile.mkdtemp(prefix="rayc-")))
    nodes: list[Node] = field(default_factory=list)

    @property
    def address(self) -> str:
        return f"127.0.0.1:{self.port}"

    def _start(self, head: bool, timeout: float) -> Node:
        k = len(self.nodes)
        out = self.temp / f"node{k}.out"
        argv = [sys.executable, "-m", "ray.scripts.scripts", "start", "--block"]
        if head:
            argv += ["--head", "--port", str(self.port), "--include-dashboard", "false"]
        else:
            argv += ["--address", self.address]
        argv += ["--num-cpus", str(self.cpus), "--disable-usage-stats", *_node_ports()]
        argv += ["--temp-dir", str(self.temp / "ray")] if head else []
        with out.open("wb") as sink:
            proc = subprocess.Popen(
                argv, stdout=sink, stderr=subprocess.STDOUT, start_new_session=True
            )
        node = Node(proc, out, head)
        self.nodes.append(node)
        deadline = time.monotonic() + timeout
        while b"Ray runtime started" not in out.read_bytes():
            if proc.poll() is not None or time.monotonic() > deadline:
                tail = out.read_text(errors="replace")[-2000:]
                raise RuntimeError(f"ray start (node {k}) did not come up:\n{tail}")
            time.sleep(0.3)
        return node

    def start(self, workers: int = 1, timeout: float = 120.0) -> LocalRayCluster:
        """The head, then ``workers`` more nodes."""
        self._start(True, timeout)
        for _ in range(workers):
            self._start(False, timeout)
        return self

    def add_node(self, timeout: float = 120.0) -> Node:
        """One more worker node."""
        return self._start(False, timeout)

    def stop(self) -> None:
        """End every process this cluster started: SIGTERM to each node's process group,
        SIGKILL to what is left of them and of their workers after 15 s."""
        started = {pid for node in self.nodes for pid in node.descendants()}
        for node in reversed(self.nodes):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(node.proc.pid, signal.SIGTERM)
        deadline = time.monotonic() + 15
        for node in self.nodes:
            with contextlib.suppress(subprocess.TimeoutExpired):
                node.proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        while time.monotonic() < deadline and any(_alive(p) for p in started):
            time.sleep(0.2)
        for node in self.nodes:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(node.proc.pid, signal.SIGKILL)
        for pid in started:
            if _alive(pid):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
        for node in self.nodes:
            with contextlib.suppress(subprocess.TimeoutExpired):
                node.proc.wait(timeout=5)

    def __enter__(self) -> LocalRayCluster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _pids() -> list[int]:
    return [int(p) for p in os.listdir("/proc") if p.isdigit()]


def _pgid(pid: int) -> int:
    try:
        return os.getpgid(pid)
    except (ProcessLookupError, PermissionError):
        return -1


def _cmdline(pid: int) -> str:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return ""
    return raw.replace(b"\0", b" ").decode(errors="replace").strip()


def _parent(pid: int) -> int:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return -1
    return int(stat.rsplit(")", 1)[1].split()[1])


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, dead but not yet reaped, does not)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _tree(root: int) -> list[int]:
    """``root`` and every process under it."""
    parents = {pid: _parent(pid) for pid in _pids()}
    found = []
    for pid in parents:
        p = pid
        while p > 1 and p != root:
            p = parents.get(p, -1)
        if p == root:
            found.append(pid)
    return found


def ray_processes(root: int, title: str) -> list[int]:
    """The processes under ``root`` (itself included) whose command line starts with
    ``title`` (Ray names a worker after what it runs: ``ray::replay_task``, ``ray::IDLE``)."""
    return [pid for pid in _tree(root) if _cmdline(pid).startswith(title)]


__all__ = ["LocalRayCluster", "Node", "free_port", "ray_processes"]
