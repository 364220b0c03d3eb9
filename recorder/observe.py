"""What a running session shows its observers: a live viewer, a Foxglove server.

A :class:`SessionObserver` is told about every message the log receives, as the recorder writes
it (:meth:`~SessionObserver.message`: the topic, the log time and how to build the record, not
the record: an observer builds only what it shows, e.g. a few maps a second, see
:func:`build` and :func:`encoded`), about the session's progress figures at every map instant
(:meth:`~SessionObserver.progress`), and when the session ends (:meth:`~SessionObserver.close`).

The contract that keeps the log what it is: an observer only reads. It gets the very values
the log writer gets, must not change them (they are written later, from another process), and
nothing it does reaches the loop: no random numbers, no sim state. A failing observer is
dropped and named in :attr:`~youbot_logs.recorder.session.Session.observer_failures`; the
recording goes on. The recorder imports nothing to show anything: the display package
implements observers (:mod:`youbot_logs.replay.display.live`), the command line plugs them in.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any, Protocol

from youbot_logs.log import cdr
from youbot_logs.log.messages import Record
from youbot_logs.log.topics import topic_spec


@dataclass(frozen=True)
class SessionSummary:
    """What a recording did; printed at the end and logged with the ``session_end`` event."""

    reason: str = "duration"
    sim_time: float = 0.0
    steps: int = 0
    scans: int = 0
    coverage: float = 0.0
    distance: float = 0.0
    collisions: int = 0
    plans_ok: int = 0
    plans_failed: int = 0
    targets: int = 0
    messages: int = 0
    file_size: int = 0
    path: str = ""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Progress:
    """A snapshot handed to the progress callback."""

    sim_time: float
    duration: float
    coverage: float
    messages: int
    collisions: int
    plans_ok: int
    plans_failed: int
    distance: float = 0.0
    """Metres driven so far."""


Maker = Callable[..., Record | bytes]
"""Builds a message from ``args``: its record, or its CDR bytes (the log writer's deferred
form, :meth:`youbot_logs.log.writer.LogWriter.write_deferred`)."""


class SessionObserver(Protocol):
    """Watches a session as it runs (see the module docstring)."""

    def message(self, topic: str, t_ns: int, make: Maker | None, args: tuple[Any, ...]) -> None:
        """The log receives ``make(*args)`` on ``topic`` at ``t_ns`` (``make`` None: ``args``
        is ``(record,)``). Called in the loop: keep it short."""

    def progress(self, p: Progress) -> None:
        """The session's figures at a map instant (coverage, distance, ...)."""

    def close(self, summary: SessionSummary | None) -> None:
        """The session ended (``summary`` None: it failed); release what the observer holds."""


class Throttle:
    """How often an observer passes a topic on: at most ``wall_hz[topic]`` messages a wall
    second, and at least one every ``sim_every_s[topic]`` sim seconds (so a fast recording
    still shows that many); a topic in neither passes every message."""

    def __init__(
        self,
        wall_hz: Mapping[str, float],
        sim_every_s: Mapping[str, float] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.wall_gap = {t: 1.0 / hz for t, hz in wall_hz.items()}
        self.sim_gap_ns = {t: round(s * 1e9) for t, s in (sim_every_s or {}).items()}
        self.clock = clock
        self._last: dict[str, tuple[float, int]] = {}

    def limited(self, topic: str) -> bool:
        return topic in self.wall_gap or topic in self.sim_gap_ns

    def due(self, topic: str, t_ns: int) -> bool:
        """Whether a message of ``topic`` at ``t_ns`` goes out now (and if so, it is counted)."""
        wall_gap = self.wall_gap.get(topic)
        sim_gap = self.sim_gap_ns.get(topic)
        if wall_gap is None and sim_gap is None:
            return True
        now = self.clock()
        last = self._last.get(topic)
        if (
            last is None
            or (wall_gap is not None and now - last[0] >= wall_gap)
            or (sim_gap is not None and t_ns - last[1] >= sim_gap)
        ):
            self._last[topic] = (now, t_ns)
            return True
        return False


def build(topic: str, make: Maker | None, args: tuple[Any, ...]) -> Record:
    """The record of a :meth:`SessionObserver.message`."""
    if make is None:
        rec: Record = args[0]
        return rec
    made = make(*args)
    if isinstance(made, bytes):
        return cdr.decode(topic_spec(topic).type_name, made)
    return made


def encoded(make: Maker | None, args: tuple[Any, ...]) -> bytes:
    """The CDR bytes of a :meth:`SessionObserver.message`, as the log holds them."""
    made = args[0] if make is None else make(*args)
    return made if isinstance(made, bytes) else cdr.encode(made)


__all__ = [
    "Maker",
    "Progress",
    "SessionObserver",
    "SessionSummary",
    "Throttle",
    "build",
    "encoded",
]
