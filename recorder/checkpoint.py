"""The closed loop's state as data: what a checkpoint holds and how it is read back.

A checkpoint (``youbot_logs/msg/SessionCheckpoint`` on ``/youbot_logs/checkpoint``) is the whole
state of a recording at the start of one control step: the simulated base, the generators, the
behaviour (targets, set-aside list and timers, hysteresis, the path and its follower, the guard's
memory), the safety layer's recent scans and the loop's counters. A log is untrusted input, so
a checkpoint is data and nothing else: JSON (``state``) plus raw little-endian array buffers
(``data``), both covered by a CRC-32. Reading one builds only the plain values below and
instances of the classes of :data:`CLASSES` (their attributes set, no code of theirs run).

Schema version 1. ``state`` is a JSON object::

    {"version": 1, "step": k, "t_ns": ...,
     "world": {"pose": [x, y, yaw], "twist": [f, l, w], "steps": n},
     "rng": {"gps": <bit_generator.state>, "noise": <bit_generator.state>},
     "map": {"t_ns": t, "scans": n, "crc32": c, "last_box": [y0, y1, x0, x1],
             "spec": [origin_x, origin_y, size_m, cells_per_m]},
     "recent": [[world pose, stack pose, noise state or null], ...],   # the safety scans
     "loop": {"prev_xy": [x, y] | null, "last_map_ns": t, "tally": {...}},
     "behaviour": <value>}

The map is not repeated: a checkpoint is written only at a step whose previous step logged
``/map/state`` (periodic or at a plan), and ``map`` names that message (its log time, scans and
the CRC-32 of its levels). A ``<value>`` is JSON ``null``, a boolean, an integer, a string, a
finite float (``repr``: exact), a list, or an object of exactly one of these keys:

* ``{"f": "inf" | "-inf" | "nan"}``: a non-finite float;
* ``{"T": [...]}``: a tuple; ``{"Q": [...], "maxlen": n | null}``: a deque;
* ``{"D": [[key, value], ...]}``: a dict;
* ``{"n": dtype, "v": value}``: a numpy scalar;
* ``{"A": [offset, nbytes], "dtype": "<f8", "shape": [...]}``: an array whose bytes lie in
  ``data`` (``"|b1"`` arrays are bit-packed, ``numpy.packbits`` order);
* ``{"C": section}``: the configuration's section (``""``: the whole configuration), taken from
  the configuration the loop resumes with, not stored;
* ``{"S": [origin_x, origin_y, size_m, cells_per_m]}``: a :class:`~youbot_logs.frames.GridSpec`;
* ``{"N": "nav"}``: the behaviour's :class:`~youbot_logs.stack.NavigationGrid`, rebuilt from the
  map (it always equals ``navigation_free`` of it);
* ``{"O": class, "d": {attribute: value}}``: an instance of a class of :data:`CLASSES`.
"""

from __future__ import annotations

import json
import math
import zlib
from collections import deque
from dataclasses import fields, is_dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from youbot_logs import stack
from youbot_logs.config import Config
from youbot_logs.control.follower import WaypointFollower
from youbot_logs.control.holonomic import PathTracker
from youbot_logs.errors import LogError
from youbot_logs.frames import GridSpec
from youbot_logs.log import messages as msg
from youbot_logs.recorder import frontier
from youbot_logs.recorder.behaviour import SeedBehaviour

VERSION = 1
"""The state schema's version (``SessionCheckpoint.version``)."""

CLASSES: dict[str, type] = {
    "SeedBehaviour": SeedBehaviour,
    "FrontierBehaviour": frontier.FrontierBehaviour,
    "_Goal": frontier._Goal,
    "_Aside": frontier._Aside,
    "_SeedDrive": frontier._SeedDrive,
    "_HoloDrive": frontier._HoloDrive,
    "WaypointFollower": WaypointFollower,
    "PathTracker": PathTracker,
}
"""The only classes a checkpoint may instantiate."""
_NAMES = {cls: name for name, cls in CLASSES.items()}
_DTYPES = frozenset({"<f8", "<i8", "<i4", "<i2", "|u1", "|i1", "|b1", "<u4", "<u8"})


