"""``LogWriter``: one MCAP file per session (ROS 2 profile, cdr + ros2msg, zstd chunks).

Chunk policy: a chunk is closed when its uncompressed size passes ``chunk_size`` or when the next
message would make it span more than ``chunk_max_s`` of log time (sim time). Every closed chunk is
flushed to the file at once, so a recorder killed with SIGKILL loses only its open chunk: at most
``chunk_max_s`` of sim time (plus one step). The chunk boundaries are managed here, not by mcap's
size trigger (the underlying ``mcap.writer.Writer`` gets an unreachable ``chunk_size``), and a
chunk is closed with ``Writer.flush()`` (public since mcap 1.6, the oldest version allowed). The
schemas and channels a chunk introduced are repeated as records of their own right after it, so
that one damaged chunk never makes the messages of the later ones undecodable.

Output is deterministic: the same calls give the same bytes (attachment ``create_time`` is the
log time, never the wall clock).

``background=True`` (POSIX): the writer forks a writer process after the file is opened and its
header written; the caller's calls go to it through a pipe, in order, and the records are encoded,
compressed and written there, off the caller's critical path. The same calls give the same bytes as
in process. :meth:`LogWriter.write_deferred` hands the writer process a function and its arguments
instead of a record, so that building the record costs the caller nothing either. The crash
semantics are the in-process ones: :meth:`LogWriter.close` (also on an exception inside ``with``)
finishes the file and waits for it; a caller that dies without closing (SIGKILL) leaves the file
as the writer process had it, its open chunk lost, for ``recover`` (the writer process writes
what reached it, sees the pipe end and stops without finishing; it ignores SIGINT, which the
caller handles). What such a caller loses on top of the open chunk is the batch it had not sent
yet: at most ``_BATCH_NS`` (0.25 s) of log time or ``_BATCH_OPS`` calls. An error of
the writer process (disk full) comes back as the :class:`~youbot_logs.errors.LogError` of the next
call, or of :meth:`close`.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import struct
import sys
import threading
import time
import weakref
import zlib
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING, Any, NamedTuple

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.records import Channel as McapChannel
from mcap.records import ChunkIndex
from mcap.records import Schema as McapSchema
from mcap.writer import LIBRARY_IDENTIFIER as MCAP_LIBRARY
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

import youbot_logs
from youbot_logs.config import LogConfig
from youbot_logs.errors import ConfigError, LogError, YoubotLogsError
from youbot_logs.log import cdr, live
from youbot_logs.log.messages import Record
from youbot_logs.log.topics import QOS_VOLATILE, TopicSpec, topic_spec
from youbot_logs.outputs import fault_cause

if TYPE_CHECKING:
    from youbot_logs.log.reader import RawMessage

PROFILE = "ros2"
LIBRARY = f"youbot-logs/{youbot_logs.__version__} {MCAP_LIBRARY}"
_NEVER = 2**62  # chunk_size handed to mcap: its own size trigger never fires
_MESSAGE_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, two times
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}
_BATCH_OPS = 256
"""Deferred writes a background writer gathers before it sends them to its writer process."""
_BATCH_NS = 250_000_000
"""... or the log time they may span (what a SIGKILLed caller loses on top of the open chunk)."""
_PIPE_BYTES = 1 << 20
_LEN = struct.Struct("<Q")
_HEAD = struct.Struct("<BQ")
_INDEX_HEAD = struct.Struct("<HI")
"""A message index record's channel id and the byte length of its (time, offset) pairs."""
_INBOX_BYTES = 256 << 20
"""Batches the writer process holds read but not yet written, at most (then the caller waits)."""
_INBOX_POLL_S = 0.002


class _ChannelDef(NamedTuple):
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    message_encoding: str
    metadata: dict[str, str]


def _record_size(record: McapSchema | McapChannel) -> int:
    rb = RecordBuilder()
    record.write(rb)
    return rb.count


def close_chunk(writer: McapWriter) -> None:
    """Finish ``writer``'s open chunk (if it holds a message) and flush its stream."""
    writer.flush()  # type: ignore[no-untyped-call]


