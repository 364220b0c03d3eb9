"""What is in a foreign bag: files, topics, types, counts, rates, duration, the TF tree."""

from __future__ import annotations

from dataclasses import dataclass

from youbot_logs.bag.remap import LASER_SCAN, load_transforms
from youbot_logs.bag.source import Bag
from youbot_logs.log.damage import Verdict


@dataclass(frozen=True)
class TopicRow:
    topic: str
    type_name: str
    count: int
    rate_hz: float | None
    first_s: float | None
    """Seconds since the bag's first message."""
    last_s: float | None


@dataclass(frozen=True)
class BagInfo:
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

    @property
    def damaged(self) -> bool:
        return self.verdict is not None and self.verdict.damaged

    def to_dict(self) -> dict[str, object]:
        """JSON-ready; the damage keys are those of an own log's ``info --json``."""
        return {
            **(self.verdict.as_dict() if self.verdict is not None else {}),
            "path": self.path,
            "files": list(self.files),
            "distro": self.distro,
            "duration_s": self.duration_s,
            "start_ns": self.start_ns,
            "message_count": self.message_count,
            "topics": [r.__dict__ for r in self.topics],
            "scan_topics": list(self.scan_topics),
            "tf_static": [list(x) for x in self.static_links],
            "tf": [list(x) for x in self.dynamic_links],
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
