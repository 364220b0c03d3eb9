"""Bounded parsing of MCAP records, for files that may be damaged anywhere.

mcap's own record readers trust every length they read: a corrupt string length becomes a
``UnicodeDecodeError`` or a multi-gigabyte read (``MemoryError``). The parsers here read from one
record body whose size is already bounded by the file size, check every inner length against what
is left of that body, decode strings strictly, bound the decompressed size of a chunk by its
header (and the compressor's own frame header), and raise :class:`Corrupt` — one exception type,
with a reason — for anything that does not add up. They return mcap's record dataclasses, so the
rest of the package keeps mcap's types.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Final

import zstandard
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

try:  # ISA-L's CRC-32 (SIMD): the same checksum as zlib's, 4-6x faster on 160 KB chunks
    from isal.isal_zlib import crc32
except ImportError:  # pragma: no cover - isal is a dependency; zlib gives the same value
    from zlib import crc32

MAGIC: Final = b"\x89MCAP0\r\n"
HEAD: Final = struct.Struct("<BQ")
"""Every record starts with its opcode (u8) and the length of its body (u64)."""
FOOTER_SIZE: Final = 9 + 20
"""A Footer record: opcode, length, summary start, summary offset start, summary CRC."""
MAX_CHUNK_BYTES: Final = 1 << 31
"""No chunk of a real log decompresses to more than this (2 GiB): a larger header is corrupt."""

CHUNK_HEAD: Final = struct.Struct("<QQQII")
"""A Chunk body's fixed start: start time, end time, uncompressed size, uncompressed CRC, length
of the compression name."""
_MSG: Final = struct.Struct("<HIQQ")
_MESSAGE: Final = int(Opcode.MESSAGE)

DATA_OPCODES: Final = frozenset(
    int(o)
    for o in (
        Opcode.SCHEMA,
        Opcode.CHANNEL,
        Opcode.MESSAGE,
        Opcode.CHUNK,
        Opcode.MESSAGE_INDEX,
        Opcode.ATTACHMENT,
        Opcode.METADATA,
        Opcode.DATA_END,
    )
)
"""Records that belong in the data section (after the Header)."""
SUMMARY_OPCODES: Final = frozenset(
    int(o)
    for o in (
        Opcode.SCHEMA,
        Opcode.CHANNEL,
        Opcode.CHUNK_INDEX,
        Opcode.ATTACHMENT_INDEX,
        Opcode.METADATA_INDEX,
        Opcode.STATISTICS,
        Opcode.SUMMARY_OFFSET,
    )
)

"""Records that belong in the summary section."""
MIN_BODY: Final = {
    int(Opcode.HEADER): 8,
    int(Opcode.FOOTER): 20,
    int(Opcode.SCHEMA): 2 + 4 + 4 + 4,
    int(Opcode.CHANNEL): 2 + 2 + 4 + 4 + 4,
    int(Opcode.MESSAGE): 22,
    int(Opcode.CHUNK): CHUNK_HEAD.size + 8,
    int(Opcode.MESSAGE_INDEX): 2 + 4,
    int(Opcode.CHUNK_INDEX): 8 * 4 + 4 + 8 + 4 + 8 + 8,
    int(Opcode.ATTACHMENT): 8 + 8 + 4 + 4 + 8 + 4,
    int(Opcode.ATTACHMENT_INDEX): 8 * 5 + 4 + 4,
    int(Opcode.STATISTICS): 8 + 2 + 4 * 4 + 8 + 8 + 4,
    int(Opcode.METADATA): 4 + 4,
    int(Opcode.METADATA_INDEX): 8 + 8 + 4,
    int(Opcode.SUMMARY_OFFSET): 1 + 8 + 8,
    int(Opcode.DATA_END): 4,
}
"""The smallest body each known record can have."""


class Corrupt(ValueError):
    """A record (or a chunk's contents) that cannot be what it claims to be."""


def opname(opcode: int) -> str:
    """``CHUNK``, ``METADATA``, ... or ``opcode 0x7f`` for an unknown one."""
    try:
        return Opcode(opcode).name
    except ValueError:
        return f"opcode 0x{opcode:02x}"


class Cursor:
    """Reads little-endian fields from ``buf[pos:end]``; every read is checked against ``end``."""

    __slots__ = ("buf", "end", "pos")

    def __init__(self, buf: bytes | memoryview, pos: int = 0, end: int | None = None) -> None:
        self.buf = buf
        self.pos = pos
        self.end = len(buf) if end is None else end

    @property
    def left(self) -> int:
        return self.end - self.pos

    def _need(self, n: int, what: str) -> None:
        if n < 0 or self.pos + n > self.end:
            raise Corrupt(f"{what} ({n} bytes) runs past the record ({self.left} bytes left)")

    def _unpack(self, fmt: struct.Struct, what: str) -> int:
        self._need(fmt.size, what)
        (v,) = fmt.unpack_from(self.buf, self.pos)
        self.pos += fmt.size
        return int(v)

    def u8(self, what: str = "field") -> int:
        return self._unpack(_U8, what)

    def u16(self, what: str = "field") -> int:
        return self._unpack(_U16, what)

    def u32(self, what: str = "field") -> int:
        return self._unpack(_U32, what)

    def u64(self, what: str = "field") -> int:
        return self._unpack(_U64, what)

    def take(self, n: int, what: str = "data") -> bytes:
        self._need(n, what)
        out = bytes(self.buf[self.pos : self.pos + n])
        self.pos += n
        return out

    def view(self, n: int, what: str = "data") -> memoryview:
        self._need(n, what)
        out = memoryview(self.buf)[self.pos : self.pos + n]
        self.pos += n
        return out

    def string(self, what: str = "string") -> str:
        n = self.u32(f"length of {what}")
        raw = self.take(n, what)
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError:
            raise Corrupt(f"{what} is not UTF-8") from None

    def string_map(self, what: str) -> dict[str, str]:
        n = self.u32(f"length of {what}")
        self._need(n, what)
        stop = self.pos + n
        out: dict[str, str] = {}
        inner = Cursor(self.buf, self.pos, stop)
        while inner.pos < stop:
            key = inner.string(f"key of {what}")
            out[key] = inner.string(f"value of {what}")
        self.pos = stop
        return out

    def id_map(self, what: str) -> dict[int, int]:
        """A map of u16 -> u64 (channel id -> count or offset)."""
        n = self.u32(f"length of {what}")
        if n % 10:
            raise Corrupt(f"{what} is {n} bytes, not a whole number of u16/u64 pairs")
        self._need(n, what)
        out: dict[int, int] = {}
        for k in range(n // 10):
            cid, value = _ID_U64.unpack_from(self.buf, self.pos + 10 * k)
            if cid in out:
                raise Corrupt(f"{what} lists channel {cid} twice")
            out[cid] = value
        self.pos += n
        return out


_U8 = struct.Struct("<B")
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_ID_U64 = struct.Struct("<HQ")


@dataclass(frozen=True)
class ChunkRecord:
    """A Chunk record's header fields and where its compressed data lies in the body."""

    start_ns: int
    end_ns: int
    uncompressed_size: int
    uncompressed_crc: int
    compression: str
    data_offset: int
    """Offset of the compressed data in the record body."""
    data_length: int

    @property
    def body_length(self) -> int:
        """The body length the fields imply (the record's length field should agree)."""
        return self.data_offset + self.data_length


def parse_chunk_head(body: bytes | memoryview) -> ChunkRecord:
    """The fields of a Chunk body (not its data)."""
    c = Cursor(body)
    c._need(CHUNK_HEAD.size, "chunk header")
    start, end, size, crc, name_len = CHUNK_HEAD.unpack_from(body, 0)
    c.pos = CHUNK_HEAD.size
    raw_name = c.take(name_len, "compression name")
    try:
        compression = raw_name.decode("ascii")
    except UnicodeDecodeError:
        raise Corrupt(f"compression name {raw_name[:16]!r} is not ASCII") from None
    n = c.u64("length of the chunk data")
    c._need(n, "chunk data")
    if start > end:
        raise Corrupt(f"chunk starts at {start} ns, after its end at {end} ns")
    return ChunkRecord(start, end, size, crc, compression, c.pos, n)


def decompress(head: ChunkRecord, body: bytes | memoryview) -> bytes:
    """The uncompressed records of a chunk: size bounded, CRC checked (when the writer set it)."""
    size = head.uncompressed_size
    if size > MAX_CHUNK_BYTES:
        raise Corrupt(f"chunk claims {size} uncompressed bytes")
    data = memoryview(body)[head.data_offset : head.data_offset + head.data_length]
    try:
        if head.compression == "zstd":
            out = _zstd(data, size)
        elif head.compression == "lz4":
            out = _lz4(data, size)
        elif head.compression == "":
            out = bytes(data)
        else:
            raise Corrupt(f"unsupported compression {head.compression!r}")
    except zstandard.ZstdError as exc:
        raise Corrupt(f"zstd: {exc}") from None
    if len(out) != size:
        raise Corrupt(f"chunk decompresses to {len(out)} bytes, its header says {size}")
    if head.uncompressed_crc != 0:
        actual = crc32(out)
        if actual != head.uncompressed_crc:
            raise Corrupt(
                f"CRC mismatch: expected {head.uncompressed_crc:#010x}, computed {actual:#010x}"
            )
    return out


def _zstd(data: memoryview, size: int) -> bytes:
    try:
        params = zstandard.get_frame_parameters(data)
    except zstandard.ZstdError as exc:
        raise Corrupt(f"zstd frame header: {exc}") from None
    declared = params.content_size
    # python-zstandard allocates a frame's declared content size up front: check it first.
    if declared not in (zstandard.CONTENTSIZE_UNKNOWN, zstandard.CONTENTSIZE_ERROR):
        if declared != size:
            raise Corrupt(f"zstd frame holds {declared} bytes, the chunk header says {size}")
        out: bytes = zstandard.ZstdDecompressor().decompress(data)
        return out
    # Without a declared size, stream with a bounded read (never more than the header says).
    reader = zstandard.ZstdDecompressor().stream_reader(data, read_across_frames=True)
    streamed: bytes = reader.read(size + 1)
    return streamed


def _lz4(data: memoryview, size: int) -> bytes:
    try:
        import lz4.frame  # type: ignore[import-untyped]
    except ImportError:
        raise Corrupt("lz4-compressed, and the lz4 package is not installed") from None
    try:
        d = lz4.frame.LZ4FrameDecompressor()
        out: bytes = d.decompress(bytes(data), max_length=size + 1)
    except RuntimeError as exc:  # lz4's error type for a corrupt frame
        raise Corrupt(f"lz4: {exc}") from None
    return out


def chunk_items(data: bytes) -> Iterator[tuple[int, int, int, int]]:
    """``(offset, opcode, body start, body end)`` of every record of an uncompressed chunk; a cut
    record or a Message record under its minimal size raises."""
    n = len(data)
    o = 0
    while o < n:
        if o + 9 > n:
            raise Corrupt(f"record header cut at byte {o} of {n} uncompressed")
        opcode, length = HEAD.unpack_from(data, o)
        b = o + 9
        if length > n - b:
            raise Corrupt(f"record at byte {o} runs past the uncompressed data ({n} bytes)")
        if opcode == _MESSAGE and length < 22:
            raise Corrupt(f"message record at byte {o} is {length} bytes, under 22")
        yield o, opcode, b, b + length
        o = b + length


def message_head(data: bytes | memoryview, body: int) -> tuple[int, int, int, int]:
    """``(channel id, sequence, log time, publish time)`` of the Message body at ``body``."""
    cid, seq, t, pt = _MSG.unpack_from(data, body)
    return int(cid), int(seq), int(t), int(pt)


def implied_length(opcode: int, prefix: bytes | memoryview) -> int | None:
    """The body length that the inner length fields of a Chunk, Attachment or Metadata record
    imply, read from the first bytes of its body (None: not such a record, or ``prefix`` is too
    short to tell). Used to read past a record whose own length field is corrupt."""
    c = Cursor(prefix)

    def skip_string() -> None:
        n = c.u32()
        c.pos += n

    try:
        if opcode == Opcode.CHUNK:
            c.pos = CHUNK_HEAD.size - 4  # the compression name
            skip_string()
            n = c.u64()
            return c.pos + n
        if opcode == Opcode.ATTACHMENT:
            c.pos = 16  # log time, create time
            skip_string()
            skip_string()
            n = c.u64()
            return c.pos + n + 4
        if opcode == Opcode.METADATA:
            skip_string()
            n = c.u32()
            return c.pos + n
    except Corrupt:
        return None
    return None


# -- one parser per record type (bodies only: after the opcode and length) ----------------------


def parse_header(body: bytes | memoryview) -> Header:
    c = Cursor(body)
    return Header(profile=c.string("profile"), library=c.string("library"))


def header_extra(body: bytes | memoryview) -> bytes:
    """The bytes of a Header body after its two strings (none from this MCAP version's
    writers; a later version's fields otherwise, or a library string cut short by a corrupt
    length)."""
    c = Cursor(body)
    c.string("profile")
    c.string("library")
    return c.take(c.left)


def parse_footer(body: bytes | memoryview) -> Footer:
    c = Cursor(body)
    return Footer(summary_start=c.u64(), summary_offset_start=c.u64(), summary_crc=c.u32())


def parse_schema(body: bytes | memoryview) -> Schema:
    c = Cursor(body)
    sid = c.u16("schema id")
    name = c.string("schema name")
    encoding = c.string("schema encoding")
    n = c.u32("length of the schema data")
    return Schema(id=sid, name=name, encoding=encoding, data=c.take(n, "schema data"))


def parse_channel(body: bytes | memoryview) -> Channel:
    c = Cursor(body)
    cid = c.u16("channel id")
    schema_id = c.u16("schema id")
    topic = c.string("topic")
    encoding = c.string("message encoding")
    meta = c.string_map("channel metadata")
    return Channel(
        id=cid, topic=topic, message_encoding=encoding, metadata=meta, schema_id=schema_id
    )


def parse_message(body: bytes | memoryview) -> Message:
    if len(body) < 22:
        raise Corrupt(f"message record is {len(body)} bytes, under 22")
    cid, seq, t, pt = _MSG.unpack_from(body, 0)
    return Message(channel_id=cid, sequence=seq, log_time=t, publish_time=pt, data=bytes(body[22:]))


def parse_message_index(body: bytes | memoryview) -> MessageIndex:
    c = Cursor(body)
    cid = c.u16("channel id")
    n = c.u32("length of the message index")
    if n % 16:
        raise Corrupt(f"message index entries are {n} bytes, not a whole number of pairs")
    c._need(n, "message index entries")
    entries = list(struct.iter_unpack("<QQ", c.take(n)))
    # Bytes after the entries are fields of a later MCAP version: ignored, as the spec says.
    return MessageIndex(channel_id=cid, records=entries)


def message_index_extra(body: bytes | memoryview) -> int:
    """Bytes of a MessageIndex body after its entries (0 from this MCAP version's writers;
    more is either a later version's fields or a corrupt length: the survey tells them apart by
    whether a record follows)."""
    if len(body) < 6:
        return 0
    (n,) = _U32.unpack_from(body, 2)
    return max(0, len(body) - 6 - n)


def parse_chunk_index(body: bytes | memoryview) -> ChunkIndex:
    c = Cursor(body)
    start, end, offset, length = c.u64(), c.u64(), c.u64(), c.u64()
    offsets = c.id_map("message index offsets")
    index_length = c.u64()
    compression = c.string("compression")
    compressed, uncompressed = c.u64(), c.u64()
    if start > end:
        raise Corrupt(f"chunk index starts at {start} ns, after its end at {end} ns")
    return ChunkIndex(
        message_start_time=start,
        message_end_time=end,
        chunk_start_offset=offset,
        chunk_length=length,
        message_index_offsets=offsets,
        message_index_length=index_length,
        compression=compression,
        compressed_size=compressed,
        uncompressed_size=uncompressed,
    )


def parse_attachment(body: bytes | memoryview) -> Attachment:
    c = Cursor(body)
    log_time, create_time = c.u64(), c.u64()
    name = c.string("attachment name")
    media_type = c.string("media type")
    n = c.u64("length of the attachment data")
    data = c.take(n, "attachment data")
    stop = c.pos
    crc = c.u32("attachment CRC")
    if crc != 0:
        actual = crc32(memoryview(body)[:stop])
        if actual != crc:
            raise Corrupt(f"attachment {name!r} fails its CRC")
    return Attachment(
        log_time=log_time, create_time=create_time, name=name, media_type=media_type, data=data
    )


def parse_attachment_index(body: bytes | memoryview) -> AttachmentIndex:
    c = Cursor(body)
    offset, length, log_time, create_time, size = c.u64(), c.u64(), c.u64(), c.u64(), c.u64()
    return AttachmentIndex(
        offset=offset,
        length=length,
        log_time=log_time,
        create_time=create_time,
        data_size=size,
        name=c.string("attachment name"),
        media_type=c.string("media type"),
    )


def parse_metadata(body: bytes | memoryview) -> Metadata:
    c = Cursor(body)
    name = c.string("metadata name")
    return Metadata(name=name, metadata=c.string_map("metadata"))


def parse_metadata_index(body: bytes | memoryview) -> MetadataIndex:
    c = Cursor(body)
    offset, length = c.u64(), c.u64()
    return MetadataIndex(offset=offset, length=length, name=c.string("metadata name"))


def parse_statistics(body: bytes | memoryview) -> Statistics:
    c = Cursor(body)
    message_count = c.u64()
    schema_count = c.u16()
    channel_count, attachment_count = c.u32(), c.u32()
    metadata_count, chunk_count = c.u32(), c.u32()
    start, end = c.u64(), c.u64()
    counts = c.id_map("channel message counts")
    return Statistics(
        message_count=message_count,
        schema_count=schema_count,
        channel_count=channel_count,
        attachment_count=attachment_count,
        metadata_count=metadata_count,
        chunk_count=chunk_count,
        message_start_time=start,
        message_end_time=end,
        channel_message_counts=counts,
    )


def parse_summary_offset(body: bytes | memoryview) -> SummaryOffset:
    c = Cursor(body)
    return SummaryOffset(group_opcode=c.u8(), group_start=c.u64(), group_length=c.u64())


def parse_data_end(body: bytes | memoryview) -> DataEnd:
    return DataEnd(data_section_crc=Cursor(body).u32())


__all__ = [
    "CHUNK_HEAD",
    "DATA_OPCODES",
    "FOOTER_SIZE",
    "HEAD",
    "MAGIC",
    "MAX_CHUNK_BYTES",
    "MIN_BODY",
    "SUMMARY_OPCODES",
    "ChunkRecord",
    "Corrupt",
    "Cursor",
    "chunk_items",
    "crc32",
    "decompress",
    "header_extra",
    "implied_length",
    "message_head",
    "message_index_extra",
    "opname",
    "parse_attachment",
    "parse_attachment_index",
    "parse_channel",
    "parse_chunk_head",
    "parse_chunk_index",
    "parse_data_end",
    "parse_footer",
    "parse_header",
    "parse_message",
    "parse_message_index",
    "parse_metadata",
    "parse_metadata_index",
    "parse_schema",
    "parse_statistics",
    "parse_summary_offset",
]
