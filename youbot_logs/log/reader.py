"""``LogReader``: open a session log, summarize it, stream its records — damaged files too.

An intact file is read through its index (mcap's ``SeekingReader``: summary, statistics, chunk
and message indexes). Its messages are streamed by a fast path of this module: the chunks that
hold a wanted channel are read and decompressed directly (CRC checked), their Message records
parsed with ``struct``, in exactly the order of mcap's ``iter_messages(log_time_order=True)``
(log time, ties in file order); a file whose chunks overlap in time goes through mcap's reader.

A file without a valid summary — truncated, killed before ``finish()``, cut inside the summary —
is read by a linear scan of its data section that keeps every complete chunk
and stops cleanly at the damage (``summary.damaged``, with how many bytes, chunks and messages
were readable). Messages are decoded with the numpy codec of :mod:`youbot_logs.log.cdr`.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from itertools import pairwise
from operator import itemgetter
from pathlib import Path
from types import MappingProxyType, TracebackType
from typing import IO, Any

import numpy as np
import zstandard
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, ChunkIndex, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.summary import Summary

from youbot_logs.errors import LogError
from youbot_logs.log import cdr
from youbot_logs.log._scan import MAGIC, ChunkContents, ScanResult, scan
from youbot_logs.log.messages import Record

_HEAD = struct.Struct("<BQ")


@dataclass(frozen=True)
class TopicInfo:
    """One channel of a log."""

    topic: str
    type_name: str
    message_encoding: str
    count: int
    first_ns: int | None
    """Log time of the first message (None when unknown or no message)."""
    last_ns: int | None

    @property
    def rate_hz(self) -> float | None:
        """Mean message rate ``(count - 1) / (last - first)``; None with fewer than 2 messages."""
        if self.count < 2 or self.first_ns is None or self.last_ns is None:
            return None
        span = (self.last_ns - self.first_ns) * 1e-9
        return (self.count - 1) / span if span > 0 else None


@dataclass(frozen=True)
class LogSummary:
    """What is in a log file, from its index (or, for a damaged file, from a scan)."""

    path: Path
    file_bytes: int
    profile: str
    library: str
    topics: Mapping[str, TopicInfo]
    message_count: int
    chunk_count: int
    start_ns: int | None
    end_ns: int | None
    metadata_names: tuple[str, ...]
    attachment_names: tuple[str, ...]
    indexed: bool
    """Read through a valid summary section."""
    damaged: bool
    """The file is cut or corrupt; what follows describes the readable part."""
    readable_bytes: int
    """Bytes up to the end of the last complete record (the file size when intact)."""
    damage: str | None = None
    """What is wrong with the file (None when intact)."""
    lost_chunk: tuple[int, int, int] | None = None
    """(start ns, end ns, uncompressed bytes) of a chunk cut by the damage, if its header is on
    disk."""

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) * 1e-9

    @property
    def lost_bytes(self) -> int:
        return self.file_bytes - self.readable_bytes


@dataclass(frozen=True)
class RawMessage:
    """A message as stored: channel, schema and the encoded bytes."""

    topic: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    schema_name: str
    message_encoding: str
    data: bytes


@dataclass
class _Scanned:
    summary: LogSummary
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: dict[str, bytes] = field(default_factory=dict)


class LogReader:
    """Read a session log. Raises :class:`LogError` (one line naming the file) when the file is
    missing, empty or not MCAP. Damaged files open: see :attr:`summary`.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        p = Path(path)
        if not p.exists():
            raise LogError(f"{p}: no such file")
        if p.is_dir():
            raise LogError(f"{p}: is a directory, not an MCAP log")
        size = p.stat().st_size
        if size == 0:
            raise LogError(f"{p}: empty file (0 bytes), not an MCAP log")
        try:
            with open(p, "rb") as f:
                head = f.read(8)
        except OSError as exc:
            raise LogError(f"{p}: cannot read ({exc.strerror or exc})") from None
        if head != MAGIC:
            if len(head) < 8 and MAGIC.startswith(head):
                raise LogError(f"{p}: cut to {size} bytes inside the MCAP magic, nothing readable")
            raise LogError(f"{p}: not an MCAP file (bad magic {head!r})")
        self.path = p
        self.size = size
        self._decoders: dict[str, Callable[[bytes], Record]] = {}
        self._summary: LogSummary | None = None
        self._scanned: _Scanned | None = None
        self._index, self._problem = self._open_index()

    def __repr__(self) -> str:
        return f"LogReader({str(self.path)!r})"

    # Each operation opens the file for its own duration (iterators included), so a reader holds
    # no file handle between calls; the context manager exists for symmetry with LogWriter.
    def __enter__(self) -> LogReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Nothing to release (files are opened per operation); kept for symmetry."""

    # -- summary --------------------------------------------------------------------------

    @property
    def damaged(self) -> bool:
        """The file is cut or corrupt (see :attr:`summary` for what is readable)."""
        return self.summary.damaged

    @property
    def indexed(self) -> bool:
        """The file has a valid summary section (read through its index)."""
        return self._index is not None

    @property
    def problem(self) -> str | None:
        """Why the summary section could not be used (None for an intact file)."""
        return self._problem

    @property
    def summary(self) -> LogSummary:
        """Topics, types, counts, start/end; for a damaged file, what is readable."""
        if self._summary is None:
            if self._index is not None:
                self._summary = self._indexed_summary(self._index)
            else:
                self._summary = self._scan().summary
        return self._summary

    def _open_index(self) -> tuple[Summary | None, str | None]:
        """The summary section when the file is intact; else (None, what is wrong)."""
        try:
            with open(self.path, "rb") as f:
                f.seek(max(0, self.size - 8))
                if f.read(8) != MAGIC or self.size < 8 + 9 + 8:
                    return None, "no MCAP magic at the end: the file is truncated or unfinished"
                f.seek(0)
                summary = SeekingReader(f).get_summary()
        except Exception as exc:  # RecordLengthLimitExceeded, struct.error, ...: damaged
            return None, f"summary unreadable ({type(exc).__name__}: {exc})"
        if summary is None:
            return None, None  # a valid file without a summary section: scan it
        if summary.statistics is None:
            return None, None  # no counts to summarize from: scan (the file is not damaged)
        if not summary.chunk_indexes and summary.statistics.message_count:
            return None, None  # unchunked: mcap would load the whole file to sort it; scan
        for ci in summary.chunk_indexes:
            if ci.chunk_start_offset + ci.chunk_length > self.size:
                return None, "chunk index points past the end of the file"
        return summary, None

    def _indexed_summary(self, s: Summary) -> LogSummary:
        stats = s.statistics
        assert stats is not None
        with open(self.path, "rb") as f:
            header = SeekingReader(f).get_header()
            times = _topic_times(f, s)
        topics: dict[str, TopicInfo] = {}
        for cid in sorted(s.channels):
            ch = s.channels[cid]
            schema = s.schemas.get(ch.schema_id)
            first, last = times.get(cid, (None, None))
            topics[ch.topic] = TopicInfo(
                topic=ch.topic,
                type_name=schema.name if schema is not None else "",
                message_encoding=ch.message_encoding,
                count=int(stats.channel_message_counts.get(cid, 0)),
                first_ns=first,
                last_ns=last,
            )
        count = int(stats.message_count)
        return LogSummary(
            path=self.path,
            file_bytes=self.size,
            profile=header.profile,
            library=header.library,
            topics=MappingProxyType(topics),
            message_count=count,
            chunk_count=len(s.chunk_indexes),
            start_ns=int(stats.message_start_time) if count else None,
            end_ns=int(stats.message_end_time) if count else None,
            metadata_names=tuple(m.name for m in s.metadata_indexes),
            attachment_names=tuple(a.name for a in s.attachment_indexes),
            indexed=True,
            damaged=False,
            readable_bytes=self.size,
        )

    def _scan(self) -> _Scanned:
        if self._scanned is not None:
            return self._scanned
        result = ScanResult(size=self.size)
        counts: dict[int, int] = {}
        first: dict[int, int] = {}
        last: dict[int, int] = {}
        metadata: dict[str, dict[str, str]] = {}
        attachments: dict[str, bytes] = {}

        def seen(m: Message) -> None:
            cid = m.channel_id
            counts[cid] = counts.get(cid, 0) + 1
            t = m.log_time
            first[cid] = min(first.get(cid, t), t)
            last[cid] = max(last.get(cid, t), t)

        for item in scan(self.path, result):
            if isinstance(item, ChunkContents):
                for rec in item.records:
                    if isinstance(rec, Message):
                        seen(rec)
            elif isinstance(item, Message):
                seen(item)
            elif isinstance(item, Metadata):
                metadata[item.name] = dict(item.metadata)
            elif isinstance(item, Attachment):
                attachments[item.name] = bytes(item.data)
        header = _read_header(self.path)
        topics: dict[str, TopicInfo] = {}
        for cid in sorted(result.channels):
            ch = result.channels[cid]
            schema = result.schemas.get(ch.schema_id)
            topics[ch.topic] = TopicInfo(
                topic=ch.topic,
                type_name=schema.name if schema is not None else "",
                message_encoding=ch.message_encoding,
                count=counts.get(cid, 0),
                first_ns=first.get(cid),
                last_ns=last.get(cid),
            )
        damaged = self._problem is not None or not result.data_end
        damage = None
        if damaged:
            parts = [x for x in (self._problem, result.error) if x]
            if result.data_end:
                parts.append("the data section is complete, only the summary is lost")
            damage = "; ".join(parts) if parts else "incomplete file"
        summary = LogSummary(
            path=self.path,
            file_bytes=self.size,
            profile=header.profile if header is not None else "",
            library=header.library if header is not None else "",
            topics=MappingProxyType(topics),
            message_count=result.messages,
            chunk_count=result.chunks,
            start_ns=min(first.values()) if first else None,
            end_ns=max(last.values()) if last else None,
            metadata_names=tuple(metadata),
            attachment_names=tuple(attachments),
            indexed=False,
            damaged=damaged,
            readable_bytes=result.good_end if damaged else self.size,
            damage=damage,
            lost_chunk=result.lost_chunk,
        )
        self._scanned = _Scanned(summary, metadata, attachments)
        return self._scanned

    # -- metadata and attachments -------------------------------------------------------------

    def metadata(self) -> dict[str, dict[str, str]]:
        """Metadata records, name -> key/value dict (a later record of the same name wins)."""
        if self._index is None:
            return {k: dict(v) for k, v in self._scan().metadata.items()}
        out: dict[str, dict[str, str]] = {}
        try:
            with open(self.path, "rb") as f:
                for m in SeekingReader(f).iter_metadata():
                    out[m.name] = dict(m.metadata)
        except Exception as exc:
            raise LogError(f"{self.path}: cannot read metadata ({exc})") from None
        return out

    def attachments(self) -> dict[str, bytes]:
        """Attachments, name -> bytes."""
        if self._index is None:
            return dict(self._scan().attachments)
        out: dict[str, bytes] = {}
        try:
            with open(self.path, "rb") as f:
                for a in SeekingReader(f).iter_attachments():
                    out[a.name] = bytes(a.data)
        except Exception as exc:
            raise LogError(f"{self.path}: cannot read attachments ({exc})") from None
        return out

    def require_topics(self, names: Iterable[str]) -> None:
        """LogError naming the file and the topics that have no message."""
        topics = self.summary.topics
        missing = [n for n in names if n not in topics or topics[n].count == 0]
        if missing:
            have = ", ".join(t for t, i in topics.items() if i.count) or "no messages"
            damaged = " (the file is damaged)" if self.summary.damaged else ""
            raise LogError(
                f"{self.path}: missing topic{'s' if len(missing) > 1 else ''} "
                f"{', '.join(missing)}{damaged}; it has: {have}"
            )

    # -- messages -----------------------------------------------------------------------------

    def iter_raw(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Messages as stored, in log-time order (file order within the damaged part)."""
        wanted = None if topics is None else set(topics)
        if self._index is not None:
            yield from self._iter_indexed(wanted)
        else:
            yield from self._iter_scanned(wanted)

    def iter_messages(
        self, topics: Iterable[str] | None = None
    ) -> Iterator[tuple[str, int, Record]]:
        """``(topic, log_time_ns, record)`` in log-time order, decoded with the numpy codec.

        Streams chunk by chunk (never the whole file). On a damaged file, yields every message
        of the complete chunks (sorted by log time within each chunk) and stops at the damage.
        """
        for raw in self.iter_raw(topics):
            yield raw.topic, raw.log_time_ns, self._decode(raw)

    def _decode(self, raw: RawMessage) -> Record:
        fn = self._decoders.get(raw.schema_name)
        if fn is None:
            if raw.message_encoding != "cdr":
                raise LogError(
                    f"{self.path}: {raw.topic} is {raw.message_encoding!r}-encoded, not cdr"
                )
            if raw.schema_name.replace("/msg/", "/") not in {
                t.replace("/msg/", "/") for t in cdr.SUPPORTED_TYPES
            }:
                raise LogError(
                    f"{self.path}: {raw.topic} has type {raw.schema_name!r}, "
                    "which youbot-logs cannot decode"
                )
            name = raw.schema_name

            def fn(data: bytes, name: str = name) -> Record:
                return cdr.decode(name, data)

            self._decoders[raw.schema_name] = fn
        try:
            return fn(raw.data)
        except cdr.CdrError as exc:
            raise LogError(
                f"{self.path}: {raw.topic} message at {raw.log_time_ns * 1e-9:.3f} s: {exc}"
            ) from None

    def _iter_indexed(self, wanted: set[str] | None) -> Iterator[RawMessage]:
        s = self._index
        assert s is not None
        want = {cid for cid, ch in s.channels.items() if wanted is None or ch.topic in wanted}
        chunks = _chunks_in_order(s, want, wanted is None)
        if _overlapping(chunks):
            yield from self._iter_mcap(wanted)
        else:
            yield from self._iter_fast(chunks, want)

    def _iter_mcap(self, wanted: set[str] | None) -> Iterator[RawMessage]:
        """mcap's ``SeekingReader`` in log-time order: a heap of chunk indexes and messages, for
        files whose chunks overlap in time (correct for any file, but slow)."""
        with open(self.path, "rb") as f:
            reader = SeekingReader(f, validate_crcs=True)
            it = reader.iter_messages(
                topics=None if wanted is None else sorted(wanted), log_time_order=True
            )
            while True:
                try:
                    item = next(it)
                except StopIteration:
                    return
                except Exception as exc:
                    raise LogError(f"{self.path}: damaged chunk ({exc})") from None
                schema, channel, message = item
                yield _raw(schema, channel, message)

    def _iter_fast(self, chunks: list[ChunkIndex], want: set[int]) -> Iterator[RawMessage]:
        """The messages of ``want``'s channels in ``chunks`` (sorted by start time, then offset),
        in exactly the order of mcap's ``iter_messages(log_time_order=True)``.

        mcap pops the least of chunk indexes, keyed ``(message_start_time, chunk offset)``, and
        messages, keyed ``(log_time, chunk offset, place in the chunk)``, opening a chunk when it
        is popped. The same here without a heap: a chunk's messages are sorted once (stably, by
        log time) into a buffer that is drained up to the next chunk's key before that chunk is
        opened. When chunks do not overlap the buffer is empty at every opening, so memory is one
        chunk; if they do overlap (or an index understates a chunk's end), what is left is merged
        with the new chunk, which keeps the order exact for any file.
        """
        s = self._index
        assert s is not None
        info: dict[int, tuple[str, str, str]] = {}
        for cid in want:
            ch = s.channels[cid]
            schema = s.schemas.get(ch.schema_id) if ch.schema_id else None
            info[cid] = (ch.topic, schema.name if schema is not None else "", ch.message_encoding)
        known = set(s.channels)
        zstd = zstandard.ZstdDecompressor()
        buf: list[_Entry] = []
        pos = 0
        with open(self.path, "rb") as f:
            for ci in chunks:
                start, offset = ci.message_start_time, ci.chunk_start_offset
                end = len(buf)
                while pos < end:
                    e = buf[pos]
                    if e[0] > start or (e[0] == start and e[1] >= offset):
                        break
                    topic, schema_name, encoding = info[e[3]]
                    yield RawMessage(topic, e[0], e[5], e[4], schema_name, encoding, e[6])
                    pos += 1
                try:
                    entries = _read_chunk(f, ci, want, known, zstd)
                except _Damage as exc:
                    raise LogError(f"{self.path}: damaged chunk at byte {offset} ({exc})") from None
                except Exception as exc:  # ZstdError, lz4's RuntimeError, OSError, struct.error
                    raise LogError(
                        f"{self.path}: damaged chunk at byte {offset} ({type(exc).__name__}: {exc})"
                    ) from None
                if pos < end:
                    entries = buf[pos:] + entries
                    entries.sort(key=_ORDER)
                buf, pos = entries, 0
            for e in buf[pos:]:
                topic, schema_name, encoding = info[e[3]]
                yield RawMessage(topic, e[0], e[5], e[4], schema_name, encoding, e[6])

    def _iter_scanned(self, wanted: set[str] | None) -> Iterator[RawMessage]:
        result = ScanResult(size=self.size)
        for item in scan(self.path, result):
            if isinstance(item, ChunkContents):
                msgs = [r for r in item.records if isinstance(r, Message)]
                msgs.sort(key=lambda m: m.log_time)
                for m in msgs:
                    raw = _raw_from(result, m)
                    if raw is not None and (wanted is None or raw.topic in wanted):
                        yield raw
            elif isinstance(item, Message):
                raw = _raw_from(result, item)
                if raw is not None and (wanted is None or raw.topic in wanted):
                    yield raw


