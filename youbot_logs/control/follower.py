"""The seed's waypoint FIFO: pop on arrival, report "nearly empty" and blocked paths."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import pmath
from youbot_logs.config import ControlConfig
from youbot_logs.control._kernels import PAIRWISE_MAX, seed_command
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
from youbot_logs.planning._kernels import segment_free_grid, segments_free_grid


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
        self._path: F64 | None = None
        """:meth:`path` until the FIFO next changes (the compiled command reads it)."""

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
            self._path = None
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

    def drive_command(self, pose: ArrayLike) -> tuple[float, float, float]:
        """``(forward, lateral, yaw_rate)`` the seed behaviour sends: pure pursuit on
        :meth:`path` for the yaw rate, its speed capped by :meth:`speed_limit`, the omni
        composition toward :attr:`current` (the goal once the FIFO is empty).

        Compiled (:mod:`youbot_logs.control._kernels`), with the same bits as composing
        :func:`pure_pursuit`, :meth:`speed_limit` and :func:`omni_command`, which run instead
        where the kernel does not decide (a non-finite path, a FIFO longer than it sums as
        numpy does, a look-ahead that is not positive: they raise or handle it)."""
        x, y, yaw = check_pose(pose)
        cfg = self.cfg
        n = len(self._fifo)
        if cfg.lookahead > 0.0 and n <= PAIRWISE_MAX:
            if self._path is None:
                self._path = self.path()
            out = seed_command(
                x,
                y,
                yaw,
                self._path,
                n,
                self.current,
                cfg.lookahead,
                cfg.max_yaw_rate,
                cfg.speed,
            )
            if out is not None:
                return out
        v, omega, _ = pure_pursuit((x, y, yaw), self.path(), cfg)
        v = min(v, self.speed_limit((x, y, yaw)))
        fwd, lat, yaw_rate = omni_command((x, y, yaw), self.current, v, omega)
        return (float(fwd), float(lat), float(yaw_rate))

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
        arr = np.asarray(free)
        if (
            arr.dtype == np.bool_
            and arr.shape == spec.shape
            and arr.flags.c_contiguous
            and clearance >= 0.0
        ):
            return self._blocked_fast(arr, spec, x, y, clearance)
        if not segment_free(free, spec, (x, y), self._fifo[0], escape_m=clearance):
            return True
        return any(not segment_free(free, spec, a, b) for a, b in pairwise(self._fifo))

    def _blocked_fast(
        self, free: NDArray[np.bool_], spec: GridSpec, x: float, y: float, clearance: float
    ) -> bool:
        """:meth:`blocked` on a checked mask: the grid units of
        :func:`~youbot_logs.planning.segment_free` (``(p - origin + size / 2) * cells_per_m``)
        and its escape parameter, computed on floats, and the legs between FIFO waypoints in
        one call."""
        ox, oy = (float(v) for v in spec.origin_pos)
        half = spec.size_m / 2.0
        cpm = spec.cells_per_m
        fx, fy = self._fifo[0]
        length = pmath.hypot(fx - x, fy - y)
        escape_t = math.inf if length == 0.0 else clearance / length
        a = np.array([((x - ox) + half) * cpm, ((y - oy) + half) * cpm])
        b = np.array([((fx - ox) + half) * cpm, ((fy - oy) + half) * cpm])
        if not segment_free_grid(free, a, b, escape_t):
            return True
        if len(self._fifo) < 2:
            return False
        if self._path is None:
            self._path = self.path()
        g = ((self._path[1:] - np.array([ox, oy])) + half) * cpm
        return not bool(np.all(segments_free_grid(free, g[:-1], g[1:])))
