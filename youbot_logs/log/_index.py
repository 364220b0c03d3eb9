"""The index side of :mod:`youbot_logs.log.reader`: parsing and checking a summary section,
chunk indexes and message indexes, loading and splitting chunk records, and ordering what a
merge opens (chunks or runs of loose messages). Functions over file handles and bytes; every
length is checked against the file size (:mod:`youbot_logs.log._mcap`)."""

from __future__ import annotations

import os
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from itertools import pairwise
from operator import itemgetter
from typing import IO

from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Schema
from mcap.summary import Summary

from youbot_logs.log import _mcap as m
from youbot_logs.log._mcap import Corrupt
from youbot_logs.log._scan import Layout, Region

_CHUNK = int(Opcode.CHUNK)
_MESSAGE = int(Opcode.MESSAGE)
_MESSAGE_INDEX = int(Opcode.MESSAGE_INDEX)
_METADATA = int(Opcode.METADATA)
_ATTACHMENT = int(Opcode.ATTACHMENT)
_DATA_END = int(Opcode.DATA_END)
_HEADER = int(Opcode.HEADER)
_FOOTER = int(Opcode.FOOTER)
_CHUNK_PEEK = 9 + m.CHUNK_HEAD.size + 16 + 8
"""Bytes read at a chunk index's offset to check the chunk record's header against it."""

_TIME = itemgetter(0)
_ChannelInfo = tuple[str, str, str]
"""Topic, schema name, message encoding."""
_Entry = tuple[int, int, int, int, int, int, bytes]


@dataclass(frozen=True)
class _Source:
    """Something the merge opens in turn: a chunk record, or a run of loose messages."""

    start_ns: int
    offset: int
    length: int
    loose: tuple[tuple[int, int], ...] = ()
    """For a run of loose Message records: their (offset, record length)."""


def _min(a: int | None, b: int | None) -> int | None:
    return b if a is None else a if b is None else min(a, b)


def _max(a: int | None, b: int | None) -> int | None:
    return b if a is None else a if b is None else max(a, b)


def _may_hold_data(r: Region, size: int) -> bool:
    """Whether a damaged stretch may have held messages: a lone message index does not, unless
    the file ends in it (a cut: what followed is gone)."""
    return r.end >= size or r.opcode not in (_MESSAGE_INDEX, _DATA_END)


def _neighbour_times(lay: Layout, r: Region) -> tuple[int, int | None]:
    """The end of the last good chunk before ``r`` and the start of the first after it."""
    lo = 0
    hi: int | None = None
    for c in lay.chunks:
        if c.offset < r.offset:
            lo = max(lo, c.end_ns)
        elif hi is None or c.start_ns < hi:
            hi = c.start_ns
    return lo, hi


def _info(
    channels: Mapping[int, Channel], schemas: Mapping[int, Schema], want: set[int]
) -> dict[int, _ChannelInfo]:
    out: dict[int, _ChannelInfo] = {}
    for cid in want:
        ch = channels[cid]
        schema = schemas.get(ch.schema_id) if ch.schema_id else None
        out[cid] = (ch.topic, schema.name if schema is not None else "", ch.message_encoding)
    return out


def _survey_sources(lay: Layout, want: set[int], stop_at: int | None) -> list[_Source]:
    """The chunks holding a wanted channel, and runs of loose messages, in mcap's order."""
    out = [
        _Source(c.start_ns, c.offset, c.length)
        for c in lay.chunks
        if (stop_at is None or c.offset < stop_at) and not want.isdisjoint(c.channels)
    ]
    run: list[tuple[int, int]] = []
    run_start: int | None = None
    loose = [lr for lr in lay.loose if (stop_at is None or lr.offset < stop_at)]
    for k, lr in enumerate(loose):
        if lr.channel_id in want:
            run.append((lr.offset, lr.length))
            run_start = lr.log_time if run_start is None else min(run_start, lr.log_time)
        if run and run_start is not None and (len(run) >= 1000 or k == len(loose) - 1):
            out.append(_Source(run_start, run[0][0], 0, tuple(run)))
            run, run_start = [], None
    out.sort(key=lambda s: (s.start_ns, s.offset))
    return out


