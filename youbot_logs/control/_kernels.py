"""Compiled per-step control maths (numba, cached): the seed's command and its safety layer.

Each kernel does the operations of its numpy original (:mod:`youbot_logs.control.pursuit`,
:mod:`youbot_logs.control.follower`, :mod:`youbot_logs.control.safety`) in the same order on the
same values, one element at a time instead of one small array at a time, so it gives the same
bits (``tests/test_control_kernels.py`` compares them with the numpy code they replace). Where
numpy's order is its own it is spelled out: a sum over an axis is ``0.0`` plus numpy's pairwise
sum (eight accumulators, blocks of 128), ``np.clip`` keeps a ``-0.0``, Python's ``min`` / ``max``
keep the first of equal arguments. numba compiles without ``fastmath``: no fused multiply-adds
(``tests/test_pmath.py`` reads the machine code).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from youbot_logs import _pmath_nb as pmath
from youbot_logs._jitcache import njit

F64 = NDArray[np.float64]

PAIRWISE_MAX = 128
"""The longest array :func:`_sum` adds as numpy does (numpy splits longer ones in halves)."""


def _sum_py(a: F64, n: int) -> float:
    """``np.sum(a[:n])`` for ``n <= PAIRWISE_MAX``, bit for bit: numpy starts the reduction at
    0.0 and adds the pairwise sum, which for up to 128 elements runs eight accumulators over
    blocks of eight, adds them as a tree, then the rest one by one."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return 0.0 + res
    r0 = a[0]
    r1 = a[1]
    r2 = a[2]
    r3 = a[3]
    r4 = a[4]
    r5 = a[5]
    r6 = a[6]
    r7 = a[7]
    i = 8
    m = n - n % 8
    while i < m:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    acc: float = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        acc += a[i]
        i += 1
    return 0.0 + acc


_sum: Callable[[F64, int], float] = njit()(_sum_py)


