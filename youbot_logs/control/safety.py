"""A reactive safety layer between the controller and the base.

The seed drives blind between scans: pure pursuit turns at up to 1 rad/s, and a 0.57 m × 0.36 m
base rotating next to a wall end sweeps into it. Before a command is sent, the base's footprint
(plus a margin) is predicted over a short horizon and checked against recently seen obstacle
points (scan hits in the world frame). A command that would touch one is softened: first without
rotation, then rotation only, then a stop, and the caller is told so it can re-plan. Pure numpy,
no state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from youbot_logs import pmath

F64 = NDArray[np.float64]
Command = tuple[float, float, float]


@dataclass(frozen=True)
class SafetyResult:
    """The command to send and what the layer did (``"ok"``, ``"no_turn"``, ``"turn_only"``,
    ``"stop"``)."""

    command: Command
    action: str


def footprint_hits(
    pose: tuple[float, float, float],
    points: F64,
    length: float,
    width: float,
    margin: float,
) -> bool:
    """Whether any world point lies inside the base rectangle at ``pose`` grown by ``margin``."""
    if len(points) == 0:
        return False
    x, y, yaw = pose
    s, c = pmath.sincos(yaw)
    dx = points[:, 0] - x
    dy = points[:, 1] - y
    bx = c * dx + s * dy
    by = -s * dx + c * dy
    hx, hy = length / 2.0 + margin, width / 2.0 + margin
    return bool(np.any((np.abs(bx) <= hx) & (np.abs(by) <= hy)))


def _hits(
    pose: tuple[float, float, float],
    points: F64,
    close: F64,
    length: float,
    width: float,
    margin: float,
) -> bool:
    """``footprint_hits(pose, points, ..., margin) or footprint_hits(pose, close, ..., 0.0)``,
    the same arithmetic with one ``sincos`` of the pose."""
    x, y, yaw = pose
    s, c = pmath.sincos(yaw)
    for pts, m in ((points, margin), (close, 0.0)):
        if len(pts) == 0:
            continue
        dx = pts[:, 0] - x
        dy = pts[:, 1] - y
        bx = c * dx + s * dy
        by = -s * dx + c * dy
        hx, hy = length / 2.0 + m, width / 2.0 + m
        if np.any((np.abs(bx) <= hx) & (np.abs(by) <= hy)):
            return True
    return False


def predict(pose: tuple[float, float, float], cmd: Command, t: float) -> tuple[float, float, float]:
    """The pose after driving the body twist ``cmd`` for ``t`` seconds (straight-line
    approximation of the arc, yaw at the midpoint)."""
    x, y, yaw = pose
    fwd, lat, w = cmd
    mid = yaw + 0.5 * w * t
    s, c = pmath.sincos(mid)
    return (x + (c * fwd - s * lat) * t, y + (s * fwd + c * lat) * t, yaw + w * t)


def safe_command(
    pose: tuple[float, float, float],
    cmd: Command,
    points: F64,
    *,
    length: float,
    width: float,
    margin: float = 0.05,
    horizon: float = 0.2,
    steps: int = 4,
) -> SafetyResult:
    """The first of ``cmd``, ``cmd`` without rotation, rotation only, and stop whose predicted
    footprints over ``horizon`` touch no obstacle point.

    Points already within the margin at ``pose`` itself are checked against the bare
    footprint only, so a base brushing an obstacle can still move away from it.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    close = pts[:0]
    if len(pts):
        reach = (
            pmath.hypot(length, width) / 2.0
            + margin
            + horizon * (abs(cmd[0]) + abs(cmd[1]) + 0.5)
            + 0.1
        )
        dx = pts[:, 0] - pose[0]
        dy = pts[:, 1] - pose[1]
        # A point off the square round the reach (by more than rounding) is not near: only the
        # others get the distance, so the same points pass as with the distance of every one.
        lim = reach * (1.0 + 1e-9) + 1e-12
        box = (np.abs(dx) < lim) & (np.abs(dy) < lim)
        pts, dx, dy = pts[box], dx[box], dy[box]
        pts = pts[pmath.hypot_array(dx, dy) < reach]
        if len(pts):
            x, y, yaw = pose
            s, c = pmath.sincos(yaw)
            bx = c * (pts[:, 0] - x) + s * (pts[:, 1] - y)
            by = -s * (pts[:, 0] - x) + c * (pts[:, 1] - y)
            inside = (np.abs(bx) <= length / 2.0 + margin) & (np.abs(by) <= width / 2.0 + margin)
            close, pts = pts[inside], pts[~inside]
    if len(pts) == 0 and len(close) == 0:
        return SafetyResult(cmd, "ok")  # nothing near: every footprint is clear
    candidates: tuple[tuple[Command, str], ...] = (
        (cmd, "ok"),
        ((cmd[0], cmd[1], 0.0), "no_turn"),
        ((0.0, 0.0, cmd[2]), "turn_only"),
    )
    for candidate, action in candidates:
        if action != "ok" and candidate == cmd:
            continue
        poses = [predict(pose, candidate, horizon * k / steps) for k in range(1, steps + 1)]
        clear = not any(_hits(p, pts, close, length, width, margin) for p in poses)
        if clear:
            return SafetyResult(candidate, action)
    return SafetyResult((0.0, 0.0, 0.0), "stop")


__all__ = ["SafetyResult", "footprint_hits", "predict", "safe_command"]