class _Damage(Exception):
    """A chunk that cannot be read (the reason, for the LogError)."""


_Entry = tuple[int, int, int, int, int, int, bytes]
"""A wanted message of an opened chunk: (log time, chunk offset, offset in the chunk, channel id,
sequence, publish time, data). The first three are mcap's ``log_time_order`` key."""
_TIME = itemgetter(0)
_ORDER = itemgetter(0, 1, 2)
# Chunk record after its opcode and length: start, end, uncompressed size, uncompressed CRC,
# length of the compression name (then the name, the u64 data length and the data).
_CHUNK = struct.Struct("<QQQII")
_U64 = struct.Struct("<Q")
_MSG = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_MESSAGE = int(Opcode.MESSAGE)
_CHUNK_OP = int(Opcode.CHUNK)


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


def _lz4_decompress(data: memoryview) -> bytes:
    try:
        import lz4.frame  # type: ignore[import-untyped]
    except ImportError:
        raise _Damage("lz4-compressed, and the lz4 package is not installed") from None
    out: bytes = lz4.frame.decompress(data)
    return out


def _read_chunk(
    f: IO[bytes],
    ci: ChunkIndex,
    want: set[int],
    known: set[int],
    zstd: zstandard.ZstdDecompressor,
) -> list[_Entry]:
    """The wanted messages of one chunk, stably sorted by log time; the chunk's uncompressed CRC
    is checked (as mcap's ``validate_crcs=True``). Raises :class:`_Damage` (or the decompressor's
    error) for a chunk that cannot be read."""
    offset = ci.chunk_start_offset
    f.seek(offset)
    rec = f.read(ci.chunk_length)
    if len(rec) != ci.chunk_length:
        raise _Damage(f"only {len(rec)} of its {ci.chunk_length} bytes are in the file")
    if len(rec) < _HEAD.size + _CHUNK.size + _U64.size:
        raise _Damage("too short for a chunk record")
    opcode, length = _HEAD.unpack_from(rec)
    if opcode != _CHUNK_OP or _HEAD.size + length != len(rec):
        raise _Damage("the chunk index does not point at a chunk record of its length")
    _, _, size, crc, name_len = _CHUNK.unpack_from(rec, _HEAD.size)
    p = _HEAD.size + _CHUNK.size
    compression = rec[p : p + name_len]
    p += name_len
    if p + _U64.size > len(rec):
        raise _Damage("chunk header runs past the record")
    (data_len,) = _U64.unpack_from(rec, p)
    p += _U64.size
    if p + data_len > len(rec):
        raise _Damage("chunk data runs past the record")
    if compression == b"zstd":
        data = zstd.decompress(memoryview(rec)[p : p + data_len], max_output_size=size)
    elif compression == b"lz4":
        data = _lz4_decompress(memoryview(rec)[p : p + data_len])
    elif compression == b"":
        data = rec[p : p + data_len]
    else:
        raise _Damage(f"unsupported compression {compression.decode(errors='replace')!r}")
    if crc != 0:
        actual = zlib.crc32(data)
        if actual != crc:
            raise _Damage(f"CRC mismatch: expected {crc:#010x}, computed {actual:#010x}")
    return _messages(data, offset, want, known)


