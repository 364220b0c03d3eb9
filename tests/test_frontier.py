"""The frontier strategy: doorway choice, no frontier, visited places, corners, pieces, kernels."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pytest
from numpy.typing import ArrayLike
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from youbot_logs.config import ExploreConfig, RobotConfig
from youbot_logs.errors import ConfigError, InputError
from youbot_logs.explore import (
    FREE,
    FrontierParams,
    TargetChoice,
    analyze_frontiers,
    choose_target_frontier,
    frontier_mask,
)
from youbot_logs.explore.frontier import OCCUPIED, UNKNOWN, _distance_transform
from youbot_logs.frames import GridSpec
from youbot_logs.mapping import inflate, inflation_radius_cells
from youbot_logs.planning import plan_grid_astar

SPEC = GridSpec((0.4, -0.3), 20.0, 5)  # 100 x 100 cells of 0.2 m
CFG = ExploreConfig()
RADIUS = RobotConfig().radius


def cell_box(x0: float, x1: float, y0: float, y1: float) -> tuple[slice, slice]:
    """Rows and columns of the cells holding the GPS corners ``(x0, y0)`` .. ``(x1, y1)``."""
    (ax, ay), (bx, by) = SPEC.gps_to_cell((x0, y0)), SPEC.gps_to_cell((x1, y1))
    return slice(ay, by + 1), slice(ax, bx + 1)


def paint(cls: np.ndarray, x0: float, x1: float, y0: float, y1: float, value: int) -> None:
    """Set the cells holding the GPS box ``[x0, x1] x [y0, y1]``."""
    cls[cell_box(x0, x1, y0, y1)] = value


def walled(cls: np.ndarray, x0: float, x1: float, y0: float, y1: float) -> tuple[int, ...]:
    """Known-free box with a one-cell wall ring around it; returns its cell bounds."""
    rows, cols = cell_box(x0, x1, y0, y1)
    cls[rows.start - 1 : rows.stop + 1, cols.start - 1 : cols.stop + 1] = OCCUPIED
    cls[rows, cols] = FREE
    return (cols.start, cols.stop - 1, rows.start, rows.stop - 1)


def nav_free(cls: np.ndarray, spec: GridSpec = SPEC) -> np.ndarray:
    """The stack's traversable mask: probabilities inflated by the robot radius, then < 0.5."""
    prob = np.where(cls == FREE, 0.2, np.where(cls == OCCUPIED, 0.8, 0.5))
    infl = inflate(prob, inflation_radius_cells(RADIUS, spec.cells_per_m))
    return infl < 0.5


def room(
    doors: tuple[str, ...] = ("east",), x0: float = -4.0, x1: float = 0.0, half: float = 2.0
) -> np.ndarray:
    """A known room ``[x0, x1] x [-half, half]`` walled by one-cell walls, unknown outside.

    Each door is a gap of 9 cells (1.8 m) centred on y = 0 in the east or west wall, known free.
    """
    cls = np.full(SPEC.shape, UNKNOWN, dtype=np.int8)
    ax, bx, _, _ = walled(cls, x0, x1, -half, half)
    iy = int(SPEC.gps_to_cell((0.0, 0.0))[1])
    for door in doors:
        ix = bx + 1 if door == "east" else ax - 1
        cls[iy - 4 : iy + 5, ix] = FREE
    return cls


def choose(
    cls: np.ndarray,
    pose: tuple[float, float, float],
    visited: ArrayLike | None = None,
    **kw: Any,
) -> TargetChoice:
    return choose_target_frontier(
        cls,
        SPEC,
        pose,
        nav_free(cls),
        CFG,
        np.random.default_rng(0),
        visited=visited,
        params=FrontierParams(**kw),
    )


def test_doorway_is_chosen_and_reachable() -> None:
    cls = room(("east",))
    pose = (-3.0, 0.5, math.pi)  # facing away from the door: the strategy looks all around
    free = nav_free(cls)
    res = choose_target_frontier(cls, SPEC, pose, free, CFG, np.random.default_rng(0))
    assert res.found and res.target is not None
    assert res.half_angle_deg == 180.0 and res.candidates == 1
    door_cells = np.argwhere(room(("east",)) != room(()))  # (iy, ix) of the doorway
    door = SPEC.cell_to_gps(door_cells[:, ::-1]).mean(axis=0)
    assert math.dist(res.target, door) < 1.0
    cell = SPEC.gps_to_cell(res.target)
    np.testing.assert_allclose(SPEC.cell_to_gps(cell), res.target)  # a cell centre
    assert free[cell[1], cell[0]]
    plan = plan_grid_astar(free, SPEC, pose[:2], res.target)
    assert plan.ok
    fa = analyze_frontiers(cls, SPEC, pose, free)
    assert fa.clusters == 1 and fa.pieces == 1
    # the frontier is the doorway column: 1.6 m of cells
    assert fa.size[0] == 9 and fa.gain_m[0] == pytest.approx(1.8)
    assert fa.travel_m[0] == pytest.approx(plan.length, rel=0.15)


