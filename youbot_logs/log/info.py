"""``info(path)``: what a session log holds, as a JSON-ready dict (its table:
:mod:`youbot_logs.cli.info`)."""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import Any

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


def info(path: str | os.PathLike[str] | LogReader, *, quick: bool = False) -> dict[str, Any]:
    """Summary of a log as plain JSON-serializable data.

    Unless ``quick``, every chunk is decompressed and checked (CRC, records) against the summary
    first, like ``mcap doctor``: the figures are what the file really holds, and a chunk that
    fails is reported as damage. ``quick`` trusts a summary section that checks out on its own
    (its CRC, statistics and chunk headers).

    Keys: ``path, file_bytes, profile, library, indexed, verified, damaged, damage,
    being_written`` (a recorder is still writing it: the figures are what it holds so far),
    ``readable``
    (bytes, lost_bytes, chunks, messages), ``losses`` (offset, length, reason, start_ns, end_ns,
    messages, topics), ``lost_records``, ``start_s, end_s, duration_s, message_count,
    chunk_count``, ``topics`` (list of topic, type, count, rate_hz, first_s, last_s), ``scene,
    strategy, seed, format_version`` (from the ``youbot_logs`` metadata record), ``metadata`` and
    ``attachments`` (names), ``session`` (details of the last ``session_end`` event, or None),
    ``session_end_s``, and what :func:`contents` gives (schemas, channels, attachment and
    metadata records, notes).
    """
    reader = path if isinstance(path, LogReader) else LogReader(path)
    if not quick:
        reader.verify()
    meta = reader.metadata()
    session_meta = meta.get(SESSION_METADATA, {})
    session: dict[str, Any] | None = None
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
            session = rec.details()
            session_end_s = t / 1e9
    s = reader.summary  # after reading: includes anything found damaged on the way
    topics = [
        {
            "topic": ti.topic,
            "type": ti.type_name,
            "count": ti.count,
            "rate_hz": ti.rate_hz,
            "first_s": _seconds(ti.first_ns),
            "last_s": _seconds(ti.last_ns),
        }
        for ti in s.topics.values()
    ]
    return {
        "path": str(s.path),
        "file_bytes": s.file_bytes,
        "profile": s.profile,
        "library": s.library,
        "indexed": s.indexed,
        "verified": s.verified,
        "damaged": s.damaged,
        "damage": s.damage,
        "being_written": s.being_written,
        "readable": {
            "bytes": s.readable_bytes,
            "lost_bytes": s.lost_bytes,
            "chunks": s.chunk_count,
            "messages": s.message_count,
        },
        "losses": [x.as_dict() for x in s.losses],
        "lost_records": list(s.lost_records),
        "start_s": _seconds(s.start_ns),
        "end_s": _seconds(s.end_ns),
        "duration_s": s.duration_s,
        "message_count": s.message_count,
        "chunk_count": s.chunk_count,
        "topics": topics,
        "scene": session_meta.get("scene"),
        "strategy": session_meta.get("strategy"),
        "seed": _maybe_int(session_meta.get("seed")),
        "format_version": session_meta.get("format_version"),
        "metadata": sorted(meta),
        "attachments": list(s.attachment_names),
        "session": session,
        "session_end_s": session_end_s,
        "branch": _branch(meta.get("branch")),
        **contents(reader),
    }


def _branch(meta: dict[str, str] | None) -> dict[str, Any] | None:
    """A branch's parent, branch point and changes (``youbot-logs branch``); None otherwise."""
    if meta is None:
        return None
    changes = meta.get("changes", "")
    return {
        "parent": meta.get("parent"),
        "parent_sha256": meta.get("parent_sha256"),
        "at_s": float(meta["at"]) if "at" in meta else None,
        "at": meta.get("at_spec"),
        "changes": changes.split() if changes else [],
    }


def contents(reader: LogReader) -> dict[str, Any]:
    """What any MCAP file holds besides its messages, JSON-ready: ``schemas`` (id, name,
    encoding), ``channels`` (id, topic, message_encoding, schema_id, metadata),
    ``attachment_records`` (name, media_type, log_time_ns, create_time_ns, bytes),
    ``metadata_records`` (name, values) and ``notes`` (what the file leaves out that MCAP makes
    optional: not damage)."""
    metadata, attachments = reader.records()
    channels, schemas = reader.definitions()
    return {
        "schemas": [
            {"id": sc.id, "name": sc.name, "encoding": sc.encoding}
            for _, sc in sorted(schemas.items())
        ],
        "channels": [
            {
                "id": ch.id,
                "topic": ch.topic,
                "message_encoding": ch.message_encoding,
                "schema_id": ch.schema_id,
                "metadata": dict(ch.metadata),
            }
            for _, ch in sorted(channels.items())
        ],
        "attachment_records": [
            {
                "name": a.name,
                "media_type": a.media_type,
                "log_time_ns": int(a.log_time),
                "create_time_ns": int(a.create_time),
                "bytes": len(a.data),
            }
            for a in attachments
        ],
        "metadata_records": [{"name": name, "values": values} for name, values in metadata],
        "notes": list(reader.summary.notes),
    }


def files_contents(
    paths: Iterable[str | os.PathLike[str] | LogReader], *, quick: bool = False
) -> dict[str, Any]:
    """:func:`contents` of the files of a bag (one, or a rosbag2 folder's splits) merged, with
    the ``attachments`` and ``metadata`` names and the damage verdict (``damaged``,
    ``damage``); each file verified first unless ``quick`` (as :func:`info` does). With several
    files, a note or damage names its file."""
    readers = [p if isinstance(p, LogReader) else LogReader(p) for p in paths]
    out: dict[str, Any] = {
        "schemas": [],
        "channels": [],
        "attachment_records": [],
        "metadata_records": [],
        "notes": [],
    }
    damage: list[str] = []
    for reader in readers:
        path = reader.path
        if not quick:
            reader.verify()
        c = contents(reader)
        for key in ("schemas", "channels", "attachment_records", "metadata_records"):
            out[key].extend(c[key])
        who = f"{path.name}: " if len(readers) > 1 else ""
        out["notes"].extend(who + n for n in c["notes"])
        s = reader.summary
        if s.damaged:
            damage.append(who + (s.damage or "damaged"))
    out["attachments"] = [a["name"] for a in out["attachment_records"]]
    out["metadata"] = [md["name"] for md in out["metadata_records"]]
    out["damaged"] = bool(damage)
    out["damage"] = "; ".join(damage) if damage else None
    return out


def _is_end(rec: Record) -> bool:
    return isinstance(rec, Log) and rec.name == SESSION_END


__all__ = ["SESSION_END", "SESSION_METADATA", "contents", "files_contents", "info"]
