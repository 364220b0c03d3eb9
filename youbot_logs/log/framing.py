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
runs past the end of the file, a Footer that is not the last record, or none at all.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from youbot_logs.log import _mcap as m

_FOOTER = 0x02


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
            if opcode == _FOOTER:
                if nxt != end:
                    return _fault(
                        pos, prev, f"a Footer record {end - nxt} bytes before the end of the file"
                    )
                return None
            prev = (pos, opcode, length)
            pos = nxt


def _what(opcode: int) -> str:
    name = m.opname(opcode)
    return f"a record ({name})" if name.startswith("opcode") else f"a {name} record"


def _fault(pos: int, prev: tuple[int, int, int] | None, problem: str) -> FramingFault:
    if prev is None:
        return FramingFault(pos, None, None, None, problem)
    return FramingFault(pos, prev[0], prev[1], prev[2], problem)


__all__ = ["FramingFault", "check_framing"]
