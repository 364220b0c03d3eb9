"""The better stack's explore behaviour (``explore.strategy = "frontier"``).

A small state machine over the map, like
:class:`~youbot_logs.recorder.behaviour.SeedBehaviour` (same step interface, same events for
what both do), with what the seed lacks:

* **Targets** from frontiers (:func:`~youbot_logs.explore.analyze_frontiers`): scored by the
  information gain at the goal (``explore.frontier_info_weight``), the frontier's length, a
  corner bonus and a penalty near the targets reached so far, against the travel distance
  over the inflated map. With ``frontier_period_s`` > 0 (the best preset: 1 s) they are
  re-scored that often while driving; the current one is kept unless a new one scores
  ``frontier_hysteresis_m`` more (no dithering), and dropped at once when its frontier is gone
  (seen from on the way). With 0 (the default) a target is kept until it is reached.
* **Set aside, not given up**: a target whose plan fails, that the robot gets no closer to for
  ``frontier_progress_s``, or whose frontier is still there when the robot stands on it, is set
  aside for ``frontier_retry_s`` (doubled at each retry) together with the candidates within
  ``frontier_aside_radius_m``; when only set-aside targets are left they are all retried. The
  session ends ``explored`` exactly when the analysis finds no frontier the robot can reach
  over the inflated map (never ``no_target`` while one is left).
* **Planning** through :func:`youbot_logs.stack.plan` (``planner.kind``: the A* threads any door
  the inflation leaves open) on the :class:`~youbot_logs.stack.NavigationGrid` kept up to date
  scan by scan; the path is re-planned to the same target when the map blocks it.
* **Driving** with :class:`~youbot_logs.control.holonomic.PathTracker` (``control.mode =
  "holonomic"``; the seed's pure pursuit otherwise), facing the frontier on arrival, and
  through :func:`~youbot_logs.control.guard.guard_command` (``control.guard``), which never
  sends a command whose stopping sweep touches a scan hit, an occupied (or once occupied) cell
  or a cell never seen that the base has not driven over.

No simulator, no files; no randomness (the frontier choice and the A* are deterministic; a PRM
plan draws from the generator its request names, as in the seed).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from youbot_logs import pmath, stack
from youbot_logs import rng as rngmod
from youbot_logs.config import Config
from youbot_logs.control import WaypointFollower, omni_command, pure_pursuit
from youbot_logs.control.guard import blocked_cells, guard_command, mark_swept
from youbot_logs.control.holonomic import PathTracker
from youbot_logs.control.kinematics import Twist, limit_twist
from youbot_logs.control.safety import safe_command
from youbot_logs.explore import FrontierAnalysis, FrontierParams, analyze_frontiers
from youbot_logs.frames import GridSpec, wrap_angle
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.mapping.levels import logodds_level
from youbot_logs.planning._kernels import grid_astar
from youbot_logs.recorder.behaviour import PlanOutcome, StepOutput, plan_details

Pose = tuple[float, float, float]
Command = tuple[float, float, float]

PROGRESS_M = 0.3
"""Getting this much closer (path length) to the target counts as progress."""
ARRIVAL_DWELL_S = 1.0
"""On arrival, at most this long to turn toward the frontier before judging it."""
ALIGNED_RAD = 0.2
"""Heading error below which the robot faces the frontier on arrival."""
GUARD_REPLAN_S = 1.0
"""Braking by the guard this long re-plans the path from where the robot stands."""
GUARD_ASIDE_S = 4.0
"""Braking by the guard this long sets the target aside."""
GUARD_WINDOW_M = 1.5
"""Half side of the window of map cells the guard is given, m."""
MAX_PLAN_TRIES = 5
"""Candidates tried (best first) in one step when their plans fail."""
LOOK_AROUND_RATE = 0.5
PROBE_DWELL_S = 2.0
"""At a probe (a place short of what blocks the way to a frontier): how long to look."""
PROBE_AHEAD = 3
"""A probe looks toward the cell this many steps past it on the blocked way."""
"""Yaw rate of the turn in place when no traversable cell is near the robot, rad/s."""


@dataclass
class _Goal:
    target: tuple[float, float]
    look: float | None
    score: float
    chosen_k: int
    best_remaining: float
    progress_k: int
    arrived_k: int = -1
    probe: bool = False
    """Not a candidate of the frontier analysis: a frontier found over the less inflated map,
    or a place to look at a blocked way to one from."""
    narrow: bool = False
    """The current path was found over the map inflated by ``planner.narrow_radius_m``."""


@dataclass
class _Aside:
    x: float
    y: float
    until_k: int
    tries: int


class _SeedDrive:
    """The seed's waypoint FIFO and pure pursuit behind the tracker interface."""

    def __init__(self, path: NDArray[np.float64], cfg: Config) -> None:
        self.cfg = cfg
        self.follower = WaypointFollower(path, cfg.control)
        self.goal = self.follower.goal

    def update(self, pose: Pose) -> float:
        self.follower.update(pose)
        return self.follower.remaining_length(pose)

    def reached(self, pose: Pose) -> bool:
        return self.follower.remaining == 0

    def command(self, pose: Pose) -> Command:
        f = self.follower
        if f.remaining == 0:
            return (0.0, 0.0, 0.0)
        v, omega, _ = pure_pursuit(pose, f.remaining_path(pose), self.cfg.control)
        v = min(v, f.speed_limit(pose))
        fwd, lat, w = omni_command(pose, f.current, v, omega)
        return (float(fwd), float(lat), float(w))

    def blocked(self, nav: NDArray[np.bool_], grid: OccupancyGrid, pose: Pose) -> bool:
        return self.follower.blocked(nav, grid.spec, pose, clearance=self.cfg.robot.radius)


