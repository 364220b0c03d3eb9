"""Pure pursuit (MATLAB ``controllerPurePursuit`` semantics) and the seed's omni composition."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import pmath
from youbot_logs.config import ControlConfig
from youbot_logs.errors import InputError
from youbot_logs.frames import gps_to_robot, wrap_angle

F64 = NDArray[np.float64]


def check_pose(pose: ArrayLike) -> tuple[float, float, float]:
    """A finite ``(x, y, yaw)``."""
    if isinstance(pose, tuple) and len(pose) == 3 and all(type(v) is float for v in pose):
        x, y, yaw = pose  # the common case (the recorder's poses): no array needed
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw):
            return x, y, yaw
    p = np.asarray(pose, dtype=np.float64).reshape(-1)
    if p.size != 3 or not np.all(np.isfinite(p)):
        raise InputError(f"pose must be a finite (x, y, yaw), got {pose!r}")
    return float(p[0]), float(p[1]), float(p[2])


def check_path(path: ArrayLike) -> F64:
    """A finite ``(K, 2)`` path with ``K >= 1``."""
    arr = np.asarray(path, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0 or not np.all(np.isfinite(arr)):
        raise InputError(f"path must be a finite (K, 2) array with K >= 1, got shape {arr.shape}")
    return arr


def closest_point(p: tuple[float, float], path: F64) -> tuple[int, F64]:
    """Index of the path segment holding the point closest to ``p``, and that point.

    Ties go to the earliest segment. A one-point path: segment 0, that point.
    """
    if path.shape[0] == 1:
        return 0, path[0].copy()
    a = path[:-1]
    ab = path[1:] - a
    q = np.array(p, dtype=np.float64)
    len2 = np.sum(ab * ab, axis=1)
    t = np.divide(np.sum((q - a) * ab, axis=1), len2, out=np.zeros_like(len2), where=len2 > 0.0)
    t = np.clip(t, 0.0, 1.0)
    proj = a + t[:, None] * ab
    d2 = np.sum((proj - q) ** 2, axis=1)
    i = int(np.argmin(d2))
    return i, proj[i]


def point_along(path: F64, seg: int, start: F64, distance: float) -> F64:
    """The point ``distance`` further along ``path`` from ``start`` on segment ``seg``.

    Past the end: the last point of the path.
    """
    cur = start
    left = distance
    for j in range(seg, path.shape[0] - 1):
        nxt = path[j + 1]
        step = pmath.hypot(float(nxt[0] - cur[0]), float(nxt[1] - cur[1]))
        if step >= left and step > 0.0:
            return np.asarray(cur + (nxt - cur) * (left / step), dtype=np.float64)
        left -= step
        cur = nxt
    return np.array(path[-1], dtype=np.float64)


def pure_pursuit(
    pose: ArrayLike, path: ArrayLike, cfg: ControlConfig
) -> tuple[float, float, tuple[float, float]]:
    """``(v, omega, lookahead_point)`` for ``pose`` ``(x, y, yaw)`` on ``path`` ``(K, 2)`` GPS.

    MATLAB ``controllerPurePursuit``: the closest point on the path (ties to the earliest
    segment; this function is stateless, so it searches the whole path it is given), the
    look-ahead point ``cfg.lookahead`` further along the path (the last point when the path
    ends sooner), ``alpha = wrap(bearing - yaw)``, ``omega = 2 sin(alpha) / lookahead`` clamped
    to ``+-cfg.max_yaw_rate``, ``v = cfg.speed`` constant. A look-ahead point at the robot's own
    position gives ``omega = 0``.
    """
    x, y, yaw = check_pose(pose)
    pts = check_path(path)
    if not cfg.lookahead > 0.0:
        raise InputError(f"control.lookahead = {cfg.lookahead} must be positive")
    seg, proj = closest_point((x, y), pts)
    look = point_along(pts, seg, proj, cfg.lookahead)
    lx, ly = float(look[0]), float(look[1])
    alpha = 0.0 if lx == x and ly == y else wrap_angle(pmath.atan2(ly - y, lx - x) - yaw)
    omega = 2.0 * pmath.sin(alpha) / cfg.lookahead
    limit = cfg.max_yaw_rate
    omega = min(max(omega, -limit), limit)
    return float(cfg.speed), omega, (lx, ly)


def omni_command(
    pose: ArrayLike, target: ArrayLike, v: float, omega: float
) -> tuple[float, float, float]:
    """``(forward, lateral, yaw_rate)`` in the base frame (REP-103: x forward, y left).

    The seed's omni composition: the target in the robot frame ``(tx, ty)``, ``alpha =
    atan2(ty, tx)`` between the forward axis and the target, body velocity ``(v cos alpha,
    v sin alpha)``, yaw rate the pursuit's ``omega``. A target at the robot's own position gives
    no translation (``(0, 0, omega)``).
    """
    x, y, yaw = check_pose(pose)
    t = np.asarray(target, dtype=np.float64).reshape(-1)
    if t.size != 2 or not np.all(np.isfinite(t)):
        raise InputError(f"target must be a finite (x, y), got {target!r}")
    tx, ty = (float(c) for c in gps_to_robot(t, (x, y, yaw)))
    if tx == 0.0 and ty == 0.0:
        return 0.0, 0.0, float(omega)
    alpha = pmath.atan2(ty, tx)
    s, c = pmath.sincos(alpha)
    return v * c, v * s, float(omega)


def approach_speed(v: float, remaining: float, cfg: ControlConfig) -> float:
    """The speed near the final goal: ``v * min(1, remaining / lookahead)``.

    Not in the seed (which drove at a constant 1 m/s and overshot its last waypoint). Full speed
    until the remaining path is shorter than the look-ahead, then a linear ramp down; the goal is
    popped at ``waypoint_radius``, so the speed there is ``v * waypoint_radius / lookahead``.
    """
    if not remaining >= 0.0:
        raise InputError(f"remaining must be >= 0, got {remaining}")
    return float(v) * min(1.0, remaining / cfg.lookahead)
