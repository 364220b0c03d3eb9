"""Frames of the seed, in REP-103 conventions (x forward, y left, yaw counter-clockwise from x).

* **GPS** (world): metres, the frame of the exact pose the simulator reports.
* **map**: metres from the map's lower-left corner: ``map = gps - origin_pos + size / 2``, where
  ``origin_pos`` is the first GPS reading, so the session starts at the map centre.
* **grid**: integer cell indices ``(ix, iy)`` with ``ix = floor(map_x * cells_per_m)``; arrays are
  indexed ``[iy, ix]`` with row 0 at the lowest y (ROS ``OccupancyGrid`` row order).
* **robot**: the base frame, ``gps = R(yaw) @ p + robot_pos``.

Every function is vectorized over ``(N, 2)`` arrays (a single ``(2,)`` point works too).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import pmath

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


def _pts(p: ArrayLike) -> F64:
    return np.asarray(p, dtype=np.float64)


def gps_to_map(p: ArrayLike, origin_pos: ArrayLike, size_m: float) -> F64:
    """Seed: ``p - originPos + size(map)/2``."""
    return _pts(p) - _pts(origin_pos) + size_m / 2.0


def map_to_gps(p: ArrayLike, origin_pos: ArrayLike, size_m: float) -> F64:
    """Seed: ``p + originPos - size(map)/2``."""
    return _pts(p) + _pts(origin_pos) - size_m / 2.0


def map_to_grid(p: ArrayLike, cells_per_m: int) -> I64:
    """Cell indices ``(ix, iy)`` of map points (cells are half-open ``[i, i+1) / cells_per_m``)."""
    return np.floor(_pts(p) * cells_per_m).astype(np.int64)


def grid_to_map(cells: ArrayLike, cells_per_m: int) -> F64:
    """Centres of cells ``(ix, iy)`` in the map frame."""
    return (np.asarray(cells, dtype=np.float64) + 0.5) / cells_per_m


def rotation(yaw: float) -> F64:
    """The 2-D rotation matrix ``R(yaw)``."""
    s, c = pmath.sincos(yaw)
    return np.array([[c, -s], [s, c]], dtype=np.float64)


def _pose3(pose: ArrayLike) -> tuple[float, float, float]:
    """``(x, y, yaw)`` of a pose as Python floats (a tuple of floats is taken as it is)."""
    if isinstance(pose, tuple) and len(pose) >= 3:
        x, y, yaw = pose[0], pose[1], pose[2]
        if type(x) is float and type(y) is float and type(yaw) is float:
            return x, y, yaw
    x, y, yaw = (float(v) for v in np.asarray(pose, dtype=np.float64)[:3])
    return x, y, yaw


def _rotate_into(out: F64, qx: F64, qy: F64, c: float, s: float, x: float, y: float) -> F64:
    """``out[:, 0] = (c*qx - s*qy) + x``, ``out[:, 1] = (s*qx + c*qy) + y`` for ``out (K, 2)``
    and 1-D ``qx``, ``qy``: the roundings of those expressions (one multiply, add or subtract
    at a time, in that order), each step on contiguous arrays."""
    ox = np.multiply(qx, c)
    tmp = np.multiply(qy, s)
    np.subtract(ox, tmp, out=ox)
    np.add(ox, x, out=ox)
    oy = np.multiply(qx, s)
    np.multiply(qy, c, out=tmp)
    np.add(oy, tmp, out=oy)
    np.add(oy, y, out=oy)
    out[:, 0] = ox
    out[:, 1] = oy
    return out


def robot_to_gps(p: ArrayLike, pose: ArrayLike) -> F64:
    """Seed: ``R(theta) * p + robotPos``; ``pose`` is ``(x, y, yaw)``.

    Written out elementwise (``c*px - s*py + x``), not as a matrix product: numpy hands ``@`` to
    BLAS, whose kernels differ per CPU (and may fuse multiply-adds).
    """
    x, y, yaw = _pose3(pose)
    s, c = pmath.sincos(yaw)
    q = _pts(p)
    if q.ndim == 2 and q.shape[1] == 2:
        return _rotate_into(np.empty(q.shape, dtype=np.float64), q[:, 0], q[:, 1], c, s, x, y)
    out: F64 = np.empty(np.broadcast_shapes(q.shape, (2,)), dtype=np.float64)
    out[..., 0] = (c * q[..., 0] - s * q[..., 1]) + x
    out[..., 1] = (s * q[..., 0] + c * q[..., 1]) + y
    return out


def compose(
    a: tuple[float, float, float], b: tuple[float, float, float]
) -> tuple[float, float, float]:
    """The 2-D pose ``a ∘ b``: ``b`` (``(x, y, yaw)`` in ``a``'s frame) in ``a``'s parent."""
    s, c = pmath.sincos(a[2])
    return ((c * b[0] - s * b[1]) + a[0], (s * b[0] + c * b[1]) + a[1], a[2] + b[2])


def body_increment(
    before: tuple[float, float, float], after: tuple[float, float, float]
) -> tuple[float, float, float]:
    """The motion from ``before`` to ``after`` in the base frame at ``before``: forward,
    lateral, yaw wrapped to ``[-pi, pi)`` (what an odometry integration between two control
    steps measures; :func:`compose` applies it)."""
    s, c = pmath.sincos(before[2])
    ex, ey = after[0] - before[0], after[1] - before[1]
    return (c * ex + s * ey, c * ey - s * ex, wrap_angle(after[2] - before[2]))


def gps_to_robot(p: ArrayLike, pose: ArrayLike) -> F64:
    """Seed: ``R(theta)^-1 * (p - robotPos)``; ``pose`` is ``(x, y, yaw)`` (elementwise, as
    :func:`robot_to_gps`)."""
    x, y, yaw = (float(v) for v in np.asarray(pose, dtype=np.float64)[:3])
    s, c = pmath.sincos(yaw)
    q = _pts(p)
    dx = q[..., 0] - x
    dy = q[..., 1] - y
    out: F64 = np.empty(np.broadcast_shapes(q.shape, (2,)), dtype=np.float64)
    out[..., 0] = c * dx + s * dy
    out[..., 1] = c * dy - s * dx
    return out


@functools.lru_cache(maxsize=8)
def _ray_trig(angle_bytes: bytes) -> tuple[F64, F64]:
    """Portable ``(sin, cos)`` of a scan's ray angles, memoized on their bytes (a scan's angles
    repeat from one scan to the next)."""
    s, c = pmath.sincos_array(np.frombuffer(angle_bytes, dtype=np.float64))
    s.setflags(write=False)
    c.setflags(write=False)
    return s, c


def scan_hits_to_gps(ranges: ArrayLike, angles: ArrayLike, pose: ArrayLike) -> F64:
    """GPS points ``(K, 2)`` of the rays of a scan taken at ``pose`` that returned (finite range).

    Ray ``i`` at ``angles[i]`` in the robot frame ends at ``R(yaw) (r cos a, r sin a) + pos``:
    the robot-frame point ``(r cos a, r sin a)`` first, then :func:`robot_to_gps`.
    """
    r = np.asarray(ranges, dtype=np.float64)
    s, c = _ray_trig(np.ascontiguousarray(angles, dtype=np.float64).tobytes())
    hit = np.isfinite(r)
    if r.ndim != 1 or r.shape != c.shape:
        rh, ch, sh = r[hit], c[hit], s[hit]  # unusual shapes: boolean indexing decides
    else:
        idx = hit.nonzero()[0]
        if idx.size == r.size:
            rh, ch, sh = r, c, s  # every ray returned
        else:
            rh, ch, sh = r[idx], c[idx], s[idx]
    x, y, yaw = _pose3(pose)
    sy, cy = pmath.sincos(yaw)
    out: F64 = np.empty((rh.size, 2), dtype=np.float64)
    return _rotate_into(out, np.multiply(rh, ch), np.multiply(rh, sh), cy, sy, x, y)


def polyline_length(points: ArrayLike) -> float:
    """Length of the polyline through ``points (K, 2)`` (0 for fewer than two points)."""
    d = np.diff(np.asarray(points, dtype=np.float64).reshape(-1, 2), axis=0)
    return float(np.sum(pmath.hypot_array(d[:, 0], d[:, 1])))


def wrap_angle(a: float) -> float:
    """Angle wrapped to ``[-pi, pi)``."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``yaw`` about z."""
    s, c = pmath.sincos(yaw / 2.0)
    return (0.0, 0.0, s, c)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw of a quaternion (the rotation about z of its ZYX Euler angles)."""
    return pmath.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_to_yaw_array(
    x: NDArray[np.float64], y: NDArray[np.float64], z: NDArray[np.float64], w: NDArray[np.float64]
) -> NDArray[np.float64]:
    """:func:`quaternion_to_yaw` elementwise, bit for bit (the same operations, each rounded)."""
    return pmath.atan2_array(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def canonical_yaw(yaw: float) -> float:
    """The yaw exactly as a reader of the logged quaternion recovers it.

    The stack uses this value, so a replay that reads the quaternion back sees bit for bit the
    yaw the recorder used.
    """
    return quaternion_to_yaw(*yaw_to_quaternion(yaw))


__all__ = [
    "GridSpec",
    "body_increment",
    "canonical_yaw",
    "compose",
    "gps_to_map",
    "gps_to_robot",
    "grid_to_map",
    "map_to_gps",
    "map_to_grid",
    "polyline_length",
    "quaternion_to_yaw",
    "quaternion_to_yaw_array",
    "robot_to_gps",
    "rotation",
    "scan_hits_to_gps",
    "wrap_angle",
    "yaw_to_quaternion",
]


@dataclass(frozen=True)
class GridSpec:
    """Geometry of a square map: where its cells lie in the GPS frame.

    ``origin_pos`` is the first GPS reading (the map centre); the lower-left corner of cell
    ``(0, 0)`` is at ``origin_pos - size_m / 2`` in GPS. Immutable and hashable.
    """

    origin_pos: tuple[float, float]
    size_m: float
    cells_per_m: int
    cells: int = field(init=False)
    resolution: float = field(init=False)
    corner: tuple[float, float] = field(init=False)

    def __post_init__(self) -> None:
        ox, oy = (float(v) for v in np.asarray(self.origin_pos, dtype=np.float64)[:2])
        object.__setattr__(self, "origin_pos", (ox, oy))
        object.__setattr__(self, "size_m", float(self.size_m))
        object.__setattr__(self, "cells_per_m", int(self.cells_per_m))
        object.__setattr__(self, "cells", round(self.size_m * self.cells_per_m))
        object.__setattr__(self, "resolution", 1.0 / self.cells_per_m)
        object.__setattr__(self, "corner", (ox - self.size_m / 2.0, oy - self.size_m / 2.0))

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the arrays indexed ``[iy, ix]``."""
        return (self.cells, self.cells)

    def gps_to_cell(self, p: ArrayLike) -> I64:
        """``(ix, iy)`` of GPS points (may lie outside ``[0, cells)``)."""
        return map_to_grid(gps_to_map(p, self.origin_pos, self.size_m), self.cells_per_m)

    def cell_to_gps(self, cells: ArrayLike) -> F64:
        """GPS coordinates of the centres of cells ``(ix, iy)``."""
        return map_to_gps(grid_to_map(cells, self.cells_per_m), self.origin_pos, self.size_m)

    def contains(self, cells: ArrayLike) -> NDArray[np.bool_]:
        """Whether cells ``(ix, iy)`` lie inside the grid."""
        c = np.asarray(cells)
        inside: NDArray[np.bool_] = np.all((c >= 0) & (c < self.cells), axis=-1)
        return inside