class CheckpointError(LogError):
    """A checkpoint that cannot be read back (damaged, foreign or of another version)."""


class _Out:
    """Array buffers gathered while encoding."""

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.size = 0

    def add(self, b: bytes) -> list[int]:
        ref = [self.size, len(b)]
        self.parts.append(b)
        self.size += len(b)
        return ref


def _section_names(cfg: Config) -> dict[int, str]:
    out = {id(cfg): ""}
    for f in fields(cfg):
        out[id(getattr(cfg, f.name))] = f.name
    return out


def _enc(v: Any, out: _Out, cfg: dict[int, str]) -> Any:
    if v is None or isinstance(v, (bool, str)):
        return v
    if isinstance(v, np.generic):
        return {"n": v.dtype.str, "v": _enc(v.item(), out, cfg)}
    if isinstance(v, int):
        return int(v)
    if isinstance(v, float):
        if math.isfinite(v):
            return v
        return {"f": "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")}
    if isinstance(v, tuple):
        return {"T": [_enc(x, out, cfg) for x in v]}
    if isinstance(v, list):
        return [_enc(x, out, cfg) for x in v]
    if isinstance(v, deque):
        return {"Q": [_enc(x, out, cfg) for x in v], "maxlen": v.maxlen}
    if isinstance(v, dict):
        return {"D": [[_enc(k, out, cfg), _enc(x, out, cfg)] for k, x in v.items()]}
    if isinstance(v, np.ndarray):
        a = np.ascontiguousarray(v)
        dt = a.dtype.newbyteorder("<") if a.dtype.byteorder == ">" else a.dtype
        if dt.str not in _DTYPES:
            raise CheckpointError(f"checkpoint: arrays of dtype {a.dtype} are not supported")
        raw = np.packbits(a.reshape(-1)).tobytes() if dt.str == "|b1" else a.astype(dt).tobytes()
        return {"A": out.add(raw), "dtype": dt.str, "shape": list(a.shape)}
    if id(v) in cfg:
        return {"C": cfg[id(v)]}
    if isinstance(v, GridSpec):
        return {"S": [v.origin_pos[0], v.origin_pos[1], v.size_m, v.cells_per_m]}
    if isinstance(v, stack.NavigationGrid):
        return {"N": "nav"}
    name = _NAMES.get(type(v))
    if name is None:
        raise CheckpointError(f"checkpoint: cannot store a {type(v).__name__}")
    attrs = (
        {f.name: getattr(v, f.name) for f in fields(v)}
        if is_dataclass(v) and not hasattr(v, "__dict__")
        else vars(v)
    )
    return {"O": name, "d": {k: _enc(x, out, cfg) for k, x in attrs.items()}}


def encode(state: dict[str, Any], cfg: Config) -> tuple[str, bytes]:
    """``state`` (plain values, arrays, configuration sections and :data:`CLASSES` instances)
    as ``(JSON text, array buffers)``."""
    out = _Out()
    tree = {k: _enc(v, out, _section_names(cfg)) for k, v in state.items()}
    return json.dumps(tree, separators=(",", ":"), allow_nan=False), b"".join(out.parts)


