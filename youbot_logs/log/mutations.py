"""Seeded mutations of an intact log file: the damage the robustness tests and the campaign in
``bench/mutations.py`` feed to every command.

Each mutation is a pure function of the intact bytes, its :class:`FileMap` and a seeded
generator, and says which bytes of the original it touched, so an oracle can tell what a command
must report (a damaged chunk, what ``recover`` must keep). Kinds:

===================  =========================================================================
``bit_flip``         one bit anywhere
``chunk_bit``        one bit inside a chunk's compressed data (fails its CRC or zstd check)
``zero_bytes``       1-16 bytes set to 0 anywhere
``zero_range``       a range (up to 4 KiB) set to 0
``random_range``     a range (up to 4 KiB) of random bytes
``cut``              the file truncated anywhere
``delete_range``     a range (up to 4 KiB) removed
``duplicate_range``  a range (up to 32 KiB) repeated right after itself
``swap_ranges``      two ranges of equal length (up to 4 KiB) swapped
``magic``            a byte of the leading or trailing magic
``header``           a byte of the Header record (its profile or library string or a length)
``footer``           a byte of the Footer record
``record_length``    the length field of a record (a random value, or one bit)
``chunk_index``      12 bytes of a ChunkIndex record zeroed
``statistics``       a byte of the Statistics record
``metadata_length``  the length field of a Metadata or Attachment record (one bit)
``index_length``     a MessageIndex record of the data section one byte longer: nothing is lost
                     to a reader with the index, but a stream reader stops there
``bag_cut``          the log made to look foreign (no ``/pose``, ``/events``, ``/map/state``,
                     metadata or attachments: every command takes the foreign-bag path), cut
``bag_chunk_bit``    that foreign-looking log with one bit flipped in a chunk's data
``bag_record_length``  that foreign-looking log with a record's length field changed
``unrelated_mcap``   a valid MCAP file with other topics, no metadata
``bad_scan``         a valid log with one LaserScan broken (ranges vs angles, zero increment,
                     NaN or negative ranges, non-finite range limits)
===================  =========================================================================
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from mcap.opcode import Opcode
from mcap.writer import Writer as McapWriter

from youbot_logs.log import _mcap as m
from youbot_logs.log.messages import LaserScan
from youbot_logs.log.reader import LogReader
from youbot_logs.log.writer import LogWriter


@dataclass(frozen=True)
class Record:
    """One record of the intact file."""

    offset: int
    length: int
    """The whole record: opcode, length field and body."""
    opcode: int
    messages: int = 0
    """For a chunk: how many messages it holds."""

    @property
    def end(self) -> int:
        return self.offset + self.length


@dataclass(frozen=True)
class FileMap:
    """Where the records of an intact file lie."""

    size: int
    records: tuple[Record, ...]
    summary_start: int
    """Start of the summary section (the file size minus the footer when there is none)."""

    def of(self, opcode: int) -> list[Record]:
        return [r for r in self.records if r.opcode == opcode]

    @property
    def chunks(self) -> list[Record]:
        return self.of(int(Opcode.CHUNK))

    @property
    def messages(self) -> int:
        return sum(r.messages for r in self.chunks)

    def at(self, offset: int) -> Record | None:
        """The record holding byte ``offset`` (None: the magic)."""
        for r in self.records:
            if r.offset <= offset < r.end:
                return r
        return None


def file_map(path: Path) -> FileMap:
    """The records of an intact log, in file order."""
    data = path.read_bytes()
    records: list[Record] = []
    pos = 8
    summary_start = len(data) - 8 - m.FOOTER_SIZE
    while pos + 9 <= len(data) - 8:
        opcode, length = m.HEAD.unpack_from(data, pos)
        n = 0
        if opcode == Opcode.CHUNK:
            body = memoryview(data)[pos + 9 : pos + 9 + length]
            head = m.parse_chunk_head(body)
            raw = m.decompress(head, body)
            n = sum(1 for _, op, _, _ in m.chunk_items(raw) if op == Opcode.MESSAGE)
        if opcode == Opcode.DATA_END:
            summary_start = pos + 9 + length
        records.append(Record(pos, 9 + length, opcode, n))
        pos += 9 + length
    return FileMap(len(data), tuple(records), summary_start)


@dataclass(frozen=True)
class Mutation:
    """One mutated copy: what was done, and to which bytes of the original."""

    kind: str
    seed: int
    description: str
    touched: tuple[tuple[int, int], ...]
    """Byte ranges ``[a, b)`` of the original that differ or are gone (empty for a rewrite)."""
    damaged_chunks: tuple[int, ...] = ()
    """Offsets of the original's chunks whose bytes were touched."""
    lost_messages: int | None = None
    """For a flip inside one chunk's data: the messages of that chunk (what recover loses)."""
    rewritten: bool = False
    """The file was rewritten (``unrelated_mcap``, ``bad_scan``): a valid MCAP file."""
    messages: int | None = None
    """Messages of the intact file the damage was done to, when it is not the source (the
    ``bag_*`` kinds damage a foreign-looking rewrite of it)."""
    stream_broken: bool = False
    """A stream reader (mcap's NonSeekingReader) stops in this file: ``info`` must say so."""


