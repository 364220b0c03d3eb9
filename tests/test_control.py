"""Pure pursuit, the seed's omni composition and the waypoint FIFO."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from youbot_logs.config import ControlConfig
from youbot_logs.control import (
    WaypointFollower,
    approach_speed,
    omni_command,
    pure_pursuit,
)
from youbot_logs.errors import InputError
from youbot_logs.frames import GridSpec

CFG = ControlConfig()
SPEC = GridSpec((0.0, 0.0), 50.0, 5)


def dist_to_polyline(p: np.ndarray, path: np.ndarray) -> float:
    best = math.inf
    for a, b in pairwise(path):
        ab = b - a
        n2 = float(ab @ ab)
        t = 0.0 if n2 == 0 else min(1.0, max(0.0, float((p - a) @ ab) / n2))
        best = min(best, float(np.hypot(*(a + t * ab - p))))
    return best


def step(pose: np.ndarray, fwd: float, lat: float, yaw_rate: float, dt: float) -> np.ndarray:
    """Integrate a body-frame command (the kinematic base of the simulator)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return pose + dt * np.array([fwd * c - lat * s, fwd * s + lat * c, yaw_rate])


# --- pure pursuit -------------------------------------------------------------------------


def test_straight_path_on_track() -> None:
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    v, omega, look = pure_pursuit((2.0, 0.0, 0.0), path, CFG)
    assert v == CFG.speed
    assert omega == pytest.approx(0.0, abs=1e-12)
    assert look == pytest.approx((3.0, 0.0))


def test_offset_and_turn_signs() -> None:
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    # robot 0.3 m right of the path, heading along it: turn left (omega > 0)
    _, omega, look = pure_pursuit((2.0, -0.3, 0.0), path, CFG)
    assert omega > 0.0
    assert look == pytest.approx((3.0, 0.0))
    alpha = math.atan2(0.3, 1.0)
    assert omega == pytest.approx(2.0 * math.sin(alpha) / CFG.lookahead)
    # left of it: turn right
    assert pure_pursuit((2.0, 0.3, 0.0), path, CFG)[1] < 0.0


def test_omega_is_clamped() -> None:
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    _, omega, _ = pure_pursuit((2.0, 0.0, math.pi / 2), path, CFG)  # 90 deg off: 2/L = 2 rad/s
    assert omega == -CFG.max_yaw_rate
    cfg = ControlConfig(max_yaw_rate=5.0)
    assert pure_pursuit((2.0, 0.0, math.pi / 2), path, cfg)[1] == pytest.approx(-2.0)


def test_lookahead_past_a_corner_and_at_the_end() -> None:
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 5.0]])
    _, _, look = pure_pursuit((0.6, 0.0, 0.0), path, CFG)
    assert look == pytest.approx((1.0, 0.6))  # 0.4 m to the corner, 0.6 m up
    _, omega, look = pure_pursuit((1.0, 4.5, math.pi / 2), path, CFG)
    assert look == (1.0, 5.0)  # the path ends sooner: its last point
    assert omega == pytest.approx(0.0, abs=1e-12)
    _, omega, look = pure_pursuit((3.0, 3.0, 0.0), np.array([[3.0, 3.0]]), CFG)
    assert look == (3.0, 3.0) and omega == 0.0


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    x=st.floats(-6.0, 6.0),
    y=st.floats(-6.0, 6.0),
    yaw=st.floats(-math.pi, math.pi),
)
def test_lookahead_point_is_on_the_path(seed: int, x: float, y: float, yaw: float) -> None:
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.uniform(-2.0, 2.0, size=(int(rng.integers(1, 8)), 2)), axis=0)
    v, omega, look = pure_pursuit((x, y, yaw), path, CFG)
    assert v == CFG.speed
    assert abs(omega) <= CFG.max_yaw_rate
    if path.shape[0] == 1:
        assert look == tuple(path[0])
    else:
        assert dist_to_polyline(np.array(look), path) < 1e-9


