"""The pybullet world (real pybullet, DIRECT, headless): Hokuyo, drive, GPS, determinism."""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from youbot_logs.config import Config, GpsConfig, RobotConfig, SensorConfig
from youbot_logs.control.kinematics import integrate, limit_twist, trs_to_twist
from youbot_logs.errors import InputError, SceneError
from youbot_logs.sim import World
from youbot_logs.sim.scenes import Scene, house_scene, load_scene

ROOT = Path(__file__).resolve().parents[1]
F64 = NDArray[np.float64]


@pytest.fixture
def house() -> Iterator[World]:
    w = World(house_scene(), Config())
    yield w
    w.close()


# -- analytic references ----------------------------------------------------------------------


def _ray_boxes(o: F64, d: F64, boxes: tuple[tuple[float, ...], ...], h: float) -> F64:
    """Distance along unit rays ``d`` (N, 2) from ``o`` to the first box face (slab method)."""
    best = np.full(len(d), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for cx, cy, sx, sy, height in boxes:
            if height <= h:
                continue
            t1x, t2x = (cx - sx / 2 - o[0]) / d[:, 0], (cx + sx / 2 - o[0]) / d[:, 0]
            t1y, t2y = (cy - sy / 2 - o[1]) / d[:, 1], (cy + sy / 2 - o[1]) / d[:, 1]
            tmin = np.maximum(np.minimum(t1x, t2x), np.minimum(t1y, t2y))
            tmax = np.minimum(np.maximum(t1x, t2x), np.maximum(t1y, t2y))
            ok = (tmax >= tmin) & (tmin >= 0)
            best = np.where(ok & (tmin < best), tmin, best)
    return best


def _ray_discs(o: F64, d: F64, cylinders: tuple[tuple[float, ...], ...], h: float) -> F64:
    best = np.full(len(d), np.inf)
    for cx, cy, r, height in cylinders:
        if height <= h:
            continue
        c = np.array([cx, cy]) - o
        b = d @ c
        disc = b * b - (c @ c - r * r)
        t = b - np.sqrt(np.maximum(disc, 0.0))
        ok = (disc >= 0) & (t >= 0)
        best = np.where(ok & (t < best), t, best)
    return best


def _overlaps(pose: tuple[float, float, float], scene: Scene, robot: RobotConfig) -> bool:
    """Exact overlap (SAT / disc distance) of the base rectangle with any obstacle."""
    x, y, yaw = pose
    hx, hy = robot.length / 2, robot.width / 2
    c, s = math.cos(yaw), math.sin(yaw)
    for cx, cy, sx, sy, _ in scene.boxes:
        dx, dy = cx - x, cy - y
        # Axes: world x, world y, body x, body y.
        ext_r_world_x = abs(c) * hx + abs(s) * hy
        ext_r_world_y = abs(s) * hx + abs(c) * hy
        if abs(dx) >= sx / 2 + ext_r_world_x - 1e-9 or abs(dy) >= sy / 2 + ext_r_world_y - 1e-9:
            continue
        bx, by = c * dx + s * dy, -s * dx + c * dy
        if abs(bx) >= hx + abs(c) * sx / 2 + abs(s) * sy / 2 - 1e-9:
            continue
        if abs(by) >= hy + abs(s) * sx / 2 + abs(c) * sy / 2 - 1e-9:
            continue
        return True
    for cx, cy, r, _ in scene.cylinders:
        bx, by = c * (cx - x) + s * (cy - y), -s * (cx - x) + c * (cy - y)
        qx, qy = max(abs(bx) - hx, 0.0), max(abs(by) - hy, 0.0)
        if math.hypot(qx, qy) < r - 1e-6:
            return True
    return False


# -- Hokuyo -------------------------------------------------------------------------------------


def test_scan_layout_follows_the_contract(house: World) -> None:
    cfg = SensorConfig()
    scan = house.scan()
    n = cfg.rays
    assert scan.ranges.shape == (n,) and scan.ranges.dtype == np.float64
    assert scan.points.shape == (3, n) and scan.contacts.dtype == np.bool_
    fov = math.radians(cfg.fov_deg)
    inc = fov / (n - 1)
    assert scan.angles[0] == -fov / 2 and scan.angles[-1] == pytest.approx(fov / 2, abs=1e-12)
    assert np.array_equal(scan.angles, -fov / 2 + np.arange(n) * inc)
    assert np.array_equal(scan.contacts, np.isfinite(scan.ranges))
    reach = np.where(scan.contacts, scan.ranges, cfg.range_m)
    assert np.allclose(np.hypot(scan.points[0], scan.points[1]), reach, atol=1e-12)
    assert np.allclose(np.arctan2(scan.points[1], scan.points[0]), scan.angles, atol=1e-12)
    assert not scan.points[2].any()
    assert (~scan.contacts).any() and scan.contacts.any()
    assert np.all(scan.ranges[scan.contacts] < cfg.range_m)
    with pytest.raises(ValueError):
        scan.ranges[0] = 1.0  # read-only


def _check_scan_against_walls(world: World) -> tuple[int, int]:
    """Compare a scan with the analytic walls (1 mm) and tables; counts of both kinds of rays.

    Tables are ray-cast as 128-sided inscribed prisms: their hit points lie within 0.2 mm of the
    true circle (the error along a grazing ray is larger).
    """
    x, y, yaw = world.pose()
    scan = world.scan()
    h, rng = world.cfg.sensor.height_m, world.cfg.sensor.range_m
    a = scan.angles + yaw
    d = np.stack([np.cos(a), np.sin(a)], axis=1)
    o = np.array([x, y])
    walls = _ray_boxes(o, d, world.scene.boxes, h)
    tables = _ray_discs(o, d, world.scene.cylinders, h)
    expect = np.minimum(walls, tables)
    expect = np.where(expect < rng, expect, np.inf)
    wall_rays = np.isfinite(expect) & (walls < tables - 1e-3)
    table_rays = np.isfinite(expect) & (tables < walls - 1e-3)
    none = ~np.isfinite(expect)
    assert np.isinf(scan.ranges[none]).all()
    assert np.abs(scan.ranges[wall_rays] - expect[wall_rays]).max(initial=0) < 1e-3
    assert np.abs(scan.ranges[table_rays] - expect[table_rays]).max(initial=0) < 5e-3
    pts = o + scan.ranges[table_rays, np.newaxis] * d[table_rays]
    centres = np.array([c[:2] for c in world.scene.cylinders])
    radius = world.scene.cylinders[0][2]
    radial = np.min(np.hypot(*(pts[:, np.newaxis, :] - centres[np.newaxis]).transpose(2, 0, 1)), 1)
    assert np.all(np.abs(radial - radius) < 2e-4)
    return int(wall_rays.sum()), int(table_rays.sum())


def test_scan_matches_the_analytic_house_from_the_start(house: World) -> None:
    walls, tables = _check_scan_against_walls(house)
    assert walls > 200 and tables > 50  # both tables in front of the start are seen
    # Box faces are exact, not just within 1 mm.
    x, y, yaw = house.pose()
    scan = house.scan()
    a = scan.angles + yaw
    d = np.stack([np.cos(a), np.sin(a)], axis=1)
    ref = _ray_boxes(np.array([x, y]), d, house.scene.boxes, 0.174)
    tab = _ray_discs(np.array([x, y]), d, house.scene.cylinders, 0.174)
    sel = np.isfinite(scan.ranges) & (ref < tab) & (ref < 5.0)
    assert np.abs(scan.ranges[sel] - ref[sel]).max() < 1e-9


def test_scan_matches_the_analytic_house_from_many_poses(house: World) -> None:
    rng = np.random.default_rng(1)
    done = 0
    while done < 15:
        pose = (rng.uniform(-7, 7), rng.uniform(-7, 7), rng.uniform(-math.pi, math.pi))
        if not house.set_pose(pose):
            continue
        _check_scan_against_walls(house)
        done += 1


def test_scan_never_sees_the_robot(house: World) -> None:
    # Rays through the base itself (from outside it, across the centre) find nothing there.
    x, y, _ = house.pose()
    hits = house.cast_rays(
        np.array([[x + 1.0, y, 0.1], [x, y + 1.0, 0.1]]),
        np.array([[x - 1.0, y, 0.1], [x, y - 1.0, 0.1]]),
    )
    assert [h[0] for h in hits] == [-1, -1]
    # And no scan range is shorter than the distance to the nearest obstacle.
    assert np.nanmin(house.scan().ranges) > 0.5


def test_scan_noise_is_off_by_default_and_seeded_when_on() -> None:
    scene = house_scene()
    with World(scene) as w:
        exact = w.scan().ranges
        assert np.array_equal(w.scan().ranges, exact)
    cfg = replace(Config(), sensor=replace(SensorConfig(), noise=True))
    with World(scene, cfg) as w, pytest.raises(ValueError, match="noise generator"):
        w.scan()
    runs = []
    for _ in range(2):
        with World(scene, cfg, noise_rng=np.random.default_rng(42)) as w:
            runs.append(w.scan().ranges)
    assert np.array_equal(runs[0], runs[1])
    noisy = runs[0]
    assert np.array_equal(np.isinf(noisy), np.isinf(exact))
    hit = np.isfinite(exact)
    err = noisy[hit] - exact[hit]
    sigma = np.where(exact[hit] < 1.0, 0.03, 0.03 * exact[hit])
    assert 0.7 < np.std(err / sigma) < 1.3
    assert np.all(noisy[hit] >= 0) and np.all(noisy[hit] <= 5.0)


# -- drive ---------------------------------------------------------------------------------------


def test_driving_into_a_wall_stops_at_it_and_reports_a_collision(house: World) -> None:
    # The start faces world -y; the outer wall's inner face is at y = -7.4.
    robot = house.cfg.robot
    collisions = 0
    for _ in range(200):
        res = house.drive(robot.max_speed, 0.0, 0.0)
        collisions += res.collided
        x, y, yaw = house.pose()
        assert y - robot.length / 2 >= -7.4 - 1e-9, "inside the wall"
        assert not _overlaps(house.pose(), house.scene, robot)
        if res.collided:
            assert res.velocity == (0.0, 0.0, 0.0) and res.pose == house.pose()
    assert collisions > 10
    gap = (y - robot.length / 2) - (-7.4)
    assert 0.0 <= gap < 0.006  # stopped at the wall (one creeping step short at most)
    assert x == -2.125 and yaw == -math.pi / 2


def test_rejected_move_keeps_the_pose_and_zeroes_the_velocity(house: World) -> None:
    assert house.set_pose((-2.125, -7.4 + 0.285 + 0.01, -math.pi / 2))
    for _ in range(3):
        house.drive(0.8, 0.0, 0.0)
    before = house.pose()
    res = house.drive(0.8, 0.0, 0.0)
    assert res.collided and house.pose() == before and house.velocity() == (0.0, 0.0, 0.0)
    # Backing off works at once.
    res = house.drive(-0.8, 0.0, 0.0)
    assert not res.collided and house.pose()[1] > before[1]


def test_random_driving_never_penetrates() -> None:
    for spec in ("house", "random:3"):
        scene = load_scene(spec)
        rng = np.random.default_rng(7)
        with World(scene) as w:
            hits = 0
            for _ in range(600):
                cmd = (rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1.5, 1.5))
                for _ in range(5):
                    hits += w.drive(*cmd).collided
                    assert not _overlaps(w.pose(), scene, w.cfg.robot), w.pose()
            assert hits > 0


