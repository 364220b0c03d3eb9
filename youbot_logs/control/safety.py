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
from youbot_logs.control._kernels import safe_choice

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
    footprint only, so a base brushing an obstacle can still move away from it. Only the points
    within reach of the footprints (the base's half diagonal, the margin, the travel over the
    horizon and 0.1 m) are checked. Compiled (:func:`youbot_logs.control._kernels.safe_choice`):
    the arithmetic of :func:`predict` and :func:`footprint_hits`, point by point.
    """
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))
    choice = safe_choice(pose, cmd, pts, length, width, margin, horizon, steps)
    if choice == 0:
        return SafetyResult(cmd, "ok")
    if choice == 1:
        return SafetyResult((cmd[0], cmd[1], 0.0), "no_turn")
    if choice == 2:
        return SafetyResult((0.0, 0.0, cmd[2]), "turn_only")
    return SafetyResult((0.0, 0.0, 0.0), "stop")


__all__ = ["SafetyResult", "footprint_hits", "predict", "safe_command"]
