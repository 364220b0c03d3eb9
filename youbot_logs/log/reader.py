"""``LogReader``: open a session log, summarize it, stream its records — damaged files too.

Every record is parsed by the bounded parsers of :mod:`youbot_logs.log._mcap` (no length is
trusted beyond the file size), never by mcap's readers.

An intact file is read through its index. The summary section is trusted only when it checks
out: its CRC (when the writer set one), the statistics against the chunk indexes, and every chunk
index against the header of the chunk record it points at (one small read per chunk). Messages
are then streamed by reading and decompressing only the chunks that hold a wanted channel (CRC
checked), in exactly the order of mcap's ``iter_messages(log_time_order=True)``: log time, ties in
file order.

Any other file — truncated, killed before ``finish()``, corrupt anywhere — is read through a
survey of its data section (:mod:`youbot_logs.log._scan`) that keeps every intact chunk,
metadata record and attachment, steps over damaged stretches and remembers what they held.
:meth:`LogReader.verify` checks every chunk of an indexed file against its summary (what ``info``
does unless ``--quick``); a disagreement moves the reader to the survey.

A chunk that turns out to be damaged while it is read is skipped, the reader stops there, or it
raises, as the caller asks (``on_damage``); :attr:`LogReader.summary` then says what was lost.
Messages are decoded with the numpy codec of :mod:`youbot_logs.log.cdr`; a LaserScan whose
geometry does not add up is a :class:`LogError` naming the file, topic and log time.
"""

from __future__ import annotations

import math
import os
import struct
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from operator import itemgetter
from pathlib import Path
from types import MappingProxyType, TracebackType
from typing import Literal, cast

import numpy as np
from mcap.records import Attachment, Channel, ChunkIndex, Header, Schema
from mcap.summary import Summary
from numpy.typing import NDArray

from youbot_logs.errors import LogError
from youbot_logs.frames import quaternion_to_yaw
from youbot_logs.log import _mcap as m
from youbot_logs.log import cdr, live, planar
from youbot_logs.log._index import (
    _ATTACHMENT,
    _FOOTER,
    _HEADER,
    _METADATA,
    _channel_times,
    _ChannelInfo,
    _check_index,
    _chunks_in_order,
    _Entry,
    _index_entries,
    _info,
    _load_chunk,
    _loose_messages,
    _max,
    _may_hold_data,
    _messages,
    _min,
    _neighbour_times,
    _parse_summary,
    _record_body,
    _Source,
    _summary_gaps,
    _survey_sources,
    _topic_times,
)
from youbot_logs.log._mcap import MAGIC, Corrupt
from youbot_logs.log._scan import Layout, Region, survey
from youbot_logs.log.damage import Loss, TopicLoss
from youbot_logs.log.messages import (
    LaserScan,
    Odometry,
    PoseStamped,
    PoseWithCovarianceStamped,
    Record,
)

_POSE_TYPES = frozenset({PoseWithCovarianceStamped.TYPE, Odometry.TYPE})

OnDamage = Literal["skip", "stop", "raise"]
"""What message iteration does at a damaged chunk: step over it (and say so in the summary),
stop there (everything before it in log time was yielded), or raise a one-line LogError."""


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
        span_ns = self.last_ns - self.first_ns
        # in integers, then one correctly rounded division: 9 messages in 9 ns is 1e9 Hz exactly
        return (self.count - 1) * 1_000_000_000 / span_ns if span_ns > 0 else None


@dataclass(frozen=True)
class LogSummary:
    """What is in a log file: from its index, or from a survey of the data (damaged files)."""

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
    """The file is cut or corrupt somewhere; the figures describe the readable part."""
    readable_bytes: int
    """The file size minus the bytes of the damaged stretches."""
    damage: str | None = None
    """What is wrong with the file (None when intact)."""
    losses: tuple[Loss, ...] = ()
    """What the damage cost: one entry per damaged stretch that held (or may have held) data."""
    lost_records: tuple[str, ...] = ()
    """Metadata and attachments the summary lists but that could not be read."""
    verified: bool = False
    """Every chunk was decompressed and checked (a survey, or :meth:`LogReader.verify`)."""
    notes: tuple[str, ...] = ()
    """What the file leaves out that the MCAP specification makes optional (the summary
    section, parts of it, message indexes): said, but not damage; the figures come from the
    data section then."""
    being_written: bool = False
    """A writer is still writing the file (:func:`youbot_logs.log.live.being_written`): its
    missing end is not damage, the figures are what it holds so far."""

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9  # correctly rounded: 9 ns is 9e-09

    @property
    def lost_bytes(self) -> int:
        return self.file_bytes - self.readable_bytes

    @property
    def lost(self) -> bool:
        """Whether anything (messages, metadata, attachments) was or may have been lost."""
        return bool(self.losses or self.lost_records)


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


RawRow = tuple[str, int, int, int, str, str, bytes]
"""The fields of a :class:`RawMessage` as a tuple, in its order (:meth:`LogReader.iter_rows`)."""