def test_set_pose_and_in_collision(house: World) -> None:
    assert not house.in_collision()
    assert house.in_collision((-1.5, 0.0, 0.0))  # on the wall x = -1.5
    assert not house.set_pose((-1.5, 0.0, 0.0))
    assert house.pose() == (-2.125, -4.975, -math.pi / 2)
    assert house.in_collision((-3.0, -6.0 + 0.4 + 0.17, 0.0))  # on a table
    assert not house.in_collision((-3.0, -6.0 + 0.4 + 0.19, 0.0))
    with pytest.raises(InputError):
        house.drive(float("nan"), 0.0, 0.0)


def test_start_in_an_obstacle_is_a_scene_error() -> None:
    s = house_scene()
    bad = Scene("bad", s.boxes, s.cylinders, (-1.5, 0.0, 0.0), s.bounds)
    with pytest.raises(SceneError, match="collides"):
        World(bad)


def test_velocity_and_acceleration_limits() -> None:
    robot = RobotConfig()
    dt = 0.05
    t = limit_twist((10.0, 0.0, 10.0), (0.0, 0.0, 0.0), robot, dt)
    assert t[0] == pytest.approx(robot.max_accel * dt) and t[2] == robot.max_yaw_accel * dt
    cur = (0.0, 0.0, 0.0)
    for _ in range(100):
        cur = limit_twist((3.0, 4.0, -5.0), cur, robot, dt)
    assert math.hypot(cur[0], cur[1]) == pytest.approx(robot.max_speed)
    assert cur[0] / cur[1] == pytest.approx(0.75) and cur[2] == -robot.max_yaw_rate


