"""The base of the message records (:mod:`youbot_logs.log.messages` gathers them): :class:`Record`,
the coercion helpers their ``__post_init__`` uses, trusted construction for the decoder
(:func:`unchecked`), and plain nested dicts (:func:`to_dict`).

Immutable records for the ROS 2 messages the log holds (ROS 2 Jazzy definitions).

Every record is a frozen dataclass whose field names are the ROS field names, so
:func:`to_dict` gives exactly the nested structure ``rclpy`` / ``mcap_ros2`` use. Bulk fields are
read-only numpy arrays (a record never changes after construction): ``LaserScan.ranges``,
``OccupancyGrid.data``, ``MapState.logodds``, ``Marker.points`` ``(N, 3)`` and friends. Scalars
are coerced on construction to what the wire can carry (``float32`` fields are rounded to float32,
integers are range-checked), so ``decode(encode(r)) == r`` holds exactly.

Equality compares arrays bit for bit (dtype, shape and bytes) and treats NaN scalars as equal.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import fields
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from youbot_logs.errors import InputError

_NAN_KEY = ("nan",)


class Record:
    """Base of every message record: value equality (arrays bit for bit) and hashing."""

    __slots__ = ()
    TYPE: ClassVar[str] = ""
    """Full ROS type name, e.g. ``sensor_msgs/msg/LaserScan``."""
    STRUCT_ARRAYS: ClassVar[Mapping[str, tuple[str, ...]]] = {}
    """Array fields that hold a sequence of structs: field name -> the struct's member names."""

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(
            _value_eq(getattr(self, f.name), getattr(other, f.name))
            for f in fields(self)  # type: ignore[arg-type]
        )

    def __hash__(self) -> int:
        keys = (_hash_key(getattr(self, f.name)) for f in fields(self))  # type: ignore[arg-type]
        return hash((type(self).__name__, *keys))


R = TypeVar("R", bound=Record)