def test_fully_explored_closed_map_finds_nothing() -> None:
    cls = room(())
    rng = np.random.default_rng(3)
    res = choose_target_frontier(cls, SPEC, (-2.0, 0.0, 0.0), nav_free(cls), CFG, rng)
    assert res == TargetChoice(found=False, target=None, half_angle_deg=180.0, candidates=0)
    assert rng.integers(1 << 30) == np.random.default_rng(3).integers(1 << 30)  # no draw


def test_unreachable_frontier_finds_nothing() -> None:
    """A frontier outside the closed room (seen through nothing the robot can pass)."""
    cls = room(())
    paint(cls, 2.0, 4.0, -1.0, 1.0, FREE)  # a free patch beyond the wall, bordered by unknown
    free = nav_free(cls)
    fa = analyze_frontiers(cls, SPEC, (-2.0, 0.0, 0.0), free)
    assert fa.clusters == 1 and fa.pieces >= 1 and fa.goals.shape == (0, 2)
    assert not choose(cls, (-2.0, 0.0, 0.0)).found


def test_robot_in_the_inflated_margin() -> None:
    cls = room(("east",))
    free = nav_free(cls)
    # the second row off the south wall: inside the inflated margin, 0.2 m from a free cell
    rows, cols = cell_box(-4.0, 0.0, -2.0, 2.0)
    pose = (*SPEC.cell_to_gps((cols.start + 8, rows.start + 1)), 0.0)
    assert not free[SPEC.gps_to_cell(pose[:2])[1], SPEC.gps_to_cell(pose[:2])[0]]
    assert choose(cls, pose).found
    fa = analyze_frontiers(cls, SPEC, pose, free)
    assert fa.start_cell is not None
    s = SPEC.cell_to_gps(fa.start_cell)
    assert math.dist(s, pose[:2]) <= RADIUS
    # no free cell within the snap radius: nothing, as a value
    assert not choose(cls, pose, snap_m=0.1).found
    assert analyze_frontiers(cls, SPEC, pose, free, FrontierParams(snap_m=0.1)).start_cell is None


def test_visited_penalty_moves_the_choice() -> None:
    cls = room(("east", "west"))
    pose = (-1.8, 0.0, 0.0)  # nearer to the east door
    first = choose(cls, pose)
    assert first.found and first.target is not None and first.target[0] > -1.0
    assert first.candidates == 2
    second = choose(cls, pose, visited=[first.target])
    assert second.found and second.target is not None and second.target[0] < -3.0
    # the penalty is graded: far-away visits do not matter
    far = choose(cls, pose, visited=np.array([[first.target[0] - 3.0, 5.0]]))
    assert far == first
    # visit_limit drops a twice-visited goal even with no penalty; 0 disables the drop
    twice = [first.target, first.target]
    dropped = choose(cls, pose, visited=twice, visited_penalty_m=0.0)
    assert dropped.target == second.target and dropped.candidates == 1
    kept = choose(cls, pose, visited=twice, visited_penalty_m=0.0, visit_limit=0)
    assert kept == first
    both = [first.target, first.target, second.target, second.target]
    assert choose(cls, pose, visited=both) == TargetChoice(False, None, 180.0, 0)
    fa = analyze_frontiers(cls, SPEC, pose, nav_free(cls), visited=[first.target])
    row = int(np.argmin(np.hypot(*(fa.targets - np.array(first.target)).T)))
    assert fa.visits[row] == 1 and fa.penalty_m[row] == pytest.approx(4.0)
    assert choose(cls, pose, visited=np.zeros((0, 2))) == first


