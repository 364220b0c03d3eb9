"""Holonomic path tracking for the youBot's omnidirectional base (``control.mode = "holonomic"``).

The seed composes pure pursuit's yaw rate with a body velocity toward the next waypoint: the
heading and the direction of travel are coupled, so a turn on the path is an arc and a corner is
cut. The youBot does not need that: it can move in any direction while it turns. Here the two
are decoupled:

* **Translation** follows the path: the body velocity points at the *look-ahead point*
  ``control.lookahead`` metres further along the path than the robot's projection on it (the
  projection only moves forward, so a path that doubles back is followed in order).
* **Speed** is the smallest of ``control.speed``, ``robot.max_speed``, a braking profile
  ``sqrt(v_c^2 + 2 * decel * d)`` toward each vertex ahead (``v_c`` the corner speed for its
  turn angle: ``corner_speed`` at 90 degrees, proportionally less for sharper turns, no limit
  below 20 degrees; held until the robot is a look-ahead past the vertex) and toward the goal
  (``v_c = 0``), and 0.3 m/s while the direction of travel
  lies more than 90 degrees off the heading (the scanner sees 240 degrees ahead).
* **Heading** turns toward the path's direction just ahead of the robot (so the scanner looks
  where the robot goes, and the long side of the base lies along a door it passes through), and
  toward ``final_heading`` (e.g. the frontier) within a metre of the goal, at
  ``heading_gain`` rad/s per radian, capped by ``max_yaw_rate`` and by what the yaw
  acceleration can stop in time.

The body-frame command uses the heading at the middle of the control period, so a straight
world-frame motion stays straight while the base turns. Pure functions and one small class;
:mod:`youbot_logs.pmath` for every angle.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import pmath
from youbot_logs.config import ControlConfig, RobotConfig
from youbot_logs.control.pursuit import check_path, check_pose
from youbot_logs.frames import GridSpec, wrap_angle
from youbot_logs.planning import segment_free
from youbot_logs.planning._common import to_grid_units
from youbot_logs.planning._kernels import segments_free_grid

F64 = NDArray[np.float64]

VIEW_DISTANCE = 1.0
"""Within this path distance of the goal the heading turns toward ``final_heading``, m."""
SEARCH_AHEAD = 1.0
"""How far past its last projection the tracker looks for the robot's new one, m."""
SIDEWAYS_SPEED = 0.3
"""Speed cap while the direction of travel lies more than 90 degrees off the heading, m/s."""
STRAIGHT_TURN = 0.3490658503988659
"""Turns up to this angle (20 degrees) need no slowing down."""
TANGENT_AHEAD = 0.15
"""The heading follows the path's direction this far ahead of the robot's projection, m."""


@dataclass(frozen=True)
class TrackCommand:
    """One command of :class:`PathTracker` and what it was computed from."""

    forward: float
    lateral: float
    yaw_rate: float
    lookahead: tuple[float, float]
    heading: float
    """The heading the yaw rate turns toward."""
    speed: float
    """The planar speed of the command."""


