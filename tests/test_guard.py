"""control.guard: the stopping sweep, and why the seed's safety layer could collide."""

from __future__ import annotations

import numpy as np

from youbot_logs.config import Config, RobotConfig
from youbot_logs.control.guard import (
    blocked_cells,
    compiled_sweep,
    guard_command,
    mark_swept,
    stopping_sweep,
)
from youbot_logs.control.kinematics import limit_twist
from youbot_logs.control.safety import safe_command
from youbot_logs.frames import GridSpec, scan_hits_to_gps
from youbot_logs.sim import World
from youbot_logs.sim.scenes import Scene

ROBOT = RobotConfig()
DT = 0.05


def test_compiled_sweep_is_the_python_sweep_bit_for_bit() -> None:
    rng = np.random.default_rng(0)
    for k in range(300):
        pose = (*(float(v) for v in rng.uniform(-10, 10, 2)), float(rng.uniform(-4, 4)))
        tw = tuple(float(v) for v in rng.uniform([-0.8, -0.5, -1.0], [0.8, 0.5, 1.0]))
        cmd = tuple(float(v) for v in rng.uniform([-1.2, -1.0, -1.5], [1.2, 1.0, 1.5]))
        if k % 5 == 0:
            tw = (0.0, 0.0, 0.0)
        a, fa = stopping_sweep(pose, tw, cmd, ROBOT, DT)  # type: ignore[arg-type]
        b, fb = compiled_sweep(pose, tw, cmd, ROBOT, DT)  # type: ignore[arg-type]
        assert a.shape == b.shape and np.array_equal(a, b) and fa == fb


def _wall_world() -> World:
    """A wall across the way 2 m ahead of a robot at (-1, 0) facing +x."""
    scene = Scene(
        "wall", ((1.05, 0.0, 0.1, 6.0, 0.4),), (), (-1.0, 0.0, 0.0), (-2.0, -3.0, 1.1, 3.0)
    )
    return World(scene, Config())


def _drive(use_guard: bool) -> tuple[int, float]:
    """Full speed at the wall, then sideways along it while turning, 0.23 m before the bumper
    would touch: returns the collisions and the closest gap between the front and the wall."""
    collisions, closest = 0, 9.0
    with _wall_world() as w:
        twist = (0.0, 0.0, 0.0)
        for _ in range(120):
            x, y, yaw = w.pose()
            front = 1.0 - (x + ROBOT.length / 2.0)
            closest = min(closest, front)
            cmd = (1.0, 0.0, 0.0) if front > 0.23 else (0.0, -1.0, 1.0)
            scan = w.scan()
            hits = scan_hits_to_gps(scan.ranges, scan.angles, (x, y, yaw))
            if use_guard:
                cmd = guard_command(
                    (x, y, yaw),
                    twist,
                    cmd,
                    hits,
                    np.zeros((0, 2)),
                    cell_size=0.1,
                    robot=ROBOT,
                    margin=0.05,
                    dt=DT,
                ).command
            else:
                cmd = safe_command(
                    (x, y, yaw), cmd, hits, length=ROBOT.length, width=ROBOT.width
                ).command
            res = w.drive(*cmd)
            collisions += res.collided
            twist = res.velocity
    return collisions, closest


def test_momentum_is_what_the_seed_safety_layer_misses() -> None:
    """The cause of the collision in issue 11: the seed's safety layer predicts the *commanded*
    twist, but the base gets there through its acceleration limits. Sliding sideways and
    turning 0.23 m before a wall at 0.8 m/s looks safe to it (that footprint never reaches the
    wall) while the base still rolls forward ~0.2 m and its corner swings in: it hits the wall.
    The guard sweeps the limited twist and the braking after it, so it brakes in time."""
    seed_hits, _ = _drive(use_guard=False)
    assert seed_hits > 0
    guard_hits, closest = _drive(use_guard=True)
    assert guard_hits == 0 and closest > 0.0


def test_stopping_sweep_ends_where_braking_in_the_simulator_ends() -> None:
    with World(
        Scene("empty", ((9.0, 9.0, 0.1, 0.1, 0.4),), (), (0.0, 0.0, 0.3), (-1.0, -1.0, 9.1, 9.1))
    ) as w:
        for _ in range(12):
            w.drive(0.8, 0.2, 0.7)
        start, tw = w.pose(), w.velocity()
        poses, first = stopping_sweep(start, tw, (0.0, 0.0, 0.0), ROBOT, DT)
        assert first == limit_twist((0.0, 0.0, 0.0), tw, ROBOT, DT)
        while w.velocity() != (0.0, 0.0, 0.0):
            w.drive(0.0, 0.0, 0.0)
        assert tuple(poses[-1]) == w.pose()