"""A wanted message of an opened chunk: (log time, chunk offset, offset in the chunk, channel id,
sequence, publish time, data). The first three are mcap's ``log_time_order`` key."""
_ORDER = itemgetter(0, 1, 2)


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
        # Asked before the size is read: a writer that held the file then was writing it when
        # the size was read (once finished, the file has its footer and reads as it is).
        writing = live.being_written(p)
        try:
            size = p.stat().st_size
            with open(p, "rb") as f:
                head = f.read(8)
                f.seek(max(0, size - 8))
                tail = f.read(8)
                f.seek(8)
                first = f.read(9)
        except OSError as exc:
            raise LogError(f"{p}: cannot read ({exc.strerror or exc})") from None
        if size == 0:
            raise LogError(f"{p}: empty file (0 bytes), not an MCAP log")
        self.path = p
        self.size = size
        self.being_written = writing and tail != MAGIC
        """A writer was still writing the file when it was opened (see :attr:`summary`)."""
        self._notes: list[str] = []
        """Damage that by itself lost nothing (magic, header, summary)."""
        if head != MAGIC:
            if len(head) < 8 and MAGIC.startswith(head):
                raise LogError(f"{p}: cut to {size} bytes inside the MCAP magic, nothing readable")
            near = len(head) == 8 and sum(a != b for a, b in zip(head, MAGIC, strict=True)) == 1
            header_next = len(first) == 9 and first[0] == _HEADER
            if not (tail == MAGIC and size > 16) and not near and not header_next:
                raise LogError(f"{p}: not an MCAP file (bad magic {head!r})")
            self._notes.append(f"the leading MCAP magic is corrupt ({head!r})")
        self._summary_absent = False
        """The footer says the file has no summary section (valid: it is optional)."""
        self._decoders: dict[str, Callable[[bytes], Record]] = {}
        self._scan_ok: tuple[float | int, ...] | None = None  # the last LaserScan geometry checked
        self._header = self._read_header()
        self._index: Summary | None
        self._summary_problem: str | None
        self._claimed: Summary | None
        self._index, self._summary_problem, self._claimed = self._open_index()
        self._layout: Layout | None = None
        self._gaps: dict[int, Loss] = {}
        """Chunks of an indexed file found damaged while read (offset -> loss)."""
        self._bad_records: dict[str, str] = {}
        """Metadata / attachments listed by the index whose records are corrupt."""
        self._exact: dict[int, tuple[int, int, int]] | None = None
        """Per channel (count, first, last) from :meth:`verify` of an indexed file."""
        self._summary: LogSummary | None = None
        self._summary_key: tuple[int, int, bool] = (-1, -1, False)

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

    # -- opening ------------------------------------------------------------------------------

    def _read_header(self) -> Header | None:
        with open(self.path, "rb") as f:
            f.seek(8)
            head = f.read(9)
            if len(head) < 9:
                return None  # the survey says the file is cut
            opcode, length = m.HEAD.unpack(head)
            if opcode != _HEADER:
                self._notes.append(f"the Header record is missing ({m.opname(opcode)} at byte 8)")
                return None
            if length > self.size - 17:
                self._notes.append(f"the Header record's length ({length} bytes) is corrupt")
                return None
            body = f.read(length)
        try:
            header = m.parse_header(body)
            extra = m.header_extra(body)
        except Corrupt as exc:
            self._notes.append(f"the Header record is corrupt ({exc})")
            return None
        # Bytes after its strings are a later MCAP version's fields, to be ignored (the spec),
        # unless they read as the rest of the library string: then its length is corrupt.
        if _reads_as_text(extra):
            self._notes.append(
                f"the Header record has {len(extra)} bytes of text after its library string "
                "(a corrupt length)"
            )
        return header

    def _open_index(self) -> tuple[Summary | None, str | None, Summary | None]:
        """(the trusted summary, why it is not trusted, what the summary section says at all)."""
        size = self.size
        if size < 8 + 9 + m.FOOTER_SIZE + 8:
            return None, "no MCAP magic at the end: the file is truncated or unfinished", None
        with open(self.path, "rb") as f:
            f.seek(size - 8 - m.FOOTER_SIZE)
            tail = f.read(m.FOOTER_SIZE + 8)
            if tail[-8:] != MAGIC:
                return None, "no MCAP magic at the end: the file is truncated or unfinished", None
            opcode, length = m.HEAD.unpack_from(tail)
            if opcode != _FOOTER or length != 20:
                return None, "the Footer record is corrupt", None
            footer = m.parse_footer(tail[9:29])
            footer_at = size - 8 - m.FOOTER_SIZE
            start = footer.summary_start
            if start == 0:
                self._summary_absent = True
                return None, None, None  # a valid file without a summary section: survey it
            if not 8 < start <= footer_at:
                problem = f"the Footer points at a summary at byte {start}, outside the file"
                return None, problem, None
            f.seek(start)
            section = f.read(footer_at - start)
            if footer.summary_crc != 0:
                crc = m.crc32(tail[:25], m.crc32(section))
                crc_ok = crc == footer.summary_crc
            else:
                crc_ok = True
            claimed, parse_problem = _parse_summary(section, start)
            if parse_problem is None and not crc_ok:
                parse_problem = "the summary section fails its CRC"
            if parse_problem is not None:
                return None, parse_problem, claimed
            if _summary_gaps(claimed):
                # an incomplete summary (statistics, channels, schemas or indexes left out):
                # the spec makes each optional, so not damage; the data section speaks
                return None, None, claimed
            assert claimed.statistics is not None
            if not claimed.chunk_indexes and claimed.statistics.message_count:
                return None, None, claimed  # unchunked: mcap would load it all to sort it; survey
            mismatch = _check_index(claimed, f, start, size)
        if mismatch is not None:
            return None, f"the summary disagrees with the file ({mismatch})", claimed
        return claimed, None, claimed

    # -- summary ------------------------------------------------------------------------------

    @property
    def damaged(self) -> bool:
        """The file is cut or corrupt (see :attr:`summary` for what is readable)."""
        return self.summary.damaged

    @property
    def indexed(self) -> bool:
        """The file is read through its (checked) summary section."""
        return self._index is not None

    @property
    def problem(self) -> str | None:
        """What is wrong with the file, as far as known (None for an intact file)."""
        return self.summary.damage

    @property
    def summary(self) -> LogSummary:
        """Topics, types, counts, start/end; for a damaged file, what is readable and what was
        lost (updated when reading messages finds a damaged chunk)."""
        key = (len(self._gaps), len(self._bad_records), self._index is None)
        if self._summary is None or key != self._summary_key:
            if self._index is not None:
                self._summary = self._indexed_summary(self._index)
            else:
                self._summary = self._surveyed_summary(self._survey())
            self._summary_key = key
        return self._summary

    def verify(self) -> LogSummary:
        """Decompress and check every chunk of an indexed file and compare what it holds with the
        summary (a damaged file is surveyed anyway); returns the :attr:`summary`."""
        s = self._index
        if s is None:
            self._survey()
            return self.summary
        exact: dict[int, tuple[int, int, int]] = {}
        mismatch: str | None = None
        bad_indexes: list[int] = []
        with open(self.path, "rb") as f:
            for ci in sorted(s.chunk_indexes, key=lambda c: c.chunk_start_offset):
                try:
                    data = _load_chunk(f, ci.chunk_start_offset, ci.chunk_length)
                    per = _channel_times(data, s.channels)
                except Corrupt as exc:
                    self._gaps[ci.chunk_start_offset] = self._index_loss(ci, exc)
                    continue
                if not per and ci.message_start_time == ci.message_end_time == 0:
                    continue
                lo = min((a for _, a, _ in per.values()), default=ci.message_start_time)
                hi = max((b for _, _, b in per.values()), default=ci.message_end_time)
                if (lo, hi) != (ci.message_start_time, ci.message_end_time) and mismatch is None:
                    mismatch = f"chunk at byte {ci.chunk_start_offset} holds other log times"
                for cid, (n, a, b) in per.items():
                    n0, a0, b0 = exact.get(cid, (0, a, b))
                    exact[cid] = (n0 + n, min(a0, a), max(b0, b))
                if ci.message_index_offsets and _index_entries(f, ci, self.size) != per:
                    bad_indexes.append(ci.chunk_start_offset)
        if bad_indexes:
            more = f" and {len(bad_indexes) - 1} more" if len(bad_indexes) > 1 else ""
            self._notes.append(
                f"the message indexes of the chunk at byte {bad_indexes[0]}{more} are corrupt "
                "(they only speed up reading: nothing is lost)"
            )
        stats = s.statistics
        assert stats is not None
        counts = {cid: n for cid, (n, _, _) in exact.items()}
        claimed = {cid: n for cid, n in stats.channel_message_counts.items() if n}
        if mismatch is None and not self._gaps and counts != claimed:
            mismatch = (
                f"the summary counts {stats.message_count} messages, the chunks hold "
                f"{sum(counts.values())}"
            )
        if self._gaps or mismatch is not None:
            if mismatch is not None:
                self._notes.append(f"the summary disagrees with the data ({mismatch})")
            self._index = None  # from now on the data speaks: survey it
            self._gaps.clear()
        else:
            self._exact = exact
        return self.summary

    def _indexed_summary(self, s: Summary) -> LogSummary:
        stats = s.statistics
        assert stats is not None
        times: dict[int, tuple[int | None, int | None]]
        if self._exact is not None:
            times = {cid: (a, b) for cid, (_, a, b) in self._exact.items()}
        else:
            with open(self.path, "rb") as f:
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
        losses = tuple(self._gaps[k] for k in sorted(self._gaps))
        lost_records = tuple(f"{k} ({v})" for k, v in sorted(self._bad_records.items()))
        parts = [*self._notes, *(x.reason for x in losses), *lost_records]
        lost_bytes = sum(x.length for x in losses)
        return LogSummary(
            path=self.path,
            file_bytes=self.size,
            profile=self._header.profile if self._header is not None else "",
            library=self._header.library if self._header is not None else "",
            topics=MappingProxyType(topics),
            message_count=count,
            chunk_count=len(s.chunk_indexes),
            start_ns=int(stats.message_start_time) if count else None,
            end_ns=int(stats.message_end_time) if count else None,
            metadata_names=tuple(mi.name for mi in s.metadata_indexes),
            attachment_names=tuple(a.name for a in s.attachment_indexes),
            indexed=True,
            damaged=bool(parts),
            readable_bytes=self.size - lost_bytes,
            damage="; ".join(parts) if parts else None,
            losses=losses,
            lost_records=lost_records,
            verified=self._exact is not None,
            notes=_index_notes(s),
        )

    def _survey(self) -> Layout:
        if self._layout is None:
            self._layout = survey(self.path, self.size)
        return self._layout

    def _channels(self) -> tuple[dict[int, Channel], dict[int, Schema]]:
        """Channels and schemas of the survey, completed from the summary section for ids whose
        definition was only in a damaged chunk."""
        lay = self._survey()
        channels = dict(lay.channels)
        schemas = dict(lay.schemas)
        if self._claimed is not None:
            for cid, ch in self._claimed.channels.items():
                channels.setdefault(cid, ch)
            for sid, sc in self._claimed.schemas.items():
                schemas.setdefault(sid, sc)
        return channels, schemas

    def _surveyed_summary(self, lay: Layout) -> LogSummary:
        channels, schemas = self._channels()
        per: dict[int, tuple[int, int, int]] = {}
        for c in lay.chunks:
            for cid, (k, lo, hi) in c.channels.items():
                n0, a0, b0 = per.get(cid, (0, lo, hi))
                per[cid] = (n0 + k, min(a0, lo), max(b0, hi))
        for lr in lay.loose:
            n0, a0, b0 = per.get(lr.channel_id, (0, lr.log_time, lr.log_time))
            per[lr.channel_id] = (n0 + 1, min(a0, lr.log_time), max(b0, lr.log_time))
        topics: dict[str, TopicInfo] = {}
        readable = 0
        for cid in sorted(set(channels) | set(per)):
            ch = channels.get(cid)
            if ch is None:
                continue
            n, a0, b0 = per.get(cid, (0, -1, -1))
            a: int | None = a0 if n else None
            b: int | None = b0 if n else None
            readable += n
            schema = schemas.get(ch.schema_id)
            old = topics.get(ch.topic)
            if old is not None:  # two channels on one topic: add them up
                n += old.count
                a = _min(a, old.first_ns)
                b = _max(b, old.last_ns)
            topics[ch.topic] = TopicInfo(
                topic=ch.topic,
                type_name=schema.name if schema is not None else "",
                message_encoding=ch.message_encoding,
                count=n,
                first_ns=a,
                last_ns=b,
            )
        losses, harmless = self._survey_losses(lay, channels, per)
        metadata = tuple(dict.fromkeys(md.name for md in lay.metadata))
        attachments = tuple(dict.fromkeys(a.name for a in lay.attachments))
        lost_records: list[str] = []
        if self._claimed is not None:
            for mi in self._claimed.metadata_indexes:
                if mi.name not in metadata:
                    lost_records.append(f"metadata {mi.name!r}")
            for ai in self._claimed.attachment_indexes:
                if ai.name not in attachments:
                    lost_records.append(f"attachment {ai.name!r}")
        writing = self.being_written
        lost_bytes = lay.lost_bytes
        if writing:
            # Not written yet, not lost: the missing summary and end, and the record the writer
            # is in the middle of (a stretch that runs to the end of the file).
            if lay.regions and lay.regions[-1].end >= self.size:
                tail = lay.regions[-1]
                lost_bytes -= tail.end - tail.offset
                losses = tuple(x for x in losses if x.offset != tail.offset)
            losses = tuple(x for x in losses if not (x.offset == self.size and x.length == 0))
        parts = list(self._notes)
        if self._summary_problem is not None and not writing:
            parts.append(self._summary_problem)
        if lay.header_problem is not None and self._header is not None:
            parts.append(lay.header_problem)
        parts.extend(lay.notes)
        parts.extend(harmless)
        parts.extend(x.reason for x in losses)
        parts.extend(f"{r} is lost" for r in lost_records)
        damaged = bool(parts) or not (lay.data_end or writing)
        if lay.data_end and self._summary_problem is not None and not lay.regions:
            lost_summary = self._claimed is None or "runs past" in self._summary_problem
            if lost_summary or "truncated" in self._summary_problem:
                parts.append("the data section is complete, only the summary is lost")
        starts = [a for _, a, _ in per.values()]
        ends = [b for _, _, b in per.values()]
        return LogSummary(
            path=self.path,
            file_bytes=self.size,
            profile=self._header.profile if self._header is not None else "",
            library=self._header.library if self._header is not None else "",
            topics=MappingProxyType(topics),
            message_count=readable,
            chunk_count=len(lay.chunks),
            start_ns=min(starts) if starts else None,
            end_ns=max(ends) if ends else None,
            metadata_names=metadata,
            attachment_names=attachments,
            indexed=False,
            damaged=damaged,
            readable_bytes=self.size - lost_bytes,
            damage=("; ".join(dict.fromkeys(parts)) or "incomplete file") if damaged else None,
            losses=losses,
            lost_records=tuple(lost_records),
            verified=True,
            notes=() if writing else self._survey_notes(lay, channels, schemas),
            being_written=writing,
        )

    def _survey_notes(
        self, lay: Layout, channels: Mapping[int, Channel], schemas: Mapping[int, Schema]
    ) -> tuple[str, ...]:
        """What the summary section leaves out of what the data section holds (not damage)."""
        c = self._claimed
        if c is None:
            if self._summary_absent:
                return ("no summary section (optional): read from the data section",)
            return ()
        missing = []
        if c.statistics is None:
            missing.append("statistics")
        if set(lay.schemas) - set(c.schemas) or any(
            ch.schema_id and ch.schema_id not in c.schemas for ch in c.channels.values()
        ):
            missing.append("schemas")
        if set(lay.channels) - set(c.channels):
            missing.append("channels")
        if len(lay.chunks) > len(c.chunk_indexes):
            missing.append("chunk indexes")
        if len(lay.attachments) > len(c.attachment_indexes):
            missing.append("attachment indexes")
        if len(lay.metadata) > len(c.metadata_indexes):
            missing.append("metadata indexes")
        if not missing:
            return ()
        return (f"the summary leaves out {_and(missing)} (optional): read from the data section",)

    def _survey_losses(
        self,
        lay: Layout,
        channels: Mapping[int, Channel],
        per: Mapping[int, tuple[int, int, int]],
    ) -> tuple[tuple[Loss, ...], list[str]]:
        """What each damaged stretch cost, and the stretches that cost nothing."""
        out: list[Loss] = []
        harmless: list[str] = []
        claimed_index = self._claimed.chunk_indexes if self._claimed is not None else []
        claimed_trusted = self._claimed is not None and self._summary_problem is None
        kept = {c.key: c.offset for c in lay.chunks}
        for r in lay.regions:
            if r.chunk_key is not None and r.chunk_key in kept:
                harmless.append(
                    f"{r.reason} (a broken copy of the chunk at byte {kept[r.chunk_key]}, "
                    "which is kept)"
                )
                continue
            lo, hi = _neighbour_times(lay, r)
            topics = self._region_topics(r, channels, claimed_index if claimed_trusted else [])
            if topics:
                start = min((t.start_ns for t in topics if t.start_ns is not None), default=lo)
                end = max((t.end_ns for t in topics if t.end_ns is not None), default=hi)
            elif (
                r.chunk_times is not None
                and lo <= r.chunk_times[0]
                and (hi is None or r.chunk_times[1] <= hi)
            ):
                start, end = r.chunk_times
            else:
                start, end = lo, hi
            if not topics and not _may_hold_data(r, lay.size):
                harmless.append(f"{r.reason} (a message index: nothing lost)")
                continue
            out.append(Loss(r.offset, r.end - r.offset, r.reason, start, end, tuple(topics)))
        orphans = {
            cid: v for cid, v in per.items() if cid not in channels and v[0] > 0
        }  # messages whose channel definition was only in damaged stretches
        for cid, (n, a, b) in sorted(orphans.items()):
            out.append(
                Loss(
                    0,
                    0,
                    f"{n} messages on channel {cid}, whose definition is lost",
                    a,
                    b,
                    (TopicLoss(f"channel {cid}", n, a, b),),
                )
            )
        if not lay.data_end and (not lay.regions or lay.regions[-1].end < self.size):
            last = max((c.end_ns for c in lay.chunks), default=None)
            out.append(
                Loss(
                    self.size,
                    0,
                    f"the file ends at byte {self.size} without a DataEnd record (an unfinished "
                    "recording: what it had not yet written is lost)",
                    last,
                    None,
                )
            )
        return tuple(out), harmless

    def _region_topics(
        self, r: Region, channels: Mapping[int, Channel], index: list[ChunkIndex]
    ) -> list[TopicLoss]:
        lost: dict[int, tuple[int, int, int]] = dict(r.lost)
        if not lost and index:
            with open(self.path, "rb") as f:
                for ci in index:
                    if r.offset <= ci.chunk_start_offset < r.end:
                        for cid, (n, a, b) in _index_entries(f, ci, self.size).items():
                            n0, a0, b0 = lost.get(cid, (0, a, b))
                            lost[cid] = (n0 + n, min(a0, a), max(b0, b))
        out = []
        for cid in sorted(lost):
            n, a, b = lost[cid]
            ch = channels.get(cid)
            out.append(TopicLoss(ch.topic if ch is not None else f"channel {cid}", n, a, b))
        return out

    def _index_loss(self, ci: ChunkIndex, exc: Exception) -> Loss:
        """What a damaged chunk of an indexed file held, from its index and message indexes."""
        s = self._index if self._index is not None else self._claimed
        assert s is not None
        with open(self.path, "rb") as f:
            entries = _index_entries(f, ci, self.size)
        topics: list[TopicLoss] = []
        for cid in sorted(entries or ci.message_index_offsets):
            ch = s.channels.get(cid)
            name = ch.topic if ch is not None else f"channel {cid}"
            if cid in entries:
                n, a, b = entries[cid]
                topics.append(TopicLoss(name, n, a, b))
            else:
                topics.append(TopicLoss(name, None, ci.message_start_time, ci.message_end_time))
        return Loss(
            ci.chunk_start_offset,
            ci.chunk_length,
            f"chunk at byte {ci.chunk_start_offset} is damaged ({exc})",
            ci.message_start_time,
            ci.message_end_time,
            tuple(topics),
        )

    # -- metadata and attachments -------------------------------------------------------------

    def metadata(self) -> dict[str, dict[str, str]]:
        """Metadata records, name -> key/value dict (a later record of the same name wins)."""
        return dict(self.records()[0])

    def attachments(self) -> dict[str, bytes]:
        """Attachments, name -> bytes (CRC checked)."""
        return {a.name: bytes(a.data) for a in self.records()[1]}

    def records(self) -> tuple[list[tuple[str, dict[str, str]]], list[Attachment]]:
        """Every readable metadata record (name, key/values) and attachment, in file order
        (what :func:`~youbot_logs.log.recover.recover` copies)."""
        metadata: list[tuple[str, dict[str, str]]] = []
        refs: list[tuple[str, int, int]]
        if self._index is None:
            lay = self._survey()
            metadata = [(md.name, dict(md.metadata)) for md in lay.metadata]
            refs = [(a.name, a.offset, a.length) for a in lay.attachments]
        else:
            with open(self.path, "rb") as f:
                for mi in sorted(self._index.metadata_indexes, key=lambda x: x.offset):
                    try:
                        md = m.parse_metadata(_record_body(f, mi.offset, mi.length, _METADATA))
                    except Corrupt as exc:
                        self._bad_records[f"metadata {mi.name!r}"] = str(exc)
                        continue
                    metadata.append((md.name, dict(md.metadata)))
            refs = [
                (a.name, a.offset, a.length)
                for a in sorted(self._index.attachment_indexes, key=lambda x: x.offset)
            ]
        attachments: list[Attachment] = []
        surveyed = self._index is None
        with open(self.path, "rb") as f:
            for name, offset, length in refs:
                try:
                    body = _record_body(f, offset, length, _ATTACHMENT, surveyed=surveyed)
                    attachments.append(m.parse_attachment(body))
                except Corrupt as exc:
                    self._bad_records[f"attachment {name!r}"] = str(exc)
        return metadata, attachments

    def definitions(self) -> tuple[Mapping[int, Channel], Mapping[int, Schema]]:
        """Every channel and schema, by id (from the checked summary, else the data section)."""
        if self._index is not None:
            return MappingProxyType(self._index.channels), MappingProxyType(self._index.schemas)
        channels, schemas = self._channels()
        return MappingProxyType(channels), MappingProxyType(schemas)

    def channel_definitions(self) -> dict[str, tuple[Channel, Schema | None]]:
        """Topic -> (channel, schema) of every channel (the first one of a topic)."""
        if self._index is not None:
            channels, schemas = self._index.channels, self._index.schemas
        else:
            channels, schemas = self._channels()
        out: dict[str, tuple[Channel, Schema | None]] = {}
        for cid in sorted(channels):
            ch = channels[cid]
            out.setdefault(ch.topic, (ch, schemas.get(ch.schema_id)))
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

    def iter_raw(
        self,
        topics: Iterable[str] | None = None,
        *,
        on_damage: OnDamage = "skip",
        since_offset: int = 0,
        since_ns: int = 0,
    ) -> Iterator[RawMessage]:
        """Messages as stored, in log-time order (ties in file order). ``since_offset`` /
        ``since_ns``: only the chunks that start at that file offset or later / that end at
        that log time or later (the messages of the others are passed over unread; without a
        summary index ``since_ns`` skips nothing: filter the times)."""
        return cast(
            Iterator[RawMessage],
            self._iter(topics, on_damage, False, since_offset, since_ns),
        )

    def chunk_indexes(self) -> list[ChunkIndex] | None:
        """The chunk indexes of an indexed log, in file order (None when it has no index)."""
        if self._index is None:
            return None
        return sorted(self._index.chunk_indexes, key=lambda c: c.chunk_start_offset)

    def indexed_definitions(self) -> tuple[dict[int, Channel], dict[int, Schema]] | None:
        """The channels and schemas of an indexed log's summary, by id (None without one)."""
        if self._index is None:
            return None
        return dict(self._index.channels), dict(self._index.schemas)

    def iter_rows(
        self, topics: Iterable[str] | None = None, *, on_damage: OnDamage = "skip"
    ) -> Iterator[RawRow]:
        """:meth:`iter_raw` as plain tuples (:data:`RawRow`, the fields of a
        :class:`RawMessage` in its order; ``RawMessage(*row)`` is that message), for a caller
        that passes most messages over (a replay): no object is built per message."""
        return cast(Iterator[RawRow], self._iter(topics, on_damage, True))

    def _iter(
        self,
        topics: Iterable[str] | None,
        on_damage: OnDamage,
        rows: bool,
        since_offset: int = 0,
        since_ns: int = 0,
    ) -> Iterator[RawMessage | RawRow]:
        wanted = None if topics is None else set(topics)
        if self._index is not None:
            s = self._index
            want = {cid for cid, ch in s.channels.items() if wanted is None or ch.topic in wanted}
            info = _info(s.channels, s.schemas, want)
            chunks = [
                ci
                for ci in _chunks_in_order(s, want, wanted is None)
                if ci.chunk_start_offset >= since_offset and ci.message_end_time >= since_ns
            ]
            sources = [
                _Source(ci.message_start_time, ci.chunk_start_offset, ci.chunk_length)
                for ci in chunks
            ]
            by_offset = {ci.chunk_start_offset: ci for ci in chunks}

            def damaged(src: _Source, exc: Corrupt) -> None:
                self._gaps[src.offset] = self._index_loss(by_offset[src.offset], exc)

            yield from self._merge(sources, want, info, on_damage, damaged, set(s.channels), rows)
        else:
            lay = self._survey()
            channels, schemas = self._channels()
            want = {cid for cid, ch in channels.items() if wanted is None or ch.topic in wanted}
            info = _info(channels, schemas, want)
            ls = self.summary
            if ls.losses and on_damage == "raise":
                raise LogError(f"{self.path}: damaged ({ls.damage}); run `youbot-logs recover`")
            # "stop": end at the first stretch that lost something (a broken duplicate or a
            # lone message index costs nothing)
            stops = [x.offset for x in ls.losses if x.length > 0]
            stop_at = min(stops) if stops and on_damage == "stop" else None

            def unexpected(src: _Source, exc: Corrupt) -> None:  # the file changed under us
                raise LogError(f"{self.path}: chunk at byte {src.offset} changed ({exc})")

            srcs = [
                x
                for x in _survey_sources(lay, want, stop_at)
                if x.offset >= since_offset  # (since_ns: an index-only saving)
            ]
            yield from self._merge(srcs, want, info, on_damage, unexpected, None, rows)

    def last_messages(self, topic: str) -> list[tuple[str, int, Record]]:
        """The messages of ``topic`` in the last chunk(s) that hold it (those with its latest
        end time), decoded, in log-time order: the end of a session without reading the rest
        (``info --quick``). A damaged chunk there is reported by :attr:`summary` and skipped."""
        if self._index is not None:
            s = self._index
            want = {cid for cid, ch in s.channels.items() if ch.topic == topic}
            chunks = _chunks_in_order(s, want, False)
            sources = [
                _Source(ci.message_start_time, ci.chunk_start_offset, ci.chunk_length)
                for ci in chunks
            ]
            ends = [ci.message_end_time for ci in chunks]
            by_offset = {ci.chunk_start_offset: ci for ci in chunks}

            def damaged(src: _Source, exc: Corrupt) -> None:
                self._gaps[src.offset] = self._index_loss(by_offset[src.offset], exc)

            info = _info(s.channels, s.schemas, want)
            known: set[int] | None = set(s.channels)
        else:
            lay = self._survey()
            channels, schemas = self._channels()
            want = {cid for cid, ch in channels.items() if ch.topic == topic}
            refs = [c for c in lay.chunks if not want.isdisjoint(c.channels)]
            sources = [_Source(c.start_ns, c.offset, c.length) for c in refs]
            ends = [c.end_ns for c in refs]

            def damaged(src: _Source, exc: Corrupt) -> None:
                raise LogError(f"{self.path}: chunk at byte {src.offset} changed ({exc})")

            info = _info(channels, schemas, want)
            known = None
        if not sources:
            return []
        last = max(ends)
        tail = [src for src, end in zip(sources, ends, strict=True) if end == last]
        out = []
        for raw in cast(
            Iterator[RawMessage], self._merge(tail, want, info, "skip", damaged, known)
        ):
            out.append((raw.topic, raw.log_time_ns, self._checked(raw)))
        return out

    def iter_messages(
        self, topics: Iterable[str] | None = None, *, on_damage: OnDamage = "skip"
    ) -> Iterator[tuple[str, int, Record]]:
        """``(topic, log_time_ns, record)`` in log-time order, decoded with the numpy codec.

        Streams chunk by chunk (never the whole file). A damaged chunk is stepped over (and
        reported by :attr:`summary`), ends the iteration (``on_damage="stop"``) or raises.
        """
        for raw in self.iter_raw(topics, on_damage=on_damage):
            yield raw.topic, raw.log_time_ns, self._checked(raw)

    def decode(self, raw: RawMessage) -> Record:
        """One message of :meth:`iter_raw` decoded, as :meth:`iter_messages` decodes it (a
        caller that needs only some messages decodes only those)."""
        return self._checked(raw)

    def scan_values(self, row: RawRow) -> tuple[float, float, float, NDArray[np.float32]]:
        """``(angle_min, angle_increment, range_max, ranges)`` of a ``/scan`` row of
        :meth:`iter_rows`, read straight off its bytes (:func:`cdr.scan_values`): the values
        :meth:`decode` gives, checked as it checks them (a geometry other than the last one
        checked goes through :meth:`decode`; so does anything the short path does not read, and
        it raises what :meth:`decode` raises)."""
        if row[4] == LaserScan.TYPE and row[5] == "cdr":
            try:
                v = cdr.scan_values(row[6])
            except (cdr.CdrError, struct.error, ValueError):
                v = None
            if v is not None and v[0] == self._scan_ok:
                key = v[0]
                return key[0], key[2], key[4], v[1]
        rec = self._checked(RawMessage(*row))
        if not isinstance(rec, LaserScan):
            raise LogError(f"{self.path}: {row[0]} has type {row[4]!r}, not a LaserScan")
        return rec.angle_min, rec.angle_increment, rec.range_max, rec.ranges

    def pose_values(self, row: RawRow) -> tuple[float, float, float]:
        """``(x, y, yaw)`` of a ``PoseStamped`` (or ``PoseWithCovarianceStamped``, ``Odometry``:
        their pose) row of :meth:`iter_rows`, read straight off its
        bytes (:func:`cdr.pose_stamped_values`): ``decode(...).pose.xy_yaw()``, bit for bit
        (anything the short path does not read goes through :meth:`decode`)."""
        if row[4] == PoseStamped.TYPE and row[5] == "cdr":
            try:
                x, y, qx, qy, qz, qw = cdr.pose_stamped_values(row[6])
            except (cdr.CdrError, struct.error, ValueError):
                pass
            else:
                return (x, y, quaternion_to_yaw(qx, qy, qz, qw))
        elif row[4] in _POSE_TYPES and row[5] == "cdr":
            try:
                x, y, qx, qy, qz, qw = planar.pose_values_of(row[4], row[6])
            except (cdr.CdrError, struct.error, ValueError):
                pass
            else:
                return (x, y, quaternion_to_yaw(qx, qy, qz, qw))
        rec = self._checked(RawMessage(*row))
        if isinstance(rec, PoseStamped):
            return rec.pose.xy_yaw()
        if isinstance(rec, PoseWithCovarianceStamped | Odometry):
            return rec.pose.pose.xy_yaw()
        raise LogError(f"{self.path}: {row[0]} has type {row[4]!r}, which holds no pose")

    def _checked(self, raw: RawMessage) -> Record:
        """``raw`` decoded; a LaserScan whose geometry does not add up is a LogError."""
        rec = self._decode(raw)
        if isinstance(rec, LaserScan):
            # A scan's geometry repeats from one message to the next: checked when it changes
            # (a NaN in it never compares equal, so such a scan is always checked).
            key = (
                rec.angle_min,
                rec.angle_max,
                rec.angle_increment,
                rec.range_min,
                rec.range_max,
                rec.ranges.shape[0],
                rec.intensities.shape[0],
            )
            if key != self._scan_ok:
                problem = scan_problem(rec)
                if problem is not None:
                    raise LogError(
                        f"{self.path}: {raw.topic} message at {raw.log_time_ns / 1e9:.3f} s: "
                        f"{problem}"
                    )
                self._scan_ok = key
        return rec

    def _decode(self, raw: RawMessage) -> Record:
        fn = self._decoders.get(raw.schema_name)
        if fn is None:
            if raw.message_encoding != "cdr":
                raise LogError(
                    f"{self.path}: {raw.topic} is {raw.message_encoding!r}-encoded, not cdr"
                )
            if not cdr.supports(raw.schema_name):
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
                f"{self.path}: {raw.topic} message at {raw.log_time_ns / 1e9:.3f} s: {exc}"
            ) from None

    def _merge(
        self,
        sources: list[_Source],
        want: set[int],
        info: Mapping[int, _ChannelInfo],
        on_damage: OnDamage,
        damaged: Callable[[_Source, Corrupt], None],
        known: set[int] | None,
        rows: bool = False,
    ) -> Iterator[RawMessage | RawRow]:
        """The wanted messages of ``sources`` (sorted by start time, then offset), in exactly the
        order of mcap's ``iter_messages(log_time_order=True)``.

        mcap pops the least of chunk indexes, keyed ``(message_start_time, chunk offset)``, and
        messages, keyed ``(log_time, chunk offset, place in the chunk)``, opening a chunk when it
        is popped. The same here without a heap: a chunk's messages are sorted once (stably, by
        log time) into a buffer that is drained up to the next chunk's key before that chunk is
        opened. When chunks do not overlap the buffer is empty at every opening, so memory is one
        chunk; if they do overlap (or an index understates a chunk's end), what is left is merged
        with the new chunk, which keeps the order exact for any file.
        """
        buf: list[_Entry] = []
        pos = 0
        with open(self.path, "rb") as f:
            for src in sources:
                start, offset = src.start_ns, src.offset
                end = len(buf)
                while pos < end:
                    e = buf[pos]
                    if e[0] > start or (e[0] == start and e[1] >= offset):
                        break
                    topic, schema_name, encoding = info[e[3]]
                    if rows:
                        yield (topic, e[0], e[5], e[4], schema_name, encoding, e[6])
                    else:
                        yield RawMessage(topic, e[0], e[5], e[4], schema_name, encoding, e[6])
                    pos += 1
                try:
                    if src.loose:
                        entries = _loose_messages(f, src.loose, want)
                    else:
                        data = _load_chunk(f, src.offset, src.length, surveyed=known is None)
                        entries = _messages(data, offset, want, known)
                except Corrupt as exc:
                    damaged(src, exc)
                    if on_damage == "raise":
                        raise LogError(
                            f"{self.path}: damaged chunk at byte {offset} ({exc}); "
                            "run `youbot-logs recover`"
                        ) from None
                    if on_damage == "stop":
                        return
                    continue
                if pos < end:
                    entries = buf[pos:] + entries
                    entries.sort(key=_ORDER)
                buf, pos = entries, 0
            for e in buf[pos:]:
                topic, schema_name, encoding = info[e[3]]
                if rows:
                    yield (topic, e[0], e[5], e[4], schema_name, encoding, e[6])
                else:
                    yield RawMessage(topic, e[0], e[5], e[4], schema_name, encoding, e[6])


