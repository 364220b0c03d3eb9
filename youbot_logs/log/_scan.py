"""A linear, damage-tolerant scan of an MCAP file's data section.

Reads record by record from the start, keeps every record that is complete (a chunk only when its
whole body is on disk, decompresses and passes its CRC), and stops cleanly at the first record
that is cut or corrupt, remembering where and why. Memory is one record at a time.
"""

from __future__ import annotations

import io
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

MAGIC = b"\x89MCAP0\r\n"
_HEAD = struct.Struct("<BQ")


@dataclass
class ChunkContents:
    """The records of one complete chunk (schemas, channels, messages in file order)."""

    offset: int
    message_start_time: int
    message_end_time: int
    records: list[Schema | Channel | Message]


ScanItem = ChunkContents | Schema | Channel | Message | Metadata | Attachment


@dataclass
class ScanResult:
    """What a scan found; filled in while :func:`scan` is iterated."""

    size: int
    good_end: int = 0
    """Offset just after the last complete record (bytes readable)."""
    chunks: int = 0
    messages: int = 0
    data_end: bool = False
    """The DataEnd record was reached: the data section is complete."""
    error: str | None = None
    """Why the scan stopped early (None if it reached DataEnd or a clean end of file)."""
    lost_chunk: tuple[int, int, int] | None = None
    """(start ns, end ns, uncompressed bytes) of a cut chunk whose header was readable."""
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)


def scan(path: Path, result: ScanResult) -> Iterator[ScanItem]:
    """Yield the complete records of ``path``'s data section; ``result`` tracks progress."""
    with open(path, "rb") as f:
        if f.read(8) != MAGIC:
            result.error = "bad magic"
            return
        pos = 8
        result.good_end = pos
        while True:
            head = f.read(9)
            if len(head) == 0:
                result.error = f"file ends at byte {pos} without a DataEnd record (unfinished)"
                return
            if len(head) < 9:
                result.error = f"record header cut at byte {pos}"
                return
            opcode, length = _HEAD.unpack(head)
            if pos + 9 + length > result.size:
                result.error = (
                    f"{_opname(opcode)} record at byte {pos} ({length} bytes) runs past the end "
                    f"of the file ({result.size} bytes)"
                )
                if opcode == Opcode.CHUNK:
                    result.lost_chunk = _chunk_head(f.read(24))
                return
            body = f.read(length)
            try:
                item = _parse(opcode, body, pos, result)
            except Exception as exc:  # McapError, struct.error, zstd errors...: damage, not a crash
                result.error = f"{_opname(opcode)} record at byte {pos} is corrupt ({exc})"
                return
            pos += 9 + length
            result.good_end = pos
            if opcode == Opcode.DATA_END:
                result.data_end = True
                return
            if opcode == Opcode.FOOTER:
                return
            if item is not None:
                yield item


def _parse(opcode: int, body: bytes, pos: int, result: ScanResult) -> ScanItem | None:
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.CHUNK:
        chunk = Chunk.read(stream)
        records: list[Schema | Channel | Message] = []
        for rec in breakup_chunk(chunk, validate_crc=True):
            if isinstance(rec, Schema | Channel | Message):
                records.append(rec)
        # Commit only once the whole chunk parsed.
        for rec in records:
            _register(rec, result)
        result.chunks += 1
        return ChunkContents(pos, chunk.message_start_time, chunk.message_end_time, records)
    if opcode == Opcode.SCHEMA:
        schema: Schema = Schema.read(stream)
        _register(schema, result)
        return schema
    if opcode == Opcode.CHANNEL:
        channel: Channel = Channel.read(stream)
        _register(channel, result)
        return channel
    if opcode == Opcode.MESSAGE:
        message: Message = Message.read(stream, len(body))
        _register(message, result)
        return message
    if opcode == Opcode.METADATA:
        md: Metadata = Metadata.read(stream)
        return md
    if opcode == Opcode.ATTACHMENT:
        att: Attachment = Attachment.read(stream)
        return att
    return None


def _register(rec: Schema | Channel | Message, result: ScanResult) -> None:
    if isinstance(rec, Schema):
        result.schemas[rec.id] = rec
    elif isinstance(rec, Channel):
        result.channels[rec.id] = rec
    else:
        result.messages += 1


def _chunk_head(data: bytes) -> tuple[int, int, int] | None:
    if len(data) < 24:
        return None
    start, end, size = struct.unpack("<QQQ", data)
    return (start, end, size)


def _opname(opcode: int) -> str:
    try:
        return Opcode(opcode).name
    except ValueError:
        return f"opcode 0x{opcode:02x}"


__all__ = ["MAGIC", "ChunkContents", "ScanItem", "ScanResult", "scan"]