def test_corners_are_privileged() -> None:
    """Two unknown pockets: one in a room corner, a bigger and nearer one mid-wall."""
    cls = np.full(SPEC.shape, UNKNOWN, dtype=np.int8)
    walled(cls, -4.0, 4.0, -2.0, 2.0)
    paint(cls, -4.0, -3.5, 1.5, 2.0, UNKNOWN)  # north-west corner pocket
    paint(cls, 3.5, 4.0, -0.25, 0.25, UNKNOWN)  # middle of the east wall
    pose = (0.3, 0.0, 0.0)  # a little nearer the east pocket
    free = nav_free(cls)
    fa = analyze_frontiers(cls, SPEC, pose, free)
    assert fa.goals.shape[0] == 2
    west = int(np.argmin(fa.targets[:, 0]))
    east = 1 - west
    assert fa.corner[west] > 0.3 and fa.corner[east] == 0.0
    assert choose(cls, pose, corner_bonus_m=0.0).target == tuple(fa.targets[east])
    # score gap without the bonus: (2.2 - 2.97) - (1.2 - 4.1) = 2.13 m; corner 0.5
    assert fa.score[east] - fa.score[west] == pytest.approx(2.133 - 0.5, abs=0.01)
    assert choose(cls, pose, corner_bonus_m=4.0).target == tuple(fa.targets[east])
    assert choose(cls, pose, corner_bonus_m=4.5).target == tuple(fa.targets[west])
    # a corridor (walls on two opposite sides only) is not a corner
    cls2 = np.full(SPEC.shape, UNKNOWN, dtype=np.int8)
    rows, _ = cell_box(-4.0, 4.0, -0.8, 0.8)
    cls2[rows.start - 1 : rows.stop + 1, 20:80] = OCCUPIED
    cls2[rows, 20:80] = FREE
    fa2 = analyze_frontiers(cls2, SPEC, (0.0, 0.0, 0.0), nav_free(cls2))
    assert fa2.goals.shape[0] == 2 and np.all(fa2.corner == 0.0)


def test_long_frontiers_are_split_doorways_are_not() -> None:
    cls = np.full(SPEC.shape, UNKNOWN, dtype=np.int8)
    _, bx, _, _ = walled(cls, -4.0, 0.0, -3.0, 3.0)
    cls[:, bx + 1] = np.where(cls[:, bx + 1] == OCCUPIED, UNKNOWN, cls[:, bx + 1])
    cls[:, bx] = np.where(cls[:, bx] == OCCUPIED, UNKNOWN, cls[:, bx])  # east side open
    pose = (-2.0, 0.0, 0.0)
    fa = analyze_frontiers(cls, SPEC, pose, nav_free(cls))
    assert fa.clusters == 1 and fa.pieces == 3  # 31 cells over 3 m tiles: ceil(6.2 / 3)
    assert fa.size.sum() == 31 and np.all(fa.size <= 15)
    assert (
        analyze_frontiers(cls, SPEC, pose, nav_free(cls), FrontierParams(split_m=0.0)).pieces == 1
    )
    door = analyze_frontiers(room(("east",)), SPEC, pose, nav_free(room(("east",))))
    assert door.pieces == 1


def test_small_clusters_and_unknown_holes_are_ignored() -> None:
    cls = room(())
    ix, iy = SPEC.gps_to_cell((-2.0, 0.0))
    cls[iy, ix] = UNKNOWN  # a one-cell hole: four frontier cells around it
    pose = (-3.0, 1.0, 0.0)
    assert not choose(cls, pose).found
    fa = analyze_frontiers(cls, SPEC, pose, nav_free(cls), FrontierParams(min_unknown_m2=0.01))
    assert fa.clusters == 1 and int(fa.frontier.sum()) == 4
    fa = analyze_frontiers(
        cls, SPEC, pose, nav_free(cls), FrontierParams(min_unknown_m2=0.01, min_frontier_m=1.0)
    )
    assert fa.clusters == 0
    # a bigger unknown region (6 cells >= 0.2 m^2 = 5 cells) is a frontier at the defaults
    cls[iy, ix : ix + 3] = UNKNOWN
    cls[iy + 1, ix : ix + 3] = UNKNOWN
    assert analyze_frontiers(cls, SPEC, pose, nav_free(cls)).clusters == 1


def test_frontier_cells_and_clusters_match_scipy() -> None:
    rng = np.random.default_rng(11)
    for _ in range(5):
        cls = rng.choice(np.array([FREE, FREE, FREE, OCCUPIED, UNKNOWN], np.int8), SPEC.shape)
        fa = analyze_frontiers(
            cls,
            SPEC,
            (0.0, 0.0, 0.0),
            cls == FREE,
            FrontierParams(min_unknown_m2=0.01, min_frontier_m=0.01),
        )
        ref = frontier_mask(cls)
        np.testing.assert_array_equal(fa.frontier, ref)
        _, n = ndimage.label(ref, structure=np.ones((3, 3), bool))
        assert fa.clusters == n
    # off-map neighbours are not unknown
    cls = np.full(SPEC.shape, FREE, dtype=np.int8)
    assert not frontier_mask(cls).any()
    assert not choose_target_frontier(
        cls, SPEC, (0.0, 0.0, 0.0), cls == FREE, CFG, np.random.default_rng(0)
    ).found