def test_pursuit_inputs() -> None:
    with pytest.raises(InputError):
        pure_pursuit((0, 0, 0), np.zeros((0, 2)), CFG)
    with pytest.raises(InputError):
        pure_pursuit((0, 0), np.zeros((2, 2)), CFG)
    with pytest.raises(InputError):
        pure_pursuit((0, 0, 0), np.array([[0, 0], [1, math.nan]]), CFG)


# --- omni composition ---------------------------------------------------------------------


def test_omni_command_directions() -> None:
    # robot facing world +y; a target to its left is at world -x
    fwd, lat, yaw_rate = omni_command((1.0, 1.0, math.pi / 2), (-1.0, 1.0), 0.5, 0.2)
    assert lat == pytest.approx(0.5) and fwd == pytest.approx(0.0, abs=1e-12)
    assert yaw_rate == 0.2
    fwd, lat, _ = omni_command((1.0, 1.0, math.pi / 2), (1.0, 3.0), 0.5, 0.0)
    assert fwd == pytest.approx(0.5) and lat == pytest.approx(0.0, abs=1e-12)
    fwd, lat, _ = omni_command((0.0, 0.0, 0.0), (1.0, -1.0), 1.0, 0.0)  # ahead-right
    assert fwd == pytest.approx(math.sqrt(0.5)) and lat == pytest.approx(-math.sqrt(0.5))
    assert omni_command((0.0, 0.0, 0.3), (0.0, 0.0), 1.0, 0.4) == (0.0, 0.0, 0.4)


@settings(max_examples=40, deadline=None)
@given(
    yaw=st.floats(-math.pi, math.pi),
    tx=st.floats(-5.0, 5.0),
    ty=st.floats(-5.0, 5.0),
)
def test_omni_velocity_points_at_the_target(yaw: float, tx: float, ty: float) -> None:
    if math.hypot(tx, ty) < 1e-3:
        return
    fwd, lat, _ = omni_command((0.0, 0.0, yaw), (tx, ty), 0.7, 0.0)
    assert math.hypot(fwd, lat) == pytest.approx(0.7)
    world = (fwd * math.cos(yaw) - lat * math.sin(yaw), fwd * math.sin(yaw) + lat * math.cos(yaw))
    assert world[0] * ty - world[1] * tx == pytest.approx(0.0, abs=1e-9)  # parallel
    assert world[0] * tx + world[1] * ty > 0.0  # and toward it


# --- waypoint FIFO ------------------------------------------------------------------------


def test_follower_pops_and_reports() -> None:
    path = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    f = WaypointFollower(path, CFG)
    assert f.remaining == 3 and f.target == (1.0, 0.0)  # path[0] is where the robot stands
    s = f.update((0.0, 0.0, 0.0))
    assert (len(s.popped), s.remaining, s.goal_reached, s.nearly_empty) == (0, 3, False, False)
    s = f.update((0.8, 0.1, 0.0))  # 0.22 m from (1, 0): within 0.25
    assert (len(s.popped), s.remaining, s.nearly_empty) == (1, 2, False)
    s = f.update((1.9, 0.0, 0.0))
    assert (len(s.popped), s.remaining, s.goal_reached, s.nearly_empty) == (1, 1, False, True)
    s = f.update((2.5, 0.0, 0.0))  # no pop: not reported again
    assert (len(s.popped), s.nearly_empty) == (0, False)
    s = f.update((3.1, 0.0, 0.0))
    assert (len(s.popped), s.remaining, s.goal_reached, s.nearly_empty) == (1, 0, True, True)
    assert f.target is None and f.current == (3.0, 0.0)
    c = f.command((3.1, 0.0, 0.0))
    assert (c.forward, c.lateral, c.yaw_rate) == (0.0, 0.0, 0.0)