class _Reader:
    def __init__(self, data: bytes, cfg: Config, grid: Any) -> None:
        self.data = data
        self.cfg = cfg
        self.grid = grid

    def array(self, v: dict[str, Any]) -> NDArray[Any]:
        off, n = (int(x) for x in v["A"])
        shape = tuple(int(s) for s in v["shape"])
        dt = str(v["dtype"])
        if dt not in _DTYPES or off < 0 or n < 0 or off + n > len(self.data):
            raise CheckpointError("an array lies outside the checkpoint's data")
        raw = self.data[off : off + n]
        count = math.prod(shape)
        if dt == "|b1":
            bits = np.unpackbits(np.frombuffer(raw, dtype=np.uint8), count=count)
            return bits.astype(np.bool_).reshape(shape)
        arr = np.frombuffer(raw, dtype=np.dtype(dt))
        if arr.size != count:
            raise CheckpointError("an array's size does not match its shape")
        return arr.reshape(shape).astype(np.dtype(dt).newbyteorder("="), copy=True)

    def value(self, v: Any) -> Any:
        if v is None or isinstance(v, (bool, str, int, float)):
            return v
        if isinstance(v, list):
            return [self.value(x) for x in v]
        if not isinstance(v, dict) or len(v) not in (1, 2, 3):
            raise CheckpointError("an unknown value in the checkpoint")
        if "f" in v:
            return {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}[v["f"]]
        if "T" in v:
            return tuple(self.value(x) for x in v["T"])
        if "Q" in v:
            m = v.get("maxlen")
            return deque((self.value(x) for x in v["Q"]), maxlen=None if m is None else int(m))
        if "D" in v:
            return {self.value(k): self.value(x) for k, x in v["D"]}
        if "n" in v:
            return np.dtype(str(v["n"])).type(self.value(v["v"]))
        if "A" in v:
            return self.array(v)
        if "C" in v:
            name = str(v["C"])
            if name == "":
                return self.cfg
            if name not in {f.name for f in fields(self.cfg)}:
                raise CheckpointError(f"an unknown configuration section {name!r}")
            return getattr(self.cfg, name)
        if "S" in v:
            ox, oy, size, cpm = v["S"]
            return GridSpec((float(ox), float(oy)), float(size), int(cpm))
        if "N" in v:
            return stack.NavigationGrid(self.grid, self.cfg)
        if "O" in v:
            cls = CLASSES.get(str(v["O"]))
            if cls is None or not isinstance(v.get("d"), dict):
                raise CheckpointError(f"the checkpoint names a class {v['O']!r} it may not")
            obj: Any = object.__new__(cls)
            for k, x in v["d"].items():
                object.__setattr__(obj, str(k), self.value(x))
            return obj
        raise CheckpointError("an unknown value in the checkpoint")


def decode(state: str | dict[str, Any], data: bytes, cfg: Config, grid: Any) -> dict[str, Any]:
    """The values :func:`encode` stored (``state``: its JSON text, or that text parsed);
    configuration sections are ``cfg``'s, navigation grids rebuilt from ``grid``.
    CheckpointError for anything else."""
    try:
        tree = json.loads(state) if isinstance(state, str) else state
        if not isinstance(tree, dict):
            raise CheckpointError("the checkpoint's state is not a JSON object")
        rd = _Reader(data, cfg, grid)
        return {k: rd.value(v) for k, v in tree.items()}
    except CheckpointError:
        raise
    except (ValueError, TypeError, KeyError, IndexError, OverflowError, RecursionError) as exc:
        raise CheckpointError(f"the checkpoint cannot be read ({type(exc).__name__})") from None


def crc(state: str, data: bytes) -> int:
    """The CRC-32 a checkpoint carries."""
    return zlib.crc32(data, zlib.crc32(state.encode("utf-8"))) & 0xFFFFFFFF


def message(t_ns: int, step: int, state: str, data: bytes) -> msg.SessionCheckpoint:
    """The checkpoint record of ``state`` and ``data`` at step ``step``."""
    return msg.SessionCheckpoint(
        header=msg.Header.at(t_ns, "world"),
        version=VERSION,
        step=step,
        crc32=crc(state, data),
        state=state,
        data=np.frombuffer(data, dtype=np.uint8),
    )


def peek(record: msg.SessionCheckpoint) -> dict[str, Any]:
    """The JSON object of a checkpoint whose version and CRC are checked (the values are
    decoded by :func:`decode`)."""
    if record.version != VERSION:
        raise CheckpointError(
            f"checkpoint schema version {record.version}, this version reads {VERSION}"
        )
    data = bytes(record.data)
    if crc(record.state, data) != record.crc32:
        raise CheckpointError("the checkpoint's CRC does not match (damaged)")
    try:
        tree = json.loads(record.state)
    except ValueError:
        raise CheckpointError("the checkpoint's state is not JSON") from None
    if not isinstance(tree, dict):
        raise CheckpointError("the checkpoint's state is not a JSON object")
    return tree


__all__ = ["CLASSES", "VERSION", "CheckpointError", "crc", "decode", "encode", "message", "peek"]