def _chunks_in_order(s: Summary, want: set[int], every: bool) -> list[ChunkIndex]:
    """The chunks that may hold a wanted message (as mcap selects them: every chunk when no topic
    filter, else those whose message indexes name a wanted channel, or that have no message index
    at all), in mcap's order of opening: by start time, then file offset."""
    out = [
        ci
        for ci in s.chunk_indexes
        if every or not ci.message_index_offsets or not want.isdisjoint(ci.message_index_offsets)
    ]
    out.sort(key=lambda ci: (ci.message_start_time, ci.chunk_start_offset))
    return out


def _overlapping(chunks: list[ChunkIndex]) -> bool:
    """Some chunk starts before the previous one (in opening order) ends."""
    return any(b.message_start_time < a.message_end_time for a, b in pairwise(chunks))


def _record_body(
    f: IO[bytes], offset: int, length: int, opcode: int, *, surveyed: bool = False
) -> bytes:
    """The body of the record of ``length`` bytes (whole record) at ``offset`` (a ``surveyed``
    one may have had its opcode or length field repaired by the survey)."""
    f.seek(offset)
    rec = f.read(length)
    if len(rec) != length or length < 9:
        raise Corrupt(f"only {len(rec)} of its {length} bytes are in the file")
    if surveyed:
        return rec[9:]
    op, n = m.HEAD.unpack_from(rec)
    if op != opcode:
        raise Corrupt(f"byte {offset} holds {m.opname(op)}, not {m.opname(opcode)}")
    if n > length - 9:
        raise Corrupt(f"its length field ({n} bytes) runs past the record")
    return rec[9 : 9 + n]


def _load_chunk(f: IO[bytes], offset: int, length: int, *, surveyed: bool = False) -> bytes:
    """The uncompressed records of the chunk record of ``length`` bytes at ``offset`` (a
    ``surveyed`` one may have had its opcode or length field repaired by the survey)."""
    f.seek(offset)
    rec = f.read(length)
    if len(rec) != length:
        raise Corrupt(f"only {len(rec)} of its {length} bytes are in the file")
    if len(rec) < 9 or (rec[0] != _CHUNK and not surveyed):
        raise Corrupt("no chunk record there")
    body = memoryview(rec)[9:]
    head = m.parse_chunk_head(body)
    if head.body_length != len(body):
        raise Corrupt(f"its fields imply {head.body_length} bytes, the record has {len(body)}")
    return m.decompress(head, body)


def _messages(data: bytes, offset: int, want: set[int], known: set[int] | None) -> list[_Entry]:
    """Parse the records of an uncompressed chunk: Message records of wanted channels are kept
    (their data copied), every other record is stepped over without a copy. With ``known``
    (an index), a message on a channel it does not list is damage."""
    out: list[_Entry] = []
    append = out.append
    head = m.HEAD.unpack_from
    message = _MSG.unpack_from
    n = len(data)
    last = n - 9
    o = 0
    while o < n:
        if o > last:
            raise Corrupt(f"record header cut at byte {o} of {n} uncompressed")
        opcode, length = head(data, o)
        b = o + 9
        e = b + length
        if e > n:
            raise Corrupt(f"record at byte {o} runs past the uncompressed data ({n} bytes)")
        if opcode == _MESSAGE:
            if length < 22:
                raise Corrupt(f"message record at byte {o} is {length} bytes, under 22")
            cid, seq, t, pt = message(data, b)
            if cid in want:
                append((t, offset, b, cid, seq, pt, data[b + 22 : e]))
            elif known is not None and cid not in known:
                raise Corrupt(f"message on channel {cid}, which the summary does not list")
        o = e
    out.sort(key=_TIME)
    return out


