"""Salvage a truncated or killed recording into a valid, indexed MCAP file.

Every complete chunk of the input (its schemas, channels and messages, bytes unchanged) and every
metadata record and attachment found before the damage is rewritten through :class:`LogWriter`
(same chunk policy, full summary and indexes). The report says what was kept per topic and what
was lost: the bytes after the last complete record, and the time span of a chunk cut by the
damage when its header survived. (A writer killed before ``finish()`` also loses its open chunk,
which never reached the disk: at most ``chunk_max_s`` of sim time with :class:`LogWriter`.)
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from rich.console import Console
from rich.table import Table

from youbot_logs.config import LogConfig
from youbot_logs.errors import LogError
from youbot_logs.log._scan import ChunkContents, ScanResult, scan
from youbot_logs.log.reader import LogReader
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
    """Bytes of the input up to the end of its last complete record."""
    last_log_time_ns: int | None
    """Log time of the last message kept."""
    lost_chunk: tuple[int, int, int] | None
    """(start ns, end ns, uncompressed bytes) of a chunk cut by the damage, when known."""

    @property
    def lost_bytes(self) -> int:
        """Bytes after the last complete record (what could not be salvaged)."""
        return self.input_bytes - self.readable_bytes

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (paths as str, times in ns)."""
        lost = None
        if self.lost_chunk is not None:
            a, b, n = self.lost_chunk
            lost = {"start_ns": a, "end_ns": b, "uncompressed_bytes": n}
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
            "lost_chunk": lost,
        }

    def render(self, console: Console | None = None) -> Table:
        """A rich table of the kept messages per topic, the losses in the caption; printed to
        ``console`` when one is given."""
        state = "[bold red]damaged[/]" if self.damaged else "intact"
        table = Table(title=f"recovered {self.in_path} ({state}) -> {self.out_path}")
        table.add_column("topic", style="bold")
        table.add_column("messages kept", justify="right")
        for topic, n in self.messages.items():
            table.add_row(topic, str(n))
        lines = self.describe().splitlines()[1:]
        if self.metadata_kept or self.attachments_kept:
            kept = [*self.metadata_kept, *self.attachments_kept]
            lines.append(f"metadata / attachments kept: {', '.join(kept)}")
        table.caption = "\n".join(lines)
        if console is not None:
            console.print(table)
        return table

    def describe(self) -> str:
        """A few human-readable lines."""
        lines = [
            f"{self.in_path} -> {self.out_path}",
            f"kept {self.messages_kept} messages in {self.chunks_kept} chunks "
            f"({self.readable_bytes} of {self.input_bytes} bytes readable, "
            f"{self.lost_bytes} lost)",
        ]
        if self.damage:
            lines.append(f"damage: {self.damage}")
        if self.lost_chunk is not None:
            a, b, n = self.lost_chunk
            lines.append(f"cut chunk: {a * 1e-9:.3f}-{b * 1e-9:.3f} s, {n} bytes uncompressed")
        return "\n".join(lines)


def _same(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def recover(
    in_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    *,
    chunk_size: int = LogConfig.chunk_size,
    chunk_max_s: float = LogConfig.chunk_max_s,
) -> RecoverReport:
    """Rewrite everything readable of ``in_path`` into a valid indexed MCAP at ``out_path``."""
    src, dst = Path(in_path), Path(out_path)
    reader = LogReader(src)  # missing / empty / not MCAP -> LogError
    if _same(src, dst):
        raise LogError(f"{dst}: refusing to recover a file onto itself; choose another output")
    if dst.exists() and not dst.is_file():
        raise LogError(f"{dst}: exists and is not a regular file; choose another output")
    result = ScanResult(size=reader.size)
    per_topic: dict[str, int] = {}
    metadata: list[str] = []
    attachments: list[str] = []
    last_time: int | None = None
    tmp = dst.with_name(dst.name + ".partial")
    writer = LogWriter(tmp, chunk_size=chunk_size, chunk_max_s=chunk_max_s)
    try:

        def put(m: Message) -> None:
            nonlocal last_time
            channel: Channel | None = result.channels.get(m.channel_id)
            if channel is None:
                return
            schema: Schema | None = result.schemas.get(channel.schema_id)
            writer.write_encoded(
                channel.topic,
                schema.name if schema is not None else "",
                schema.encoding if schema is not None else "",
                schema.data if schema is not None else b"",
                channel.message_encoding,
                m.data,
                int(m.log_time),
                int(m.publish_time),
                int(m.sequence),
                dict(channel.metadata),
            )
            per_topic[channel.topic] = per_topic.get(channel.topic, 0) + 1
            last_time = int(m.log_time) if last_time is None else max(last_time, int(m.log_time))

        for item in scan(src, result):
            if isinstance(item, ChunkContents):
                for rec in item.records:
                    if isinstance(rec, Message):
                        put(rec)
            elif isinstance(item, Message):
                put(item)
            elif isinstance(item, Metadata):
                writer.add_metadata(item.name, dict(item.metadata))
                metadata.append(item.name)
            elif isinstance(item, Attachment):
                writer.add_attachment(
                    item.name,
                    item.media_type,
                    bytes(item.data),
                    int(item.log_time),
                    int(item.create_time),
                )
                attachments.append(item.name)
        writer.close()
        os.replace(tmp, dst)
    except BaseException:
        writer.close()
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    damaged = reader.problem is not None or not result.data_end
    damage = None
    if damaged:
        parts = [x for x in (reader.problem, result.error) if x]
        damage = "; ".join(parts) if parts else "incomplete file"
    return RecoverReport(
        in_path=src,
        out_path=dst,
        damaged=damaged,
        damage=damage,
        messages=MappingProxyType(dict(sorted(per_topic.items()))),
        messages_kept=sum(per_topic.values()),
        chunks_kept=result.chunks,
        metadata_kept=tuple(metadata),
        attachments_kept=tuple(attachments),
        input_bytes=reader.size,
        readable_bytes=result.good_end if damaged else reader.size,
        last_log_time_ns=last_time,
        lost_chunk=result.lost_chunk,
    )


__all__ = ["RecoverReport", "recover"]
