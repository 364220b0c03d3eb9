"""Kinematic youBot base: velocity limits, exact SE(2) integration, the TRS drive mapping.

Pure Python floats (no numpy, no pybullet) and :mod:`youbot_logs.pmath` for sin / cos, so the
same inputs give bit-identical poses in every process, on every CPU. Velocities are body-frame
twists ``(forward, lateral, yaw_rate)`` in REP-103 axes (x forward, y left, yaw
counter-clockwise), m/s and rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from youbot_logs import pmath
from youbot_logs.config import RobotConfig
from youbot_logs.frames import wrap_angle

Twist = tuple[float, float, float]
"""``(forward, lateral, yaw_rate)`` in the body frame (m/s, m/s, rad/s)."""
Pose = tuple[float, float, float]

MAX_STEP_M = 0.05
"""A drive step longer than this (or turning more than MAX_STEP_RAD) is checked in sub-steps,
so no step jumps over a 0.1 m wall whatever the speed limits."""
MAX_STEP_RAD = 0.1


@dataclass(frozen=True)
class DriveResult:
    """Outcome of one control period of :meth:`World.drive`.

    ``collided``: the move would have hit an obstacle and was rejected (pose unchanged, velocity
    zeroed). ``pose``: the pose after the period. ``velocity``: the body twist applied after the
    limits (zero when the move was rejected).
    """

    collided: bool
    pose: Pose
    velocity: Twist = (0.0, 0.0, 0.0)


def limit_twist(command: Twist, current: Twist, robot: RobotConfig, dt: float) -> Twist:
    """The twist reached after one period from ``current`` towards ``command`` under the limits.

    The planar velocity is capped at ``max_speed`` (norm) and changes by at most
    ``max_accel * dt`` (norm of the change); the yaw rate is capped at ``max_yaw_rate`` and
    changes by at most ``max_yaw_accel * dt``.
    """
    vf, vl, w = command
    speed = pmath.hypot(vf, vl)
    if speed > robot.max_speed:
        scale = robot.max_speed / speed
        vf, vl = vf * scale, vl * scale
    df, dl = vf - current[0], vl - current[1]
    dv = pmath.hypot(df, dl)
    max_dv = robot.max_accel * dt
    if dv > max_dv:
        scale = max_dv / dv
        vf, vl = current[0] + df * scale, current[1] + dl * scale
    w = min(max(w, -robot.max_yaw_rate), robot.max_yaw_rate)
    max_dw = robot.max_yaw_accel * dt
    w = min(max(w, current[2] - max_dw), current[2] + max_dw)
    return (vf, vl, w)


def integrate(pose: Pose, twist: Twist, dt: float) -> Pose:
    """Pose after holding the body ``twist`` for ``dt`` (exact SE(2) exponential)."""
    x, y, yaw = pose
    vf, vl, w = twist
    th = w * dt
    if abs(th) < 1e-9:
        # Second-order expansion of the arc: exact to rounding at these angles.
        bx = (vf - vl * th / 2.0) * dt
        by = (vl + vf * th / 2.0) * dt
    else:
        s, c = pmath.sincos(th)
        c1 = 1.0 - c
        bx = (vf * s - vl * c1) / w
        by = (vf * c1 + vl * s) / w
    s, c = pmath.sincos(yaw)
    return (x + c * bx - s * by, y + s * bx + c * by, wrap_angle(yaw + th))


def substeps(start: Pose, twist: Twist, dt: float) -> list[Pose]:
    """The poses :meth:`World.drive` checks for collision when ``twist`` is held for ``dt``
    from ``start``: ``n = max(1, ceil(max(dist / MAX_STEP_M, turn / MAX_STEP_RAD)))`` equal
    sub-steps of the exact arc, the last one being the pose after ``dt``."""
    dist = pmath.hypot(twist[0], twist[1]) * dt
    turn = abs(twist[2]) * dt
    n = max(1, math.ceil(max(dist / MAX_STEP_M, turn / MAX_STEP_RAD)))
    return [integrate(start, twist, dt * k / n) for k in range(1, n + 1)]


def trs_to_twist(forw_back_vel: float, left_right_vel: float, rot_vel: float) -> Twist:
    """Body twist of the TRS call ``youbot_drive(forwBackVel, leftRightVel, rotVel)``.

    In V-REP the youBot's forward axis is its local -y and the wheel motors are mounted reversed,
    so the TRS arguments are the REP-103 body twist with every sign flipped:
    ``forwBackVel < 0`` drives forward, ``leftRightVel > 0`` (the TRS demo's ``rightVel``) drives
    to the right, ``rotVel > 0`` (``rotateRightVel``) turns clockwise. Units are taken as m/s
    and rad/s (the TRS wheel-speed scaling is not reproduced).
    """
    return (-forw_back_vel, -left_right_vel, -rot_vel)


__all__ = [
    "MAX_STEP_M",
    "MAX_STEP_RAD",
    "DriveResult",
    "Pose",
    "Twist",
    "integrate",
    "limit_twist",
    "substeps",
    "trs_to_twist",
]
