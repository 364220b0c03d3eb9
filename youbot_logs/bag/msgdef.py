"""Decode CDR messages of any type from the ``ros2msg`` definition a bag carries in its schema.

A bag written by another tool may hold types the project's numpy codec
(:mod:`youbot_logs.log.cdr`) does not know (``nav_msgs/msg/Odometry``, ...). Its MCAP schema
records carry their full concatenated definition (the type's ``.msg`` text, then for each
dependency a line of 80 ``=``, ``MSG: pkg/Type`` and its text), so the wire layout is known from
the file itself, whatever the distro (Humble, Jazzy) that wrote it.

Wire format (XCDR1, as the ROS 2 middlewares write it): a 4-byte encapsulation header (byte 1:
1 little endian, 0 big endian), then the fields in order, each primitive aligned to its size
relative to the end of the header; strings are a ``uint32`` length counting the terminating NUL,
then the bytes; unbounded and bounded sequences a ``uint32`` count, then the elements; fixed
arrays just the elements. A message without fields is one ``uint8``.

Decoded messages are plain ``dict``\\ s (field name -> value), nested for sub-messages; arrays of
numbers are read-only numpy arrays, arrays of strings or messages are lists.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from youbot_logs.errors import CdrError

SEPARATOR = "=" * 80

_PRIMITIVES: Mapping[str, str] = {
    "bool": "?",
    "byte": "B",
    "char": "B",
    "int8": "b",
    "uint8": "B",
    "int16": "h",
    "uint16": "H",
    "int32": "i",
    "uint32": "I",
    "int64": "q",
    "uint64": "Q",
    "float32": "f",
    "float64": "d",
}
_STRINGS = frozenset({"string", "wstring"})
_BUILTINS: Mapping[str, tuple[tuple[str, str], ...]] = {
    "builtin_interfaces/Time": (("int32", "sec"), ("uint32", "nanosec")),
    "builtin_interfaces/Duration": (("int32", "sec"), ("uint32", "nanosec")),
}
_CONSTANT = re.compile(r"^\S+\s+[A-Za-z]\w*\s*=")
_FIELD = re.compile(r"^([A-Za-z][\w/]*)(?:<=\d+)?(\[(?:<=)?(\d*)\])?\s+([A-Za-z]\w*)(\s.*)?$")


@dataclass(frozen=True)
class Field:
    """One field of a message: its base type, name and array kind."""

    type_name: str
    """A primitive (``float64``), ``string`` / ``wstring``, or a full ``pkg/Type``."""
    name: str
    array: str
    """``""`` (a single value), ``"fixed"`` (``length`` elements) or ``"sequence"``."""
    length: int = 0


@dataclass(frozen=True)
class MessageDefinitions:
    """Every type of one concatenated definition, keyed ``pkg/Type``; ``root`` is the first."""

    root: str
    types: Mapping[str, tuple[Field, ...]]


def short_type(name: str) -> str:
    """``pkg/msg/Type`` -> ``pkg/Type``."""
    parts = name.split("/")
    if len(parts) == 3:
        return f"{parts[0]}/{parts[2]}"
    return name


def parse(type_name: str, text: str) -> MessageDefinitions:
    """The types of the concatenated ``ros2msg`` definition ``text`` of ``type_name``.

    Raises :class:`CdrError` on a line that is neither a field, a constant nor a comment.
    """
    root = short_type(type_name)
    blocks: list[tuple[str, list[str]]] = [(root, [])]
    for line in text.splitlines():
        if line.strip() == SEPARATOR:
            blocks.append(("", []))
            continue
        if line.startswith("MSG: ") and not blocks[-1][0]:
            blocks[-1] = (short_type(line[5:].strip()), blocks[-1][1])
            continue
        blocks[-1][1].append(line)
    types: dict[str, tuple[Field, ...]] = {}
    for name, lines in blocks:
        if not name:
            raise CdrError(f"definition of {type_name}: a block without a 'MSG: pkg/Type' line")
        types[name] = _fields(name, lines, type_name)
    return MessageDefinitions(root, types)


def _fields(name: str, lines: list[str], where: str) -> tuple[Field, ...]:
    pkg = name.split("/")[0]
    out: list[Field] = []
    for raw in lines:
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if _CONSTANT.match(line):
            continue
        m = _FIELD.match(line)
        if m is None:
            raise CdrError(f"definition of {where}: cannot parse {raw.strip()!r} in {name}")
        base, brackets, size, fname, _default = m.groups()
        if base in _PRIMITIVES or base in _STRINGS:
            full = base
        elif base == "Header":
            full = "std_msgs/Header"
        elif "/" in base:
            full = short_type(base)
        else:
            full = f"{pkg}/{base}"
        if brackets is None:
            out.append(Field(full, fname, ""))
        elif size and "<=" not in brackets:
            out.append(Field(full, fname, "fixed", int(size)))
        else:
            out.append(Field(full, fname, "sequence"))
    return tuple(out)


class _Cursor:
    __slots__ = ("data", "end", "pos", "prefix")

    def __init__(self, data: bytes) -> None:
        if len(data) < 4:
            raise CdrError(f"CDR message of {len(data)} bytes has no encapsulation header")
        if data[1] not in (0, 1):
            raise CdrError(f"unsupported CDR encapsulation {data[:4]!r}")
        self.data = data
        self.prefix = "<" if data[1] == 1 else ">"
        self.pos = 4
        self.end = len(data)

    def align(self, n: int) -> None:
        self.pos += -(self.pos - 4) % n

    def take(self, n: int) -> int:
        start = self.pos
        if n < 0 or start + n > self.end:
            raise CdrError(f"CDR message ends at byte {self.end}, needs {start + n}")
        self.pos = start + n
        return start

    def scalar(self, code: str) -> Any:
        size = struct.calcsize(code)
        self.align(size)
        return struct.unpack_from(self.prefix + code, self.data, self.take(size))[0]

    def string(self) -> str:
        n = int(self.scalar("I"))
        start = self.take(n)
        raw = self.data[start : start + max(n - 1, 0)]
        return raw.decode("utf-8", errors="replace")

    def array(self, code: str, count: int) -> Any:
        size = struct.calcsize(code)
        if count:
            self.align(size)
        start = self.take(size * count)
        dtype = np.dtype(self.prefix + code) if code != "?" else np.dtype(np.bool_)
        arr = np.frombuffer(self.data, dtype=dtype, count=count, offset=start)
        return arr


class Decoder:
    """Decodes the CDR bytes of one type, laid out as its ``ros2msg`` definition says."""

    def __init__(self, type_name: str, definition: str) -> None:
        self.type_name = type_name
        self.definitions = parse(type_name, definition)

    def __call__(self, data: bytes) -> dict[str, Any]:
        cur = _Cursor(bytes(data))
        try:
            return self._message(cur, self.definitions.root)
        except (struct.error, ValueError) as exc:
            raise CdrError(f"cannot decode {self.type_name}: {exc}") from None

    def _fields_of(self, name: str) -> tuple[Field, ...]:
        fields = self.definitions.types.get(name)
        if fields is not None:
            return fields
        builtin = _BUILTINS.get(name)
        if builtin is not None:
            return tuple(Field(t, n, "") for t, n in builtin)
        raise CdrError(f"definition of {self.type_name} does not define {name}")

    def _message(self, cur: _Cursor, name: str) -> dict[str, Any]:
        fields = self._fields_of(name)
        if not fields:
            cur.scalar("B")
            return {}
        out: dict[str, Any] = {}
        for f in fields:
            if f.array:
                count = f.length if f.array == "fixed" else int(cur.scalar("I"))
                code = _PRIMITIVES.get(f.type_name)
                if code is not None:
                    out[f.name] = cur.array(code, count)
                elif f.type_name in _STRINGS:
                    out[f.name] = [cur.string() for _ in range(count)]
                else:
                    if count > cur.end:
                        raise CdrError(f"{f.name}: {count} elements cannot fit the message")
                    out[f.name] = [self._message(cur, f.type_name) for _ in range(count)]
            else:
                code = _PRIMITIVES.get(f.type_name)
                if code is not None:
                    out[f.name] = cur.scalar(code)
                elif f.type_name in _STRINGS:
                    out[f.name] = cur.string()
                else:
                    out[f.name] = self._message(cur, f.type_name)
        return out


def flatten(message: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"pose.pose.position.x": 1.0, ...}``: the scalar fields of a decoded message (arrays of
    up to 9 numbers as ``name.0`` ... ``name.8``, longer arrays and lists of messages skipped)."""
    out: dict[str, Any] = {}
    for key, value in message.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        elif isinstance(value, np.ndarray):
            if value.size <= 9:
                for i, v in enumerate(value.tolist()):
                    out[f"{name}.{i}"] = v
        elif isinstance(value, list):
            continue
        else:
            out[name] = value
    return out


__all__ = ["Decoder", "Field", "MessageDefinitions", "flatten", "parse", "short_type"]