class LogWriter:
    """Writes the log's records to one MCAP file.

    ``write(topic, log_time_ns, record)`` checks the topic against the registry
    (:data:`youbot_logs.log.topics.TOPICS`) and the record's type against the topic's. The
    publish time is the log time. Use as a context manager; :meth:`close` finishes the file
    (summary, indexes) and is idempotent. On an exception inside ``with`` the file is still
    finished, so everything written so far stays readable.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        chunk_size: int = LogConfig.chunk_size,
        chunk_max_s: float = LogConfig.chunk_max_s,
        compression: str = "zstd",
        background: bool = False,
    ) -> None:
        if chunk_size <= 0:
            raise ConfigError(f"log.chunk_size = {chunk_size} must be positive")
        if not chunk_max_s > 0:
            raise ConfigError(f"log.chunk_max_s = {chunk_max_s} must be positive")
        if compression not in _COMPRESSION:
            raise ConfigError(f"log compression {compression!r} is not one of zstd, lz4, ''")
        self.path = Path(path)
        self.chunk_size = int(chunk_size)
        self.chunk_max_ns = round(chunk_max_s * 1e9)
        try:
            self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise LogError(f"{self.path}: cannot create log ({exc.strerror or exc})") from None
        # Held until the file is finished and closed, by whichever process then has it (a
        # writer process inherits it): readers see "being written" (youbot_logs.log.live).
        self.locked = live.hold(self._file)
        self._mcap = McapWriter(
            self._file,
            chunk_size=_NEVER,
            compression=_COMPRESSION[compression],
        )
        try:
            with self._io():
                self._mcap.start(profile=PROFILE, library=LIBRARY)
                self._file.flush()
        except LogError:
            # Not even the header fits (a full disk): the file holds nothing worth salvaging.
            with contextlib.suppress(OSError):
                self._file.close()
            with contextlib.suppress(OSError):
                self.path.unlink()
            raise
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self._channels: dict[str, int] = {}
        self._channel_types: dict[str, str] = {}
        self._sequence: dict[int, int] = {}
        self._definitions: list[McapSchema | McapChannel] = []
        """Schemas and channels registered in the open chunk (repeated after it)."""
        self._chunk_bytes = 0
        self._chunk_messages = 0
        self._chunk_start = 0
        self._chunk_end = 0
        self._closed = False
        self.messages_written = 0
        self.chunks_written = 0
        self._bg: _Background | None = None
        if background and hasattr(os, "fork"):
            self._bg = _Background(self)

    @classmethod
    def from_config(
        cls, path: str | os.PathLike[str], cfg: LogConfig, *, background: bool = False
    ) -> LogWriter:
        """A writer with the chunk policy of ``cfg``."""
        return cls(
            path, chunk_size=cfg.chunk_size, chunk_max_s=cfg.chunk_max_s, background=background
        )

    @property
    def background(self) -> bool:
        """Whether a writer process encodes and writes (``background=True`` where it can)."""
        return self._bg is not None

    # -- context manager ------------------------------------------------------------------

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        return self._closed

    # -- writing ----------------------------------------------------------------------------

    def write(self, topic: str, log_time_ns: int, record: Record) -> None:
        """Write ``record`` on ``topic`` at ``log_time_ns`` (sim time, ns)."""
        spec = topic_spec(topic)
        if not isinstance(record, spec.record):
            raise LogError(
                f"{topic} carries {spec.record.__name__} ({spec.type_name}), "
                f"got {type(record).__name__}"
            )
        if self._bg is not None:
            self._check_open()
            t = _log_time(topic, log_time_ns)
            # pickled now: what the record holds is sent as it is at this call
            blob = pickle.dumps(record, protocol=pickle.HIGHEST_PROTOCOL)
            self._bg.put(("w", topic, t, blob))
            self.messages_written += 1
            return
        self._write_cdr(spec, topic, log_time_ns, cdr.encode(record))

    def _write_cdr(self, spec: TopicSpec, topic: str, log_time_ns: int, data: bytes) -> None:
        def channel() -> _ChannelDef:
            return _ChannelDef(
                spec.type_name,
                "ros2msg",
                spec.schema.encode(),
                "cdr",
                {"offered_qos_profiles": spec.qos},
            )

        self._write(topic, spec.type_name, channel, data, log_time_ns, log_time_ns, None)

    def write_deferred(
        self, topic: str, log_time_ns: int, make: Callable[..., Record | bytes], *args: Any
    ) -> None:
        """``write(topic, log_time_ns, make(*args))``; a background writer calls ``make`` in its
        writer process. ``make`` must then be picklable (a module-level function or a
        classmethod) and ``args`` values that nothing changes afterwards: they are pickled with
        the next batch, not at this call. ``make`` may return the record's CDR bytes instead
        (what :func:`youbot_logs.log.cdr.encode` gives, e.g. :func:`~youbot_logs.log.cdr.
        pose_stamped_planar`): they are written as they are, for a record of the topic's
        type."""
        if self._bg is None:
            self._make(topic, log_time_ns, make, args)
            return
        topic_spec(topic)
        self._check_open()
        self._bg.put(("d", topic, _log_time(topic, log_time_ns), make, args))
        self.messages_written += 1

    def _make(
        self,
        topic: str,
        log_time_ns: int,
        make: Callable[..., Record | bytes],
        args: tuple[Any, ...],
    ) -> None:
        made = make(*args)
        if isinstance(made, bytes):
            self._write_cdr(topic_spec(topic), topic, log_time_ns, made)
        else:
            self.write(topic, log_time_ns, made)

    def write_raw(self, raw: RawMessage, channel: McapChannel, schema: McapSchema | None) -> None:
        """Write a message as another file stored it (``raw``, on ``channel`` with ``schema``, as
        :meth:`~youbot_logs.log.reader.LogReader.channel_definitions` gives them): the same
        bytes, times, sequence and channel metadata."""
        self.write_encoded(
            raw.topic,
            raw.schema_name,
            schema.encoding if schema is not None else "",
            schema.data if schema is not None else b"",
            raw.message_encoding,
            raw.data,
            raw.log_time_ns,
            raw.publish_time_ns,
            raw.sequence,
            dict(channel.metadata),
        )

    def write_encoded(
        self,
        topic: str,
        schema_name: str,
        schema_encoding: str,
        schema_data: bytes,
        message_encoding: str,
        data: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int | None = None,
        channel_metadata: Mapping[str, str] | None = None,
    ) -> None:
        """Write already-encoded message bytes on any channel (used by recover).

        A topic's first call fixes its schema and encoding; later calls must agree on the schema.
        """
        meta = {"offered_qos_profiles": QOS_VOLATILE}
        if channel_metadata is not None:
            meta = dict(channel_metadata)
        definition = _ChannelDef(
            schema_name, schema_encoding, bytes(schema_data), message_encoding, meta
        )
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        if self._bg is not None:
            self._check_open()
            args = (topic, schema_name, definition, bytes(data), log_time_ns, publish, sequence)
            self._bg.put(("e", *args), now=True)
            self.messages_written += 1
            return
        self._write(topic, schema_name, lambda: definition, data, log_time_ns, publish, sequence)

    def _write(
        self,
        topic: str,
        schema_name: str,
        definition: Callable[[], _ChannelDef],
        data: bytes,
        log_time: int,
        publish_time: int,
        sequence: int | None,
    ) -> None:
        self._check_open()
        log_time = _log_time(topic, log_time)
        # Time bound first, so that a new channel's record lands in the chunk of its message.
        if self._chunk_messages:
            start = min(self._chunk_start, log_time)
            end = max(self._chunk_end, log_time)
            if end - start > self.chunk_max_ns:
                self._close_chunk()
        channel_id = self._channels.get(topic)
        if channel_id is None:
            channel_id = self._register(topic, definition())
        elif self._channel_types[topic] != schema_name:
            raise LogError(f"{topic} carries {self._channel_types[topic]}, not {schema_name}")
        if sequence is None:
            sequence = self._sequence.get(channel_id, 0) + 1
        self._sequence[channel_id] = sequence
        self._mcap.add_message(
            channel_id=channel_id,
            log_time=log_time,
            data=data,
            publish_time=publish_time,
            sequence=sequence & 0xFFFFFFFF,
        )
        if self._chunk_messages == 0:
            self._chunk_start = self._chunk_end = log_time
        else:
            self._chunk_start = min(self._chunk_start, log_time)
            self._chunk_end = max(self._chunk_end, log_time)
        self._chunk_messages += 1
        self._chunk_bytes += _MESSAGE_OVERHEAD + len(data)
        self.messages_written += 1
        if self._chunk_bytes > self.chunk_size:
            self._close_chunk()

    def _register(self, topic: str, d: _ChannelDef) -> int:
        key = (d.schema_name, d.schema_encoding, d.schema_data)
        schema_id = self._schemas.get(key)
        if schema_id is None:
            schema_id = self._mcap.register_schema(
                name=d.schema_name, encoding=d.schema_encoding, data=d.schema_data
            )
            self._schemas[key] = schema_id
            schema = McapSchema(
                id=schema_id, name=d.schema_name, encoding=d.schema_encoding, data=d.schema_data
            )
            self._chunk_bytes += _record_size(schema)
            self._definitions.append(schema)
        channel_id = self._mcap.register_channel(
            topic=topic,
            message_encoding=d.message_encoding,
            schema_id=schema_id,
            metadata=d.metadata,
        )
        channel = McapChannel(
            id=channel_id,
            topic=topic,
            message_encoding=d.message_encoding,
            schema_id=schema_id,
            metadata=d.metadata,
        )
        self._chunk_bytes += _record_size(channel)
        self._definitions.append(channel)
        self._channels[topic] = channel_id
        self._channel_types[topic] = d.schema_name
        return channel_id

    @contextlib.contextmanager
    def _io(self) -> Iterator[None]:
        """An OS error while writing (disk full, file system gone) as one line naming the file."""
        try:
            yield
        except OSError as exc:
            raise LogError(f"{self.path}: cannot write ({fault_cause(exc)})") from None

    def _close_chunk(self) -> None:
        with self._io():
            if self._chunk_messages:
                close_chunk(self._mcap)
                self._write_definitions()
                self.chunks_written += 1
                self._chunk_bytes = 0
                self._chunk_messages = 0
            self._file.flush()

    def _write_definitions(self) -> None:
        """Repeat the schemas and channels first used in the chunk just written as records of
        their own after it: if that chunk is ever damaged, the messages of later chunks can still
        be decoded (mcap keeps them only inside the chunk and in the summary, which a cut file
        lacks)."""
        if not self._definitions:
            return
        rb = RecordBuilder()
        for record in self._definitions:
            record.write(rb)
        self._file.write(rb.end())  # type: ignore[no-untyped-call]
        self._definitions.clear()

    def copy_chunks(
        self,
        src: str | os.PathLike[str],
        chunks: Sequence[ChunkIndex],
        end_offset: int,
        channels: Mapping[int, McapChannel],
        schemas: Mapping[int, McapSchema],
    ) -> bool:
        """Append the bytes of ``src`` from its first chunk of ``chunks`` (its indexes, in file
        order) up to ``end_offset`` as they are: the chunks, their message indexes and the
        records between them, neither decompressed nor re-encoded; the summary indexes them.
        ``channels`` and ``schemas`` are ``src``'s (by id). Only before anything else was
        written to a channel (the copied chunks' channels then get the same ids here), in
        process. False (nothing done) when that cannot be: the caller copies message by
        message instead."""
        w = self._mcap
        stats = getattr(w, "_Writer__statistics", None)
        indices = getattr(w, "_Writer__chunk_indices", None)
        if (
            self._bg is not None
            or self._channels
            or self._chunk_messages
            or not chunks
            or stats is None
            or not isinstance(indices, list)
        ):
            return False
        used = sorted({cid for ci in chunks for cid in ci.message_index_offsets})
        if used != list(range(1, len(used) + 1)) or any(c not in channels for c in used):
            return False
        sids = sorted({channels[c].schema_id for c in used} - {0})
        if sids != list(range(1, len(sids) + 1)) or any(i not in schemas for i in sids):
            return False
        start = chunks[0].chunk_start_offset
        with self._io():
            for i in sids:  # the ids src gave them, in the same order
                sc = schemas[i]
                got = w.register_schema(name=sc.name, encoding=sc.encoding, data=sc.data)
                self._schemas[(sc.name, sc.encoding, bytes(sc.data))] = got
            for c in used:
                ch = channels[c]
                got = w.register_channel(
                    topic=ch.topic,
                    message_encoding=ch.message_encoding,
                    schema_id=ch.schema_id,
                    metadata=dict(ch.metadata),
                )
                self._channels[ch.topic] = got
                self._channel_types[ch.topic] = schemas[ch.schema_id].name
            self._file.flush()
            delta = self._file.tell() - start
            crcs = bool(getattr(w, "_Writer__enable_data_crcs", False))
            crc = int(getattr(w, "_Writer__data_section_crc", 0))
            with open(src, "rb") as f:
                f.seek(start)
                left = end_offset - start
                raw = f.read(left)
            if len(raw) != left:
                raise LogError(f"{src}: ends inside the chunks being copied")
            if crcs:
                w._Writer__data_section_crc = zlib.crc32(raw, crc)  # type: ignore[attr-defined]
            self._file.write(raw)
        counts: dict[int, int] = {}
        for ci in chunks:
            o = ci.chunk_start_offset + ci.chunk_length - start
            body = memoryview(raw)[o : o + ci.message_index_length]
            p = 0
            while p + 9 <= len(body):
                opcode, length = _HEAD.unpack_from(body, p)
                if opcode == 0x07 and length >= 6:
                    cid, n = _INDEX_HEAD.unpack_from(body, p + 9)
                    counts[cid] = counts.get(cid, 0) + n // 16
                p += 9 + length
            indices.append(
                ChunkIndex(
                    message_start_time=ci.message_start_time,
                    message_end_time=ci.message_end_time,
                    chunk_start_offset=ci.chunk_start_offset + delta,
                    chunk_length=ci.chunk_length,
                    message_index_offsets={
                        k: v + delta for k, v in ci.message_index_offsets.items()
                    },
                    message_index_length=ci.message_index_length,
                    compression=ci.compression,
                    compressed_size=ci.compressed_size,
                    uncompressed_size=ci.uncompressed_size,
                )
            )
        total = sum(counts.values())
        lo = min(ci.message_start_time for ci in chunks)
        hi = max(ci.message_end_time for ci in chunks)
        stats.message_start_time = (
            lo if stats.message_count == 0 else min(lo, stats.message_start_time)
        )
        stats.message_end_time = max(hi, stats.message_end_time)
        stats.message_count += total
        stats.chunk_count += len(chunks)
        for cid, n in counts.items():
            stats.channel_message_counts[cid] += n
            self._sequence[cid] = n  # a recording numbers each channel's messages from 1
        self.messages_written += total
        self.chunks_written += len(chunks)
        return True

    def flush(self) -> None:
        """Close the open chunk now and flush the file (a background writer: asks its writer
        process to, without waiting)."""
        self._check_open()
        if self._bg is not None:
            self._bg.put(("f",), now=True)
            return
        self._close_chunk()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """A metadata record; every key and value must be a ``str``."""
        self._check_open()
        bad = [k for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise LogError(f"metadata {name!r}: values must be str (not for {bad[:3]})")
        if self._bg is not None:
            self._bg.put(("m", name, dict(data)), now=True)
            return
        with self._io():
            self._mcap.add_metadata(name, dict(data))
            self._file.flush()

    def add_attachment(
        self,
        name: str,
        media_type: str,
        data: bytes,
        log_time_ns: int = 0,
        create_time_ns: int | None = None,
    ) -> None:
        """An attachment; ``create_time`` defaults to the log time (deterministic bytes)."""
        self._check_open()
        if self._bg is not None:
            op = ("a", name, media_type, bytes(data), log_time_ns, create_time_ns)
            self._bg.put(op, now=True)
            return
        with self._io():
            self._mcap.add_attachment(
                create_time=log_time_ns if create_time_ns is None else create_time_ns,
                log_time=log_time_ns,
                name=name,
                media_type=media_type,
                data=bytes(data),
            )
            self._file.flush()

    def close(self) -> None:
        """Finish the file (open chunk, summary, footer) and close it. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if self._bg is not None:
            self.chunks_written = self._bg.finish()
            return
        with self._io():
            try:
                if self._chunk_messages:
                    self.chunks_written += 1
                self._mcap.finish()  # type: ignore[no-untyped-call]
                self._file.flush()
            finally:
                self._file.close()

    def _check_open(self) -> None:
        if self._closed:
            raise LogError(f"{self.path}: log writer is closed")


def _log_time(topic: str, log_time: Any) -> int:
    if isinstance(log_time, np.integer):
        log_time = int(log_time)
    if isinstance(log_time, bool) or not isinstance(log_time, int) or not (0 <= log_time < 2**64):
        raise LogError(f"{topic}: log time {log_time!r} must be an integer ns in [0, 2^64)")
    return log_time


_PIPES: set[int] = set()
"""Write ends of the pipes to live writer processes (a new writer process closes its copies)."""


class _Background:
    """The caller's side of a writer process: forked from a :class:`LogWriter` whose file is open
    and its header written, it owns that writer from then on. Calls go to it as pickled batches
    of operations (length-prefixed); it answers once, at the end (or at its first error), on a
    second pipe."""

    def __init__(self, writer: LogWriter) -> None:
        self.path = writer.path
        self._ops: list[tuple[Any, ...]] = []
        self._first_ns = -1
        self._sends = 0
        self._status = b""
        self._error: BaseException | None = None
        self._raised = False
        """The caller has seen ``_error`` (close then finishes the file without raising it)."""
        rfd, wfd = os.pipe()
        srfd, swfd = os.pipe()
        with contextlib.suppress(OSError, AttributeError):
            import fcntl

            fcntl.fcntl(wfd, fcntl.F_SETPIPE_SZ, _PIPE_BYTES)  # type: ignore[attr-defined]
        for stream in (sys.stdout, sys.stderr):  # nothing buffered is written twice
            with contextlib.suppress(Exception):
                stream.flush()
        pid = os.fork()
        if pid == 0:  # the writer process: never returns
            code = 1
            try:
                signal.signal(signal.SIGINT, signal.SIG_IGN)  # the caller handles Ctrl-C
                for fd in (wfd, srfd, *_PIPES):
                    os.close(fd)
                writer._bg = None
                code = _serve(writer, rfd, swfd)
            finally:
                os._exit(code)
        os.close(rfd)
        os.close(swfd)
        writer._file.close()  # the writer process's now (nothing is buffered: start() flushed)
        self.pid = pid
        self._fd = wfd
        self._sfd = srfd
        os.set_blocking(srfd, False)
        _PIPES.add(wfd)
        self._finalizer = weakref.finalize(self, _abandon, pid, wfd, srfd)

    def put(self, op: tuple[Any, ...], now: bool = False) -> None:
        """Queue ``op``; send the queue when it is full, spans ``_BATCH_NS`` or ``now``."""
        ops = self._ops
        ops.append(op)
        if not now and len(ops) < _BATCH_OPS:
            t = op[2]
            if self._first_ns < 0:
                self._first_ns = t
                return
            if t - self._first_ns < _BATCH_NS:
                return
        self.send()

    def send(self) -> None:
        if self._error is not None:
            self._raise()
        try:
            self._send()
        except OSError:  # the writer process is gone: its error, if it said one
            self._poll(block=True)
            raise self._failed() from None
        self._sends += 1
        if self._sends % 16 == 0:
            self._poll(block=False)

    def _send(self) -> None:
        if not self._ops:
            return
        data = pickle.dumps(self._ops, protocol=pickle.HIGHEST_PROTOCOL)
        self._ops = []
        self._first_ns = -1
        _write_all(self._fd, _LEN.pack(len(data)) + data)

    def finish(self) -> int:
        """Send the rest and close; wait until the file is finished. The chunks written."""
        self._ops.append(("c",))
        with contextlib.suppress(OSError):
            self._send()
        self._finalizer.detach()
        _PIPES.discard(self._fd)
        with contextlib.suppress(OSError):
            os.close(self._fd)  # so a writer process that missed the close sees the end
        self._poll(block=True)
        with contextlib.suppress(OSError):
            os.close(self._sfd)
        _, status = os.waitpid(self.pid, 0)
        report = _unpack_status(self._status)
        if self._error is not None and not self._raised:
            raise self._error  # not seen by the caller yet
        if report is None:
            raise self._failed(status)
        return int(report[1])

    def _poll(self, block: bool) -> None:
        """Read what the writer process said (to its end with ``block``)."""
        if block:
            os.set_blocking(self._sfd, True)
        while True:
            try:
                chunk = os.read(self._sfd, 65536)
            except BlockingIOError:
                break
            except OSError:
                break
            if not chunk:
                break
            self._status += chunk
        for report in _iter_status(self._status):
            if report[0] == "error" and self._error is None:
                self._error = report[1]
        if self._error is not None and not block:
            self._raise()

    def _raise(self) -> None:
        assert self._error is not None
        self._raised = True
        raise self._error

    def _failed(self, status: int | None = None) -> BaseException:
        if self._error is not None:
            return self._error
        how = ""
        if status is not None and os.WIFSIGNALED(status):
            how = f" (killed by signal {os.WTERMSIG(status)})"
        elif status is not None and os.WIFEXITED(status):
            how = f" (exit status {os.WEXITSTATUS(status)})"
        return LogError(f"{self.path}: the writer process ended before the log was finished{how}")


def _write_all(fd: int, data: bytes) -> None:
    """All of ``data``; SIGINT waits until it is written (a KeyboardInterrupt between two partial
    writes would leave half a batch in the pipe, and the file could not be finished)."""
    masked = hasattr(signal, "pthread_sigmask")
    if masked:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        view = memoryview(data)
        while view:
            n = os.write(fd, view)
            view = view[n:]
    finally:
        if masked:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _iter_status(buf: bytes) -> Iterator[tuple[Any, ...]]:
    o = 0
    while o + _LEN.size <= len(buf):
        (n,) = _LEN.unpack_from(buf, o)
        if o + _LEN.size + n > len(buf):
            return
        yield pickle.loads(buf[o + _LEN.size : o + _LEN.size + n])
        o += _LEN.size + n


def _unpack_status(buf: bytes) -> tuple[Any, ...] | None:
    last = None
    for report in _iter_status(buf):
        if report[0] == "done":
            last = report
    return last


def _abandon(pid: int, wfd: int, srfd: int) -> None:
    """A background writer dropped without :meth:`LogWriter.close`: its writer process sees the
    pipe end and stops, leaving the file unfinished (as a killed caller would)."""
    _PIPES.discard(wfd)
    for fd in (wfd, srfd):
        with contextlib.suppress(OSError):
            os.close(fd)
    with contextlib.suppress(OSError):
        os.waitpid(pid, os.WNOHANG)


def _serve(writer: LogWriter, rfd: int, sfd: int) -> int:
    """The writer process's loop: apply the caller's operations to ``writer`` in order until it
    closes (finish the file, report) or goes away (leave the file as it is). After an error
    the operations are skipped, but a close still finishes the file."""

    def report(*what: Any) -> None:
        data = pickle.dumps(what, protocol=pickle.HIGHEST_PROTOCOL)
        with contextlib.suppress(OSError):
            _write_all(sfd, _LEN.pack(len(data)) + data)

    failed = False
    inbox = _Inbox(rfd)
    while True:
        payload = inbox.get()
        if payload is None:
            return 0  # the caller is gone: the file stays as it is
        for op in pickle.loads(payload):
            kind = op[0]
            if kind == "c":
                try:
                    writer.close()
                except BaseException as exc:
                    if not failed:
                        report("error", _portable(writer, exc))
                    return 1
                report("done", writer.chunks_written, writer.messages_written)
                return 0
            if failed:
                continue
            try:
                _apply(writer, op)
            except BaseException as exc:
                failed = True
                report("error", _portable(writer, exc))


class _Inbox:
    """The writer process's end of the pipe: a thread takes the caller's batches as they come
    (up to ``_INBOX_BYTES`` ahead of the writing), so the caller is not held up by a writer
    process that waits for a core. It looks every ``_INBOX_POLL_S`` rather than sleeping in a
    read: a reader asleep on a pipe is woken by each write as a "sync" wake-up, which puts it on
    the writer's core, where it takes the caller's time (the scheduler's guess for a writer
    about to wait, which the caller is not)."""

    def __init__(self, fd: int) -> None:
        self._fd = fd
        os.set_blocking(fd, False)
        self._items: deque[bytes | None] = deque()
        self._bytes = 0
        self._cond = threading.Condition()
        threading.Thread(target=self._read, name="youbot-logs-inbox", daemon=True).start()

    def _read(self) -> None:
        buf = bytearray()
        try:
            while True:
                try:
                    chunk = os.read(self._fd, 1 << 20)
                except BlockingIOError:
                    time.sleep(_INBOX_POLL_S)
                    continue
                if not chunk:
                    break  # the caller is gone (a cut last batch is dropped)
                buf += chunk
                ready: list[bytes] = []
                o = 0
                while len(buf) - o >= _LEN.size:
                    (n,) = _LEN.unpack_from(buf, o)
                    if len(buf) - o - _LEN.size < n:
                        break
                    ready.append(bytes(buf[o + _LEN.size : o + _LEN.size + n]))
                    o += _LEN.size + n
                del buf[:o]
                if ready:
                    with self._cond:
                        while self._bytes > _INBOX_BYTES:
                            self._cond.wait()
                        self._items.extend(ready)
                        self._bytes += sum(len(r) for r in ready)
                        self._cond.notify_all()
        finally:
            with self._cond:
                self._items.append(None)
                self._cond.notify_all()

    def get(self) -> bytes | None:
        """The next batch; None once the caller is gone."""
        with self._cond:
            while not self._items:
                self._cond.wait()
            payload = self._items.popleft()
            if payload is not None:
                self._bytes -= len(payload)
            self._cond.notify_all()
            return payload


def _apply(writer: LogWriter, op: tuple[Any, ...]) -> None:
    kind = op[0]
    if kind == "d":
        writer._make(op[1], op[2], op[3], op[4])
    elif kind == "w":
        writer.write(op[1], op[2], pickle.loads(op[3]))
    elif kind == "e":
        topic, schema_name, definition, data, log_time, publish, sequence = op[1:]
        writer._write(topic, schema_name, lambda: definition, data, log_time, publish, sequence)
    elif kind == "m":
        writer.add_metadata(op[1], op[2])
    elif kind == "a":
        writer.add_attachment(op[1], op[2], op[3], op[4], op[5])
    elif kind == "f":
        writer.flush()


def _portable(writer: LogWriter, exc: BaseException) -> BaseException:
    """``exc`` as the caller can raise it: the project's own errors as they are, anything else
    as a :class:`LogError` naming the file."""
    if isinstance(exc, YoubotLogsError):
        try:
            pickle.loads(pickle.dumps(exc))
        except Exception:
            return LogError(str(exc))
        return exc
    if isinstance(exc, OSError):
        return LogError(f"{writer.path}: cannot write ({fault_cause(exc)})")
    return LogError(f"{writer.path}: cannot write ({type(exc).__name__}: {exc})")


__all__ = ["LIBRARY", "PROFILE", "LogWriter", "close_chunk"]
