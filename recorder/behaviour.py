"""The TRS stack's explore behaviour: choose a target, plan, follow, re-plan.

See docs/explore-stack.md, "The TRS stack".

A small state machine over the map; no simulator and no files. Each control step it returns the
command to drive and the things that happened (events, a new goal, a plan), which the session
loop logs. Every random draw comes from a generator derived from the session seed and a counter
(:mod:`youbot_logs.rng`), and the counter is logged with the event, so a replay can redraw it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from youbot_logs import rng as rngmod
from youbot_logs import stack
from youbot_logs.config import Config
from youbot_logs.control import WaypointFollower
from youbot_logs.control.safety import safe_command
from youbot_logs.explore import FrontierParams, choose_target, choose_target_frontier
from youbot_logs.mapping import FREE, OCCUPIED, OccupancyGrid
from youbot_logs.planning import PlanResult

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class PlanOutcome:
    """One plan the behaviour made, with what a replay needs to redo it."""

    request: stack.PlanRequest
    result: PlanResult


@dataclass
class StepOutput:
    """What one control step decided."""

    command: tuple[float, float, float] = (0.0, 0.0, 0.0)
    events: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    goal: tuple[float, float] | None = None
    plans: list[PlanOutcome] = field(default_factory=list)
    done: str | None = None
    """Why the session must end (e.g. ``no_target``), or None."""


def plan_details(req: stack.PlanRequest, result: PlanResult, why: str) -> dict[str, Any]:
    """The plan event's details: what a replay needs to redo the plan, and its outcome."""
    return {
        "start": list(req.start),
        "goal": list(req.goal),
        "seed": [req.seed, rngmod.PURPOSES["plan"], req.counter],
        "counter": req.counter,
        "scans": req.scans,
        "attempts": result.attempts,
        "nodes": len(result.nodes),
        "length": result.length if math.isfinite(result.length) else None,
        "reason": result.reason,
        "why": why,
    }