def _messages(data: bytes, offset: int, want: set[int], known: set[int]) -> list[_Entry]:
    """Parse the records of an uncompressed chunk: Message records of wanted channels are kept
    (their data copied), every other record is stepped over without a copy."""
    out: list[_Entry] = []
    append = out.append
    head = _HEAD.unpack_from
    message = _MSG.unpack_from
    n = len(data)
    last = n - _HEAD.size
    o = 0
    while o < n:
        if o > last:
            raise _Damage(f"record header cut at byte {o} of {n} uncompressed")
        opcode, length = head(data, o)
        b = o + 9
        o = b + length
        if o > n:
            raise _Damage(f"record at byte {b - 9} runs past the uncompressed data ({n} bytes)")
        if opcode == _MESSAGE:
            if length < 22:
                raise _Damage(f"message record at byte {b - 9} is {length} bytes, under 22")
            cid, seq, t, pt = message(data, b)
            if cid in want:
                append((t, offset, b, cid, seq, pt, data[b + 22 : o]))
            elif cid not in known:
                raise _Damage(f"message on channel {cid}, which the summary does not list")
    out.sort(key=_TIME)
    return out


def _raw(schema: Schema | None, channel: Channel, message: Message) -> RawMessage:
    return RawMessage(
        topic=channel.topic,
        log_time_ns=int(message.log_time),
        publish_time_ns=int(message.publish_time),
        sequence=int(message.sequence),
        schema_name=schema.name if schema is not None else "",
        message_encoding=channel.message_encoding,
        data=message.data,
    )