def _loose_messages(f: IO[bytes], run: tuple[tuple[int, int], ...], want: set[int]) -> list[_Entry]:
    out: list[_Entry] = []
    for offset, length in run:
        msg = m.parse_message(_record_body(f, offset, length, _MESSAGE))
        if msg.channel_id in want:
            out.append(
                (
                    int(msg.log_time),
                    offset,
                    0,
                    int(msg.channel_id),
                    int(msg.sequence),
                    int(msg.publish_time),
                    bytes(msg.data),
                )
            )
    out.sort(key=_TIME)
    return out


def _channel_times(data: bytes, channels: Mapping[int, Channel]) -> dict[int, tuple[int, int, int]]:
    """Per channel (messages, first, last log time) of an uncompressed chunk; a message on a
    channel the summary does not list is damage."""
    per: dict[int, tuple[int, int, int]] = {}
    for _, opcode, b, _ in m.chunk_items(data):
        if opcode == _MESSAGE:
            cid, _, t, _ = m.message_head(data, b)
            if cid not in channels:
                raise Corrupt(f"message on channel {cid}, which the summary does not list")
            n, a, z = per.get(cid, (0, t, t))
            per[cid] = (n + 1, min(a, t), max(z, t))
    return per


_MSG = struct.Struct("<HIQQ")


def _parse_summary(section: bytes, start: int) -> tuple[Summary, str | None]:
    """The records of a summary section (as many as parse) and the first problem met."""
    s = Summary()
    view = memoryview(section)
    o = 0
    n = len(section)
    while o < n:
        if o + 9 > n:
            return s, f"summary record cut at byte {start + o}"
        opcode, length = m.HEAD.unpack_from(section, o)
        if length > n - o - 9:
            return s, f"summary {m.opname(opcode)} record at byte {start + o} runs past the section"
        body = view[o + 9 : o + 9 + length]
        try:
            if opcode == Opcode.SCHEMA:
                sc = m.parse_schema(body)
                s.schemas[sc.id] = sc
            elif opcode == Opcode.CHANNEL:
                ch = m.parse_channel(body)
                s.channels[ch.id] = ch
            elif opcode == Opcode.CHUNK_INDEX:
                s.chunk_indexes.append(m.parse_chunk_index(body))
            elif opcode == Opcode.ATTACHMENT_INDEX:
                s.attachment_indexes.append(m.parse_attachment_index(body))
            elif opcode == Opcode.METADATA_INDEX:
                s.metadata_indexes.append(m.parse_metadata_index(body))
            elif opcode == Opcode.STATISTICS:
                s.statistics = m.parse_statistics(body)
            elif opcode == Opcode.SUMMARY_OFFSET:
                m.parse_summary_offset(body)
            elif opcode < 0x80:
                return s, f"{m.opname(opcode)} record at byte {start + o} in the summary"
        except Corrupt as exc:
            return s, f"summary {m.opname(opcode)} record at byte {start + o} is corrupt ({exc})"
        o += 9 + length
    return s, None


def _summary_gaps(s: Summary) -> list[str]:
    """What a summary section shows by itself that it leaves out (each part is optional in
    MCAP): no statistics, or fewer channels, schemas, chunk, attachment or metadata indexes than
    its statistics count or its channels name. Empty: complete as far as it can tell."""
    stats = s.statistics
    if stats is None:
        return ["statistics"]
    out = []
    if stats.schema_count > len(s.schemas) or any(
        ch.schema_id and ch.schema_id not in s.schemas for ch in s.channels.values()
    ):
        out.append("schemas")
    if stats.channel_count > len(s.channels) or any(
        cid not in s.channels for cid in stats.channel_message_counts
    ):
        out.append("channels")
    if stats.chunk_count > len(s.chunk_indexes):
        out.append("chunk indexes")
    if stats.attachment_count > len(s.attachment_indexes):
        out.append("attachment indexes")
    if stats.metadata_count > len(s.metadata_indexes):
        out.append("metadata indexes")
    return out


