"""``record --foxglove``: the session's messages served live over the Foxglove WebSocket protocol.

:class:`FoxgloveLive` is a :class:`~youbot_logs.recorder.observe.SessionObserver` built on the
official ``foxglove-sdk`` package (the optional extra ``foxglove``): a WebSocket server on
127.0.0.1 with one channel per log topic, each with the topic's schema as in the log (ROS 2
``ros2msg`` text, message encoding ``cdr``), carrying the very CDR bytes the log holds, stamped
with their log time (sim time). Foxglove's app connects to ``ws://127.0.0.1:PORT`` and shows the
same panels as with the file.

Rates: every message of the sparse topics (goals, plans, roadmaps, events); the frequent ones
at most :data:`WALL_HZ` a wall second and at least one every :data:`SIM_EVERY_S` sim seconds,
so a recording at 60x real time still gives a subscriber two scans each simulated second. The
latched topics (maps, ``/tf_static``, the configuration and scene) are sent again to a client
that subscribes later, as a ROS latched publisher would.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any, Final

from youbot_logs.errors import ConfigError, OutputError
from youbot_logs.log.topics import TOPICS
from youbot_logs.recorder.observe import Maker, Throttle, encoded

if TYPE_CHECKING:
    from youbot_logs.recorder.observe import Progress, SessionSummary

WALL_HZ: Final = {
    "/scan": 30.0,
    "/pose": 30.0,
    "/tf": 30.0,
    "/cmd_vel": 30.0,
    "/map": 2.0,
    "/map/state": 1.0,
    "/map/inflated": 2.0,
}
"""At most this many messages a wall second per topic (other topics: every message)."""
SIM_EVERY_S: Final = {"/scan": 0.5, "/pose": 0.5, "/tf": 0.5, "/cmd_vel": 0.5}
"""And at least one every this many sim seconds."""
EXTRA_HINT: Final = "pip install 'youbot-logs[foxglove]'"


class FoxgloveLive:
    """A Foxglove WebSocket server that the session's messages go to as they are logged."""

    def __init__(self, port: int, *, name: str = "youbot-logs") -> None:
        try:
            import foxglove
        except ImportError:
            raise ConfigError(
                f"--foxglove needs the foxglove extra (the foxglove-sdk package): {EXTRA_HINT}"
            ) from None
        self.name = f"the Foxglove server on port {port}"
        self.port = port
        self.url = f"ws://127.0.0.1:{port}"
        self._fox = foxglove
        self._context = foxglove.Context()
        self._channels: dict[str, Any] = {}
        self._latched: dict[str, tuple[bytes, int]] = {}
        self._pending: dict[str, tuple[int, Maker | None, tuple[Any, ...]]] = {}
        self._lock = threading.Lock()
        self._throttle = Throttle(WALL_HZ, SIM_EVERY_S)
        self.sent = 0
        """Messages sent to the server."""
        # The channels exist before the server starts: a client sees every topic at once.
        for topic, spec in TOPICS.items():
            self._channels[topic] = foxglove.Channel(
                topic,
                schema=foxglove.Schema(
                    name=spec.type_name, encoding="ros2msg", data=spec.schema.encode()
                ),
                message_encoding="cdr",
                context=self._context,
                metadata={"offered_qos_profiles": spec.qos},
            )
        listener: Any = _Listener(self)  # the SDK's ServerListener protocol, in part
        try:
            self._server = foxglove.start_server(
                name=name,
                host="127.0.0.1",
                port=port,
                context=self._context,
                server_listener=listener,
            )
        except RuntimeError as exc:  # FoxgloveError: "Failed to bind port: ..."
            text = str(exc)
            if "in use" in text:
                raise OutputError(
                    f"--foxglove {port}: port {port} on 127.0.0.1 is in use; choose another "
                    "with --foxglove N"
                ) from None
            raise OutputError(f"--foxglove {port}: cannot start the server ({text})") from None

    # -- the observer ----------------------------------------------------------------------

    def message(self, topic: str, t_ns: int, make: Maker | None, args: tuple[Any, ...]) -> None:
        if topic not in self._channels:
            return
        if self._throttle.limited(topic):
            self._pending[topic] = (t_ns, make, args)
            if self._throttle.due(topic, t_ns):
                self._send(topic)
        else:
            self._log(topic, t_ns, encoded(make, args))

    def progress(self, p: Progress) -> None:
        """Nothing beyond the log's own topics goes out."""

    def close(self, summary: SessionSummary | None) -> None:
        for topic in list(self._pending):  # the final state
            self._send(topic)
        self._server.stop()

    # -- inside ----------------------------------------------------------------------------

    def _send(self, topic: str) -> None:
        t_ns, make, args = self._pending.pop(topic)
        self._log(topic, t_ns, encoded(make, args))

    def _log(self, topic: str, t_ns: int, data: bytes) -> None:
        if TOPICS[topic].latched:
            with self._lock:
                self._latched[topic] = (data, t_ns)
        self._channels[topic].log(data, log_time=t_ns)
        self.sent += 1

    def resend_latched(self, topic: str) -> None:
        """A client subscribed to ``topic``: a latched topic's last message again."""
        with self._lock:
            last = self._latched.get(topic)
        if last is not None:
            self._channels[topic].log(last[0], log_time=last[1])


class _Listener:
    """The server's callbacks (on its own thread): latched topics for late subscribers."""

    def __init__(self, live: FoxgloveLive) -> None:
        self._live = live

    def on_subscribe(self, client: Any, channel: Any) -> None:
        topic = getattr(channel, "topic", None)
        if isinstance(topic, str) and topic in TOPICS and TOPICS[topic].latched:
            self._live.resend_latched(topic)


__all__ = ["EXTRA_HINT", "SIM_EVERY_S", "WALL_HZ", "FoxgloveLive"]