def _value_eq(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray):
        return (
            isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if isinstance(a, float):
        return isinstance(b, float) and (a == b or (math.isnan(a) and math.isnan(b)))
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(map(_value_eq, a, b))
    return a == b


def _hash_key(v: object) -> object:
    if isinstance(v, np.ndarray):
        return (v.dtype.str, v.shape, v.tobytes())
    if isinstance(v, float) and math.isnan(v):
        return _NAN_KEY
    if isinstance(v, tuple):
        return tuple(_hash_key(x) for x in v)
    return v


# ---------------------------------------------------------------------------------------------
# coercion helpers (used in __post_init__ of the frozen records)


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


def _int(obj: object, name: str, lo: int, hi: int) -> None:
    v = getattr(obj, name)
    if isinstance(v, bool) or not isinstance(v, int | np.integer):
        raise InputError(f"{type(obj).__name__}.{name} must be an integer, got {v!r}")
    v = int(v)
    if not lo <= v <= hi:
        raise InputError(f"{type(obj).__name__}.{name} = {v} is outside [{lo}, {hi}]")
    _set(obj, name, v)


def _i32(obj: object, *names: str) -> None:
    for n in names:
        _int(obj, n, -(2**31), 2**31 - 1)


def _u32(obj: object, *names: str) -> None:
    for n in names:
        _int(obj, n, 0, 2**32 - 1)


def _u8(obj: object, *names: str) -> None:
    for n in names:
        _int(obj, n, 0, 255)


def _f64(obj: object, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        try:
            _set(obj, n, float(v))
        except (TypeError, ValueError):
            raise InputError(f"{type(obj).__name__}.{n} must be a number, got {v!r}") from None


_F32 = struct.Struct("<f")


def _to_f32(v: float) -> float:
    try:
        out: float = _F32.unpack(_F32.pack(v))[0]
    except OverflowError:  # beyond float32: rounds to +-inf as a float32 cast does
        return math.copysign(math.inf, v)
    return out


def _f32(obj: object, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        try:
            _set(obj, n, _to_f32(float(v)))
        except (TypeError, ValueError, struct.error):
            raise InputError(f"{type(obj).__name__}.{n} must be a number, got {v!r}") from None


def _bool(obj: object, *names: str) -> None:
    for n in names:
        _set(obj, n, bool(getattr(obj, n)))


def _str(obj: object, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not isinstance(v, str):
            raise InputError(f"{type(obj).__name__}.{n} must be a str, got {v!r}")


def _rec(obj: object, name: str, cls: type[Record]) -> None:
    v = getattr(obj, name)
    if not isinstance(v, cls):
        raise InputError(f"{type(obj).__name__}.{name} must be a {cls.__name__}, got {v!r}")


def _tuple(obj: object, name: str, cls: type[Record]) -> None:
    v = getattr(obj, name)
    items = tuple(v)
    for item in items:
        if not isinstance(item, cls):
            raise InputError(
                f"{type(obj).__name__}.{name} must hold {cls.__name__} records, got {item!r}"
            )
    _set(obj, name, items)


def readonly_array(value: ArrayLike, dtype: type[np.generic], tail: tuple[int, ...] = ()) -> Any:
    """``value`` as a C-contiguous read-only array of ``dtype`` and shape ``(N, *tail)``.

    An array that already is read-only, C-contiguous and of the right dtype is kept as is (the
    decoder hands over zero-copy views of the message bytes); anything else is copied, so a
    caller's array is never frozen or aliased.
    """
    if (
        isinstance(value, np.ndarray)
        and value.dtype == dtype
        and not value.flags.writeable
        and value.flags.c_contiguous
    ):
        arr = value
    else:
        arr = np.array(value, dtype=dtype, copy=True, order="C")
        arr.flags.writeable = False
    if arr.size == 0 and arr.shape != (0, *tail):
        arr = arr.reshape((0, *tail))
    if arr.ndim != 1 + len(tail) or arr.shape[1:] != tail:
        want = "(N" + "".join(f", {t}" for t in tail) + ")"
        raise InputError(f"expected an array of shape {want}, got {arr.shape}")
    return arr


def _arr(obj: object, name: str, dtype: type[np.generic], tail: tuple[int, ...] = ()) -> None:
    try:
        _set(obj, name, readonly_array(getattr(obj, name), dtype, tail))
    except InputError as exc:
        raise InputError(f"{type(obj).__name__}.{name}: {exc}") from None
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{type(obj).__name__}.{name}: {exc}") from None


def _empty(dtype: type[np.generic], tail: tuple[int, ...] = ()) -> Any:
    arr = np.zeros((0, *tail), dtype=dtype)
    arr.flags.writeable = False
    return arr


# ---------------------------------------------------------------------------------------------
# trusted construction (the decoder's fast path)


def unchecked(cls: type[R]) -> Callable[..., R]:
    """A positional constructor for ``cls`` that skips ``__post_init__``'s coercion and checks.

    For the CDR decoder only: its values already have the wire's types and ranges (struct-decoded
    ints and float32-exact floats, read-only arrays of the right dtype and shape). It writes the
    slots directly (generated straight-line code, as dataclasses itself does), which is what
    makes decoding small messages cheap.
    """
    names = [f.name for f in fields(cls)]  # type: ignore[arg-type]
    env: dict[str, Any] = {"new": object.__new__, "cls": cls}
    body = ["    obj = new(cls)"]
    for i, n in enumerate(names):
        env[f"set{i}"] = cls.__dict__[n].__set__
        body.append(f"    set{i}(obj, v{i})")
    body.append("    return obj")
    args = ", ".join(f"v{i}" for i in range(len(names)))
    exec(f"def make({args}):\n" + "\n".join(body), env)
    make: Callable[..., R] = env["make"]
    return make


# ---------------------------------------------------------------------------------------------
# plain nested dicts (what rclpy / mcap_ros2 take and give)


def to_dict(record: Record) -> dict[str, Any]:
    """The record as nested dicts and lists keyed by ROS field names (struct arrays as lists of
    dicts), e.g. for ``mcap_ros2``'s encoder or JSON."""
    out: dict[str, Any] = {}
    structs = type(record).STRUCT_ARRAYS
    for f in fields(record):  # type: ignore[arg-type]
        out[f.name] = _plain(getattr(record, f.name), structs.get(f.name))
    return out


def _plain(v: object, struct: tuple[str, ...] | None) -> Any:
    if isinstance(v, Record):
        return to_dict(v)
    if isinstance(v, tuple):
        return [_plain(x, None) for x in v]
    if isinstance(v, np.ndarray):
        if struct is not None:
            return [dict(zip(struct, row, strict=True)) for row in v.tolist()]
        return v.tolist()
    return v
