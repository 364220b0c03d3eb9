"""A recording watched live in Rerun: ``record --connect URL | --serve | --spawn``.

:class:`LiveRerun` is a :class:`~youbot_logs.recorder.observe.SessionObserver`: the recorder
shows it every message it logs, and it draws them with ``view``'s own code
(:class:`~youbot_logs.replay.display.view.ViewDrawer`: the same entities, on the ``sim_time``
timeline) under :func:`~youbot_logs.replay.display.blueprints.live_blueprint`, with the session's
coverage and distance driven as they grow.

What it sends is rate-limited by wall clock (:data:`WALL_HZ`), so a recording that runs at
60x real time stays fast and a viewer is not flooded: the newest pose, scan, map and command
go out at most that many times a wall second (a scan with the pose it was taken at), a map only
when it changed (at most once a second); goals, plans, roadmaps and events all go out. What was
held back when the session ends is sent then, so the viewer ends on the final state.

A viewer that goes away never stops the recording: the stream goes to Rerun's SDK, which
queues and sends from its own threads (a log call does not wait for the viewer); every
:data:`PROBE_S` the observer checks that the viewer still answers, and when it does not, it
says so in one line and stops streaming. At the end it waits at most :data:`CLOSE_TIMEOUT_S`
for the rest to go out.
"""

from __future__ import annotations

import socket
import threading
import time
import urllib.parse
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from youbot_logs.errors import SceneError, ViewerUnavailable
from youbot_logs.log.messages import Record
from youbot_logs.log.topics import SCENE_TOPIC
from youbot_logs.recorder.observe import Maker, Throttle, build
from youbot_logs.replay.display import rerun_out as ro
from youbot_logs.replay.display.view import VIEW_TOPICS, ViewDrawer
from youbot_logs.replay.display.viewer import WebViewer, port_answers
from youbot_logs.sim.scene import Scene

if TYPE_CHECKING:
    from youbot_logs.recorder.observe import Progress, SessionSummary

WALL_HZ: Final = {"/pose": 5.0, "/scan": 10.0, "/map": 1.0, "/cmd_vel": 10.0}
"""At most this many messages a wall second per topic (the rest: every message); each scan
drawn brings the pose it was taken at, so the robot moves about 10 times a wall second."""
LATENCY_S: Final = 1.0
"""The rows drawn go out this often (wall seconds): what the viewer shows is at most this late."""
SERIES_S: Final = 2.0
"""The plots' new samples go out this often (wall seconds)."""
PROBE_S: Final = 1.0
"""How often the observer checks that the viewer still answers (wall seconds)."""
CLOSE_TIMEOUT_S: Final = 3.0
"""At the end, the longest it waits for the rest of the stream to go out."""
DEFAULT_CONNECT: Final = "rerun+http://127.0.0.1:9876/proxy"
"""Where ``rerun`` (the native viewer) and ``rerun --serve-grpc`` listen by default."""


def grpc_address(url: str) -> tuple[str, int]:
    """``(host, port)`` of a Rerun gRPC URL (``rerun+http://HOST:PORT/proxy``, ``rerun://``,
    ``rerun+https://``); ViewerUnavailable for anything else."""
    u = urllib.parse.urlsplit(url)
    if u.scheme not in ("rerun", "rerun+http", "rerun+https") or not u.hostname:
        raise ViewerUnavailable(
            f"--connect {url!r}: expected a Rerun URL such as {DEFAULT_CONNECT}"
        )
    try:
        port = u.port
    except ValueError:
        raise ViewerUnavailable(f"--connect {url!r}: the port is not a number") from None
    return u.hostname, port or 9876