# -- LaserScan geometry --------------------------------------------------------------------------


def scan_problem(scan: LaserScan) -> str | None:
    """Why a LaserScan's geometry does not add up (None when it does): non-finite angles or
    range limits, a zero increment, or a number of ranges that disagrees with
    ``angle_min + (n - 1) * angle_increment = angle_max`` by half an increment or more."""
    geometry = {
        "angle_min": scan.angle_min,
        "angle_max": scan.angle_max,
        "angle_increment": scan.angle_increment,
        "range_min": scan.range_min,
        "range_max": scan.range_max,
    }
    bad = [k for k, v in geometry.items() if not math.isfinite(v)]
    if bad:
        return f"LaserScan {', '.join(bad)} not finite"
    inc = scan.angle_increment
    if inc == 0.0:
        return "LaserScan angle_increment is 0"
    if scan.range_min < 0 or scan.range_max <= scan.range_min:
        return (
            f"LaserScan range limits [{scan.range_min:g}, {scan.range_max:g}] are not "
            "0 <= range_min < range_max"
        )
    n = int(scan.ranges.shape[0])
    if n == 0:
        return "LaserScan has no ranges"
    expected = (scan.angle_max - scan.angle_min) / inc + 1.0
    if not math.isfinite(expected) or abs(expected - n) >= 0.5:
        return (
            f"LaserScan has {n} ranges, its angles ({scan.angle_min:.6g} to "
            f"{scan.angle_max:.6g} rad by {inc:.6g}) give {expected:.1f}"
        )
    k = int(scan.intensities.shape[0])
    if k not in (0, n):
        return f"LaserScan has {n} ranges but {k} intensities"
    return None


# -- helpers -------------------------------------------------------------------------------------


def _reads_as_text(extra: bytes) -> bool:
    """Whether bytes after a record's last string go on as printable UTF-8 text (a later
    version's fields start with a binary length or number)."""
    try:
        text = extra.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return bool(text) and text.isprintable()


def _and(items: list[str]) -> str:
    return items[0] if len(items) == 1 else f"{', '.join(items[:-1])} and {items[-1]}"


def _index_notes(s: Summary) -> tuple[str, ...]:
    """What an indexed file leaves out (not damage): message indexes of chunks with messages."""
    bare = [ci for ci in s.chunk_indexes if not ci.message_index_offsets]
    if not bare:
        return ()
    what = "its chunk" if len(s.chunk_indexes) == 1 else f"{len(bare)} of its chunks"
    return (f"no message indexes for {what} (optional): times read from the chunks",)


__all__ = [
    "LogReader",
    "LogSummary",
    "OnDamage",
    "RawMessage",
    "RawRow",
    "TopicInfo",
    "scan_problem",
]
