"""``info(path)``: what a session log holds, as a typed, frozen :class:`LogInfo` (its table:
:mod:`youbot_logs.cli.info`; its ``--json``: :meth:`LogInfo.to_json`)."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Literal

from youbot_logs.log.damage import Verdict
from youbot_logs.log.messages import Log, Record
from youbot_logs.log.reader import LogReader

SESSION_METADATA = "youbot_logs"
"""Name of the metadata record with the format version, versions, scene, strategy and seed."""
SESSION_END = "session_end"
"""Kind of the ``/events`` record that closes a session."""


def _seconds(ns: int | None) -> float | None:
    return None if ns is None else ns / 1e9


def _maybe_int(v: str | None) -> int | str | None:
    if v is None:
        return None
    try:
        return int(v)
    except ValueError:
        return v


# -- what any MCAP file holds besides its messages --------------------------------------------


@dataclass(frozen=True)
class SchemaRow:
    id: int
    name: str
    encoding: str

    def as_dict(self) -> dict[str, Any]:
        return {"id": self.id, "name": self.name, "encoding": self.encoding}


@dataclass(frozen=True)
class ChannelRow:
    id: int
    topic: str
    message_encoding: str
    schema_id: int
    metadata: Mapping[str, str]
    """Read-only."""

    def as_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "topic": self.topic,
            "message_encoding": self.message_encoding,
            "schema_id": self.schema_id,
            "metadata": dict(self.metadata),
        }


@dataclass(frozen=True)
class AttachmentRow:
    name: str
    media_type: str
    log_time_ns: int
    create_time_ns: int
    bytes: int
    """Size of the attachment's data."""

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "media_type": self.media_type,
            "log_time_ns": self.log_time_ns,
            "create_time_ns": self.create_time_ns,
            "bytes": self.bytes,
        }


@dataclass(frozen=True)
class MetadataRow:
    name: str
    values: Mapping[str, str]
    """Read-only."""

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "values": dict(self.values)}