def _check_index(s: Summary, f: IO[bytes], summary_start: int, size: int) -> str | None:
    """Why the summary ``s`` cannot be what the file holds (None when it checks out)."""
    stats = s.statistics
    assert stats is not None
    data_end = summary_start
    f.seek(summary_start - 13)
    end = f.read(13)
    if len(end) == 13 and end[0] == _DATA_END and m.HEAD.unpack_from(end)[1] == 4:
        data_end = summary_start - 13
    for ch in s.channels.values():
        if ch.schema_id and ch.schema_id not in s.schemas:
            return f"channel {ch.topic!r} names schema {ch.schema_id}, which it does not list"
    unknown = [cid for cid in stats.channel_message_counts if cid not in s.channels]
    if unknown:
        return f"its statistics count messages on unknown channel {unknown[0]}"
    if sum(stats.channel_message_counts.values()) != stats.message_count:
        return f"{stats.message_count} messages in all, but not per channel"
    if stats.chunk_count != len(s.chunk_indexes):
        return f"{stats.chunk_count} chunks counted, {len(s.chunk_indexes)} indexed"
    if s.chunk_indexes and stats.message_count:
        lo = min(ci.message_start_time for ci in s.chunk_indexes)
        hi = max(ci.message_end_time for ci in s.chunk_indexes)
        if (lo, hi) != (stats.message_start_time, stats.message_end_time):
            return "the message times disagree with the chunk indexes"
    previous_end = 8
    for ci in sorted(s.chunk_indexes, key=lambda c: c.chunk_start_offset):
        off, length = ci.chunk_start_offset, ci.chunk_length
        if off < previous_end or length < 9 + m.MIN_BODY[_CHUNK] or off + length > data_end:
            return f"a chunk index points at bytes {off}-{off + length}"
        previous_end = off + length
        for cid, mo in ci.message_index_offsets.items():
            if cid not in s.channels:
                return f"chunk at byte {off} indexes unknown channel {cid}"
            if not off + length <= mo < off + length + ci.message_index_length:
                return f"chunk at byte {off} has a message index outside its index area"
        # pread: a few dozen bytes per chunk, not a buffer refill (8 KiB) per seek
        peek = _pread(f, _CHUNK_PEEK, off)
        if (
            len(peek) < 9 + m.CHUNK_HEAD.size
            or peek[0] != _CHUNK
            or m.HEAD.unpack_from(peek)[1] != length - 9
        ):
            return f"no chunk record of {length} bytes at byte {off}"
        start_ns, end_ns, usize, _, name_len = m.CHUNK_HEAD.unpack_from(peek, 9)
        p = 9 + m.CHUNK_HEAD.size
        name = peek[p : p + name_len]
        dlen_at = p + name_len
        data_len = (
            int.from_bytes(peek[dlen_at : dlen_at + 8], "little")
            if len(peek) >= dlen_at + 8
            else None
        )
        if (
            (start_ns, end_ns) != (ci.message_start_time, ci.message_end_time)
            or usize != ci.uncompressed_size
            or name != ci.compression.encode()
            or (data_len is not None and data_len != ci.compressed_size)
        ):
            return f"the chunk at byte {off} does not match its index"
    for mi in s.metadata_indexes:
        if not _record_at(f, mi.offset, mi.length, _METADATA, data_end):
            return f"metadata {mi.name!r} is not where its index says"
    for ai in s.attachment_indexes:
        if not _record_at(f, ai.offset, ai.length, _ATTACHMENT, data_end):
            return f"attachment {ai.name!r} is not where its index says"
    return None


def _pread(f: IO[bytes], n: int, offset: int) -> bytes:
    """``n`` bytes at ``offset`` (fewer at the end of the file), leaving ``f``'s position."""
    try:
        fd = f.fileno()
    except (AttributeError, OSError, ValueError):
        fd = -1
    if fd < 0:
        f.seek(offset)
        return f.read(n)
    return os.pread(fd, n, offset)


def _record_at(f: IO[bytes], offset: int, length: int, opcode: int, data_end: int) -> bool:
    if offset < 8 or length < 9 or offset + length > data_end:
        return False
    f.seek(offset)
    head = f.read(9)
    return len(head) == 9 and head[0] == opcode and m.HEAD.unpack(head)[1] == length - 9


