"""What a damaged log lost: frozen records shared by the reader, ``info`` and ``recover``, and
the one damage verdict of a log of any origin (:class:`Verdict`)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Protocol


@dataclass(frozen=True)
class TopicLoss:
    """Messages of one topic that a damaged stretch held."""

    topic: str
    messages: int | None
    """How many (None when the damage hides the count)."""
    start_ns: int | None
    end_ns: int | None


@dataclass(frozen=True)
class Loss:
    """One damaged stretch of a file and what it cost.

    ``topics`` is empty when the damage hid which topics were there; the time span then comes from
    the damaged chunk's header or from the chunks around it (``end_ns`` None: up to the end).
    """

    offset: int
    """Byte offset of the damage."""
    length: int
    """Bytes that could not be read."""
    reason: str
    start_ns: int | None
    end_ns: int | None
    topics: tuple[TopicLoss, ...] = ()

    @property
    def messages(self) -> int | None:
        """Messages lost here, when the count is known."""
        if not self.topics or any(t.messages is None for t in self.topics):
            return None
        return sum(t.messages or 0 for t in self.topics)

    def as_dict(self) -> dict[str, Any]:
        return {
            "offset": self.offset,
            "length": self.length,
            "reason": self.reason,
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "messages": self.messages,
            "topics": [
                {
                    "topic": t.topic,
                    "messages": t.messages,
                    "start_ns": t.start_ns,
                    "end_ns": t.end_ns,
                }
                for t in self.topics
            ],
        }


UNKNOWN_TOPIC = "?"
"""The topic of a loss whose topics the damage hid."""


@dataclass(frozen=True)
class TopicLosses:
    """Everything one topic lost, over all damaged stretches."""

    topic: str
    messages: int | None
    """None when at least one stretch hid its count."""
    spans: tuple[tuple[int | None, int | None], ...]
    """Time spans (ns) of the losses, in file order; None = unknown / up to the end."""


def by_topic(losses: Iterable[Loss]) -> Mapping[str, TopicLosses]:
    """The losses per topic (``?`` for stretches whose topics are unknown), topics sorted."""
    counts: dict[str, int | None] = {}
    spans: dict[str, list[tuple[int | None, int | None]]] = {}
    for loss in losses:
        parts = loss.topics or (TopicLoss(UNKNOWN_TOPIC, None, loss.start_ns, loss.end_ns),)
        for t in parts:
            old = counts.get(t.topic, 0)
            counts[t.topic] = None if old is None or t.messages is None else old + t.messages
            spans.setdefault(t.topic, []).append((t.start_ns, t.end_ns))
    return MappingProxyType(
        {
            k: TopicLosses(k, counts[k], tuple(spans[k]))
            for k in sorted(counts, key=lambda k: (k == UNKNOWN_TOPIC, k))
        }
    )


def span_text(span: tuple[int | None, int | None]) -> str:
    """``12.000-13.000 s``, ``from 41.000 s``, ``up to 3.000 s`` or ``unknown``."""
    a, b = span
    if a is None:
        return "time unknown" if b is None else f"up to {b / 1e9:.3f} s"
    if b is None:
        return f"from {a / 1e9:.3f} s"
    if a == b:
        return f"{a / 1e9:.3f} s"
    return f"{a / 1e9:.3f}-{b / 1e9:.3f} s"


class Summary(Protocol):
    """What :class:`Verdict` reads of a file's summary (a
    :class:`youbot_logs.log.reader.LogSummary`)."""

    @property
    def path(self) -> Path: ...
    @property
    def damaged(self) -> bool: ...
    @property
    def damage(self) -> str | None: ...
    @property
    def file_bytes(self) -> int: ...
    @property
    def readable_bytes(self) -> int: ...
    @property
    def chunk_count(self) -> int: ...
    @property
    def message_count(self) -> int: ...
    @property
    def losses(self) -> tuple[Loss, ...]: ...
    @property
    def lost_records(self) -> tuple[str, ...]: ...
    @property
    def verified(self) -> bool: ...


@dataclass(frozen=True)
class Verdict:
    """One damage verdict for a source, however many files it has: the keys of ``info
    --json`` for a damaged file (:meth:`as_dict`)."""

    damaged: bool
    damage: str | None
    """What is wrong (a split named when there are several); None when intact."""
    file_bytes: int
    readable_bytes: int
    chunk_count: int
    message_count: int
    losses: tuple[Loss, ...] = ()
    lost_records: tuple[str, ...] = ()
    verified: bool = False
    """Every chunk of every file was checked (``info`` without ``--quick``)."""

    @property
    def lost_bytes(self) -> int:
        return self.file_bytes - self.readable_bytes

    @classmethod
    def of(cls, summaries: Sequence[Summary]) -> Verdict:
        """The verdict over the summaries of a source's files (in order)."""
        several = len(summaries) > 1
        parts = [
            f"{s.path.name}: {s.damage or 'incomplete file'}"
            if several
            else (s.damage or "incomplete file")
            for s in summaries
            if s.damaged
        ]
        return cls(
            damaged=bool(parts),
            damage="; ".join(parts) if parts else None,
            file_bytes=sum(s.file_bytes for s in summaries),
            readable_bytes=sum(s.readable_bytes for s in summaries),
            chunk_count=sum(s.chunk_count for s in summaries),
            message_count=sum(s.message_count for s in summaries),
            losses=tuple(x for s in summaries for x in s.losses),
            lost_records=tuple(r for s in summaries for r in s.lost_records),
            verified=all(s.verified for s in summaries),
        )

    def as_dict(self) -> dict[str, Any]:
        return {
            "damaged": self.damaged,
            "damage": self.damage,
            "verified": self.verified,
            "file_bytes": self.file_bytes,
            "readable": {
                "bytes": self.readable_bytes,
                "lost_bytes": self.lost_bytes,
                "chunks": self.chunk_count,
                "messages": self.message_count,
            },
            "losses": [x.as_dict() for x in self.losses],
            "lost_records": list(self.lost_records),
        }


def loss_text(tl: TopicLosses) -> str:
    """One topic's losses for humans: ``/scan: 12 messages, 3.000-4.000 s``; a count the damage
    hid is ``an unknown number of messages``, a stretch whose topics it hid is
    ``messages of unknown topics``."""
    spans = ", ".join(span_text(x) for x in tl.spans)
    if tl.topic == UNKNOWN_TOPIC:
        what = "messages of unknown topics"
        if tl.messages is not None:
            what = f"{tl.messages} {what}"
        return f"{what}, {spans}"
    if tl.messages is None:
        n = "an unknown number of messages"
    else:
        n = f"{tl.messages} message" + ("" if tl.messages == 1 else "s")
    return f"{tl.topic}: {n}, {spans}"


__all__ = [
    "UNKNOWN_TOPIC",
    "Loss",
    "TopicLoss",
    "TopicLosses",
    "Verdict",
    "by_topic",
    "loss_text",
    "span_text",
]
