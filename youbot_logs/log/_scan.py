"""A damage-tolerant survey of an MCAP file's data section.

Reads record by record from the start and keeps every record that is whole and valid: a chunk
only when its body is on disk, decompresses within its declared size and passes its CRC. At a
record that is cut or corrupt it resynchronises: it searches forward for the next position where
a valid record starts (a vectorised filter on opcode and length, then a full parse; a weakly
checked record must also be followed by a plausible record) and remembers the bytes in between
as a damaged :class:`Region`. A chunk whose fields are consistent but whose contents are corrupt
is skipped as a whole (its compressed bytes are never searched for records). A record whose
length field is corrupt is re-read with the length its own inner fields imply. Byte-identical
chunks, metadata and attachments (a duplicated range) are kept once. The message indexes that
follow a damaged chunk say which messages it held.

Nothing is decoded here: the survey keeps offsets (:class:`ChunkRef`, :class:`LooseRef`), the
schemas and channels, metadata, attachment references and what was damaged. Memory is one record
at a time plus those small tables.
"""

from __future__ import annotations

import hashlib
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Final

import numpy as np
from mcap.opcode import Opcode
from mcap.records import Channel, Header, Metadata, Schema

from youbot_logs.log import _mcap as m
from youbot_logs.log._mcap import MAGIC, Corrupt

RESYNC_WINDOW: Final = 1 << 20
"""Bytes examined per step of a resynchronising search."""
REPAIR_PREFIX: Final = 1 << 16
"""Bytes of a record body read to find the length its inner fields imply."""

_CHUNK: Final = int(Opcode.CHUNK)
_MESSAGE: Final = int(Opcode.MESSAGE)
_MESSAGE_INDEX: Final = int(Opcode.MESSAGE_INDEX)
_SCHEMA: Final = int(Opcode.SCHEMA)
_CHANNEL: Final = int(Opcode.CHANNEL)
_METADATA: Final = int(Opcode.METADATA)
_ATTACHMENT: Final = int(Opcode.ATTACHMENT)
_DATA_END: Final = int(Opcode.DATA_END)
_HEADER: Final = int(Opcode.HEADER)
_FOOTER: Final = int(Opcode.FOOTER)
_REPAIRABLE: Final = frozenset((_CHUNK, _ATTACHMENT, _METADATA))
_WEAK: Final = frozenset((_MESSAGE, _MESSAGE_INDEX, _DATA_END, _SCHEMA, _CHANNEL, _METADATA))
"""Records with no CRC of their own: a resync candidate must be followed by a plausible one."""
_AFTER_DATA: Final = m.SUMMARY_OPCODES | {_FOOTER}

_KEY: Final = struct.Struct("<QQQI")
_CANDIDATE = np.zeros(256, dtype=bool)
_CANDIDATE[sorted(m.DATA_OPCODES)] = True
_MIN = np.zeros(256, dtype=np.uint64)
for _op, _n in m.MIN_BODY.items():
    _MIN[_op] = _n


@dataclass(frozen=True)
class ChunkRef:
    """A valid chunk: where its record is, the log times and channels of its messages."""

    offset: int
    length: int
    """Length of the whole record (opcode and length field included)."""
    start_ns: int
    end_ns: int
    channels: dict[int, tuple[int, int, int]]
    """Channel id -> (messages, first, last log time)."""
    key: tuple[int, int, int, int] = (0, 0, 0, 0)
    """The header's (start, end, uncompressed size, CRC): what a broken copy would show."""

    @property
    def messages(self) -> int:
        return sum(n for n, _, _ in self.channels.values())


@dataclass(frozen=True)
class LooseRef:
    """A valid Message record outside any chunk."""

    offset: int
    length: int
    log_time: int
    channel_id: int


@dataclass(frozen=True)
class AttachmentRef:
    """A valid Attachment record (its data is read again when asked for)."""

    offset: int
    length: int
    name: str
    media_type: str
    log_time: int
    create_time: int


@dataclass
class Region:
    """A damaged stretch of the data section: nothing in ``[offset, end)`` could be read."""

    offset: int
    end: int
    reason: str
    opcode: int | None = None
    """Opcode of the record that started there, when its head was readable."""
    chunk_times: tuple[int, int] | None = None
    """``(start, end)`` log times from the header of a chunk that was there, when readable."""
    chunk_key: tuple[int, int, int, int] | None = None
    """That header's (start, end, uncompressed size, CRC)."""
    lost: dict[int, tuple[int, int, int]] = field(default_factory=dict)
    """Channel id -> (messages, first, last log time), from the message indexes that followed."""