def _index_entries(f: IO[bytes], ci: ChunkIndex, size: int) -> dict[int, tuple[int, int, int]]:
    """Per channel (messages, first, last) from a chunk's message indexes (those that check out:
    the record is there, names its channel, and its times lie within the chunk's)."""
    out: dict[int, tuple[int, int, int]] = {}
    for cid, offset in ci.message_index_offsets.items():
        times = _index_times(f, offset, cid, size)
        if times is None or not times:
            continue
        if min(times) < ci.message_start_time or max(times) > ci.message_end_time:
            continue
        out[cid] = (len(times), min(times), max(times))
    return out


def _index_times(f: IO[bytes], offset: int, cid: int, size: int) -> list[int] | None:
    """Log times of one MessageIndex record (None when it is not a valid one for ``cid``)."""
    if offset + 9 > size:
        return None
    f.seek(offset)
    head = f.read(9)
    if len(head) < 9:
        return None
    opcode, length = m.HEAD.unpack(head)
    if opcode != _MESSAGE_INDEX or length > size - offset - 9:
        return None
    body = f.read(length)
    try:
        mi = m.parse_message_index(body)
    except Corrupt:
        return None
    if mi.channel_id != cid:
        return None
    if m.message_index_extra(body) and not _record_follows(f, offset + 9 + length, size):
        return None  # bytes after the entries, then no record: a corrupt length, not a new field
    return [int(t) for t, _ in mi.records]


def _record_follows(f: IO[bytes], pos: int, size: int) -> bool:
    """Whether a data or summary record (or the footer) plausibly starts at ``pos``."""
    head = _pread(f, 9, pos)
    if len(head) < 9:
        return False
    op, length = m.HEAD.unpack(head)
    known = op in m.DATA_OPCODES or op in m.SUMMARY_OPCODES or op == _FOOTER
    return bool(known and m.MIN_BODY.get(op, 0) <= int(length) <= size - pos - 9)


def _topic_times(f: IO[bytes], s: Summary) -> dict[int, tuple[int | None, int | None]]:
    """First and last log time of every channel, from a few message indexes.

    Chunks are visited by start time (for the first) and by end time (for the last), stopping as
    soon as no later chunk can hold an earlier (later) message: a couple of small reads per
    channel for a log written in time order. A message index that does not check out is skipped.
    A chunk without message indexes (they are optional) is read itself, once.
    """
    size = os.fstat(f.fileno()).st_size
    by_start = sorted(s.chunk_indexes, key=lambda c: c.message_start_time)
    by_end = sorted(s.chunk_indexes, key=lambda c: c.message_end_time, reverse=True)
    out: dict[int, tuple[int | None, int | None]] = {}
    bare: dict[int, dict[int, tuple[int, int, int]]] = {}

    def times(ci: ChunkIndex, cid: int) -> list[int]:
        if not ci.message_index_offsets:
            per = bare.get(ci.chunk_start_offset)
            if per is None:
                try:
                    data = _load_chunk(f, ci.chunk_start_offset, ci.chunk_length)
                    per = _channel_times(data, s.channels)
                except Corrupt:
                    per = {}  # damage: reported when the chunk is read for its messages
                bare[ci.chunk_start_offset] = per
            got = per.get(cid)
            return [] if got is None else [got[1], got[2]]
        off = ci.message_index_offsets.get(cid)
        if off is None:
            return []
        t = _index_times(f, off, cid, size) or []
        return [v for v in t if ci.message_start_time <= v <= ci.message_end_time]

    for cid in s.channels:
        first: int | None = None
        for ci in by_start:
            if first is not None and ci.message_start_time > first:
                break
            t = times(ci, cid)
            if t:
                first = min(t) if first is None else min(first, min(t))
        last: int | None = None
        for ci in by_end:
            if last is not None and ci.message_end_time < last:
                break
            t = times(ci, cid)
            if t:
                last = max(t) if last is None else max(last, max(t))
        out[cid] = (first, last)
    return out