def _wrap_py(a: float) -> float:
    """:func:`youbot_logs.frames.wrap_angle` (numba's float ``%`` is Python's)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


_wrap = njit()(_wrap_py)


def _seed_command_py(
    x: float,
    y: float,
    yaw: float,
    path: F64,
    nfifo: int,
    fx: float,
    fy: float,
    lookahead: float,
    max_yaw_rate: float,
    speed: float,
) -> tuple[float, float, float, bool]:
    """``(forward, lateral, yaw_rate, ok)`` of the seed behaviour's command at ``(x, y, yaw)``:
    :func:`~youbot_logs.control.pursuit.pure_pursuit` on ``path`` (the last waypoint passed,
    then the ``nfifo`` FIFO waypoints), its speed capped by
    :meth:`~youbot_logs.control.follower.WaypointFollower.speed_limit` (the length robot ->
    FIFO, at most :data:`PAIRWISE_MAX` legs), then
    :func:`~youbot_logs.control.pursuit.omni_command` toward ``(fx, fy)`` (the FIFO front, or
    the goal). ``ok`` is False (and the rest meaningless) when a path point is not finite: the
    caller then runs the numpy code, which says so."""
    k = path.shape[0]
    for i in range(k):
        if not (math.isfinite(path[i, 0]) and math.isfinite(path[i, 1])):
            return 0.0, 0.0, 0.0, False
    # closest_point: ties to the earliest segment
    seg = 0
    px = path[0, 0]
    py = path[0, 1]
    if k > 1:
        best = math.inf
        for i in range(k - 1):
            ax = path[i, 0]
            ay = path[i, 1]
            abx = path[i + 1, 0] - ax
            aby = path[i + 1, 1] - ay
            len2 = 0.0 + ((0.0 + abx * abx) + aby * aby)
            t = 0.0
            if len2 > 0.0:
                t = (0.0 + ((0.0 + (x - ax) * abx) + (y - ay) * aby)) / len2
            if t < 0.0:
                t = 0.0
            elif t > 1.0:
                t = 1.0
            qx = ax + t * abx
            qy = ay + t * aby
            dx = qx - x
            dy = qy - y
            d2 = 0.0 + ((0.0 + dx * dx) + dy * dy)
            if i == 0 or d2 < best:
                best = d2
                seg = i
                px = qx
                py = qy
    # point_along
    lx = path[k - 1, 0]
    ly = path[k - 1, 1]
    cx = px
    cy = py
    left = lookahead
    for j in range(seg, k - 1):
        nx = path[j + 1, 0]
        ny = path[j + 1, 1]
        step = pmath.hypot(nx - cx, ny - cy)
        if step >= left and step > 0.0:
            f = left / step
            lx = cx + (nx - cx) * f
            ly = cy + (ny - cy) * f
            break
        left -= step
        cx = nx
        cy = ny
    # pure pursuit
    alpha = 0.0
    if not (lx == x and ly == y):
        alpha = _wrap(pmath.atan2(ly - y, lx - x) - yaw)
    omega = 2.0 * pmath.sin(alpha) / lookahead
    neg = -max_yaw_rate
    if neg > omega:  # min(max(omega, -limit), limit) as Python evaluates it
        omega = neg
    if max_yaw_rate < omega:
        omega = max_yaw_rate
    # speed_limit: approach_speed on the remaining length robot -> FIFO
    remaining = 0.0
    if nfifo > 0:
        h = np.empty(nfifo, dtype=np.float64)
        ox = x
        oy = y
        for i in range(nfifo):
            nx = path[k - nfifo + i, 0]
            ny = path[k - nfifo + i, 1]
            dx = nx - ox
            dy = ny - oy
            h[i] = math.sqrt(dx * dx + dy * dy)
            ox = nx
            oy = ny
        remaining = _sum(h, nfifo)
    ratio = remaining / lookahead
    limit = speed * (ratio if ratio < 1.0 else 1.0)
    v = limit if limit < speed else speed
    # omni_command toward the front
    s, c = pmath.sincos(yaw)
    dx = fx - x
    dy = fy - y
    tx = c * dx + s * dy
    ty = c * dy - s * dx
    if tx == 0.0 and ty == 0.0:
        return 0.0, 0.0, omega, True
    sa, ca = pmath.sincos(pmath.atan2(ty, tx))
    return v * ca, v * sa, omega, True


_seed_command: Callable[..., tuple[float, float, float, bool]] = njit()(_seed_command_py)


def _any_in_rect_py(
    pts: F64, n: int, x: float, y: float, s: float, c: float, hx: float, hy: float
) -> bool:
    """A point of ``pts[:n]`` within ``|bx| <= hx``, ``|by| <= hy`` in the frame of the pose
    ``(x, y)`` turned by ``(s, c)`` = ``sincos(yaw)`` (``safety._hits``'s test, its order)."""
    for i in range(n):
        dx = pts[i, 0] - x
        dy = pts[i, 1] - y
        bx = c * dx + s * dy
        by = -s * dx + c * dy
        if abs(bx) <= hx and abs(by) <= hy:
            return True
    return False


_any_in_rect = njit(inline="always")(_any_in_rect_py)


def _footprint_hit_py(
    x: float,
    y: float,
    yaw: float,
    pts: F64,
    n: int,
    close: F64,
    nc: int,
    length: float,
    width: float,
    margin: float,
) -> bool:
    """``safety._hits``: a point of ``pts[:n]`` in the base rectangle at the pose grown by
    ``margin``, or one of ``close[:nc]`` in the bare rectangle."""
    s, c = pmath.sincos(yaw)
    if _any_in_rect(pts, n, x, y, s, c, length / 2.0 + margin, width / 2.0 + margin):
        return True
    return _any_in_rect(close, nc, x, y, s, c, length / 2.0 + 0.0, width / 2.0 + 0.0)


_footprint_hit = njit()(_footprint_hit_py)


def _safe_command_py(
    x: float,
    y: float,
    yaw: float,
    c0: float,
    c1: float,
    c2: float,
    points: F64,
    length: float,
    width: float,
    margin: float,
    horizon: float,
    steps: int,
) -> int:
    """:func:`~youbot_logs.control.safety.safe_command`'s choice: 0 the command, 1 without
    rotation, 2 rotation only, 3 stop. ``points`` is ``(N, 2)``."""
    n = points.shape[0]
    if n == 0:
        return 0
    reach = pmath.hypot(length, width) / 2.0 + margin + horizon * (abs(c0) + abs(c1) + 0.5) + 0.1
    lim = reach * (1.0 + 1e-9) + 1e-12
    s, c = pmath.sincos(yaw)
    hx = length / 2.0 + margin
    hy = width / 2.0 + margin
    near = np.empty((n, 2), dtype=np.float64)
    close = np.empty((n, 2), dtype=np.float64)
    nn = 0
    nc = 0
    for i in range(n):
        dx = points[i, 0] - x
        dy = points[i, 1] - y
        if not (abs(dx) < lim and abs(dy) < lim):
            continue
        if not (math.sqrt(dx * dx + dy * dy) < reach):
            continue
        bx = c * dx + s * dy
        by = -s * dx + c * dy
        if abs(bx) <= hx and abs(by) <= hy:
            close[nc, 0] = points[i, 0]
            close[nc, 1] = points[i, 1]
            nc += 1
        else:
            near[nn, 0] = points[i, 0]
            near[nn, 1] = points[i, 1]
            nn += 1
    if nn == 0 and nc == 0:
        return 0
    for cand in range(3):
        if cand == 0:
            f, lat, w = c0, c1, c2
        elif cand == 1:
            if c2 == 0.0:
                continue  # the same command as the first
            f, lat, w = c0, c1, 0.0
        else:
            if c0 == 0.0 and c1 == 0.0:
                continue
            f, lat, w = 0.0, 0.0, c2
        clear = True
        for k in range(1, steps + 1):
            t = horizon * k / steps
            mid = yaw + 0.5 * w * t
            sm, cm = pmath.sincos(mid)
            px = x + (cm * f - sm * lat) * t
            py = y + (sm * f + cm * lat) * t
            pyaw = yaw + w * t
            if _footprint_hit(px, py, pyaw, near, nn, close, nc, length, width, margin):
                clear = False
                break
        if clear:
            return cand
    return 3


_safe_command: Callable[..., int] = njit()(_safe_command_py)


def seed_command(
    x: float,
    y: float,
    yaw: float,
    path: F64,
    nfifo: int,
    front: tuple[float, float],
    lookahead: float,
    max_yaw_rate: float,
    speed: float,
) -> tuple[float, float, float] | None:
    """Typed entry point of :func:`_seed_command`; None when the numpy code must decide."""
    out: Any = _seed_command(
        x,
        y,
        yaw,
        path,
        nfifo,
        float(front[0]),
        float(front[1]),
        float(lookahead),
        float(max_yaw_rate),
        float(speed),
    )
    if not out[3]:
        return None
    return (float(out[0]), float(out[1]), float(out[2]))


def safe_choice(
    pose: tuple[float, float, float],
    cmd: tuple[float, float, float],
    points: F64,
    length: float,
    width: float,
    margin: float,
    horizon: float,
    steps: int,
) -> int:
    """Typed entry point of :func:`_safe_command` (``points`` C-contiguous float64 ``(N, 2)``)."""
    return int(
        _safe_command(
            float(pose[0]),
            float(pose[1]),
            float(pose[2]),
            float(cmd[0]),
            float(cmd[1]),
            float(cmd[2]),
            points,
            float(length),
            float(width),
            float(margin),
            float(horizon),
            int(steps),
        )
    )


__all__ = ["PAIRWISE_MAX", "safe_choice", "seed_command"]