def test_follower_pops_several_at_once_and_replan_remaining() -> None:
    path = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [2.0, 0.0], [4.0, 0.0], [6.0, 0.0]])
    f = WaypointFollower(path, ControlConfig(replan_remaining=3))
    s = f.update((0.0, 0.0, 0.0))
    assert (len(s.popped), s.remaining, s.nearly_empty) == (2, 3, True)
    assert s.popped == ((0.1, 0.0), (0.2, 0.0))
    assert f.current == (2.0, 0.0) == f.target
    np.testing.assert_array_equal(f.path(), [[0.2, 0.0], [2.0, 0.0], [4.0, 0.0], [6.0, 0.0]])
    np.testing.assert_array_equal(f.remaining_path((0.0, 0.0, 0.0)), f.path())
    assert f.speed_limit((0.0, 0.0, 0.0)) == CFG.speed
    assert f.remaining_length((5.5, 0.0, 0.0)) == pytest.approx(7.5)  # back to (2, 0) first
    last = WaypointFollower(np.array([[0.0, 0.0], [6.0, 0.0]]), CFG)
    assert last.speed_limit((5.5, 0.0, 0.0)) == pytest.approx(0.5 * CFG.speed)


def test_follower_blocked() -> None:
    free = np.zeros(SPEC.shape, dtype=bool)
    a, b = SPEC.gps_to_cell((-5.0, -5.0)), SPEC.gps_to_cell((5.0, 5.0))
    free[a[1] : b[1], a[0] : b[0]] = True
    path = np.array([[-4.0, -4.0], [0.0, -4.0], [0.0, 4.0], [4.0, 4.0]])
    f = WaypointFollower(path, CFG)
    assert not f.blocked(free, SPEC, (-4.0, -4.0, 0.0))
    # the robot brushes an inflated margin: its own leg may leave it
    ix, iy = SPEC.gps_to_cell((-4.0, -4.0))
    free[iy - 1 : iy + 2, ix - 1 : ix + 2] = False  # 3 x 3 cells around it
    assert not f.blocked(free, SPEC, (-4.0, -4.0, 0.0))
    assert f.blocked(free, SPEC, (-4.0, -4.0, 0.0), clearance=0.0)
    # an obstacle appears on a later leg
    jx, jy = SPEC.gps_to_cell((0.0, 1.0))
    free[jy, jx] = False
    assert f.blocked(free, SPEC, (-4.0, -4.0, 0.0))
    free[jy, jx] = True
    # ... and on the robot's own leg, beyond its clearance
    kx, ky = SPEC.gps_to_cell((-2.0, -4.0))
    free[ky, kx] = False
    assert f.blocked(free, SPEC, (-4.0, -4.0, 0.0))


def test_approach_speed() -> None:
    assert approach_speed(1.0, 5.0, CFG) == 1.0
    assert approach_speed(1.0, 0.5, CFG) == pytest.approx(0.5)
    assert approach_speed(1.0, 0.0, CFG) == 0.0
    with pytest.raises(InputError):
        approach_speed(1.0, -1.0, CFG)


def test_closed_loop_reaches_the_goal_slowly() -> None:
    """Driving the commands with a kinematic base: every waypoint popped, slow at the goal."""
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [-1.0, 3.0]])
    f = WaypointFollower(path, ControlConfig(replan_remaining=0))
    pose = np.array([0.0, 0.0, -math.pi / 2])  # facing away from the first leg
    dt = 0.05
    speeds = []
    for _ in range(1000):
        status = f.update(pose)
        if status.goal_reached:
            break
        c = f.command(pose)
        speeds.append(math.hypot(c.forward, c.lateral))
        pose = step(pose, c.forward, c.lateral, c.yaw_rate, dt)
    else:
        pytest.fail("goal not reached")
    assert math.hypot(*(pose[:2] - path[-1])) <= CFG.waypoint_radius
    assert max(speeds) == pytest.approx(CFG.speed)
    assert speeds[-1] <= CFG.speed * (CFG.waypoint_radius + dt * CFG.speed) / CFG.lookahead
