"""Salvage a damaged, truncated or killed recording into a valid, indexed MCAP file.

Every intact chunk of the input (its schemas, channels and messages, message bytes unchanged),
every metadata record and every attachment that can be read is rewritten through
:class:`LogWriter` (same chunk policy, full summary and indexes), messages in log-time order. The
input is read by :class:`LogReader` with every chunk checked: through its summary when that checks
out, else by a survey that resynchronises after each damaged stretch and drops byte-identical
duplicates (see :mod:`youbot_logs.log._scan`). The report says what was kept per topic and what
was lost, by topic and time range, as far as the damage lets it be known (the message indexes
that follow a damaged chunk, or the summary, name its topics; else the chunks around it bound its
time). A writer killed before ``finish()`` also loses its open chunk, which never reached the
disk: at most ``chunk_max_s`` of sim time with :class:`LogWriter`.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from youbot_logs.config import LogConfig
from youbot_logs.errors import LogError
from youbot_logs.log.damage import Loss, TopicLosses, by_topic
from youbot_logs.log.reader import LogReader

if TYPE_CHECKING:
    from mcap.records import Attachment

    from youbot_logs.log.writer import LogWriter


@dataclass(frozen=True)
class RecoverReport:
    """What :func:`recover` kept and lost."""

    in_path: Path
    out_path: Path
    damaged: bool
    """The input was damaged (False: it was intact and has simply been rewritten)."""
    damage: str | None
    messages: Mapping[str, int]
    """Messages kept, per topic."""
    messages_kept: int
    chunks_kept: int
    metadata_kept: tuple[str, ...]
    attachments_kept: tuple[str, ...]
    input_bytes: int
    readable_bytes: int
    """Bytes of the input outside its damaged stretches."""
    last_log_time_ns: int | None
    """Log time of the last message kept."""
    losses: tuple[Loss, ...] = ()
    """One entry per damaged stretch that held (or may have held) data."""
    lost_records: tuple[str, ...] = ()
    """Metadata and attachments the input's summary lists but that could not be read."""
    notes: tuple[str, ...] = ()
    """What the input left out that MCAP makes optional (its summary, parts of it, message
    indexes): not damage; the output has them all."""

    @property
    def lost_bytes(self) -> int:
        """Bytes of the input that could not be read."""
        return self.input_bytes - self.readable_bytes

    @property
    def lost(self) -> bool:
        """Whether anything was (or may have been) lost: ``recover`` then exits 3."""
        return bool(self.losses or self.lost_records)

    @property
    def lost_by_topic(self) -> Mapping[str, TopicLosses]:
        """The losses per topic (``?``: stretches whose topics the damage hid)."""
        return by_topic(self.losses)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (paths as str, times in ns)."""
        return {
            "in_path": str(self.in_path),
            "out_path": str(self.out_path),
            "damaged": self.damaged,
            "damage": self.damage,
            "messages": dict(self.messages),
            "messages_kept": self.messages_kept,
            "chunks_kept": self.chunks_kept,
            "metadata_kept": list(self.metadata_kept),
            "attachments_kept": list(self.attachments_kept),
            "input_bytes": self.input_bytes,
            "readable_bytes": self.readable_bytes,
            "lost_bytes": self.lost_bytes,
            "last_log_time_ns": self.last_log_time_ns,
            "lost": self.lost,
            "losses": [x.as_dict() for x in self.losses],
            "lost_by_topic": {
                k: {"messages": v.messages, "spans_ns": [list(s) for s in v.spans]}
                for k, v in self.lost_by_topic.items()
            },
            "lost_records": list(self.lost_records),
            "notes": list(self.notes),
        }

    def describe(self) -> str:
        """A few human-readable lines."""
        lines = [
            f"{self.in_path} -> {self.out_path}",
            f"kept {_count(self.messages_kept, 'message')} from "
            f"{_count(self.chunks_kept, 'chunk')} ({self.readable_bytes} of {self.input_bytes} "
            f"bytes readable, {self.lost_bytes} lost)",
        ]
        kept = [*self.metadata_kept, *self.attachments_kept]
        if kept:
            lines.append(f"metadata / attachments kept: {', '.join(kept)}")
        if self.damage:
            lines.append(f"damage: {self.damage}")
        for name in self.lost_records:
            lines.append(f"lost: {name}")
        lines.extend(f"note: {n}" for n in self.notes)
        if self.lost:
            lines.append("something was lost: exit code 3")
        elif self.damaged:
            lines.append("nothing was lost")
        else:
            lines.append("no damage found")
        return "\n".join(lines)


def _count(n: int, what: str) -> str:
    return f"{n} {what}" if n == 1 else f"{n} {what}s"


def _same(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def copy_records(
    reader: LogReader, writer: LogWriter
) -> tuple[list[tuple[str, dict[str, str]]], list[Attachment]]:
    """Write every readable metadata record and attachment of ``reader`` into ``writer``, in
    file order, with their times; returns them (``reader.records()``)."""
    metadata, attachments = reader.records()
    for name, values in metadata:
        writer.add_metadata(name, values)
    for att in attachments:
        writer.add_attachment(
            att.name, att.media_type, bytes(att.data), int(att.log_time), int(att.create_time)
        )
    return metadata, attachments


def recover(
    in_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    *,
    chunk_size: int = LogConfig.chunk_size,
    chunk_max_s: float = LogConfig.chunk_max_s,
    require_messages: bool = False,
) -> RecoverReport:
    """Rewrite everything readable of ``in_path`` into a valid indexed MCAP at ``out_path``
    (written beside it as ``OUT.partial`` and renamed when complete). With
    ``require_messages``, a damaged file with no readable message, metadata or attachment is a
    LogError and ``out_path`` is left as it was (an intact empty file gives an empty one)."""
    src, dst = Path(in_path), Path(out_path)
    reader = LogReader(src)  # missing / empty / not MCAP -> LogError
    if _same(src, dst):
        raise LogError(f"{dst}: refusing to recover a file onto itself; choose another output")
    if dst.exists() and not dst.is_file():
        raise LogError(f"{dst}: exists and is not a regular file; choose another output")
    reader.verify()
    per_topic: dict[str, int] = {}
    last_time: int | None = None
    tmp = dst.with_name(dst.name + ".partial")
    from youbot_logs.log.writer import LogWriter  # not needed to read (youbot_logs.log)

    try:
        writer = LogWriter(tmp, chunk_size=chunk_size, chunk_max_s=chunk_max_s)
    except LogError as exc:  # the message names the output, not its partial name
        raise LogError(str(exc).replace(str(tmp), str(dst))) from None
    try:
        metadata, attachments = copy_records(reader, writer)
        defs = reader.channel_definitions()
        for raw in reader.iter_raw(on_damage="skip"):
            writer.write_raw(raw, *defs[raw.topic])
            per_topic[raw.topic] = per_topic.get(raw.topic, 0) + 1
            last_time = raw.log_time_ns if last_time is None else max(last_time, raw.log_time_ns)
        writer.close()
        if (
            require_messages
            and reader.summary.damaged
            and not (per_topic or metadata or attachments)
        ):
            raise LogError(
                f"{src}: nothing to salvage (no readable message, metadata or attachment)"
            )
        os.replace(tmp, dst)
    except LogError as exc:
        with contextlib.suppress(LogError):
            writer.close()
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise LogError(str(exc).replace(str(tmp), str(dst))) from None
    except BaseException:
        with contextlib.suppress(LogError):
            writer.close()
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    s = reader.summary
    return RecoverReport(
        in_path=src,
        out_path=dst,
        damaged=s.damaged,
        damage=s.damage,
        messages=MappingProxyType(dict(sorted(per_topic.items()))),
        messages_kept=sum(per_topic.values()),
        chunks_kept=s.chunk_count,
        metadata_kept=tuple(name for name, _ in metadata),
        attachments_kept=tuple(a.name for a in attachments),
        input_bytes=reader.size,
        readable_bytes=s.readable_bytes,
        last_log_time_ns=last_time,
        losses=s.losses,
        lost_records=s.lost_records,
        notes=s.notes,
    )


__all__ = ["RecoverReport", "copy_records", "recover"]