@dataclass
class Layout:
    """What a survey found."""

    size: int
    header: Header | None = None
    header_problem: str | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunks: list[ChunkRef] = field(default_factory=list)
    loose: list[LooseRef] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    attachments: list[AttachmentRef] = field(default_factory=list)
    regions: list[Region] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    """Damage that cost nothing: repaired length fields, corrected chunk times, duplicates."""
    data_end: bool = False
    """A DataEnd record closed the data section."""
    end: int = 0
    """Where the survey stopped (just after DataEnd, or the end of the data)."""

    @property
    def messages(self) -> int:
        return sum(c.messages for c in self.chunks) + len(self.loose)

    @property
    def lost_bytes(self) -> int:
        return sum(r.end - r.offset for r in self.regions)


@dataclass
class _Parsed:
    opcode: int
    pos: int
    end: int
    item: object
    key: bytes | None = None
    """Identity for dropping byte-identical duplicates (chunks, metadata, attachments)."""
    note: str | None = None


@dataclass
class _Failure:
    reason: str
    opcode: int | None = None
    extent: int | None = None
    """End of a chunk or attachment whose fields are consistent although its contents are
    corrupt: the records inside it are its own, not to be resynchronised on."""
    chunk_times: tuple[int, int] | None = None
    chunk_key: tuple[int, int, int, int] | None = None


@dataclass
class _ChunkScan:
    ref: ChunkRef
    schemas: list[Schema]
    channels: list[Channel]


def survey(path: Path, size: int) -> Layout:
    """Survey the data section of ``path`` (``size`` bytes)."""
    with open(path, "rb") as f:
        return _Surveyor(f, size).run()