class SeedBehaviour:
    """Random targets ahead, PRM plans, pure pursuit with the omnidirectional composition."""

    max_failed_plans = 25
    """Consecutive failed plans (to fresh targets) after which the session ends."""

    def __init__(self, cfg: Config, seed: int) -> None:
        self.cfg = cfg
        self.seed = seed
        self.target_counter = 0
        self.plan_counter = 0
        self.follower: WaypointFollower | None = None
        self.goal: tuple[float, float] | None = None
        self.failed_plans = 0
        self.plans_ok = 0
        self.plans_failed = 0
        self.safety_stops = 0
        self.visited: list[tuple[float, float]] = []
        self.nav: stack.NavigationGrid | None = None
        """``navigation_free`` of the map, kept up to date scan by scan (from the first step)."""

    # -- decisions ---------------------------------------------------------------------------

    def _free(self, grid: OccupancyGrid) -> NDArray[np.bool_]:
        """:func:`stack.navigation_free` of ``grid`` (the kept copy once stepping started)."""
        return self.nav.free if self.nav is not None else stack.navigation_free(grid, self.cfg)

    def _choose_target(self, grid: OccupancyGrid, pose: Pose, out: StepOutput) -> bool:
        counter = self.target_counter
        self.target_counter += 1
        # The seed keeps known-free cells; we also require the robot to fit there (free in the
        # inflated map) and, with explore.reachable_only, a way there on the current map.
        nav = self._free(grid)
        rng = rngmod.generator(self.seed, "target", counter)
        ecfg = self.cfg.explore
        if ecfg.strategy == "frontier":
            choice = choose_target_frontier(
                grid.classes(),
                grid.spec,
                pose,
                nav,
                ecfg,
                rng,
                visited=np.asarray(self.visited, dtype=np.float64).reshape(-1, 2),
                params=FrontierParams.from_config(self.cfg),
            )
        else:
            if ecfg.reachable_only:
                nav = stack.reachable_region(nav, grid.spec, pose, self.cfg.robot.radius)
            classes = np.where(nav, FREE, OCCUPIED).astype(np.int8)
            choice = choose_target(classes, grid.spec, pose, ecfg, rng)
            while not choice.found and ecfg.shrink_min and ecfg.d_min > 0.5:
                ecfg = dataclasses.replace(ecfg, d_min=max(0.5, ecfg.d_min / 2.0))
                choice = choose_target(classes, grid.spec, pose, ecfg, rng)
        if not choice.found or choice.target is None:
            out.events.append(
                ("no_target", {"seed": [self.seed, rngmod.PURPOSES["target"], counter]})
            )
            return False
        self.goal = (float(choice.target[0]), float(choice.target[1]))
        self.visited.append(self.goal)
        out.goal = self.goal
        out.events.append(
            (
                "target_chosen",
                {
                    "target": list(self.goal),
                    "half_angle_deg": choice.half_angle_deg,
                    "d_min": ecfg.d_min,
                    "strategy": ecfg.strategy,
                    "candidates": choice.candidates,
                    "seed": [self.seed, rngmod.PURPOSES["target"], counter],
                },
            )
        )
        return True

    def _plan(self, grid: OccupancyGrid, pose: Pose, out: StepOutput, why: str) -> bool:
        assert self.goal is not None
        req = stack.PlanRequest(
            start=(pose[0], pose[1]),
            goal=self.goal,
            seed=self.seed,
            counter=self.plan_counter,
            scans=grid.scans_inserted,
        )
        self.plan_counter += 1
        result = stack.plan(grid, self.cfg, req, free=self._free(grid))
        out.plans.append(PlanOutcome(req, result))
        details = plan_details(req, result, why)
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
        if result.ok:
            self.plans_ok += 1
            self.failed_plans = 0
            out.events.append(("plan_ok", details))
            self.follower = WaypointFollower(result.waypoints, self.cfg.control)
            return True
        self.plans_failed += 1
        self.failed_plans += 1
        out.events.append(("plan_failed", details))
        self.follower = None
        return False

    def _new_goal(self, grid: OccupancyGrid, pose: Pose, out: StepOutput, why: str) -> None:
        if not self._choose_target(grid, pose, out):
            out.done = "no_target"
            return
        if not self._plan(grid, pose, out, why) and self.failed_plans >= self.max_failed_plans:
            out.done = "no_reachable_target"

    # -- the step ----------------------------------------------------------------------------

    def step(
        self,
        grid: OccupancyGrid,
        pose: Pose,
        scanned: bool,
        obstacles: NDArray[np.float64] | None = None,
        guard_pose: Pose | None = None,
    ) -> StepOutput:
        """Decide one control step at ``pose`` on the current map.

        ``obstacles`` are recently seen obstacle points (world frame) for the safety layer,
        which checks from ``guard_pose`` when one is given (where the base is by the freshest
        inputs, as a fix held between two readings lags it).
        """
        out = StepOutput()
        if self.nav is None:
            self.nav = stack.NavigationGrid(grid, self.cfg)
        elif scanned:
            self.nav.update(grid, pose)  # the scan of this step: only the box it touched
        if self.follower is not None:
            upd = self.follower.update(pose)
            for wp in upd.popped:
                out.events.append(("waypoint_reached", {"waypoint": [float(wp[0]), float(wp[1])]}))
            if upd.goal_reached or upd.nearly_empty:
                why = "goal_reached" if upd.goal_reached else "fifo_low"
                out.events.append(("replan", {"why": why}))
                self.follower = None
                self._new_goal(grid, pose, out, why)
            elif scanned and self.follower.blocked(
                self._free(grid),
                grid.spec,
                pose,
                clearance=self.cfg.robot.radius,
            ):
                out.events.append(("replan", {"why": "blocked"}))
                if not self._plan(grid, pose, out, "blocked"):
                    self._new_goal(grid, pose, out, "blocked")
        else:
            self._new_goal(grid, pose, out, "start" if self.plan_counter == 0 else "no_path")
        if out.done is None and self.follower is not None:
            out.command = self._command(pose)
            if self.cfg.control.safety and obstacles is not None:
                safe = safe_command(
                    pose if guard_pose is None else guard_pose,
                    out.command,
                    obstacles,
                    length=self.cfg.robot.length,
                    width=self.cfg.robot.width,
                    margin=self.cfg.control.safety_margin,
                    horizon=self.cfg.control.safety_horizon,
                )
                out.command = safe.command
                if safe.action == "stop":
                    self.safety_stops += 1
                    out.events.append(("safety_stop", {"pose": list(pose)}))
                    self.follower = None  # plan afresh from here at the next step
        return out

    def on_collision(self, grid: OccupancyGrid, pose: Pose) -> StepOutput:
        """The last move was rejected: drop the path and plan afresh."""
        out = StepOutput()
        out.events.append(("replan", {"why": "collision"}))
        self.follower = None
        self._new_goal(grid, pose, out, "collision")
        return out

    def _command(self, pose: Pose) -> tuple[float, float, float]:
        assert self.follower is not None
        # pure pursuit on the remaining path, capped by the approach speed, the omni
        # composition toward the FIFO front (compiled; the same bits as the numpy functions)
        return self.follower.drive_command(pose)