def _reference_distances(free: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """The same graph for scipy's Dijkstra: 8-connected, no corner cutting, costs 12 / 17."""
    h, w = free.shape
    rows, cols, vals = [], [], []
    for dy, dx, c in [(0, 1, 12), (1, 0, 12), (1, 1, 17), (1, -1, 17)]:
        for y in range(h):
            for x in range(w):
                y2, x2 = y + dy, x + dx
                if not (0 <= y2 < h and 0 <= x2 < w) or not (free[y, x] and free[y2, x2]):
                    continue
                if dx and dy and not (free[y, x2] and free[y2, x]):
                    continue
                rows.append(y * w + x)
                cols.append(y2 * w + x2)
                vals.append(c)
    g = coo_matrix((vals, (rows, cols)), shape=(h * w, h * w)).tocsr()
    d = dijkstra(g, directed=False, indices=start[1] * w + start[0])
    return np.where(np.isfinite(d), d, -1).reshape(h, w)


def test_distance_transform_matches_scipy() -> None:
    rng = np.random.default_rng(5)
    for _ in range(3):
        free = rng.random((40, 50)) < 0.75
        free[20, 25] = True
        got = _distance_transform(np.ascontiguousarray(free), 25, 20)
        np.testing.assert_array_equal(got, _reference_distances(free, (25, 20)))


def test_determinism() -> None:
    cls = room(("east", "west"))
    pose = (-2.0, 0.0, 0.3)  # equidistant doors: the tie goes to the lower piece index
    a = [choose(cls, pose) for _ in range(3)]
    assert a[0] == a[1] == a[2]
    others = {
        choose_target_frontier(cls, SPEC, pose, nav_free(cls), CFG, np.random.default_rng(s)).target
        for s in range(10)
    }
    assert others == {a[0].target}
    f1 = analyze_frontiers(cls, SPEC, pose, nav_free(cls))
    f2 = analyze_frontiers(cls.copy(), SPEC, pose, nav_free(cls).copy())
    for name in ("frontier", "goals", "targets", "gain_m", "travel_m", "corner", "score"):
        np.testing.assert_array_equal(getattr(f1, name), getattr(f2, name))
    assert f1.best == f2.best


def test_bad_inputs() -> None:
    cls = room(("east",))
    free = nav_free(cls)
    rng = np.random.default_rng(0)
    with pytest.raises(InputError):
        choose_target_frontier(cls[:10], SPEC, (0, 0, 0), free, CFG, rng)
    with pytest.raises(InputError):
        choose_target_frontier(cls.astype(float), SPEC, (0, 0, 0), free, CFG, rng)
    with pytest.raises(InputError):
        choose_target_frontier(cls, SPEC, (0, 0, 0), free.astype(np.uint8), CFG, rng)
    with pytest.raises(InputError):
        choose_target_frontier(cls, SPEC, (0, 0, 0), free[:, :5], CFG, rng)
    with pytest.raises(InputError):
        choose_target_frontier(cls, SPEC, (0, math.nan, 0), free, CFG, rng)
    with pytest.raises(InputError):
        choose_target_frontier(cls, SPEC, (0, 0, 0), free, CFG, rng, visited=[1.0, 2.0, 3.0])
    with pytest.raises(ConfigError):
        FrontierParams(reach_m=0.0)
    with pytest.raises(ConfigError):
        FrontierParams(gain_weight=-1.0)
    with pytest.raises(ConfigError):
        FrontierParams(visit_limit=1.5)  # type: ignore[arg-type]
    # a robot off the map is no error: nothing is reachable
    assert not choose_target_frontier(cls, SPEC, (50.0, 0, 0), free, CFG, rng).found


def test_fast_on_the_full_seed_map() -> None:
    """250 x 250 (the seed's 50 m map): a house-sized known area and an all-free worst case."""
    spec = GridSpec((0.0, 0.0), 50.0, 5)
    rng = np.random.default_rng(2)
    cls = np.full(spec.shape, UNKNOWN, dtype=np.int8)
    cls[50:201, 50:201] = FREE  # 30 m x 30 m known: 6 x 6 rooms of 5 m, 2 m doorways
    for k in range(50, 201, 25):
        cls[k, 50:201] = OCCUPIED
        cls[50:201, k] = OCCUPIED
    for k in range(75, 200, 25):
        for c in range(50, 200, 25):
            cls[k, c + 8 : c + 18] = FREE
            cls[c + 8 : c + 18, k] = FREE
    cls[133:143, 200] = FREE  # the one doorway out of the known area, east
    iy, ix = np.mgrid[0:250, 0:250]
    inner = ((ix - 50) % 25 >= 5) & ((ix - 50) % 25 <= 20) & ((iy - 50) % 25 >= 5)
    inner &= (iy - 50) % 25 <= 20
    cls[inner & (rng.random(spec.shape) < 0.005) & (cls == FREE)] = OCCUPIED  # clutter
    worst = np.zeros(spec.shape, dtype=np.int8)
    worst[:2], worst[-2:], worst[:, :2], worst[:, -2:] = UNKNOWN, UNKNOWN, UNKNOWN, UNKNOWN
    pose = (*spec.cell_to_gps((112, 112)), 0.0)
    for c in (cls, worst):
        free = nav_free(c, spec)
        res = choose_target_frontier(c, spec, pose, free, CFG, rng)  # compiles on first use
        assert res.found and res.target is not None
        if c is cls:
            assert spec.gps_to_cell(res.target)[0] >= 195  # the east doorway, 20 m away
        times = []
        for _ in range(15):
            t = time.perf_counter()
            choose_target_frontier(c, spec, pose, free, CFG, rng)
            times.append(time.perf_counter() - t)
        # measured 1-4 ms; the bound only guards against a fall back to Python speed
        assert float(np.median(times)) < 0.05


def test_goals_keep_a_minimum_travel() -> None:
    """A frontier right beside the robot gets a goal it must drive to (which turns it)."""
    cls = room(("east",))
    pose = (-1.0, 0.0, math.pi)
    free = nav_free(cls)
    near = analyze_frontiers(cls, SPEC, pose, free, FrontierParams(min_travel_m=0.0))
    far = analyze_frontiers(cls, SPEC, pose, free, FrontierParams(min_travel_m=1.5))
    assert near.travel_m[0] < 1.5 <= far.travel_m[0] < 2.5
    # no cell far enough: the limit is dropped rather than the frontier
    none = analyze_frontiers(cls, SPEC, pose, free, FrontierParams(min_travel_m=50.0))
    np.testing.assert_array_equal(none.goals, near.goals)
    assert choose(cls, pose).found


def test_information_gain_counts_unknown_cells_rays_reach() -> None:
    """info_m2: the unknown area a turn of rays from the goal sees; walls stop rays, unknown
    cells do not; with info_weight the bigger view wins over a slightly shorter trip."""
    from youbot_logs.explore._kernels import info_gain
    from youbot_logs.pmath import PI, sincos_array

    cls = np.full((40, 40), UNKNOWN, dtype=np.int8)
    cls[15:25, 5:35] = 0  # a free corridor along x
    cls[14, :] = OCCUPIED
    cls[25, :] = OCCUPIED
    s, c = sincos_array(np.arange(72) * (2 * PI / 72))
    gx = np.array([20, 6], dtype=np.int64)
    gy = np.array([20, 20], dtype=np.int64)
    seen = info_gain(cls, gx, gy, c, s, 8.0, 0)
    # from the middle both corridor ends are far (free cells): little unknown; from x = 6 the
    # unknown end of the corridor (x < 5) is within reach
    assert seen[0] == 0 and seen[1] > 20
    cls[15:25, 4] = OCCUPIED  # close that end: the wall stops the rays
    assert info_gain(cls, gx, gy, c, s, 8.0, 0)[1] == 0
    assert info_gain(cls, gx[:1], gy[:1], c, s, 30.0, 0)[0] > 0  # the far end, in range now


def test_params_have_one_home_the_configuration() -> None:
    """FrontierParams' defaults are the configuration's; from_config carries every key."""
    from youbot_logs.config import Config
    from youbot_logs.presets import preset_config

    assert FrontierParams() == FrontierParams.from_config(Config())
    best = FrontierParams.from_config(preset_config("best"))
    e = preset_config("best").explore
    assert best.info_weight == e.frontier_info_weight > 0
    assert best.gain_rays == e.frontier_gain_rays  # counted only when weighed
    assert FrontierParams().gain_rays == 0
    cfg = Config().with_overrides(["explore.frontier_split_m=2.5", "robot.radius=0.4"])
    p = FrontierParams.from_config(cfg)
    assert (p.split_m, p.snap_m) == (2.5, 0.4)
