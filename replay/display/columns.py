"""Arrow columns of Rerun rows, built at once (what ``rr.send_columns`` takes), and the checks
of the arrays they are built from. Used by :class:`~youbot_logs.replay.display.rerun_out.RerunSink`.
"""

from __future__ import annotations

import functools
from typing import Any, Final

import numpy as np
import pyarrow as pa
import rerun as rr
from numpy.typing import ArrayLike, NDArray

from youbot_logs.replay.display.entities import TIMELINE
from youbot_logs.replay.display.palette import Rgba


def ns(t: float) -> np.timedelta64:
    """Seconds → ``timedelta64[ns]``, rounded (``rr.TimeColumn`` would truncate float seconds)."""
    return np.timedelta64(ns_int(t), "ns")


def ns_int(t: float) -> int:
    """Seconds → integer nanoseconds, rounded (the one rounding rule of this module)."""
    return round(float(t) * 1e9)


def time_column(times_ns: list[int]) -> rr.TimeColumn:
    return rr.TimeColumn(TIMELINE, duration=np.asarray(times_ns, dtype="timedelta64[ns]"))


def xy(points: ArrayLike, what: str) -> NDArray[np.float64]:
    p = np.asarray(points, dtype=np.float64)
    if p.size == 0:
        return np.zeros((0, 2), dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{what} must have shape (N, 2), got {p.shape}")
    return p


def points_xy(points: ArrayLike, what: str) -> NDArray[np.floating[Any]]:
    """:func:`xy`, but float32 points stay float32 (what Rerun stores: no cast, no copy)."""
    p = np.asarray(points)
    if p.dtype != np.float32:
        return xy(p, what)
    if p.size == 0:
        return np.zeros((0, 2), dtype=np.float32)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{what} must have shape (N, 2), got {p.shape}")
    return p


def grid(arr: ArrayLike, dtype: type[np.generic], what: str) -> NDArray[Any]:
    g = np.asarray(arr)
    if g.ndim != 2 or g.size == 0:
        raise ValueError(f"{what} must be a non-empty 2-D array, got shape {g.shape}")
    if g.dtype != np.dtype(dtype):
        raise ValueError(f"{what} must be {np.dtype(dtype)}, got {g.dtype}")
    return g


STRIP_TYPE: Final = rr.components.LineStrip2DBatch._ARROW_DATATYPE


def rgba(color: Rgba | tuple[int, int, int]) -> tuple[int, int, int, int]:
    """An RGB or RGBA colour as RGBA (opaque when no alpha is given, as Rerun reads RGB)."""
    c = tuple(int(v) for v in color)
    return (c[0], c[1], c[2], c[3] if len(c) > 3 else 255)


def strips(points: ArrayLike, offsets: ArrayLike) -> Any:
    """A ``LineStrip2D`` batch of the strips ``points[offsets[i]:offsets[i + 1]]`` (one per
    row), built as arrow arrays at once instead of strip by strip."""
    flat = np.ascontiguousarray(points, dtype=np.float32).reshape(-1)
    inner = pa.FixedSizeListArray.from_arrays(pa.array(flat), type=STRIP_TYPE.value_type)
    arr = pa.ListArray.from_arrays(
        pa.array(np.asarray(offsets, dtype=np.int32)), inner, type=STRIP_TYPE
    )
    return arr  # an arrow array of the component's own type is taken as it is


BLOB_TYPE: Final = rr.encodings.BlobBatch._ARROW_DATATYPE
"""The arrow type of an image buffer column (``list<uint8>``)."""


@functools.cache
def u8_format(height: int, width: int) -> Any:
    """The ``ImageFormat`` of a one-channel uint8 image (what ``SegmentationImage(u8)`` logs)."""
    return rr.components.ImageFormat(
        width=width, height=height, channel_datatype=rr.ChannelDatatype.U8
    )


class Prebuilt:
    """An arrow array of a component's own type as the batch a ``ComponentColumn`` takes: the
    column Rerun's ``Archetype.columns(...)`` builds, without its conversion of the values."""

    __slots__ = ("_array", "_descriptor")

    def __init__(self, descriptor: Any, array: pa.Array) -> None:
        self._descriptor = descriptor
        self._array = array

    def as_arrow_array(self) -> pa.Array:
        return self._array

    def component_descriptor(self) -> Any:
        return self._descriptor


@functools.cache
def image_templates() -> dict[str, tuple[Any, pa.Array]]:
    """Per component of an image row (``SegmentationImage`` buffer, format, opacity, draw
    order; ``Transform3D`` translation, scale): its descriptor and one value as Rerun converts
    it, by component name."""
    cols = [
        *rr.SegmentationImage.columns(
            buffer=[np.zeros(1, dtype=np.uint8)],
            format=[u8_format(1, 1)],
            opacity=[1.0],
            draw_order=[0.0],
        ),
        *rr.Transform3D.columns(translation=[[0.0, 0.0, 0.0]], scale=[[1.0, 1.0, 1.0]]),
    ]
    out: dict[str, tuple[Any, pa.Array]] = {}
    for c in cols:
        d = c.component_descriptor()
        out[d.component.split(":", 1)[1]] = (d, c.component_batch.as_arrow_array())
    return out


def image_columns(
    blobs: pa.Array,
    shapes: list[tuple[int, int]],
    cells: list[tuple[float, float, float]],
    draw_order: float,
) -> list[rr.ComponentColumn]:
    """The columns of image rows as :meth:`RerunSink._flush_images` sends them: what
    ``SegmentationImage.columns(buffer=blobs, format=<u8 formats of shapes>, opacity=1,
    draw_order)`` and ``Transform3D.columns(translation=(x, y, 0), scale=(r, r, 1))`` of each
    row's ``cells`` give (a test checks it), built as arrow arrays at once."""
    tpl = image_templates()
    n = len(shapes)
    hw = np.asarray(shapes, dtype=np.uint32).reshape(n, 2)
    fmt_type = tpl["format"][1].type
    u8 = tpl["format"][1].field("channel_datatype")[0].as_py()
    fmt = pa.StructArray.from_arrays(
        [
            pa.array(hw[:, 1], pa.uint32()),
            pa.array(hw[:, 0], pa.uint32()),
            pa.nulls(n, pa.uint8()),
            pa.nulls(n, pa.uint8()),
            pa.array(np.full(n, u8, dtype=np.uint8)),
        ],
        fields=list(fmt_type),
    )
    c = np.asarray(cells, dtype=np.float64).reshape(n, 3)
    xyz = np.zeros((n, 3), dtype=np.float32)
    xyz[:, :2] = c[:, :2]
    scale = np.ones((n, 3), dtype=np.float32)
    scale[:, 0] = scale[:, 1] = c[:, 2]
    values: dict[str, pa.Array] = {
        "buffer": blobs,
        "format": fmt,
        "opacity": pa.array(np.ones(n, dtype=np.float32)),
        "draw_order": pa.array(np.full(n, draw_order, dtype=np.float32)),
        "translation": pa.FixedSizeListArray.from_arrays(
            pa.array(xyz.reshape(-1)), type=tpl["translation"][1].type
        ),
        "scale": pa.FixedSizeListArray.from_arrays(
            pa.array(scale.reshape(-1)), type=tpl["scale"][1].type
        ),
    }
    return [
        rr.ComponentColumn(descriptor, Prebuilt(descriptor, values[name]))
        for name, (descriptor, _) in tpl.items()
    ]


def cells_of(
    origin_xy: tuple[float, float] | ArrayLike, resolution: float
) -> tuple[float, float, float]:
    """``(origin x, origin y, resolution)`` of a grid image as floats (the resolution checked):
    its cell transform, translation = the corner of cell (0, 0), scale = the resolution."""
    if isinstance(origin_xy, tuple) and len(origin_xy) == 2:
        ox, oy = float(origin_xy[0]), float(origin_xy[1])
    else:
        ox, oy = (float(v) for v in np.asarray(origin_xy, dtype=np.float64).reshape(2))
    res = float(resolution)
    if not res > 0.0:
        raise ValueError(f"resolution must be positive, got {resolution}")
    return ox, oy, res


def known_extent(
    known: NDArray[np.bool_], cells: tuple[float, float, float]
) -> tuple[float, float, float, float] | None:
    """World extent of the ``True`` cells of ``known (rows, cols)`` (ROS row order) on the grid
    ``cells``, or None when there are none."""
    rows = np.flatnonzero(known.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(known.any(axis=0))
    ox, oy, r = cells
    return (
        ox + r * float(cols[0]),
        oy + r * float(rows[0]),
        ox + r * float(cols[-1] + 1),
        oy + r * float(rows[-1] + 1),
    )


class ImageRows:
    """Buffered image rows of one entity: a palette image and its cell transform per row, the
    pixels of all rows in one flat buffer (a new one per batch: what was sent stays intact)."""

    def __init__(self, draw_order: float, known_box: bool, batch_bytes: int) -> None:
        self.draw_order = draw_order
        self.batch_bytes = batch_bytes
        """Pixels a batch holds (one larger image gets a batch of its own)."""
        self.known_box = known_box
        """Whether the known cells (not 255) of the rows frame the blueprint (maps, not diffs)."""
        self.times: list[int] = []
        self.shapes: list[tuple[int, int]] = []
        self.cells: list[tuple[float, float, float]] = []
        """``(origin x, origin y, resolution)`` per row."""
        self.offsets: list[int] = [0]
        self.pixels = np.empty(0, dtype=np.uint8)

    def fits(self, size: int) -> bool:
        return self.offsets[-1] + size <= self.pixels.size

    def reserve(
        self, t_ns: int, shape: tuple[int, int], cells: tuple[float, float, float]
    ) -> NDArray[np.uint8]:
        """A new row: its pixels, ``shape``, to be written by the caller (which checked
        :meth:`fits` or the buffer is empty)."""
        h, w = int(shape[0]), int(shape[1])
        start, size = self.offsets[-1], h * w
        if not self.times:
            self.pixels = np.empty(max(self.batch_bytes, size), dtype=np.uint8)
        self.offsets.append(start + size)
        self.times.append(t_ns)
        self.shapes.append((h, w))
        self.cells.append(cells)
        return self.pixels[start : start + size].reshape(h, w)

    def clear(self) -> None:
        self.times = []
        self.shapes = []
        self.cells = []
        self.offsets = [0]
        self.pixels = np.empty(0, dtype=np.uint8)


__all__ = [
    "BLOB_TYPE",
    "STRIP_TYPE",
    "ImageRows",
    "Prebuilt",
    "cells_of",
    "grid",
    "image_columns",
    "image_templates",
    "known_extent",
    "ns",
    "ns_int",
    "points_xy",
    "rgba",
    "strips",
    "time_column",
    "u8_format",
    "xy",
]
