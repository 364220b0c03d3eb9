"""The seed's waypoint FIFO: pop on arrival, report "nearly empty" and blocked paths."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from numpy.typing import ArrayLike

from youbot_logs import pmath
from youbot_logs.config import ControlConfig
from youbot_logs.control.pursuit import (
    F64,
    approach_speed,
    check_path,
    check_pose,
    omni_command,
    pure_pursuit,
)
from youbot_logs.frames import GridSpec, polyline_length
from youbot_logs.planning import DEFAULT_SNAP_RADIUS, segment_free


@dataclass(frozen=True)
class FollowerStatus:
    """What one :meth:`WaypointFollower.update` did and what the caller should do next."""

    popped: tuple[tuple[float, float], ...]
    """The waypoints this update popped, in order (empty: none)."""
    remaining: int
    """Waypoints left in the FIFO (the current target included)."""
    goal_reached: bool
    """The FIFO is empty: the last waypoint was reached."""
    nearly_empty: bool
    """This update popped a waypoint and left ``<= replan_remaining``: the seed's "clear and
    re-plan" (also True on the update that reaches the goal)."""


@dataclass(frozen=True)
class Command:
    """One control command and the points it was computed from."""

    forward: float
    lateral: float
    yaw_rate: float
    target: tuple[float, float]
    """The FIFO front the body velocity points at."""
    lookahead: tuple[float, float]
    """The pure-pursuit look-ahead point the yaw rate turns toward."""


class WaypointFollower:
    """A FIFO of waypoints built from a planned path ``(K, 2)`` GPS (start..goal).

    ``path[0]`` is where the robot stood when the plan was made: it becomes the *previous*
    waypoint and the FIFO holds ``path[1:]`` (a one-point path: that point). Driving, per control
    step: :meth:`update` (pop), :meth:`command` (what to send), and on map updates
    :meth:`blocked` (re-plan when True).
    """

    def __init__(self, path: ArrayLike, cfg: ControlConfig) -> None:
        pts = check_path(path)
        self.cfg = cfg
        self._prev: tuple[float, float] = (float(pts[0, 0]), float(pts[0, 1]))
        rest = pts[1:] if pts.shape[0] >= 2 else pts
        self._fifo: deque[tuple[float, float]] = deque((float(a), float(b)) for a, b in rest)
        self.goal: tuple[float, float] = (float(pts[-1, 0]), float(pts[-1, 1]))

    @property
    def remaining(self) -> int:
        """Waypoints left (the current target included)."""
        return len(self._fifo)

    @property
    def target(self) -> tuple[float, float] | None:
        """The FIFO front (the current intermediate target); None once the goal is reached."""
        return self._fifo[0] if self._fifo else None

    @property
    def current(self) -> tuple[float, float]:
        """The FIFO front the body velocity points at; the goal once the FIFO is empty."""
        return self._fifo[0] if self._fifo else self.goal

    def path(self) -> F64:
        """The remaining path: the last waypoint passed, then the FIFO."""
        return np.array([self._prev, *self._fifo], dtype=np.float64)

    def remaining_path(self, pose: ArrayLike | None = None) -> F64:
        """The path pure pursuit follows: :meth:`path` (the planned legs, not a leg from the
        robot; ``pose`` is accepted for symmetry with :meth:`speed_limit` and not used)."""
        if pose is not None:
            check_pose(pose)
        return self.path()

    def update(self, pose: ArrayLike) -> FollowerStatus:
        """Pop every leading waypoint within ``cfg.waypoint_radius`` of the robot."""
        x, y, _ = check_pose(pose)
        popped: list[tuple[float, float]] = []
        while self._fifo:
            fx, fy = self._fifo[0]
            if pmath.hypot(fx - x, fy - y) > self.cfg.waypoint_radius:
                break
            self._prev = self._fifo.popleft()
            popped.append(self._prev)
        left = len(self._fifo)
        return FollowerStatus(
            popped=tuple(popped),
            remaining=left,
            goal_reached=left == 0,
            nearly_empty=bool(popped) and left <= self.cfg.replan_remaining,
        )

    def remaining_length(self, pose: ArrayLike) -> float:
        """Path length left: robot -> FIFO front -> ... -> goal (0 once the goal is reached)."""
        x, y, _ = check_pose(pose)
        if not self._fifo:
            return 0.0
        pts = np.array([(x, y), *self._fifo], dtype=np.float64)
        return polyline_length(pts)

    def speed_limit(self, pose: ArrayLike) -> float:
        """:func:`approach_speed` of ``cfg.speed`` on the remaining length (slow near the goal)."""
        return approach_speed(self.cfg.speed, self.remaining_length(pose), self.cfg)

    def command(self, pose: ArrayLike) -> Command:
        """Pure pursuit on :meth:`path` for the yaw rate, the seed's omni composition toward the
        FIFO front, and :func:`approach_speed` on the remaining length. Goal reached: zeros."""
        x, y, yaw = check_pose(pose)
        if not self._fifo:
            return Command(0.0, 0.0, 0.0, self.goal, self.goal)
        v, omega, look = pure_pursuit((x, y, yaw), self.path(), self.cfg)
        v = min(v, self.speed_limit((x, y, yaw)))
        front = self._fifo[0]
        fwd, lat, yaw_rate = omni_command((x, y, yaw), front, v, omega)
        return Command(fwd, lat, yaw_rate, front, look)

    def blocked(
        self,
        free: ArrayLike,
        spec: GridSpec,
        pose: ArrayLike,
        *,
        clearance: float = DEFAULT_SNAP_RADIUS,
    ) -> bool:
        """Whether the remaining path crosses a non-free cell of ``free`` (then re-plan).

        Checks the leg robot -> FIFO front and every leg between FIFO waypoints with
        :func:`~youbot_logs.planning.segment_free`. On the robot's own leg the leading non-free
        cells within ``clearance`` of the robot are ignored (the robot may stand in an inflated
        margin, the planner's snap rule; default the robot radius). Goal reached: False.
        """
        x, y, _ = check_pose(pose)
        if not self._fifo:
            return False
        if not segment_free(free, spec, (x, y), self._fifo[0], escape_m=clearance):
            return True
        return any(not segment_free(free, spec, a, b) for a, b in pairwise(self._fifo))