@dataclass(frozen=True)
class Contents:
    """What any MCAP file (or the files of a bag) holds besides its messages."""

    schemas: tuple[SchemaRow, ...] = ()
    channels: tuple[ChannelRow, ...] = ()
    attachment_records: tuple[AttachmentRow, ...] = ()
    metadata_records: tuple[MetadataRow, ...] = ()
    notes: tuple[str, ...] = ()
    """What the file leaves out that MCAP makes optional: not damage."""

    @property
    def attachment_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.attachment_records)

    @property
    def metadata_names(self) -> tuple[str, ...]:
        return tuple(md.name for md in self.metadata_records)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: ``schemas, channels, attachment_records, metadata_records, notes``."""
        return {
            "schemas": [x.as_dict() for x in self.schemas],
            "channels": [x.as_dict() for x in self.channels],
            "attachment_records": [x.as_dict() for x in self.attachment_records],
            "metadata_records": [x.as_dict() for x in self.metadata_records],
            "notes": list(self.notes),
        }


def contents(reader: LogReader) -> Contents:
    """What any MCAP file holds besides its messages: its schemas, channels, attachment and
    metadata records, and notes."""
    metadata, attachments = reader.records()
    channels, schemas = reader.definitions()
    return Contents(
        schemas=tuple(SchemaRow(sc.id, sc.name, sc.encoding) for _, sc in sorted(schemas.items())),
        channels=tuple(
            ChannelRow(
                ch.id,
                ch.topic,
                ch.message_encoding,
                ch.schema_id,
                MappingProxyType(dict(ch.metadata)),
            )
            for _, ch in sorted(channels.items())
        ),
        attachment_records=tuple(
            AttachmentRow(a.name, a.media_type, int(a.log_time), int(a.create_time), len(a.data))
            for a in attachments
        ),
        metadata_records=tuple(
            MetadataRow(name, MappingProxyType(dict(values))) for name, values in metadata
        ),
        notes=tuple(reader.summary.notes),
    )


def files_contents(
    paths: Iterable[str | os.PathLike[str] | LogReader], *, quick: bool = False
) -> Contents:
    """:func:`contents` of the files of a bag (one, or a rosbag2 folder's splits) merged; each
    file verified first unless ``quick`` (as :func:`info` does). With several files, a note
    names its file. (The damage verdict of the files is :class:`Verdict`'s.)"""
    readers = [p if isinstance(p, LogReader) else LogReader(p) for p in paths]
    parts: list[Contents] = []
    for reader in readers:
        if not quick:
            reader.verify()
        c = contents(reader)
        who = f"{reader.path.name}: " if len(readers) > 1 else ""
        parts.append(
            Contents(
                c.schemas,
                c.channels,
                c.attachment_records,
                c.metadata_records,
                tuple(who + n for n in c.notes),
            )
        )
    return Contents(
        tuple(x for c in parts for x in c.schemas),
        tuple(x for c in parts for x in c.channels),
        tuple(x for c in parts for x in c.attachment_records),
        tuple(x for c in parts for x in c.metadata_records),
        tuple(x for c in parts for x in c.notes),
    )


# -- a session log ----------------------------------------------------------------------------


@dataclass(frozen=True)
class TopicStats:
    """One topic of a session log: its type, count, rate and first / last log time."""

    topic: str
    type_name: str
    count: int
    rate_hz: float | None
    first_s: float | None
    """Log time of the first message (seconds)."""
    last_s: float | None

    def as_dict(self) -> dict[str, Any]:
        return {
            "topic": self.topic,
            "type": self.type_name,
            "count": self.count,
            "rate_hz": self.rate_hz,
            "first_s": self.first_s,
            "last_s": self.last_s,
        }


@dataclass(frozen=True)
class Branch:
    """A branch's parent, branch point and changes (``youbot-logs branch``)."""

    parent: str | None
    parent_sha256: str | None
    at_s: float | None
    at: str | None
    """The ``--at`` it was made with."""
    changes: tuple[str, ...]
    """``key=value`` of every change."""

    def as_dict(self) -> dict[str, Any]:
        return {
            "parent": self.parent,
            "parent_sha256": self.parent_sha256,
            "at_s": self.at_s,
            "at": self.at,
            "changes": list(self.changes),
        }


@dataclass(frozen=True)
class LogInfo:
    """What ``info`` shows of a session log (:func:`info`); :meth:`to_json` is ``--json``."""

    path: str
    file_bytes: int
    profile: str
    library: str
    indexed: bool
    being_written: bool
    """A recorder is still writing it: the figures are what it holds so far."""
    start_s: float | None
    end_s: float | None
    duration_s: float
    message_count: int
    chunk_count: int
    topics: tuple[TopicStats, ...]
    scene: str | None
    strategy: str | None
    seed: int | str | None
    format_version: str | None
    metadata: tuple[str, ...]
    """Names of the metadata records, sorted."""
    attachments: tuple[str, ...]
    """Names of the attachments."""
    session: Mapping[str, Any] | None
    """Details of the last ``session_end`` event (read-only), or None."""
    session_end_s: float | None
    branch: Branch | None
    contents: Contents
    verdict: Verdict
    """The damage verdict, after everything :func:`info` read."""

    @property
    def kind(self) -> Literal["own"]:
        return "own"

    @property
    def damaged(self) -> bool:
        return self.verdict.damaged

    def to_json(self) -> dict[str, Any]:
        """JSON-ready, the keys of ``info --json``: ``path, file_bytes, profile, library,
        indexed, verified, damaged, damage, being_written``, ``readable`` (bytes, lost_bytes,
        chunks, messages), ``losses`` (offset, length, reason, start_ns, end_ns, messages,
        topics), ``lost_records``, ``start_s, end_s, duration_s, message_count,
        chunk_count``, ``topics`` (list of topic, type, count, rate_hz, first_s, last_s),
        ``scene, strategy, seed, format_version`` (from the ``youbot_logs`` metadata record),
        ``metadata`` and ``attachments`` (names), ``session``, ``session_end_s``, ``branch``
        (parent, parent_sha256, at_s, at, changes; or None), ``kind`` (``own``) and what
        :class:`Contents` gives (schemas, channels, attachment and metadata records,
        notes)."""
        return {
            "path": self.path,
            "profile": self.profile,
            "library": self.library,
            "indexed": self.indexed,
            "being_written": self.being_written,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "duration_s": self.duration_s,
            "message_count": self.message_count,
            "chunk_count": self.chunk_count,
            "topics": [t.as_dict() for t in self.topics],
            "scene": self.scene,
            "strategy": self.strategy,
            "seed": self.seed,
            "format_version": self.format_version,
            "metadata": list(self.metadata),
            "attachments": list(self.attachments),
            "session": None if self.session is None else dict(self.session),
            "session_end_s": self.session_end_s,
            "branch": None if self.branch is None else self.branch.as_dict(),
            **self.contents.as_dict(),
            **self.verdict.as_dict(),
            "kind": self.kind,
        }


def info(path: str | os.PathLike[str] | LogReader, *, quick: bool = False) -> LogInfo:
    """What a session log holds (:class:`LogInfo`).

    Unless ``quick``, every chunk is decompressed and checked (CRC, records) against the summary
    first, like ``mcap doctor``: the figures are what the file really holds, and a chunk that
    fails is reported as damage. ``quick`` trusts a summary section that checks out on its own
    (its CRC, statistics and chunk headers).
    """
    reader = path if isinstance(path, LogReader) else LogReader(path)
    if not quick:
        reader.verify()
    meta = reader.metadata()
    session_meta = meta.get(SESSION_METADATA, {})
    session: Mapping[str, Any] | None = None
    session_end_s: float | None = None
    events = reader.summary.topics.get("/events")
    if events is not None and events.count:
        # session_end is the last event: look in the last chunk(s) first, then everywhere
        found = [(t, r) for _, t, r in reader.last_messages("/events") if _is_end(r)]
        if not found:
            found = [(t, r) for _, t, r in reader.iter_messages(["/events"]) if _is_end(r)]
        if found:
            t, rec = found[-1]
            assert isinstance(rec, Log)
            session = MappingProxyType(rec.details())
            session_end_s = t / 1e9
    s = reader.summary  # after reading: includes anything found damaged on the way
    topics = tuple(
        TopicStats(
            ti.topic,
            ti.type_name,
            ti.count,
            ti.rate_hz,
            _seconds(ti.first_ns),
            _seconds(ti.last_ns),
        )
        for ti in s.topics.values()
    )
    what = contents(reader)
    return LogInfo(
        path=str(s.path),
        file_bytes=s.file_bytes,
        profile=s.profile,
        library=s.library,
        indexed=s.indexed,
        being_written=s.being_written,
        start_s=_seconds(s.start_ns),
        end_s=_seconds(s.end_ns),
        duration_s=s.duration_s,
        message_count=s.message_count,
        chunk_count=s.chunk_count,
        topics=topics,
        scene=session_meta.get("scene"),
        strategy=session_meta.get("strategy"),
        seed=_maybe_int(session_meta.get("seed")),
        format_version=session_meta.get("format_version"),
        metadata=tuple(sorted(meta)),
        attachments=tuple(s.attachment_names),
        session=session,
        session_end_s=session_end_s,
        branch=_branch(meta.get("branch")),
        contents=what,
        verdict=Verdict.of([reader.summary]),  # after contents: what reading them found too
    )


def _branch(meta: dict[str, str] | None) -> Branch | None:
    """A branch's parent, branch point and changes (``youbot-logs branch``); None otherwise."""
    if meta is None:
        return None
    changes = meta.get("changes", "")
    return Branch(
        parent=meta.get("parent"),
        parent_sha256=meta.get("parent_sha256"),
        at_s=float(meta["at"]) if "at" in meta else None,
        at=meta.get("at_spec"),
        changes=tuple(changes.split()) if changes else (),
    )


def _is_end(rec: Record) -> bool:
    return isinstance(rec, Log) and rec.name == SESSION_END


__all__ = [
    "SESSION_END",
    "SESSION_METADATA",
    "AttachmentRow",
    "Branch",
    "ChannelRow",
    "Contents",
    "LogInfo",
    "MetadataRow",
    "SchemaRow",
    "TopicStats",
    "contents",
    "files_contents",
    "info",
]
