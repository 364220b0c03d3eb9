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
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from types import TracebackType
from typing import IO, NamedTuple

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.records import Channel as McapChannel
from mcap.records import Schema as McapSchema
from mcap.writer import LIBRARY_IDENTIFIER as MCAP_LIBRARY
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

import youbot_logs
from youbot_logs.config import LogConfig
from youbot_logs.errors import ConfigError, LogError
from youbot_logs.log import cdr
from youbot_logs.log.messages import Record
from youbot_logs.log.topics import QOS_VOLATILE, topic_spec

PROFILE = "ros2"
LIBRARY = f"youbot-logs/{youbot_logs.__version__} {MCAP_LIBRARY}"
_NEVER = 2**62  # chunk_size handed to mcap: its own size trigger never fires
_MESSAGE_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, two times
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}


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
            with contextlib.suppress(OSError):
                self._file.close()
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

    @classmethod
    def from_config(cls, path: str | os.PathLike[str], cfg: LogConfig) -> LogWriter:
        """A writer with the chunk policy of ``cfg``."""
        return cls(path, chunk_size=cfg.chunk_size, chunk_max_s=cfg.chunk_max_s)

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

        def channel() -> _ChannelDef:
            return _ChannelDef(
                spec.type_name,
                "ros2msg",
                spec.schema.encode(),
                "cdr",
                {"offered_qos_profiles": spec.qos},
            )

        data = cdr.encode(record)
        self._write(topic, spec.type_name, channel, data, log_time_ns, log_time_ns, None)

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
        if isinstance(log_time, np.integer):
            log_time = int(log_time)
        if (
            isinstance(log_time, bool)
            or not isinstance(log_time, int)
            or not (0 <= log_time < 2**64)
        ):
            raise LogError(f"{topic}: log time {log_time!r} must be an integer ns in [0, 2^64)")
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
            raise LogError(f"{self.path}: cannot write ({exc.strerror or exc})") from None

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

    def flush(self) -> None:
        """Close the open chunk now and flush the file."""
        self._check_open()
        self._close_chunk()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """A metadata record; every key and value must be a ``str``."""
        self._check_open()
        bad = [k for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise LogError(f"metadata {name!r}: values must be str (not for {bad[:3]})")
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


__all__ = ["LIBRARY", "PROFILE", "LogWriter", "close_chunk"]