class _Surveyor:
    def __init__(self, f: IO[bytes], size: int) -> None:
        self.f = f
        self.size = size
        self.limit = self._data_limit()
        self.lay = Layout(size)
        self.seen: set[bytes] = set()
        self.region: Region | None = None
        """The damaged stretch being crossed (not yet closed)."""
        self.attribute: Region | None = None
        """The last closed region, while only message indexes have followed it."""

    def read_at(self, pos: int, n: int) -> bytes:
        self.f.seek(pos)
        return self.f.read(n)

    def _data_limit(self) -> int:
        """Where the data section must end: the summary start of a valid footer when a DataEnd
        record sits right before it, else the end of the file (minus a valid trailing footer)."""
        if self.size < 8 + 9 + m.FOOTER_SIZE + 8:
            return self.size
        tail = self.read_at(self.size - 8 - m.FOOTER_SIZE, m.FOOTER_SIZE + 8)
        if tail[-8:] != MAGIC or tail[0] != _FOOTER:
            return self.size
        _, length = m.HEAD.unpack_from(tail)
        if length != 20:
            return self.size
        footer = m.parse_footer(tail[9:29])
        start = footer.summary_start
        footer_at = self.size - 8 - m.FOOTER_SIZE
        if 8 + 13 <= start <= footer_at:
            end = self.read_at(start - 13, 13)
            if end[0] == _DATA_END and m.HEAD.unpack_from(end)[1] == 4:
                return start
        return footer_at

    # -- the walk -------------------------------------------------------------------------

    def run(self) -> Layout:
        lay = self.lay
        pos = 8
        got = self.examine(pos, header=True)
        if isinstance(got, _Parsed) and got.opcode == _HEADER:
            assert isinstance(got.item, Header)
            lay.header = got.item
            pos = got.end
        else:
            reason = got.reason if isinstance(got, _Failure) else "the first record is no Header"
            lay.header_problem = f"the Header record is corrupt ({reason})"
            nxt = self.resync(9)
            pos = self.limit if nxt is None else nxt
        while pos < self.limit:
            got = self.examine(pos)
            if isinstance(got, _Parsed):
                self.close_region(pos)
                self.accept(got)
                pos = got.end
                if got.opcode == _DATA_END:
                    lay.data_end = True
                    break
                continue
            if self.region is None:
                self.region = Region(
                    pos, pos, got.reason, got.opcode, got.chunk_times, got.chunk_key
                )
            nxt = self.resync(pos + 1, got.extent)
            if nxt is None:
                pos = self.limit
                break
            pos = nxt
        self.close_region(pos)
        lay.end = pos
        return lay

    def close_region(self, pos: int) -> None:
        if self.region is not None:
            self.region.end = pos
            self.lay.regions.append(self.region)
            self.attribute = self.region
            self.region = None

    def accept(self, p: _Parsed) -> None:
        lay = self.lay
        if p.opcode != _MESSAGE_INDEX:
            self.attribute = None
        if p.key is not None:
            if p.key in self.seen:
                lay.notes.append(
                    f"{m.opname(p.opcode)} record at byte {p.pos} repeats an earlier one "
                    "byte for byte (dropped)"
                )
                return
            self.seen.add(p.key)
        if p.note is not None:
            lay.notes.append(p.note)
        item = p.item
        if isinstance(item, _ChunkScan):
            for s in item.schemas:
                self.register_schema(s, p.pos)
            for c in item.channels:
                self.register_channel(c, p.pos)
            lay.chunks.append(item.ref)
        elif isinstance(item, Schema):
            self.register_schema(item, p.pos)
        elif isinstance(item, Channel):
            self.register_channel(item, p.pos)
        elif isinstance(item, LooseRef):
            lay.loose.append(item)
        elif isinstance(item, Metadata):
            lay.metadata.append(item)
        elif isinstance(item, AttachmentRef):
            lay.attachments.append(item)
        elif isinstance(item, tuple) and p.opcode == _MESSAGE_INDEX:
            cid, entries = item
            if self.attribute is not None and entries:
                times = [t for t, _ in entries]
                n, a, b = self.attribute.lost.get(cid, (0, min(times), max(times)))
                self.attribute.lost[cid] = (n + len(times), min(a, *times), max(b, *times))

    def register_schema(self, s: Schema, pos: int) -> None:
        old = self.lay.schemas.get(s.id)
        if old is None:
            self.lay.schemas[s.id] = s
        elif old != s:
            self.lay.notes.append(f"schema {s.id} redefined at byte {pos} (the first is kept)")

    def register_channel(self, c: Channel, pos: int) -> None:
        old = self.lay.channels.get(c.id)
        if old is None:
            self.lay.channels[c.id] = c
        elif old != c:
            self.lay.notes.append(f"channel {c.id} redefined at byte {pos} (the first is kept)")

    # -- one record ------------------------------------------------------------------------

    def examine(self, pos: int, *, header: bool = False) -> _Parsed | _Failure:
        """The record at ``pos``, parsed and checked, without side effects."""
        head = self.read_at(pos, 9)
        if len(head) < 9 or pos + 9 > self.limit:
            return _Failure(f"record header cut at byte {pos}")
        opcode, length = m.HEAD.unpack(head)
        name = m.opname(opcode)
        if header:
            if opcode != _HEADER:
                return _Failure(f"{name} at byte 8, where the Header belongs", opcode)
        elif opcode not in m.DATA_OPCODES:
            if length <= self.limit - pos - 9:
                retyped = self.retype(pos, opcode, length)
                if retyped is not None:
                    return retyped
                if opcode >= 0x80:
                    return _Parsed(opcode, pos, pos + 9 + length, None)  # a private record
            return _Failure(f"{name} record at byte {pos} does not belong in the data section")
        room = self.limit - pos - 9
        if length < m.MIN_BODY[opcode]:
            failure = _Failure(f"{name} record at byte {pos} is too short ({length} bytes)", opcode)
            return self.repair(pos, opcode, length, room) or failure
        if length > room:
            times = key = None
            if opcode == _CHUNK:
                prefix = self.read_at(pos + 9, _KEY.size)
                if len(prefix) == _KEY.size:
                    a, b, size, crc = _KEY.unpack(prefix)
                    times = (int(a), int(b)) if a <= b else None
                    key = (int(a), int(b), int(size), int(crc))
            failure = _Failure(
                f"{name} record at byte {pos} ({length} bytes) runs past the end of the "
                f"{'file' if self.limit == self.size else 'data section'} ({self.limit} bytes)",
                opcode,
                chunk_times=times,
                chunk_key=key,
            )
            return self.repair(pos, opcode, length, room) or failure
        body = self.read_at(pos + 9, length)
        try:
            return self.parse(opcode, body, pos, pos + 9 + length)
        except Corrupt as exc:
            failure = _Failure(f"{name} record at byte {pos} is corrupt ({exc})", opcode)
        if opcode == _CHUNK:
            try:
                ch = m.parse_chunk_head(body)
            except Corrupt:
                pass
            else:
                failure.chunk_times = (ch.start_ns, ch.end_ns)
                failure.chunk_key = (
                    ch.start_ns,
                    ch.end_ns,
                    ch.uncompressed_size,
                    ch.uncompressed_crc,
                )
                if ch.body_length == length:
                    failure.extent = pos + 9 + length  # the extent is sound, the contents not
        elif opcode == _ATTACHMENT and m.implied_length(opcode, body) == length:
            failure.extent = pos + 9 + length
        else:
            retyped = self.retype(pos, opcode, length)
            if retyped is not None:
                return retyped
        return self.repair(pos, opcode, length, room) or failure

    def retype(self, pos: int, opcode: int, length: int) -> _Parsed | None:
        """The record at ``pos`` read as a Chunk or an Attachment — the records with a CRC of
        their own, so a match is no accident — when its opcode byte is corrupt."""
        body = self.read_at(pos + 9, length)
        for op in (_CHUNK, _ATTACHMENT):
            if op == opcode or length < m.MIN_BODY[op]:
                continue
            try:
                if op == _CHUNK and m.parse_chunk_head(body).uncompressed_crc == 0:
                    continue
                if op == _ATTACHMENT and body[-4:] == b"\0\0\0\0":
                    continue
                got = self.parse(op, body, pos, pos + 9 + length)
            except Corrupt:
                continue
            got.note = (
                f"record at byte {pos}: its opcode ({opcode:#04x}) is corrupt, its contents "
                f"are a valid {m.opname(op)} (repaired)"
            )
            return got
        return None

    def repair(self, pos: int, opcode: int, length: int, room: int) -> _Parsed | None:
        """The record at ``pos`` read with the length its inner fields imply, when that differs
        from its (corrupt) length field and the result checks out."""
        if opcode not in _REPAIRABLE:
            return None
        implied = m.implied_length(opcode, self.read_at(pos + 9, min(room, REPAIR_PREFIX)))
        if implied is None or implied == length or implied > room:
            return None
        end = pos + 9 + implied
        try:
            got = self.parse(opcode, self.read_at(pos + 9, implied), pos, end)
        except Corrupt:
            return None
        if opcode != _CHUNK and not self.plausible_next(end, opcode):
            return None
        got.note = (
            f"{m.opname(opcode)} record at byte {pos}: its length field says {length} bytes, "
            f"its contents {implied} (repaired)"
        )
        return got

    def parse(self, opcode: int, body: bytes, pos: int, end: int) -> _Parsed:
        if opcode == _CHUNK:
            return self.parse_chunk(body, pos, end)
        if opcode == _MESSAGE:
            msg = m.parse_message(body)
            key = hashlib.blake2b(body, digest_size=16).digest()
            loose = LooseRef(pos, end - pos, int(msg.log_time), int(msg.channel_id))
            return _Parsed(opcode, pos, end, loose, key=key)
        if opcode == _SCHEMA:
            return _Parsed(opcode, pos, end, m.parse_schema(body))
        if opcode == _CHANNEL:
            return _Parsed(opcode, pos, end, m.parse_channel(body))
        if opcode == _METADATA:
            md = m.parse_metadata(body)
            return _Parsed(opcode, pos, end, md, key=b"M" + hashlib.blake2b(body).digest())
        if opcode == _ATTACHMENT:
            att = m.parse_attachment(body)
            ref = AttachmentRef(
                pos, end - pos, att.name, att.media_type, int(att.log_time), int(att.create_time)
            )
            return _Parsed(opcode, pos, end, ref, key=b"A" + hashlib.blake2b(body).digest())
        if opcode == _MESSAGE_INDEX:
            mi = m.parse_message_index(body)
            extra = m.message_index_extra(body)
            if extra and not self.plausible_next(end, opcode):
                # trailing bytes are a later version's fields only when a record follows
                raise Corrupt(f"{extra} bytes after its entries, then no record (a corrupt length)")
            return _Parsed(opcode, pos, end, (int(mi.channel_id), mi.records))
        if opcode == _DATA_END:
            return _Parsed(opcode, pos, end, m.parse_data_end(body))
        if opcode == _HEADER:
            return _Parsed(opcode, pos, end, m.parse_header(body))
        raise Corrupt(f"unexpected {m.opname(opcode)}")  # pragma: no cover - filtered before

    def parse_chunk(self, body: bytes, pos: int, end: int) -> _Parsed:
        head = m.parse_chunk_head(body)
        if head.body_length != len(body):
            raise Corrupt(f"its fields imply {head.body_length} bytes, the record has {len(body)}")
        key = b"C" + hashlib.blake2b(body, digest_size=16).digest()
        if key in self.seen:  # a duplicate: no need to decompress it again
            return _Parsed(_CHUNK, pos, end, None, key=key)
        data = m.decompress(head, body)
        schemas: list[Schema] = []
        channels: list[Channel] = []
        per: dict[int, tuple[int, int, int]] = {}
        view = memoryview(data)
        for _, opcode, b0, b1 in m.chunk_items(data):
            if opcode == _MESSAGE:
                cid, _, t, _ = m.message_head(data, b0)
                n, a, b = per.get(cid, (0, t, t))
                per[cid] = (n + 1, min(a, t), max(b, t))
            elif opcode == _SCHEMA:
                schemas.append(m.parse_schema(view[b0:b1]))
            elif opcode == _CHANNEL:
                channels.append(m.parse_channel(view[b0:b1]))
        first = min((a for _, a, _ in per.values()), default=None)
        last = max((b for _, _, b in per.values()), default=None)
        note = None
        if first is None or last is None:
            first, last = head.start_ns, head.end_ns
        elif (first, last) != (head.start_ns, head.end_ns):
            note = (
                f"chunk at byte {pos}: its header times ({head.start_ns}-{head.end_ns} ns) "
                f"disagree with its messages ({first}-{last} ns); the messages' are used"
            )
        twin = (head.start_ns, head.end_ns, head.uncompressed_size, head.uncompressed_crc)
        ref = ChunkRef(pos, end - pos, first, last, per, twin)
        return _Parsed(_CHUNK, pos, end, _ChunkScan(ref, schemas, channels), key=key, note=note)

    # -- resynchronising -------------------------------------------------------------------

    def plausible_next(self, pos: int, opcode: int) -> bool:
        """Whether a record plausibly starts at ``pos`` (or the data section ends there)."""
        if pos == self.limit:
            return True
        head = self.read_at(pos, 9)
        if len(head) < 9:
            return False
        op, length = m.HEAD.unpack(head)
        allowed = _AFTER_DATA if opcode == _DATA_END else m.DATA_OPCODES
        if op not in allowed:
            return False
        room = (self.size if opcode == _DATA_END else self.limit) - pos - 9
        return bool(m.MIN_BODY.get(op, 0) <= length <= room)

    def resync(self, start: int, extent: int | None = None) -> int | None:
        """The first position at or after ``start`` where a valid record starts. Before
        ``extent`` (inside a corrupt chunk whose fields are sound) only a record with a CRC of
        its own counts: a chunk or attachment that was copied there (a duplicated range), not the
        corrupt chunk's own inner records."""
        for c in self.candidates(start):
            if extent is not None and c < extent:
                op = self.read_at(c, 1)
                if not op or op[0] not in (_CHUNK, _ATTACHMENT):
                    continue
            got = self.examine(c)
            if not isinstance(got, _Parsed):
                continue
            if got.opcode in _WEAK and not self.plausible_next(got.end, got.opcode):
                continue
            return c
        return None

    def candidates(self, start: int) -> Iterator[int]:
        """Positions from ``start`` on whose opcode is a data record's and whose length fits,
        in order (a vectorised filter over windows of :data:`RESYNC_WINDOW` bytes)."""
        pos = start
        while pos + 9 <= self.limit:
            n = min(RESYNC_WINDOW, self.limit - pos)
            a = np.frombuffer(self.read_at(pos, n + 8), dtype=np.uint8)
            span = min(n, len(a) - 8)
            if span <= 0:
                return
            ops = a[:span]
            idx = np.flatnonzero(_CANDIDATE[ops])
            if idx.size:
                lens = np.zeros(idx.size, dtype=np.uint64)
                for k in range(8):
                    lens |= a[idx + 1 + k].astype(np.uint64) << np.uint64(8 * k)
                room = (self.limit - 9 - pos) - idx.astype(np.int64)
                fits = (room >= 0) & (lens <= np.maximum(room, 0).astype(np.uint64))
                fits &= lens >= _MIN[ops[idx]]
                found = [pos + int(i) for i in idx[fits]]
                yield from found
            pos += span


__all__ = ["AttachmentRef", "ChunkRef", "Layout", "LooseRef", "Region", "survey"]
