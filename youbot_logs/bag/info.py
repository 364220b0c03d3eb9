"""What is in a foreign bag: files, topics, types, counts, rates, duration, the TF tree."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from youbot_logs.bag.remap import LASER_SCAN, load_transforms
from youbot_logs.bag.source import Bag
from youbot_logs.log.damage import Verdict
from youbot_logs.log.info import Contents


@dataclass(frozen=True)
class TopicRow:
    topic: str
    type_name: str
    count: int
    rate_hz: float | None
    first_s: float | None
    """Seconds since the bag's first message."""
    last_s: float | None

    def as_dict(self) -> dict[str, Any]:
        return {
            "topic": self.topic,
            "type_name": self.type_name,
            "count": self.count,
            "rate_hz": self.rate_hz,
            "first_s": self.first_s,
            "last_s": self.last_s,
        }


@dataclass(frozen=True)
class BagInfo:
    """What ``info`` shows of a foreign bag (:func:`describe`; with its :attr:`contents`,
    :attr:`verdict` and :attr:`kind`: :func:`youbot_logs.sources.info_of`)."""

    path: str
    files: tuple[str, ...]
    distro: str | None
    duration_s: float
    start_ns: int | None
    message_count: int
    topics: tuple[TopicRow, ...]
    scan_topics: tuple[str, ...]
    static_links: tuple[tuple[str, str], ...]
    """``(parent, child)`` of every ``/tf_static`` transform."""
    dynamic_links: tuple[tuple[str, str, int], ...]
    """``(parent, child, samples)`` of every ``/tf`` edge."""
    verdict: Verdict | None = None
    """The damage verdict (None: not asked)."""
    contents: Contents | None = None
    """The files' schemas, channels, attachment and metadata records and notes (None: not
    asked)."""
    kind: Literal["mcap", "rosbag2"] | None = None
    """What the source is (:func:`youbot_logs.sources.open_source`; None: not said)."""

    @property
    def damaged(self) -> bool:
        return self.verdict is not None and self.verdict.damaged

    def to_json(self) -> dict[str, Any]:
        """JSON-ready: ``info --json`` of a foreign bag. The damage keys (when there is a
        :attr:`verdict`) are those of an own log's; ``path, files, distro, duration_s,
        start_ns, message_count``, ``topics`` (topic, type_name, count, rate_hz, first_s,
        last_s), ``scan_topics``, ``tf_static`` (parent, child), ``tf`` (parent, child,
        samples); with :attr:`contents` its keys and the ``attachments`` and ``metadata``
        names; with :attr:`kind`, ``kind``."""
        c = self.contents
        return {
            **(self.verdict.as_dict() if self.verdict is not None else {}),
            "path": self.path,
            "files": list(self.files),
            "distro": self.distro,
            "duration_s": self.duration_s,
            "start_ns": self.start_ns,
            "message_count": self.message_count,
            "topics": [r.as_dict() for r in self.topics],
            "scan_topics": list(self.scan_topics),
            "tf_static": [list(x) for x in self.static_links],
            "tf": [list(x) for x in self.dynamic_links],
            **(
                {
                    **c.as_dict(),
                    "attachments": list(c.attachment_names),
                    "metadata": list(c.metadata_names),
                }
                if c is not None
                else {}
            ),
            **({"kind": self.kind} if self.kind is not None else {}),
        }


def describe(bag: Bag, *, transforms: bool = True) -> BagInfo:
    """A bag's summary (``transforms``: also read the TF topics for the frame tree)."""
    t0 = bag.start_ns or 0

    def rel(ns: int | None) -> float | None:
        return None if ns is None else (ns - t0) / 1e9

    rows = tuple(
        TopicRow(t.name, t.type_name, t.count, t.rate_hz, rel(t.first_ns), rel(t.last_ns))
        for t in bag.topics.values()
    )
    static: tuple[tuple[str, str], ...] = ()
    dynamic: tuple[tuple[str, str, int], ...] = ()
    if transforms:
        tf = load_transforms(bag)
        static = tuple(sorted(tf.static_links()))
        dynamic = tuple(tf.dynamic_edges())
    v = bag.verdict  # after reading the TF topics: damage found there included
    return BagInfo(
        str(bag.path),
        tuple(str(f) for f in bag.files),
        bag.distro,
        bag.duration_s,
        bag.start_ns,
        bag.message_count,
        rows,
        tuple(bag.of_type(LASER_SCAN)),
        static,
        dynamic,
        v,
    )


__all__ = ["BagInfo", "TopicRow", "describe"]
