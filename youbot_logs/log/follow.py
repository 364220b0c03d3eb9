"""Follow a log that a recorder is still writing (``view --follow``).

:class:`Follower` reads the file from its start, record by record, as a stream reader would,
and when it reaches what the writer has not written yet it waits while the writer holds the
file (:func:`youbot_logs.log.live.being_written`), then goes on with the records that landed.
The recorder closes a chunk every ``log.chunk_max_s`` of sim time and flushes it whole, so each
new chunk is read once it is complete; a record cut at the end of the file is the one the
writer is in the middle of, read when it is whole.

It ends at the end of the data section (the file is finished), or when nothing holds the file
any more and no more bytes come: the recorder stopped without finishing it (killed), and
:attr:`Follower.unfinished` says so.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import IO, Final

from youbot_logs.errors import LogError
from youbot_logs.log import _mcap as m
from youbot_logs.log import cdr, live
from youbot_logs.log.messages import Record

POLL_S: Final = 0.2
"""How long the follower sleeps when it has read everything there is (wall seconds)."""
MAX_RECORD: Final = 1 << 31
"""A record longer than this is corrupt (no chunk of a log comes near it)."""

_SCHEMA: Final = 0x03
_CHANNEL: Final = 0x04
_MESSAGE: Final = 0x05
_CHUNK: Final = 0x06
_DATA_END: Final = 0x0F
_FOOTER: Final = 0x02


class Follower:
    """The messages of a growing log, in file order, as they land (see the module docstring).

    ``idle()`` is called each time the follower has read everything there is and waits (a
    viewer sends what it buffered); ``poll_s`` is the wait.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        poll_s: float = POLL_S,
        idle: Callable[[], None] | None = None,
    ) -> None:
        self.path = Path(path)
        self.poll_s = poll_s
        self.idle = idle
        self.finished = False
        """The end of the data section was read: the writer finished the file."""
        self.unfinished = False
        """The writer let go of the file without finishing it (it was killed)."""
        self.chunks = 0
        self.last_chunk_ns: int | None = None
        """Where the last chunk read ends (log time, ns)."""
        self._schemas: dict[int, str] = {}
        self._channels: dict[int, tuple[str, int, str]] = {}

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, Record]]:
        """``(topic, log time ns, record)`` of every message on ``topics`` (None: all that
        youbot-logs decodes), until the file is finished or its writer gone."""
        wanted = None if topics is None else set(topics)
        try:
            f = open(self.path, "rb")  # noqa: SIM115 - closed below
        except OSError as exc:
            raise LogError(f"{self.path}: cannot read ({exc.strerror or exc})") from None
        with f:
            head = self._read(f, 0, 8)
            if head is None:
                return
            if head != m.MAGIC:
                raise LogError(f"{self.path}: not an MCAP file (bad magic {head!r})")
            pos = 8
            while True:
                rec = self._read(f, pos, 9)
                if rec is None:
                    return
                opcode, length = m.HEAD.unpack(rec)
                if length > MAX_RECORD:
                    raise LogError(
                        f"{self.path}: record at byte {pos} claims {length} bytes (corrupt)"
                    )
                body = self._read(f, pos + 9, length)
                if body is None:
                    return
                pos += 9 + length
                if opcode in (_DATA_END, _FOOTER):
                    self.finished = True
                    return
                try:
                    yield from self._record(opcode, body, wanted)
                except m.Corrupt as exc:
                    raise LogError(f"{self.path}: damaged record at byte {pos} ({exc})") from None

    def _read(self, f: IO[bytes], pos: int, n: int) -> bytes | None:
        """``n`` bytes at ``pos``, waiting for them while the file is being written; None when
        they never come (the writer let go of the file before writing them)."""
        while True:
            f.seek(pos)
            data: bytes = f.read(n)
            if len(data) == n:
                return data
            if not live.being_written(self.path):
                f.seek(pos)  # the last bytes may have landed just before the writer let go
                data = f.read(n)
                if len(data) == n:
                    return data
                self.unfinished = True
                return None
            if self.idle is not None:
                self.idle()
            time.sleep(self.poll_s)

    def _record(
        self, opcode: int, body: bytes, wanted: set[str] | None
    ) -> Iterator[tuple[str, int, Record]]:
        if opcode == _SCHEMA:
            s = m.parse_schema(body)
            self._schemas[s.id] = s.name
        elif opcode == _CHANNEL:
            c = m.parse_channel(body)
            self._channels[c.id] = (c.topic, c.schema_id, c.message_encoding)
        elif opcode == _MESSAGE:
            yield from self._message(body, 0, len(body), wanted)
        elif opcode == _CHUNK:
            head = m.parse_chunk_head(body)
            data = m.decompress(head, body)
            self.chunks += 1
            self.last_chunk_ns = head.end_ns
            for _, op, b, e in m.chunk_items(data):
                if op in (_SCHEMA, _CHANNEL):
                    yield from self._record(op, data[b:e], wanted)
                elif op == _MESSAGE:
                    yield from self._message(data, b, e, wanted)

    def _message(
        self, data: bytes, b: int, e: int, wanted: set[str] | None
    ) -> Iterator[tuple[str, int, Record]]:
        cid, _, t, _ = m.message_head(data, b)
        ch = self._channels.get(cid)
        if ch is None:
            return
        topic, sid, encoding = ch
        if wanted is not None and topic not in wanted:
            return
        name = self._schemas.get(sid)
        if name is None or encoding != "cdr" or not cdr.supports(name):
            return
        try:
            rec = cdr.decode(name, data[b + 22 : e])
        except (cdr.CdrError, ValueError) as exc:
            raise LogError(f"{self.path}: {topic} message at {t / 1e9:.3f} s: {exc}") from None
        yield topic, t, rec


__all__ = ["MAX_RECORD", "POLL_S", "Follower"]