def test_an_obstacle_already_close_does_not_wedge_the_base() -> None:
    """A point inside the margin at the current pose (the base brushing a wall) is held to a
    1 cm margin only: the base may move away from it or along it, not into it."""
    pts = np.array([[0.0, ROBOT.width / 2.0 + 0.012]])  # 12 mm beside the left side
    away = guard_command(
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, -0.3, 0.0),
        pts,
        np.zeros((0, 2)),
        cell_size=0.1,
        robot=ROBOT,
        margin=0.05,
        dt=DT,
    )
    into = guard_command(
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 0.3, 0.0),
        pts,
        np.zeros((0, 2)),
        cell_size=0.1,
        robot=ROBOT,
        margin=0.05,
        dt=DT,
    )
    assert away.action == "ok"
    assert into.command[1] <= 1e-9  # along the side or away, never toward the point


def test_swept_and_blocked_cells() -> None:
    spec = GridSpec((0.0, 0.0), 10.0, 10)
    swept = np.zeros(spec.shape, dtype=bool)
    mark_swept(swept, spec, (0.0, 0.0, 0.0), half_length=0.25, half_width=0.13)
    assert swept.sum() == 5 * 2 * 2 * 2 + 0 or swept.sum() > 0
    cells = np.argwhere(swept)
    centres = spec.cell_to_gps(cells[:, ::-1])
    assert np.all(np.abs(centres[:, 0]) <= 0.25) and np.all(np.abs(centres[:, 1]) <= 0.13)
    lo = np.zeros(spec.shape, dtype=np.int16)  # all unknown
    ever = np.zeros(spec.shape, dtype=bool)
    b = blocked_cells(lo, ever, swept, spec, (0.0, 0.0), 0.5)
    near = spec.gps_to_cell(b)
    assert not swept[near[:, 1], near[:, 0]].any()  # never-seen cells, except those driven over
    lo[:] = -100
    lo[50, 52] = 100
    assert len(blocked_cells(lo, ever, swept, spec, (0.0, 0.0), 0.5)) == 1


def test_reversing_into_the_blind_sector() -> None:
    """The other way the seed's stack hits walls (office:0, seed stack, 744.85 s in
    bench/explore.py): its omni composition drives toward the next waypoint in any direction,
    backwards at full speed too, into the 120 degree sector the scanner never sees, and its
    safety layer only knows the hits of the last 2 s. The guard counts never-seen cells the base
    has not driven over as obstacles, so it does not back into what it has not seen."""
    from youbot_logs import stack

    cfg = Config().with_values({"mapping.cells_per_m": 10, "mapping.update": "per_cell"})
    scene = Scene(
        "wall behind", ((-0.75, 0.0, 0.1, 4.0, 0.4),), (), (0.0, 0.0, 0.0), (-0.8, -2.0, 1.0, 2.0)
    )
    for use_guard in (False, True):
        with World(scene, cfg) as w:
            grid = stack.new_map(cfg, w.pose()[:2])
            swept = np.zeros(grid.spec.shape, dtype=bool)
            mark_swept(swept, grid.spec, w.pose(), half_length=0.235, half_width=0.13)
            twist = (0.0, 0.0, 0.0)
            hits_total = 0
            for _ in range(40):
                pose = w.pose()
                scan = w.scan()
                stack.insert(grid, pose, scan.ranges, scan.angles, cfg.sensor.range_m)
                hits = scan_hits_to_gps(scan.ranges, scan.angles, pose)
                cmd = (-1.0, 0.0, 0.0)
                if use_guard:
                    cells = blocked_cells(
                        grid.logodds, grid.logodds > 0, swept, grid.spec, pose[:2], 1.5
                    )
                    cmd = guard_command(
                        pose,
                        twist,
                        cmd,
                        hits,
                        cells,
                        cell_size=0.1,
                        robot=ROBOT,
                        margin=0.05,
                        dt=DT,
                    ).command
                else:
                    cmd = safe_command(
                        pose, cmd, hits, length=ROBOT.length, width=ROBOT.width
                    ).command
                res = w.drive(*cmd)
                hits_total += res.collided
                twist = res.velocity
                mark_swept(swept, grid.spec, w.pose(), half_length=0.235, half_width=0.13)
        assert (hits_total > 0) == (not use_guard)
