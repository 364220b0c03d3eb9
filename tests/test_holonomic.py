"""control.mode = "holonomic": the path tracker, closed loop on the base's own kinematics."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from youbot_logs.config import ControlConfig, RobotConfig
from youbot_logs.control.holonomic import PathTracker
from youbot_logs.control.kinematics import integrate, limit_twist
from youbot_logs.frames import GridSpec, wrap_angle

CFG = ControlConfig(mode="holonomic", speed=0.8, lookahead=0.35)
ROBOT = RobotConfig()
DT = 0.05


def _run(path: np.ndarray, pose: tuple[float, float, float], look: float | None, steps: int):
    tr = PathTracker(path, CFG, ROBOT, DT, final_heading=look)
    twist = (0.0, 0.0, 0.0)
    log = []
    for _ in range(steps):
        tr.update(pose)
        c = tr.command(pose)
        twist = limit_twist((c.forward, c.lateral, c.yaw_rate), twist, ROBOT, DT)
        pose = integrate(pose, twist, DT)
        log.append((pose, twist, c))
    return tr, pose, log


def _cross_track(path: np.ndarray, p: tuple[float, float]) -> float:
    best = math.inf
    for a, b in itertools.pairwise(path):
        ab = b - a
        t = min(1.0, max(0.0, float(np.dot(np.asarray(p) - a, ab) / np.dot(ab, ab))))
        best = min(best, float(np.hypot(*(a + t * ab - np.asarray(p)))))
    return best


def test_follows_an_l_shaped_path_closely_and_stops_at_the_goal() -> None:
    path = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]])
    tr, pose, log = _run(path, (0.0, 0.0, 0.0), math.pi / 2, 400)
    worst = max(_cross_track(path, (p[0], p[1])) for p, _, _ in log)
    assert worst < 0.12  # the look-ahead rounds the corner a little; no overshoot beyond
    assert math.hypot(pose[0] - 4.0, pose[1] - 3.0) < 0.05
    assert tr.remaining() < 0.05
    assert abs(wrap_angle(pose[2] - math.pi / 2)) < 0.05  # faces the frontier at the goal
    speeds = [math.hypot(t[0], t[1]) for _, t, _ in log]
    assert max(speeds) == pytest.approx(ROBOT.max_speed)
    # slowed for the corner: the speed near the corner stays below the corner profile
    near = [math.hypot(t[0], t[1]) for p, t, _ in log if math.hypot(p[0] - 4.0, p[1]) < 0.2]
    assert near and min(near) <= CFG.corner_speed + 0.15


def test_moves_sideways_while_it_turns() -> None:
    """Travel and heading are decoupled: starting across the path, the base translates along it
    at once (no arc) while the heading turns toward it."""
    path = np.array([[0.0, 0.0], [3.0, 0.0]])
    _, _, log = _run(path, (0.0, 0.0, math.pi / 2), None, 60)
    early = log[:10]
    assert all(abs(p[1]) < 0.03 for p, _, _ in early)  # no swing off the path
    assert any(t[1] < -0.2 for _, t, _ in early)  # lateral motion (body -y = world +x)
    assert abs(wrap_angle(log[-1][0][2])) < 0.1  # heading turned to the travel direction


def test_projection_only_moves_forward_on_a_path_that_doubles_back() -> None:
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 0.3], [0.0, 0.3]])
    tr = PathTracker(path, CFG, ROBOT, DT)
    tr.update((1.0, 0.0, 0.0))
    s1 = tr.s
    tr.update((1.0, 0.28, 0.0))  # nearer the return leg, but it is 2 m further along
    assert tr.s >= s1 and tr.s < 1.5


def test_blocked_and_tangent() -> None:
    spec = GridSpec((0.0, 0.0), 10.0, 10)
    free = np.ones(spec.shape, dtype=bool)
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    tr = PathTracker(path, CFG, ROBOT, DT)
    assert not tr.blocked(free, spec, (0.0, 0.0, 0.0), clearance=0.35)
    iy, ix = spec.gps_to_cell(np.array([2.0, 1.0]))[::-1]
    free[iy, ix] = False
    assert tr.blocked(free, spec, (0.0, 0.0, 0.0), clearance=0.35)
    assert tr.tangent(0.5) == pytest.approx(0.0) and tr.tangent(2.5) == pytest.approx(math.pi / 2)