def answers(host: str, port: int, timeout_s: float = 1.0) -> bool:
    """Whether something accepts a TCP connection on ``host:port``."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return True
    except OSError:
        return False


class LiveRerun:
    """Draws a running session into a live Rerun stream (see the module docstring). Build it
    with :meth:`connect`, :meth:`serve` or :meth:`spawn`; ``warn`` gets the one line said when
    the viewer goes away."""

    def __init__(
        self,
        sink: ro.RerunSink,
        where: str,
        probe: Callable[[], bool],
        warn: Callable[[str], None],
        *,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.name = f"the live stream to {where}"
        self.where = where
        self.sink = sink
        sink.latency_s = LATENCY_S
        self.drawer = ViewDrawer(sink)
        self._probe = probe
        self._warn = warn
        self._clock = clock
        self._throttle = Throttle(WALL_HZ, clock=clock)
        self._pending: dict[str, tuple[int, Maker | None, tuple[Any, ...]]] = {}
        self._last_map: np.ndarray[Any, Any] | None = None
        now = clock()
        self._next_series = now + SERIES_S
        self._next_probe = now + PROBE_S
        self._t_ns = 0
        self.gone = False
        """The viewer went away: nothing more is sent."""
        self.sent = 0
        """Messages drawn."""

    # -- building --------------------------------------------------------------------------

    @classmethod
    def connect(cls, url: str, warn: Callable[[str], None], *, name: str) -> LiveRerun:
        """Stream to the viewer or proxy at ``url``; ViewerUnavailable (before anything is
        sent) when nothing answers there."""
        host, port = grpc_address(url)
        if not answers(host, port):
            raise ViewerUnavailable(f"nothing answers at {url} (start `rerun` there first)")
        sink = ro.RerunSink.connect(ro.live_blueprint(), url, name=name)
        return cls(sink, url, lambda: answers(host, port), warn)

    @classmethod
    def serve(cls, viewer: WebViewer, warn: Callable[[str], None], *, name: str) -> LiveRerun:
        """Stream to the started web viewer of ``--serve``."""
        sink = ro.RerunSink.serve(ro.live_blueprint(), viewer, name=name)
        return cls(sink, viewer.url, lambda: viewer.running, warn)

    @classmethod
    def spawn(cls, warn: Callable[[str], None], *, name: str, port: int = 9876) -> LiveRerun:
        """Start (or reuse) a native viewer on ``port`` and stream to it."""
        sink = ro.RerunSink.spawn(ro.live_blueprint(), port=port, name=name)
        return cls(sink, f"the Rerun viewer on port {port}", lambda: port_answers(port), warn)

    # -- the observer ----------------------------------------------------------------------

    def message(self, topic: str, t_ns: int, make: Maker | None, args: tuple[Any, ...]) -> None:
        if topic == SCENE_TOPIC and not self.gone:
            self._frame_scene(build(topic, make, args))
            return
        if self.gone or topic not in VIEW_TOPICS:
            return
        self._t_ns = t_ns
        if self._throttle.limited(topic):
            self._pending[topic] = (t_ns, make, args)
            if self._throttle.due(topic, t_ns):
                self._emit(topic)
        else:
            self._draw(topic, t_ns, make, args)
        self._tick()

    def progress(self, p: Progress) -> None:
        if self.gone:
            return
        self.drawer.add_series(p.sim_time, {"coverage": p.coverage, "distance": p.distance})
        self._tick()

    def close(self, summary: SessionSummary | None) -> None:
        if self.gone:
            return
        for topic in ("/map", "/pose", "/scan", "/cmd_vel"):  # the final state
            if topic in self._pending:
                self._emit(topic)
        self.drawer.flush_series()
        if not self.sink.close(timeout_s=CLOSE_TIMEOUT_S):
            self._warn(
                f"{self.where} did not take the end of the stream within "
                f"{CLOSE_TIMEOUT_S:.0f} s (the log is complete)"
            )

    # -- inside ----------------------------------------------------------------------------

    def _frame_scene(self, rec: Record) -> None:
        """The map view framed to the scene from the start (the session logs it first): the
        viewer watches the robot explore a house it sees whole, not a view that keeps zooming
        out; the blueprint sent at the end frames the scene and everything drawn."""
        text = getattr(rec, "data", None)
        if not isinstance(text, str):
            return
        try:
            x0, y0, x1, y1 = Scene.from_json(text).bounds
        except SceneError:
            return
        self.sink.seen.add_box(ro.ROBOT, (float(x0), float(y0), float(x1), float(y1)))
        self.sink.reframe()

    def _emit(self, topic: str) -> None:
        t_ns, make, args = self._pending.pop(topic)
        if topic == "/scan" and "/pose" in self._pending:
            self._emit("/pose")  # the scan is drawn at the pose it was taken from
        self._draw(topic, t_ns, make, args)

    def _draw(self, topic: str, t_ns: int, make: Maker | None, args: tuple[Any, ...]) -> None:
        rec = build(topic, make, args)
        if topic == "/map":
            grid = getattr(rec, "data", None)
            if isinstance(grid, np.ndarray):
                if self._last_map is not None and np.array_equal(grid, self._last_map):
                    return  # unchanged since the last map drawn
                self._last_map = grid
        self.drawer.draw(topic, t_ns, rec)
        self.sent += 1

    def _tick(self) -> None:
        now = self._clock()
        if now >= self._next_series:
            self._next_series = now + SERIES_S
            self.drawer.flush_series()
        if now >= self._next_probe:
            self._next_probe = now + PROBE_S
            if not self._probe():
                self._lost()

    def _lost(self) -> None:
        self.gone = True
        self._pending.clear()
        self._warn(
            f"{self.where} went away at {self._t_ns / 1e9:.1f} s of sim time; the recording "
            "goes on without it"
        )
        # Whatever is still queued for it is dropped off the loop's thread (the SDK may wait
        # for a last connection attempt).
        threading.Thread(target=self.sink.close, args=(0.5,), daemon=True).start()


__all__ = [
    "CLOSE_TIMEOUT_S",
    "DEFAULT_CONNECT",
    "LATENCY_S",
    "PROBE_S",
    "SERIES_S",
    "WALL_HZ",
    "LiveRerun",
    "answers",
    "grpc_address",
]
