"""The record framing of a whole MCAP file, as a stream reader meets it.

A reader without the index (mcap's ``NonSeekingReader``, a viewer fed over a pipe) walks the file
record by record: opcode (u8), length (u64), then that many bytes, up to the Footer. One wrong
length outside a chunk (a MessageIndex record's 326 read as 327) moves every later record out of
frame: the stream reader then meets a garbage length and stops, and everything after is lost to
it, while a reader that seeks through the summary reads the file whole. This module walks only
the record heads (9 bytes each; chunk bodies are seeked over: the framing inside a chunk is
checked where the chunk is decompressed, :func:`youbot_logs.log._mcap.chunk_items`).

Extra bytes at the end of a record are not damage: the specification tells readers to skip them,
and the walk follows each record's own length. Unknown opcodes are skipped as the specification
says. The framing is broken only where a stream reader cannot go on: a record head or body that
runs past the end of the file, a Footer that is not the last record, or none at all; or a record
outside the chunks whose own fields do not fit in it (a Schema whose name length was zeroed
reads its encoding and data from the wrong bytes, and a stream reader parses every such record
as it meets it). Those bodies are checked for what a reader must be able to read: each length
field within the record, each string UTF-8. Nothing else (no CRC, no cross-check with the
summary): a stream reader without CRC validation reads past those.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path

from youbot_logs.log import _mcap as m

_FOOTER = 0x02

# The fields of each record a stream reader parses outside the chunks, in order: "u8" .. "u64"
# fixed widths, "str" a u32-prefixed UTF-8 string, "map" a u32-prefixed map of strings, "arr4" /
# "arr8" bytes prefixed by a u32 / u64 length, "msg" the rest (a message's data).
_FIELDS: dict[int, tuple[str, ...]] = {
    0x01: ("str", "str"),  # Header
    0x03: ("u16", "str", "str", "arr4"),  # Schema
    0x04: ("u16", "u16", "str", "str", "map"),  # Channel
    0x05: ("u16", "u32", "u64", "u64", "msg"),  # Message
    0x07: ("u16", "arr4"),  # MessageIndex
    0x08: ("u64", "u64", "u64", "u64", "arr4", "u64", "str", "u64", "u64"),  # ChunkIndex
    0x09: ("u64", "u64", "str", "str", "arr8", "u32"),  # Attachment
    0x0A: ("u64", "u64", "u64", "u64", "u64", "str", "str"),  # AttachmentIndex
    0x0B: ("u64", "u16", "u32", "u32", "u32", "u32", "u64", "u64", "arr4"),  # Statistics
    0x0C: ("str", "map"),  # Metadata
    0x0D: ("u64", "u64", "str"),  # MetadataIndex
    0x0E: ("u8", "u64", "u64"),  # SummaryOffset
    0x0F: ("u32",),  # DataEnd
}
_WIDTH = {"u8": 1, "u16": 2, "u32": 4, "u64": 8}
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")


@dataclass(frozen=True)
class FramingFault:
    """Where a stream reader reading the file from its start stops."""

    offset: int
    """Byte offset of the record head that cannot be read."""
    after: int | None
    """Offset of the last record that was read (None: the fault is the first record)."""
    after_opcode: int | None
    after_length: int | None
    """The body length of that record, as its length field says."""
    problem: str

    def describe(self) -> str:
        """One sentence for a damage report."""
        where = f"at byte {self.offset}"
        if self.after is not None and self.after_opcode is not None:
            where = (
                f"after the {m.opname(self.after_opcode)} record at byte {self.after} (length "
                f"{self.after_length}), at byte {self.offset}"
            )
        return (
            f"the record framing breaks {where}: {self.problem}; a stream reader (mcap's "
            "NonSeekingReader) stops there"
        )


def check_framing(path: str | os.PathLike[str]) -> FramingFault | None:
    """Walk the records of ``path`` from byte 8 to its Footer (module docstring); None when a
    stream reader reads to the end, else where it stops. A file shorter than its two magics is
    left to the other checks (None)."""
    p = Path(path)
    size = p.stat().st_size
    end = size - len(m.MAGIC)  # the records end where the trailing magic starts
    if end < 8:
        return None
    pos = 8
    prev: tuple[int, int, int] | None = None
    with open(p, "rb") as f:
        while True:
            if pos + 9 > end:
                what = (
                    "the file ends without a Footer record"
                    if pos == end
                    else f"a record head is cut ({end - pos} of 9 bytes before the end)"
                )
                return _fault(pos, prev, what)
            f.seek(pos)
            opcode, length = m.HEAD.unpack(f.read(9))
            if length > end - pos - 9:
                return _fault(
                    pos,
                    prev,
                    f"{_what(opcode)} of length {length} runs past the end of the file "
                    f"({end - pos - 9} bytes left)",
                )
            nxt = pos + 9 + length
            fields = _FIELDS.get(opcode)
            if fields is not None:
                # a message's data is not parsed: its 22-byte head is all there is to check
                bad = _body_fault(f.read(min(length, 22) if opcode == 0x05 else length), fields)
                if bad is not None:
                    return _fault(pos, prev, f"the {m.opname(opcode)} record's {bad}")
            if opcode == _FOOTER:
                if nxt != end:
                    return _fault(
                        pos, prev, f"a Footer record {end - nxt} bytes before the end of the file"
                    )
                return None
            prev = (pos, opcode, length)
            pos = nxt


def _body_fault(body: bytes, fields: tuple[str, ...]) -> str | None:
    """What of ``fields`` does not fit in ``body`` (or is not UTF-8), None when all do."""
    pos, end = 0, len(body)
    for k, kind in enumerate(fields):
        width = _WIDTH.get(kind)
        if width is not None:
            if pos + width > end:
                return f"field {k + 1} runs past its end"
            pos += width
            continue
        if kind == "msg":
            return None
        wide = kind == "arr8"
        head = 8 if wide else 4
        if pos + head > end:
            return f"length of field {k + 1} runs past its end"
        n = (_U64 if wide else _U32).unpack_from(body, pos)[0]
        pos += head
        if n > end - pos:
            return f"field {k + 1} ({n} bytes) runs past its end ({end - pos} bytes left)"
        if kind == "str":
            try:
                body[pos : pos + n].decode("utf-8")
            except UnicodeDecodeError:
                return f"field {k + 1} is not UTF-8"
        elif kind == "map":
            bad = _map_fault(body[pos : pos + n])
            if bad is not None:
                return f"field {k + 1}: {bad}"
        pos += n
    return None


def _map_fault(data: bytes) -> str | None:
    """What breaks a map of u32-prefixed UTF-8 key and value strings filling ``data``, None
    when nothing does."""
    pos, end, count = 0, len(data), 0
    while pos < end:
        count += 1
        if pos + 4 > end:
            return "a string length runs past the map"
        n = _U32.unpack_from(data, pos)[0]
        pos += 4
        if n > end - pos:
            return f"a string ({n} bytes) runs past the map ({end - pos} bytes left)"
        try:
            data[pos : pos + n].decode("utf-8")
        except UnicodeDecodeError:
            return "a string is not UTF-8"
        pos += n
    return "a key without a value" if count % 2 else None


def _what(opcode: int) -> str:
    name = m.opname(opcode)
    return f"a record ({name})" if name.startswith("opcode") else f"a {name} record"


def _fault(pos: int, prev: tuple[int, int, int] | None, problem: str) -> FramingFault:
    if prev is None:
        return FramingFault(pos, None, None, None, problem)
    return FramingFault(pos, prev[0], prev[1], prev[2], problem)


__all__ = ["FramingFault", "check_framing"]