def test_integration_is_exact_on_arcs() -> None:
    # A full circle at 1 rad/s and 1 m/s comes back to the start.
    pose = (1.0, 2.0, 0.3)
    for _ in range(round(2 * math.pi / 0.01)):
        pose = integrate(pose, (1.0, 0.0, 1.0), 0.01)
    assert pose[0] == pytest.approx(1.0, abs=0.02) and pose[1] == pytest.approx(2.0, abs=0.02)
    # One exact arc of a quarter turn with radius 2 from the origin facing +x.
    end = integrate((0.0, 0.0, 0.0), (2.0, 0.0, 1.0), math.pi / 2)
    assert end == pytest.approx((2.0, 2.0, math.pi / 2))
    # Lateral motion is along the body's +y (left).
    end = integrate((0.0, 0.0, math.pi / 2), (0.0, 1.0, 0.0), 1.0)
    assert end == pytest.approx((-1.0, 0.0, math.pi / 2))


def test_drive_moves_in_body_axes(house: World) -> None:
    x0, y0, _ = house.pose()  # facing world -y: forward = -y, left = +x
    for _ in range(10):
        house.drive(0.5, 0.0, 0.0)
    x1, y1, _ = house.pose()
    assert y1 < y0 and x1 == pytest.approx(x0)
    for _ in range(10):
        house.drive(0.0, 0.5, 0.0)
    x2, _, _ = house.pose()
    assert x2 > x1
    assert house.steps == 20 and house.time == pytest.approx(1.0)