class PathTracker:
    """Follows one planned path ``(K, 2)`` GPS (start..goal) with the holonomic base."""

    def __init__(
        self,
        path: ArrayLike,
        cfg: ControlConfig,
        robot: RobotConfig,
        dt: float,
        final_heading: float | None = None,
    ) -> None:
        pts = check_path(path)
        keep = np.ones(pts.shape[0], dtype=bool)
        keep[1:] = np.any(pts[1:] != pts[:-1], axis=1)
        self.pts = np.ascontiguousarray(pts[keep])
        self.cfg = cfg
        self.robot = robot
        self.dt = float(dt)
        self.final_heading = final_heading
        seg = np.diff(self.pts, axis=0)
        self.seg_len = pmath.hypot_array(seg[:, 0], seg[:, 1]) if len(seg) else np.zeros(0)
        self.cum = np.concatenate([[0.0], np.cumsum(self.seg_len)])
        self.length = float(self.cum[-1])
        self.s = 0.0
        """Arc length of the robot's projection on the path (never decreases)."""
        self.turns = _turn_angles(self.pts)
        # plain floats for the per-step loops (the same values as the arrays)
        self._p: list[tuple[float, float]] = [(float(a), float(b)) for a, b in self.pts]
        self._cum: list[float] = [float(c) for c in self.cum]
        self._len: list[float] = [float(v) for v in self.seg_len]
        self._turn: list[float] = [float(v) for v in self.turns]

    @property
    def goal(self) -> tuple[float, float]:
        return (float(self.pts[-1, 0]), float(self.pts[-1, 1]))

    def remaining(self) -> float:
        """Path length from the robot's projection to the goal."""
        return max(0.0, self.length - self.s)

    def update(self, pose: ArrayLike) -> float:
        """Advance the projection of ``pose`` on the path; returns the remaining length."""
        x, y, _ = _pose(pose)
        if self.pts.shape[0] < 2:
            return 0.0
        i0 = max(0, bisect.bisect_right(self._cum, self.s) - 1)
        i1 = min(len(self._len), bisect.bisect_left(self._cum, self.s + SEARCH_AHEAD) + 1)
        best_d2 = math.inf
        best_s = self.s
        for i in range(i0, i1):
            ax, ay = self._p[i]
            bx, by = self._p[i + 1]
            L = self._len[i]
            if L <= 0.0:
                continue
            t = ((x - ax) * (bx - ax) + (y - ay) * (by - ay)) / (L * L)
            t = min(1.0, max(0.0, t))
            px, py = ax + t * (bx - ax), ay + t * (by - ay)
            d2 = (px - x) * (px - x) + (py - y) * (py - y)
            if d2 < best_d2:
                best_d2 = d2
                best_s = self._cum[i] + t * L
        self.s = max(self.s, best_s)
        return self.remaining()

    def point_at(self, s: float) -> tuple[float, float]:
        """The path point at arc length ``s`` (clamped to the path)."""
        if self.pts.shape[0] < 2 or s >= self.length:
            return self.goal
        if s <= 0.0:
            return self._p[0]
        i = max(0, bisect.bisect_right(self._cum, s) - 1)
        i = min(i, len(self._len) - 1)
        t = (s - self._cum[i]) / self._len[i]
        (ax, ay), (bx, by) = self._p[i], self._p[i + 1]
        return (ax + t * (bx - ax), ay + t * (by - ay))

    def tangent(self, s: float) -> float:
        """Direction (radians) of the path segment at arc length ``s`` (clamped)."""
        if self.pts.shape[0] < 2:
            return 0.0
        i = bisect.bisect_right(self._cum, min(max(s, 0.0), self.length)) - 1
        i = min(max(i, 0), len(self._len) - 1)
        (ax, ay), (bx, by) = self._p[i], self._p[i + 1]
        return pmath.atan2(by - ay, bx - ax)

    def speed_limit(self, pose: ArrayLike) -> float:
        """The speed profile at the robot's projection (module docstring)."""
        x, y, _ = _pose(pose)
        cfg = self.cfg
        v = min(cfg.speed, self.robot.max_speed)
        gx, gy = self.goal
        to_goal = self.remaining() + pmath.hypot(*self._offset(x, y))
        v = min(v, math.sqrt(2.0 * cfg.decel * to_goal), 2.0 * to_goal)
        for j in range(1, len(self._p) - 1):
            d = self._cum[j] - self.s
            if d < -cfg.lookahead:
                continue  # the corner is behind the look-ahead point: taken
            if d > 3.0:
                break
            phi = self._turn[j]
            if phi <= STRAIGHT_TURN:
                continue
            vc = cfg.corner_speed * (0.5 * pmath.PI) / phi
            v = min(v, math.sqrt(vc * vc + 2.0 * cfg.decel * max(d, 0.0)))
        del gx, gy
        return max(0.0, v)

    def _offset(self, x: float, y: float) -> tuple[float, float]:
        px, py = self.point_at(self.s)
        return (x - px, y - py)

    def command(self, pose: ArrayLike) -> TrackCommand:
        """The body twist for this control period (module docstring)."""
        x, y, yaw = _pose(pose)
        cfg = self.cfg
        lx, ly = self.point_at(self.s + cfg.lookahead)
        dx, dy = lx - x, ly - y
        dist = pmath.hypot(dx, dy)
        v = self.speed_limit((x, y, yaw))
        if dist < 1e-6:
            v = 0.0
        travel = pmath.atan2(dy, dx) if dist >= 1e-6 else yaw
        near_goal = self.remaining() <= VIEW_DISTANCE
        if near_goal and self.final_heading is not None:
            heading = self.final_heading
        elif v > 0.05:
            heading = self.tangent(self.s + TANGENT_AHEAD)
        else:
            heading = yaw
        if v > 0.0 and abs(wrap_angle(travel - yaw)) > 0.5 * pmath.PI:
            v = min(v, SIDEWAYS_SPEED)
        err = wrap_angle(heading - yaw)
        w = cfg.heading_gain * err
        stop = math.sqrt(2.0 * 0.75 * self.robot.max_yaw_accel * abs(err))
        limit = min(cfg.max_yaw_rate, self.robot.max_yaw_rate, stop)
        w = min(max(w, -limit), limit)
        if dist >= 1e-6 and v > 0.0:
            vx, vy = v * dx / dist, v * dy / dist
        else:
            vx, vy = 0.0, 0.0
        s, c = pmath.sincos(yaw + 0.5 * w * self.dt)
        fwd = c * vx + s * vy
        lat = -s * vx + c * vy
        return TrackCommand(float(fwd), float(lat), float(w), (lx, ly), float(heading), float(v))

    def blocked(
        self, free: ArrayLike, spec: GridSpec, pose: ArrayLike, *, clearance: float
    ) -> bool:
        """Whether the path ahead crosses a non-free cell of ``free``: the leg from the robot to
        the next vertex past its projection (leading non-free cells within ``clearance`` of the
        robot ignored: it may stand in an inflated margin), then every later leg."""
        x, y, _ = check_pose(pose)
        if self.pts.shape[0] < 2 or self.remaining() <= 0.0:
            return False
        j = int(np.searchsorted(self.cum, self.s, side="right"))
        j = min(j, self.pts.shape[0] - 1)
        if not segment_free(free, spec, (x, y), self.pts[j], escape_m=clearance):
            return True
        rest = self.pts[j:]
        if rest.shape[0] < 2:
            return False
        grid = np.ascontiguousarray(free)
        g = to_grid_units(spec, rest)
        return not bool(np.all(segments_free_grid(grid, g[:-1], g[1:])))


def _pose(pose: ArrayLike) -> tuple[float, float, float]:
    """A finite ``(x, y, yaw)``: a tuple of floats as it is, anything else checked."""
    if isinstance(pose, tuple) and len(pose) == 3:
        x, y, yaw = (float(v) for v in pose)
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw):
            return (x, y, yaw)
    return check_pose(pose)


def _turn_angles(pts: F64) -> F64:
    """Turn angle (radians, 0..pi) of the path at each vertex (0 at both ends)."""
    out = np.zeros(pts.shape[0])
    for j in range(1, pts.shape[0] - 1):
        a = pts[j] - pts[j - 1]
        b = pts[j + 1] - pts[j]
        h1 = pmath.atan2(float(a[1]), float(a[0]))
        h2 = pmath.atan2(float(b[1]), float(b[0]))
        out[j] = abs(wrap_angle(h2 - h1))
    return out


__all__ = ["PathTracker", "TrackCommand"]