class _HoloDrive:
    """:class:`PathTracker` behind the tracker interface."""

    def __init__(self, path: NDArray[np.float64], cfg: Config, look: float | None) -> None:
        self.cfg = cfg
        self.tracker = PathTracker(path, cfg.control, cfg.robot, cfg.sim.dt, final_heading=look)
        self.goal = self.tracker.goal

    def update(self, pose: Pose) -> float:
        return self.tracker.update(pose)

    def reached(self, pose: Pose) -> bool:
        gx, gy = self.goal
        near = pmath.hypot(pose[0] - gx, pose[1] - gy) <= self.cfg.control.waypoint_radius
        return near and self.tracker.remaining() <= self.cfg.control.waypoint_radius

    def command(self, pose: Pose) -> Command:
        c = self.tracker.command(pose)
        return (c.forward, c.lateral, c.yaw_rate)

    def blocked(self, nav: NDArray[np.bool_], grid: OccupancyGrid, pose: Pose) -> bool:
        return self.tracker.blocked(nav, grid.spec, pose, clearance=self.cfg.robot.radius)


_Drive = _SeedDrive | _HoloDrive


class FrontierBehaviour:
    """Frontier targets, set-aside and retry, plans, holonomic driving and the guard."""

    def __init__(self, cfg: Config, seed: int) -> None:
        self.cfg = cfg
        self.seed = seed
        self.dt = cfg.sim.dt
        self.k = 0
        """Control steps decided so far."""
        self.target_counter = 0
        self.plan_counter = 0
        self.plans_ok = 0
        self.plans_failed = 0
        self.safety_stops = 0
        self.guard_brakes = 0
        self.visited: list[tuple[float, float]] = []
        self.aside: list[_Aside] = []
        self.goal: _Goal | None = None
        self.drive: _Drive | None = None
        self.nav: stack.NavigationGrid | None = None
        self.swept: NDArray[np.bool_] | None = None
        self.ever: NDArray[np.bool_] | None = None
        self.twist: Twist = (0.0, 0.0, 0.0)
        self.last_eval_k = -(10**9)
        self.braking = 0
        self.looking = False
        e = cfg.explore
        self.period = max(1, round(e.frontier_period_s / self.dt)) if e.frontier_period_s else 0
        self.progress_steps = max(1, round(e.frontier_progress_s / self.dt))
        self.retry_steps = max(1, round(e.frontier_retry_s / self.dt))

    @property
    def params(self) -> FrontierParams:
        """The frontier analysis's parameters (``explore.frontier_*``; built from the
        configuration, not state: a checkpoint holds none of it)."""
        return FrontierParams.from_config(self.cfg)

    # -- map-derived state -------------------------------------------------------------------

    def _sense(self, grid: OccupancyGrid, pose: Pose, scanned: bool) -> None:
        spec = grid.spec
        if self.nav is None:
            self.nav = stack.NavigationGrid(grid, self.cfg)
            self.swept = np.zeros(spec.shape, dtype=np.bool_)
            self.ever = grid.logodds > self._memory_levels[0]
            # the robot can turn where it was placed (an assumption every scene generator keeps):
            # the disc its footprint, grown by the guard's margin, sweeps there counts as driven
            m = self.cfg.control.guard_margin
            r = pmath.hypot(self.cfg.robot.length / 2.0 + m, self.cfg.robot.width / 2.0 + m)
            self._mark_disc(spec, pose, r + spec.resolution)
        elif scanned:
            y0, y1, x0, x1 = self.nav.update(grid, pose)
            assert self.ever is not None
            win = grid.logodds[y0:y1, x0:x1]
            remember, forget = self._memory_levels
            self.ever[y0:y1, x0:x1] |= win > remember
            if forget is not None:
                self.ever[y0:y1, x0:x1] &= win > forget
        self._mark_footprint(spec, pose)

    @property
    def _memory_levels(self) -> tuple[int, int | None]:
        """The guard's memory: a cell is remembered above the first level, forgotten at or
        below the second (None: never) (``control.guard_memory_p``, ``guard_forget_p``)."""
        c = self.cfg.control
        remember = logodds_level(c.guard_memory_p) if c.guard_memory_p > 0.5 else 0
        forget = logodds_level(c.guard_forget_p) if c.guard_forget_p > 0.0 else None
        return remember, forget

    def _mark_disc(self, spec: GridSpec, pose: Pose, radius: float) -> None:
        assert self.swept is not None
        mark_swept(self.swept, spec, pose, radius=radius)

    def _mark_footprint(self, spec: GridSpec, pose: Pose) -> None:
        """Cells lying under the base (their centre inside the footprint shrunk by half a cell)
        are known free: the base stands on them."""
        assert self.swept is not None
        robot = self.cfg.robot
        mark_swept(
            self.swept,
            spec,
            pose,
            half_length=robot.length / 2.0 - 0.5 * spec.resolution,
            half_width=robot.width / 2.0 - 0.5 * spec.resolution,
        )

    def _guard_cells(self, grid: OccupancyGrid, pose: Pose) -> NDArray[np.float64]:
        assert self.swept is not None and self.ever is not None
        return blocked_cells(
            grid.logodds, self.ever, self.swept, grid.spec, (pose[0], pose[1]), GUARD_WINDOW_M
        )

    # -- decisions -----------------------------------------------------------------------------

    def _analyze(self, grid: OccupancyGrid, pose: Pose) -> FrontierAnalysis:
        assert self.nav is not None
        return analyze_frontiers(
            grid.classes(),
            grid.spec,
            pose,
            self.nav.free,
            self.params,
            visited=np.asarray(self.visited, dtype=np.float64).reshape(-1, 2),
        )

    def _path_free(self, grid: OccupancyGrid) -> NDArray[np.bool_]:
        """The traversable mask the current path was planned over."""
        assert self.nav is not None and self.goal is not None
        if not self.goal.narrow:
            return self.nav.free
        pl = self.cfg.planner
        return grid.traversable(pl.narrow_radius_m, pl.unknown_is_free)

    def _is_aside(self, x: float, y: float) -> bool:
        r = self.cfg.explore.frontier_aside_radius_m
        return any(a.until_k > self.k and pmath.hypot(a.x - x, a.y - y) <= r for a in self.aside)

    def _set_aside(self, target: tuple[float, float], out: StepOutput, why: str) -> None:
        tries = 1
        for a in self.aside:
            if pmath.hypot(a.x - target[0], a.y - target[1]) <= 1e-9:
                tries = a.tries + 1
                self.aside.remove(a)
                break
        until = self.k + self.retry_steps * (1 << min(tries - 1, 10))
        self.aside.append(_Aside(target[0], target[1], until, tries))
        out.events.append(
            (
                "target_aside",
                {
                    "target": list(target),
                    "why": why,
                    "tries": tries,
                    "retry_at": until * self.dt,
                },
            )
        )

    def _order(self, fa: FrontierAnalysis) -> list[int]:
        """Eligible candidates, best score first (ties: lower row), not set aside; all of them
        (retried) when every one is set aside."""
        rows = [int(i) for i in np.flatnonzero(np.isfinite(fa.score))]
        rows.sort(key=lambda i: (-float(fa.score[i]), i))
        free = [i for i in rows if not self._is_aside(*(float(v) for v in fa.targets[i]))]
        if free or not rows:
            return free
        for a in self.aside:
            a.until_k = min(a.until_k, self.k)
        return rows

    def _match(self, fa: FrontierAnalysis) -> int | None:
        """The candidate that is the current target (its goal within the aside radius)."""
        if self.goal is None or fa.targets.shape[0] == 0:
            return None
        gx, gy = self.goal.target
        d = pmath.hypot_array(fa.targets[:, 0] - gx, fa.targets[:, 1] - gy)
        ok = np.isfinite(fa.score) & (d <= self.cfg.explore.frontier_aside_radius_m)
        if not np.any(ok):
            return None
        return int(np.flatnonzero(ok)[np.argmin(d[ok])])

    def _retarget(
        self,
        grid: OccupancyGrid,
        pose: Pose,
        out: StepOutput,
        why: str,
        fa: FrontierAnalysis | None = None,
    ) -> None:
        self.goal = None
        self.drive = None
        if fa is None:
            fa = self._analyze(grid, pose)
        self.last_eval_k = self.k
        if fa.start_cell is None:
            if not self.looking:
                out.events.append(("look_around", {"pose": list(pose)}))
            self.looking = True
            return
        self.looking = False
        if fa.targets.shape[0] == 0:
            if fa.pieces and self._probe(grid, pose, out, why):
                return
            out.events.append(("explored", {"clusters": fa.clusters, "pieces": fa.pieces}))
            out.done = "explored"
            return
        for row in self._order(fa)[:MAX_PLAN_TRIES]:
            if self._take(grid, pose, out, fa, row, why):
                return

    def _probe(self, grid: OccupancyGrid, pose: Pose, out: StepOutput, why: str) -> bool:
        """Frontiers are left but no path reaches them: before the session may end
        ``explored``, look for them over the map inflated by ``explore.frontier_verify_radius_m``
        (a noisy scanner's phantom hits narrow doors), and drive to the last cell of such a way
        that the robot can reach, facing what blocks it, so that close scans can free it. Each
        place is tried ``explore.frontier_probe_tries`` times. False: nothing to try (the claim
        stands)."""
        e = self.cfg.explore
        if e.frontier_verify_radius_m <= 0 or e.frontier_probe_tries <= 0:
            return False
        assert self.nav is not None
        relaxed = grid.traversable(e.frontier_verify_radius_m, self.cfg.planner.unknown_is_free)
        fa = analyze_frontiers(
            grid.classes(),
            grid.spec,
            pose,
            relaxed,
            dataclasses.replace(self.params, snap_m=e.frontier_verify_radius_m),
            visited=np.asarray(self.visited, dtype=np.float64).reshape(-1, 2),
        )
        if fa.start_cell is None or fa.targets.shape[0] == 0:
            return False
        tries = 0
        spec = grid.spec
        w = spec.cells
        rows = [int(i) for i in np.flatnonzero(np.isfinite(fa.score))]
        rows.sort(key=lambda i: (-float(fa.score[i]), i))
        for row in rows:
            if self.cfg.planner.narrow_radius_m > 0 and self._take_relaxed(
                grid, pose, out, fa, row, why
            ):
                return True
            path = grid_astar(
                relaxed, fa.start_cell, (int(fa.goals[row, 0]), int(fa.goals[row, 1]))
            )
            if path.size == 0:
                continue
            blocked = np.flatnonzero(~self.nav.free.ravel()[path])
            if blocked.size == 0:
                continue  # reachable after all (the analysis will find it)
            i = int(blocked[0])
            here = int(path[max(i - 1, 0)])
            ahead = int(path[min(i + PROBE_AHEAD - 1, path.size - 1)])
            px, py = (float(v) for v in spec.cell_to_gps(np.array([here % w, here // w])))
            ax, ay = (float(v) for v in spec.cell_to_gps(np.array([ahead % w, ahead // w])))
            if self._probe_spent(px, py):
                continue
            counter = self.target_counter
            self.target_counter += 1
            out.goal = (px, py)
            look = pmath.atan2(ay - py, ax - px) if (ax, ay) != (px, py) else None
            out.events.append(
                (
                    "target_chosen",
                    {
                        "target": [px, py],
                        "strategy": "probe",
                        "candidates": fa.eligible,
                        "frontier": [float(v) for v in fa.targets[row]],
                        "blocked_at": [ax, ay],
                        "why": why,
                        "seed": [self.seed, rngmod.PURPOSES["target"], counter],
                    },
                )
            )
            self.goal = _Goal((px, py), look, -math.inf, self.k, math.inf, self.k, probe=True)
            if self._plan(grid, pose, out, why):
                return True
            self._set_aside((px, py), out, "plan_failed")
            self.goal = None
            tries += 1
            if tries >= MAX_PLAN_TRIES:
                break
        return False

    def _take_relaxed(
        self,
        grid: OccupancyGrid,
        pose: Pose,
        out: StepOutput,
        fa: FrontierAnalysis,
        row: int,
        why: str,
    ) -> bool:
        """Go to candidate ``row`` of the analysis over the less inflated map when a plan (over
        ``planner.narrow_radius_m``'s inflation where the robot's is closed) reaches it."""
        target = (float(fa.targets[row, 0]), float(fa.targets[row, 1]))
        if self._probe_spent(*target):
            return False
        cx, cy = (float(v) for v in fa.centroids[row])
        look = pmath.atan2(cy - target[1], cx - target[0]) if (cx, cy) != target else None
        counter = self.target_counter
        self.target_counter += 1
        out.goal = target
        out.events.append(
            (
                "target_chosen",
                {
                    "target": list(target),
                    "strategy": "narrow",
                    "candidates": fa.eligible,
                    "score": float(fa.score[row]),
                    "why": why,
                    "seed": [self.seed, rngmod.PURPOSES["target"], counter],
                },
            )
        )
        self.goal = _Goal(target, look, -math.inf, self.k, math.inf, self.k, probe=True)
        if self._plan(grid, pose, out, why):
            return True
        self._set_aside(target, out, "plan_failed")
        self.goal = None
        return False

    def _probe_spent(self, x: float, y: float) -> bool:
        """A probe at ``(x, y)`` is set aside, or places within the aside radius were tried
        ``explore.frontier_probe_tries`` times in all."""
        r = self.cfg.explore.frontier_aside_radius_m
        near = [a for a in self.aside if pmath.hypot(a.x - x, a.y - y) <= r]
        tries = sum(a.tries for a in near)
        return tries >= self.cfg.explore.frontier_probe_tries or any(
            a.until_k > self.k for a in near
        )

    def _take(
        self,
        grid: OccupancyGrid,
        pose: Pose,
        out: StepOutput,
        fa: FrontierAnalysis,
        row: int,
        why: str,
    ) -> bool:
        target = (float(fa.targets[row, 0]), float(fa.targets[row, 1]))
        cx, cy = (float(v) for v in fa.centroids[row])
        look = (
            pmath.atan2(cy - target[1], cx - target[0])
            if (cx, cy) != target and self.cfg.control.mode == "holonomic"
            else None
        )
        counter = self.target_counter
        self.target_counter += 1
        out.goal = target
        out.events.append(
            (
                "target_chosen",
                {
                    "target": list(target),
                    "strategy": "frontier",
                    "candidates": fa.eligible,
                    "score": float(fa.score[row]),
                    "info_m2": float(fa.info_m2[row]),
                    "travel_m": float(fa.travel_m[row]),
                    "why": why,
                    "seed": [self.seed, rngmod.PURPOSES["target"], counter],
                },
            )
        )
        self.goal = _Goal(target, look, float(fa.score[row]), self.k, math.inf, self.k)
        if self._plan(grid, pose, out, why):
            return True
        self._set_aside(target, out, "plan_failed")
        self.goal = None
        return False

    def _plan(self, grid: OccupancyGrid, pose: Pose, out: StepOutput, why: str) -> bool:
        assert self.goal is not None and self.nav is not None
        req = stack.PlanRequest(
            start=(pose[0], pose[1]),
            goal=self.goal.target,
            seed=self.seed,
            counter=self.plan_counter,
            scans=grid.scans_inserted,
        )
        self.plan_counter += 1
        result = stack.plan(grid, self.cfg, req, free=self.nav.free)
        out.plans.append(PlanOutcome(req, result))
        kind = "plan_ok" if result.ok else "plan_failed"
        out.events.append((kind, plan_details(req, result, why)))
        if result.attempts > 1:
            out.events.append(
                (
                    "nodes_added",
                    {
                        "counter": req.counter,
                        "added": (result.attempts - 1) * self.cfg.planner.extra_nodes,
                        "nodes": len(result.nodes),
                    },
                )
            )
        if not result.ok:
            self.plans_failed += 1
            self.drive = None
            return False
        self.plans_ok += 1
        self.goal.narrow = result.reason.startswith(stack.NARROW)
        if self.cfg.control.mode == "holonomic":
            self.drive = _HoloDrive(result.waypoints, self.cfg, self.goal.look)
        else:
            self.drive = _SeedDrive(result.waypoints, self.cfg)
        return True

    def _reevaluate(self, grid: OccupancyGrid, pose: Pose, out: StepOutput) -> None:
        """Re-score the frontiers; switch targets when the current one is gone or beaten by
        more than the hysteresis."""
        assert self.goal is not None
        fa = self._analyze(grid, pose)
        self.last_eval_k = self.k
        if fa.start_cell is None:
            return  # keep driving: the path leads back into traversable space
        if fa.targets.shape[0] == 0:
            if not self.goal.probe:
                self._retarget(grid, pose, out, "explored", fa)
            return
        e = self.cfg.explore
        cur = self._match(fa)
        order = self._order(fa)
        if not order:
            return
        best = order[0]
        if cur is None:
            out.events.append(("replan", {"why": "frontier_gone"}))
            self._retarget(grid, pose, out, "frontier_gone", fa)
        elif best != cur and fa.score[best] > fa.score[cur] + e.frontier_hysteresis_m:
            out.events.append(("replan", {"why": "better_target"}))
            self._retarget(grid, pose, out, "better_target", fa)
        else:
            self.goal.score = float(fa.score[cur])

    def _follow(self, grid: OccupancyGrid, pose: Pose, scanned: bool, out: StepOutput) -> None:
        assert self.goal is not None and self.drive is not None and self.nav is not None
        goal = self.goal
        remaining = self.drive.update(pose)
        if remaining < goal.best_remaining - PROGRESS_M:
            goal.best_remaining = remaining
            goal.progress_k = self.k
        if self.drive.reached(pose):
            if goal.arrived_k < 0:
                goal.arrived_k = self.k
                if not goal.probe:
                    self.visited.append(goal.target)
                out.events.append(("target_reached", {"target": list(goal.target)}))
            aligned = goal.look is None or abs(wrap_angle(goal.look - pose[2])) <= ALIGNED_RAD
            dwell = (self.k - goal.arrived_k) * self.dt
            if goal.probe and dwell >= PROBE_DWELL_S:
                self._set_aside(goal.target, out, "probed")
                self._retarget(grid, pose, out, "probed")
            elif not goal.probe and (aligned or dwell >= ARRIVAL_DWELL_S):
                fa = self._analyze(grid, pose)
                if self._match(fa) is not None:
                    self._set_aside(goal.target, out, "unresolved")
                self._retarget(grid, pose, out, "goal_reached", fa)
            return
        if self.k - goal.progress_k > self.progress_steps:
            self._set_aside(goal.target, out, "no_progress")
            self._retarget(grid, pose, out, "no_progress")
            return
        if self.braking * self.dt >= GUARD_ASIDE_S:
            self.braking = 0
            self._set_aside(goal.target, out, "guard")
            self._retarget(grid, pose, out, "guard")
            return
        replan = None
        if scanned and self.drive.blocked(self._path_free(grid), grid, pose):
            replan = "blocked"
        elif self.braking > 0 and self.braking % max(1, round(GUARD_REPLAN_S / self.dt)) == 0:
            replan = "guard"
        if replan is not None:
            out.events.append(("replan", {"why": replan}))
            if not self._plan(grid, pose, out, replan):
                self._set_aside(goal.target, out, "plan_failed")
                self._retarget(grid, pose, out, replan)
            return
        if scanned and self.period and self.k - self.last_eval_k >= self.period:
            self._reevaluate(grid, pose, out)

    # -- the step ------------------------------------------------------------------------------

    def step(
        self,
        grid: OccupancyGrid,
        pose: Pose,
        scanned: bool,
        obstacles: NDArray[np.float64] | None = None,
        guard_pose: Pose | None = None,
    ) -> StepOutput:
        """Decide one control step at ``pose`` on the current map (``obstacles``: recent scan
        hits in the world frame, for the guard or the seed's safety layer; ``guard_pose``: where
        the base is by the freshest inputs when that is not ``pose``, as a fix held between two
        readings lags it, for the guard's sweeps; see
        :meth:`~youbot_logs.localization.localizer.Localizer.ahead`)."""
        out = StepOutput()
        self._sense(grid, pose, scanned)
        if self.goal is None or self.drive is None:
            idle = self.period or max(1, round(1.0 / self.dt))  # retry a search once a second
            if self.plan_counter == 0 or self.k - self.last_eval_k >= idle:
                self._retarget(grid, pose, out, "start" if self.plan_counter == 0 else "no_path")
        else:
            self._follow(grid, pose, scanned, out)
        if out.done is None:
            out.command = self._command(grid, pose, out, obstacles, guard_pose)
        self.k += 1
        return out

    def _command(
        self,
        grid: OccupancyGrid,
        pose: Pose,
        out: StepOutput,
        obstacles: NDArray[np.float64] | None,
        guard_pose: Pose | None = None,
    ) -> Command:
        cfg = self.cfg
        if self.drive is not None:
            cmd = self.drive.command(pose)
        elif self.looking:
            cmd = (0.0, 0.0, LOOK_AROUND_RATE)
        else:
            cmd = (0.0, 0.0, 0.0)
        pts = np.zeros((0, 2)) if obstacles is None else obstacles
        at = pose if guard_pose is None else guard_pose
        if cfg.control.guard:
            res = guard_command(
                at,
                self.twist,
                cmd,
                pts,
                self._guard_cells(grid, at),
                cell_size=grid.spec.resolution,
                robot=cfg.robot,
                margin=cfg.control.guard_margin,
                dt=self.dt,
            )
            if res.action == "brake" and cmd != (0.0, 0.0, 0.0):
                if self.braking == 0:
                    self.guard_brakes += 1
                    out.events.append(("guard_stop", {"pose": list(pose)}))
                self.braking += 1
            else:
                self.braking = 0
            cmd = res.command
        elif cfg.control.safety and obstacles is not None:
            safe = safe_command(
                at,
                cmd,
                obstacles,
                length=cfg.robot.length,
                width=cfg.robot.width,
                margin=cfg.control.safety_margin,
                horizon=cfg.control.safety_horizon,
            )
            cmd = safe.command
            if safe.action == "stop" and self.drive is not None:
                self.safety_stops += 1
                out.events.append(("safety_stop", {"pose": list(pose)}))
                self.braking += 1
            else:
                self.braking = 0
        self.twist = limit_twist(cmd, self.twist, cfg.robot, self.dt)
        return (float(cmd[0]), float(cmd[1]), float(cmd[2]))

    def on_collision(self, grid: OccupancyGrid, pose: Pose) -> StepOutput:
        """The last move was rejected (the base stands still): plan afresh."""
        out = StepOutput()
        out.events.append(("replan", {"why": "collision"}))
        self.twist = (0.0, 0.0, 0.0)
        if self.goal is not None:
            target = self.goal.target
            if not self._plan(grid, pose, out, "collision"):
                self._set_aside(target, out, "plan_failed")
                self._retarget(grid, pose, out, "collision")
        return out


__all__ = ["FrontierBehaviour"]
