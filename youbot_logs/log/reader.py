"""``LogReader``: open a session log (:class:`~youbot_logs.log.summary.LogFile`: its summary
and verification, damaged files too) and stream its records.

Messages are streamed by reading and decompressing only the chunks that hold a wanted channel
(CRC checked), in exactly the order of mcap's ``iter_messages(log_time_order=True)``: log time,
ties in file order. An intact file is read through its index; any other through the survey of
its data section (:mod:`youbot_logs.log.summary`).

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
from typing import Literal, cast

import numpy as np
from mcap.records import Channel, ChunkIndex, Schema
from numpy.typing import NDArray

from youbot_logs.errors import LogError
from youbot_logs.frames import quaternion_to_yaw, quaternion_to_yaw_array
from youbot_logs.log import cdr, planar
from youbot_logs.log._index import (
    _ChannelInfo,
    _chunks_in_order,
    _Entry,
    _info,
    _load_chunk,
    _loose_messages,
    _messages,
    _Source,
    _survey_sources,
)
from youbot_logs.log._mcap import Corrupt
from youbot_logs.log.messages import (
    LaserScan,
    Odometry,
    PoseStamped,
    PoseWithCovarianceStamped,
    Record,
)
from youbot_logs.log.summary import LogFile, LogSummary, TopicInfo

_POSE_TYPES = frozenset({PoseWithCovarianceStamped.TYPE, Odometry.TYPE})

OnDamage = Literal["skip", "stop", "raise"]
"""What message iteration does at a damaged chunk: step over it (and say so in the summary),
stop there (everything before it in log time was yielded), or raise a one-line LogError."""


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


class LogReader(LogFile):
    """Read a session log: :class:`~youbot_logs.log.summary.LogFile` (opening, summary,
    verification, metadata and attachments) and its messages. Raises :class:`LogError` (one
    line naming the file) when the file is missing, empty or not MCAP. Damaged files open: see
    :attr:`summary`.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        super().__init__(path)
        self._decoders: dict[str, Callable[[bytes], Record]] = {}
        self._scan_ok: tuple[float | int, ...] | None = None  # the last LaserScan geometry checked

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

    def pose_array(self, rows: list[RawRow]) -> NDArray[np.float64]:
        """:meth:`pose_values` of many rows (one topic's, say) as an ``(n, 3)`` array, bit for
        bit: ``PoseStamped`` CDR messages of one layout are read in one pass
        (:func:`cdr.pose_stamped_columns`), anything else row by row (so a bad message raises
        what :meth:`pose_values` raises)."""
        if all(r[4] == PoseStamped.TYPE and r[5] == "cdr" for r in rows):
            q = cdr.pose_stamped_columns([r[6] for r in rows])
            if q is not None:
                out = np.empty((len(rows), 3), dtype=np.float64)
                out[:, 0] = q[:, 0]
                out[:, 1] = q[:, 1]
                out[:, 2] = quaternion_to_yaw_array(q[:, 2], q[:, 3], q[:, 4], q[:, 5])
                return out
        return np.asarray([self.pose_values(r) for r in rows], dtype=np.float64).reshape(-1, 3)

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


__all__ = [
    "LogReader",
    "LogSummary",
    "OnDamage",
    "RawMessage",
    "RawRow",
    "TopicInfo",
    "scan_problem",
]