Mutator = Callable[[bytes, FileMap, np.random.Generator], tuple[bytes, str, list[tuple[int, int]]]]


def _flip(data: bytes, pos: int, bit: int) -> bytes:
    b = bytearray(data)
    b[pos] ^= 1 << bit
    return bytes(b)


def _span(rng: np.random.Generator, size: int, most: int) -> tuple[int, int]:
    n = int(rng.integers(1, min(most, size - 8) + 1))
    a = int(rng.integers(8, size - n + 1))
    return a, a + n


def _bit_flip(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    pos, bit = int(rng.integers(0, len(data))), int(rng.integers(0, 8))
    return _flip(data, pos, bit), f"bit {bit} of byte {pos}", [(pos, pos + 1)]


def _chunk_bit(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    c = fm.chunks[int(rng.integers(0, len(fm.chunks)))]
    body = memoryview(data)[c.offset + 9 : c.end]
    head = m.parse_chunk_head(body)
    pos = c.offset + 9 + head.data_offset + int(rng.integers(0, head.data_length))
    bit = int(rng.integers(0, 8))
    return _flip(data, pos, bit), f"bit {bit} of byte {pos} (chunk at {c.offset})", [(pos, pos + 1)]


def _zero_bytes(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    a, b = _span(rng, len(data), 16)
    return data[:a] + bytes(b - a) + data[b:], f"bytes {a}-{b} zeroed", [(a, b)]


def _zero_range(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    a, b = _span(rng, len(data), 4096)
    return data[:a] + bytes(b - a) + data[b:], f"bytes {a}-{b} zeroed", [(a, b)]


def _random_range(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    a, b = _span(rng, len(data), 4096)
    noise = rng.integers(0, 256, b - a, dtype=np.uint8).tobytes()
    return data[:a] + noise + data[b:], f"bytes {a}-{b} randomized", [(a, b)]


def _cut(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    at = int(rng.integers(1, len(data)))
    return data[:at], f"cut to {at} bytes", [(at, len(data))]


def _delete_range(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    a, b = _span(rng, len(data), 4096)
    return data[:a] + data[b:], f"bytes {a}-{b} deleted", [(a, len(data))]


def _duplicate_range(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    a, b = _span(rng, len(data), 32768)
    return data[:b] + data[a:b] + data[b:], f"bytes {a}-{b} repeated", [(b, len(data))]


def _swap_ranges(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    n = int(rng.integers(1, min(4096, (len(data) - 8) // 2) + 1))
    a = int(rng.integers(8, len(data) - 2 * n + 1))
    c = int(rng.integers(a + n, len(data) - n + 1))
    out = data[:a] + data[c : c + n] + data[a + n : c] + data[a : a + n] + data[c + n :]
    return out, f"bytes {a}-{a + n} and {c}-{c + n} swapped", [(a, a + n), (c, c + n)]


def _magic(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    pos = int(rng.integers(0, 8))
    if rng.random() < 0.5:
        pos = len(data) - 8 + pos
    value = (data[pos] + int(rng.integers(1, 256))) % 256
    out = data[:pos] + bytes([value]) + data[pos + 1 :]
    return out, f"magic byte {pos} set to {value:#04x}", [(pos, pos + 1)]


def _in_record(
    data: bytes, rec: Record, rng: np.random.Generator, what: str
) -> tuple[bytes, str, list[tuple[int, int]]]:
    pos = rec.offset + int(rng.integers(0, rec.length))
    value = (data[pos] + int(rng.integers(1, 256))) % 256
    out = data[:pos] + bytes([value]) + data[pos + 1 :]
    return out, f"{what} byte {pos} set to {value:#04x}", [(pos, pos + 1)]


def _header(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    rec = fm.of(int(Opcode.HEADER))[0]
    if rng.random() < 0.4:  # a string length: wrong, or huge
        at = rec.offset + 9
        if rng.random() < 0.5:
            prof = int.from_bytes(data[at : at + 4], "little")
            at += 4 + prof
        value = int(rng.choice([0xFFFFFFFF, 0x7FFFFFFF, int(rng.integers(0, 64))]))
        out = data[:at] + value.to_bytes(4, "little") + data[at + 4 :]
        return out, f"header string length at {at} set to {value}", [(at, at + 4)]
    return _in_record(data, rec, rng, "header")


def _footer(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    rec = fm.of(int(Opcode.FOOTER))[0]
    return _in_record(data, rec, rng, "footer")


def _record_length(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    rec = fm.records[int(rng.integers(0, len(fm.records)))]
    at = rec.offset + 1
    if rng.random() < 0.5:
        value = int(rng.integers(0, 2**63))
    else:
        value = (rec.length - 9) ^ (1 << int(rng.integers(0, 64)))
    out = data[:at] + value.to_bytes(8, "little") + data[at + 8 :]
    name = m.opname(rec.opcode)
    return out, f"length of the {name} at {rec.offset} set to {value}", [(at, at + 8)]


def _chunk_index(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    recs = fm.of(int(Opcode.CHUNK_INDEX))
    rec = recs[int(rng.integers(0, len(recs)))]
    a = rec.offset + 9 + int(rng.integers(0, max(1, rec.length - 9 - 12)))
    return (
        data[:a] + bytes(12) + data[a + 12 :],
        f"chunk index bytes {a}-{a + 12} zeroed",
        [(a, a + 12)],
    )


def _statistics(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    return _in_record(data, fm.of(int(Opcode.STATISTICS))[0], rng, "statistics")


def _metadata_length(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    recs = fm.of(int(Opcode.METADATA)) + fm.of(int(Opcode.ATTACHMENT))
    rec = recs[int(rng.integers(0, len(recs)))]
    at = rec.offset + 1
    value = (rec.length - 9) ^ (1 << int(rng.integers(0, 64)))
    out = data[:at] + value.to_bytes(8, "little") + data[at + 8 :]
    return (
        out,
        f"length of the {m.opname(rec.opcode)} at {rec.offset} set to {value}",
        [(at, at + 8)],
    )


def _index_length(
    data: bytes, fm: FileMap, rng: np.random.Generator
) -> tuple[bytes, str, list[tuple[int, int]]]:
    recs = [r for r in fm.of(int(Opcode.MESSAGE_INDEX)) if r.end <= fm.summary_start]
    rec = recs[int(rng.integers(0, len(recs)))]
    at = rec.offset + 1
    value = rec.length - 9 + 1
    out = data[:at] + value.to_bytes(8, "little") + data[at + 8 :]
    return out, f"length of the MESSAGE_INDEX at {rec.offset} set to {value}", [(at, at + 8)]


FOREIGN_DROPS = ("/pose", "/events", "/map/state")
"""What :func:`foreign_looking` leaves out (with every metadata record and attachment): what
marks a file as this tool's own log for every command."""


def foreign_looking(src: Path, dst: Path) -> None:
    """Rewrite the own log ``src`` into ``dst`` without what marks it as one
    (:data:`FOREIGN_DROPS`, metadata, attachments): every command reads it as a foreign bag.
    Every other message unchanged, in a valid indexed file."""
    reader = LogReader(src)
    defs = reader.channel_definitions()
    keep = [t for t in defs if t not in FOREIGN_DROPS]
    with LogWriter(dst) as w:
        for raw in reader.iter_raw(keep):
            w.write_raw(raw, *defs[raw.topic])


def _foreign_copy(src: Path, dst: Path) -> tuple[bytes, FileMap]:
    key = (str(src.resolve()), src.stat().st_size, src.stat().st_mtime_ns)
    if key not in _FOREIGN_COPIES:
        tmp = dst.with_name(dst.name + ".foreign")
        foreign_looking(src, tmp)
        _FOREIGN_COPIES.clear()
        _FOREIGN_COPIES[key] = (tmp.read_bytes(), file_map(tmp))
        tmp.unlink()
    return _FOREIGN_COPIES[key]


_FOREIGN_COPIES: dict[tuple[str, int, int], tuple[bytes, FileMap]] = {}
"""The last source's foreign-looking copy (a campaign damages it many times)."""
_BAG_KINDS = {"bag_cut": "cut", "bag_chunk_bit": "chunk_bit", "bag_record_length": "record_length"}


def unrelated_mcap() -> bytes:
    """A small, valid MCAP file of another application (JSON messages, no metadata)."""
    buf = io.BytesIO()
    w = McapWriter(buf)
    w.start(profile="", library="someone else")
    sid = w.register_schema("other/Thing", "jsonschema", b"{}")
    cid = w.register_channel("/other", "json", sid)
    for k in range(50):
        w.add_message(cid, k * 1000, f'{{"k": {k}}}'.encode(), k * 1000)
    w.finish()  # type: ignore[no-untyped-call]
    return buf.getvalue()


BAD_SCANS = (
    "short_ranges",
    "long_ranges",
    "zero_increment",
    "nan_range",
    "negative_range",
    "inf_range_max",
    "nan_angle_min",
)


def bad_scan(src: Path, dst: Path, how: str, which: int) -> str:
    """Rewrite ``src`` into ``dst`` with its ``which``-th LaserScan broken ``how``: every other
    message, metadata record and attachment unchanged (a valid, indexed file)."""
    reader = LogReader(src)
    metadata, attachments = reader.records()
    defs = reader.channel_definitions()
    with LogWriter(dst) as w:
        for name, values in metadata:
            w.add_metadata(name, values)
        for a in attachments:
            w.add_attachment(
                a.name, a.media_type, bytes(a.data), int(a.log_time), int(a.create_time)
            )
        k = 0
        for topic, t, rec in reader.iter_messages():
            if isinstance(rec, LaserScan):
                if k == which:
                    rec = _break(rec, how)
                k += 1
            if topic in defs:
                w.write(topic, t, rec)
    return f"LaserScan {which} {how}"


def _break(scan: LaserScan, how: str) -> LaserScan:
    r = scan.ranges.copy()
    if how == "short_ranges":
        return replace(scan, ranges=r[: len(r) // 2])
    if how == "long_ranges":
        return replace(scan, ranges=np.concatenate([r, r[:10]]))
    if how == "zero_increment":
        return replace(scan, angle_increment=0.0)
    if how == "nan_range":
        r[len(r) // 3] = np.nan
        return replace(scan, ranges=r)
    if how == "negative_range":
        r[len(r) // 3] = -1.0
        return replace(scan, ranges=r)
    if how == "inf_range_max":
        return replace(scan, range_max=math.inf)
    if how == "nan_angle_min":
        return replace(scan, angle_min=math.nan)
    raise ValueError(how)


MUTATORS: dict[str, Mutator] = {
    "bit_flip": _bit_flip,
    "chunk_bit": _chunk_bit,
    "zero_bytes": _zero_bytes,
    "zero_range": _zero_range,
    "random_range": _random_range,
    "cut": _cut,
    "delete_range": _delete_range,
    "duplicate_range": _duplicate_range,
    "swap_ranges": _swap_ranges,
    "magic": _magic,
    "header": _header,
    "footer": _footer,
    "record_length": _record_length,
    "chunk_index": _chunk_index,
    "statistics": _statistics,
    "metadata_length": _metadata_length,
    "index_length": _index_length,
}
KINDS = (*MUTATORS, *_BAG_KINDS, "unrelated_mcap", "bad_scan")
"""Every kind of mutation."""


def mutate(src: Path, fm: FileMap, kind: str, seed: int, dst: Path) -> Mutation:
    """Write the ``kind`` mutation of ``src`` drawn with ``seed`` to ``dst``."""
    rng = np.random.default_rng([seed, KINDS.index(kind)])
    if kind == "unrelated_mcap":
        dst.write_bytes(unrelated_mcap())
        return Mutation(kind, seed, "another application's MCAP file", (), rewritten=True)
    if kind == "bad_scan":
        how = BAD_SCANS[int(rng.integers(0, len(BAD_SCANS)))]
        scans = LogReader(src).summary.topics["/scan"].count
        text = bad_scan(src, dst, how, int(rng.integers(0, scans)))
        return Mutation(kind, seed, text, (), rewritten=True)
    intact: int | None = None
    if kind in _BAG_KINDS:  # damage done to a foreign-looking copy of the log
        data, fm = _foreign_copy(src, dst)
        out, text, touched = MUTATORS[_BAG_KINDS[kind]](data, fm, rng)
        text = f"{text} of a copy without {', '.join(FOREIGN_DROPS)}, metadata, attachments"
        intact = fm.messages
    else:
        data = src.read_bytes()
        out, text, touched = MUTATORS[kind](data, fm, rng)
    dst.write_bytes(out)
    hit = [c for c in fm.chunks if any(a < c.end and c.offset < b for a, b in touched)]
    if len(out) == len(data):  # in place: a chunk whose bytes still decode the same is intact
        hit = [c for c in hit if not same_contents(data, out, c)]
    lost = None
    if kind in ("bit_flip", "chunk_bit", "bag_chunk_bit") and len(hit) == 1:
        c = hit[0]
        # A flip in the opcode, the length field or the time fields is repaired (or harmless);
        # from the uncompressed size on (size, CRC, compression, data) the chunk is lost.
        if touched[0][0] - c.offset - 9 >= 16:
            lost = c.messages
    return Mutation(
        kind,
        seed,
        text,
        tuple(touched),
        tuple(c.offset for c in hit),
        lost,
        messages=intact,
        stream_broken=kind == "index_length",
    )


def same_contents(before: bytes, after: bytes, c: Record) -> bool:
    """Whether the chunk ``c`` of ``before`` still holds the same records in ``after`` (a
    changed bit in a compressed stream can decode to the very same bytes: nothing to detect)."""
    if after[c.offset : c.offset + 9] != before[c.offset : c.offset + 9]:
        return False
    try:
        new = memoryview(after)[c.offset + 9 : c.end]
        new_head = m.parse_chunk_head(new)
        if new_head.body_length != len(new):
            return False
        old = memoryview(before)[c.offset + 9 : c.end]
        return m.decompress(new_head, new) == m.decompress(m.parse_chunk_head(old), old)
    except m.Corrupt:
        return False


__all__ = [
    "BAD_SCANS",
    "FOREIGN_DROPS",
    "KINDS",
    "MUTATORS",
    "FileMap",
    "Mutation",
    "Record",
    "bad_scan",
    "file_map",
    "foreign_looking",
    "mutate",
    "same_contents",
    "unrelated_mcap",
]