def test_youbot_drive_uses_the_vrep_signs() -> None:
    assert trs_to_twist(-1.0, 0.0, 0.0) == (1.0, -0.0, -0.0)  # forwBackVel < 0: forward
    assert trs_to_twist(0.0, 1.0, 0.0)[1] == -1.0  # leftRightVel > 0: to the right
    assert trs_to_twist(0.0, 0.0, 1.0)[2] == -1.0  # rotVel > 0: clockwise
    scene = house_scene()
    with World(scene) as a, World(scene) as b:
        for _ in range(20):
            ra = a.youbot_drive(-0.4, 0.2, 0.3)
            rb = b.drive(0.4, -0.2, -0.3)
            assert ra == rb


def test_gps_is_exact_by_default_and_noisy_when_asked(house: World) -> None:
    assert house.gps() == house.pose()
    cfg = replace(Config(), gps=GpsConfig(noise_xy=0.05, noise_yaw=0.01))
    with World(house_scene(), cfg, noise_rng=np.random.default_rng(0)) as w:
        readings = np.array([w.gps() for _ in range(2000)])
        assert np.std(readings[:, 0]) == pytest.approx(0.05, rel=0.1)
        assert np.std(readings[:, 2]) == pytest.approx(0.01, rel=0.1)
        one = w.gps(np.random.default_rng(9))
        assert one == w.gps(np.random.default_rng(9))
    with World(house_scene(), cfg) as w, pytest.raises(ValueError):
        w.gps()


def test_other_base_size_follows_the_config() -> None:
    robot = replace(RobotConfig(), length=1.0, width=0.6)
    cfg = replace(Config(), robot=robot)
    with World(house_scene(), cfg) as w:
        assert w.in_collision((-2.125, -7.4 + 0.45, -math.pi / 2))
        assert not w.in_collision((-2.125, -7.4 + 0.55, -math.pi / 2))


def test_worlds_are_independent_clients_and_close_cleanly() -> None:
    a, b = World(house_scene()), World(load_scene("random:1"))
    assert len({a.client_id, a.ray_client_id, b.client_id, b.ray_client_id}) == 4
    a.drive(0.5, 0.0, 0.0)
    assert b.steps == 0
    a.close()
    a.close()
    assert a.closed and not b.closed
    b.scan()
    b.close()


# -- determinism -----------------------------------------------------------------------------

# A reactive wanderer: its commands depend on the scans, so any difference in a scan changes the
# path. From the house start it drives about 29 m in 1,000 steps and passes a door.
_GOLDEN_SCRIPT = r"""
import hashlib, math, sys
import numpy as np
from youbot_logs.sim import World, load_scene
h = hashlib.sha256()
with World(load_scene(sys.argv[1])) as w:
    scan = w.scan()
    for k in range(1000):
        t = k * w.dt
        blocked = float(np.min(scan.ranges[np.abs(scan.angles) < 0.6])) < 1.0
        lateral = 0.15 * math.sin(0.13 * t) if float(np.min(scan.ranges)) > 0.6 else 0.0
        turn = 0.8 if blocked else 0.5 * math.sin(0.21 * t)
        res = w.drive(0.0 if blocked else 0.8, lateral, turn)
        scan = w.scan()
        h.update(repr((res.collided, res.pose, res.velocity)).encode())
        h.update(scan.ranges.tobytes())
print(h.hexdigest(), w.pose())
"""


@pytest.mark.parametrize("spec", ["house", "random:4"])
def test_golden_hash_is_identical_across_processes(spec: str) -> None:
    # Two fresh processes, run side by side.
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _GOLDEN_SCRIPT, spec],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
        for _ in range(2)
    ]
    outs = [proc.communicate(timeout=120) for proc in procs]
    assert all(proc.returncode == 0 for proc in procs), [err for _, err in outs]
    digests = {out.strip() for out, _ in outs}
    assert len(digests) == 1
    digest, _, final = next(iter(digests)).partition(" ")
    assert len(digest) == 64
    assert final != repr(load_scene(spec).start)  # it moved


def test_ray_threads_change_no_result() -> None:
    scene = load_scene("random:9")
    with World(scene, ray_threads=1) as a, World(scene, ray_threads=2) as b:
        for _ in range(30):
            assert a.drive(0.6, 0.1, 0.7) == b.drive(0.6, 0.1, 0.7)
            assert np.array_equal(a.scan().ranges, b.scan().ranges)