def _raw_from(result: ScanResult, m: Message) -> RawMessage | None:
    channel = result.channels.get(m.channel_id)
    if channel is None:
        return None
    return _raw(result.schemas.get(channel.schema_id), channel, m)


def _read_header(path: Path) -> Header | None:
    try:
        with open(path, "rb") as f:
            rec = next(StreamReader(f).records)
    except Exception:
        return None
    return rec if isinstance(rec, Header) else None


def _index_times(f: IO[bytes], offset: int) -> Any:
    """Log times of one MessageIndex record (an empty array when unreadable)."""
    f.seek(offset)
    head = f.read(9)
    if len(head) < 9:
        return np.zeros(0, dtype=np.uint64)
    opcode, length = _HEAD.unpack(head)
    if opcode != Opcode.MESSAGE_INDEX or length < 6:
        return np.zeros(0, dtype=np.uint64)
    body = f.read(length)
    (nbytes,) = struct.unpack_from("<I", body, 2)
    pairs = np.frombuffer(body, dtype="<u8", count=min(nbytes, len(body) - 6) // 8, offset=6)
    return pairs.reshape(-1, 2)[:, 0]


def _topic_times(f: IO[bytes], s: Summary) -> dict[int, tuple[int | None, int | None]]:
    """First and last log time of every channel, from a few message indexes.

    Chunks are visited by start time (for the first) and by end time (for the last), stopping as
    soon as no later chunk can hold an earlier (later) message: a couple of small reads per
    channel for a log written in time order.
    """
    by_start = sorted(s.chunk_indexes, key=lambda c: c.message_start_time)
    by_end = sorted(s.chunk_indexes, key=lambda c: c.message_end_time, reverse=True)
    out: dict[int, tuple[int | None, int | None]] = {}
    for cid in s.channels:
        first: int | None = None
        for ci in by_start:
            if first is not None and ci.message_start_time > first:
                break
            off = ci.message_index_offsets.get(cid)
            if off is None:
                continue
            t = _index_times(f, off)
            if len(t):
                v = int(t.min())
                first = v if first is None else min(first, v)
        last: int | None = None
        for ci in by_end:
            if last is not None and ci.message_end_time < last:
                break
            off = ci.message_index_offsets.get(cid)
            if off is None:
                continue
            t = _index_times(f, off)
            if len(t):
                v = int(t.max())
                last = v if last is None else max(last, v)
        out[cid] = (first, last)
    return out


__all__ = ["LogReader", "LogSummary", "RawMessage", "TopicInfo"]
