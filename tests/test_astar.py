"""planner.kind = "astar": clearance-weighted grid A* with smoothing on the inflated map."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import ndimage

from youbot_logs import stack
from youbot_logs.config import Config, PlannerConfig, RobotConfig
from youbot_logs.frames import GridSpec
from youbot_logs.mapping import inflation_radius_cells, traversable
from youbot_logs.planning import plan_astar, plan_prm, segment_free
from youbot_logs.planning._kernels import clearance
from youbot_logs.sim.groundtruth import ground_truth
from youbot_logs.sim.scenes import Scene

CFG = PlannerConfig(kind="astar")
RADIUS = RobotConfig().radius


def _door_scene(door: float, shift: float) -> Scene:
    """Two 5 m x 4 m rooms side by side, the wall between them at x = shift with one door."""
    t, h = 0.1, 0.4
    y0 = -0.3 + shift
    boxes = (
        (0.0, -2.0, 10.1, t, h),
        (0.0, 2.0, 10.1, t, h),
        (-5.0, 0.0, t, 4.1, h),
        (5.0, 0.0, t, 4.1, h),
        (shift, (-2.05 + y0) / 2, t, y0 + 2.05, h),
        (shift, (y0 + door + 2.05) / 2, t, 2.05 - y0 - door, h),
    )
    return Scene("door", boxes, (), (-2.5, 0.3, 0.0), (-5.05, -2.05, 5.05, 2.05))


def _nav(scene: Scene, cpm: int) -> tuple[np.ndarray, GridSpec, np.ndarray]:
    spec = GridSpec((0.013, -0.027), 50.0, cpm)
    occ = ground_truth(scene, spec)
    lo = np.where(occ, 100, -100).astype(np.int16)
    return traversable(lo, inflation_radius_cells(RADIUS, cpm)), spec, occ


@pytest.mark.parametrize("door", [1.0, 1.1])
def test_threads_a_one_metre_door_at_every_alignment(door: float) -> None:
    """At 10 cells/m a 1.0 m door stays open in the inflated map whatever its offset to the
    grid, and the A* goes through it, every time; the PRM of the seed often does not."""
    prm_ok = 0
    offsets = [k * 0.0137 for k in range(15)]  # 0 .. 0.19 m: every alignment to 0.1 m cells
    for shift in offsets:
        free, spec, occ = _nav(_door_scene(door, shift), 10)
        res = plan_astar(free, spec, (-2.5, 0.3), (2.5, -0.4), CFG, snap_radius=RADIUS)
        assert res.ok, (door, shift, res.reason)
        wp = res.waypoints
        assert all(segment_free(free, spec, a, b) for a, b in itertools.pairwise(wp))
        # every point of the path keeps the inflation radius from every wall
        dense = np.concatenate([np.linspace(a, b, 50) for a, b in itertools.pairwise(wp)])
        wall = spec.cell_to_gps(np.argwhere(occ)[:, ::-1])
        d = np.min(
            np.hypot(dense[:, None, 0] - wall[None, :, 0], dense[:, None, 1] - wall[None, :, 1]),
            axis=1,
        )
        assert d.min() >= RADIUS + 0.05 - 1e-9  # cell centres: 0.4 m minus half a cell
        rng = np.random.default_rng(7)
        prm_ok += plan_prm(free, spec, (-2.5, 0.3), (2.5, -0.4), PlannerConfig(), rng).ok
    assert prm_ok < len(offsets)


def test_five_cells_per_metre_closes_some_one_metre_doors() -> None:
    """Why the better stack maps at 0.1 m: on the seed's 0.2 m grid the 0.35 m inflation (two
    cells) shuts a 1.0 m door at some offsets, and no planner can go through a closed door."""
    closed = 0
    for k in range(10):
        free, spec, _ = _nav(_door_scene(1.0, k * 0.021), 5)
        res = plan_astar(free, spec, (-2.5, 0.3), (2.5, -0.4), CFG, snap_radius=RADIUS)
        closed += not res.ok
    assert closed > 0


def test_path_keeps_to_the_middle_and_smoothing_keeps_clearance() -> None:
    free, spec, _ = _nav(_door_scene(1.2, 0.05), 10)
    cap = round(CFG.clearance_m * 10 * 12)
    clear = clearance(np.ascontiguousarray(free), cap)

    def min_clear(wp: np.ndarray) -> int:
        pts = np.concatenate([np.linspace(a, b, 80) for a, b in itertools.pairwise(wp)])
        cells = spec.gps_to_cell(pts)
        return int(clear[cells[:, 1], cells[:, 0]].min())

    smooth = plan_astar(free, spec, (-2.5, 0.3), (2.5, -0.4), CFG)
    raw = plan_astar(
        free, spec, (-2.5, 0.3), (2.5, -0.4), PlannerConfig(kind="astar", smooth=False)
    )
    plain = plan_astar(
        free, spec, (-2.5, 0.3), (2.5, -0.4), PlannerConfig(kind="astar", clearance_weight=0.0)
    )
    assert smooth.ok and raw.ok and plain.ok
    assert len(smooth.waypoints) < len(raw.waypoints)
    assert smooth.length <= raw.length + 1e-9
    assert min_clear(smooth.waypoints) >= min(min_clear(raw.waypoints), cap)
    assert min_clear(raw.waypoints) >= min_clear(plain.waypoints)


def test_clearance_matches_a_chamfer_reference() -> None:
    rng = np.random.default_rng(3)
    free = ndimage.binary_opening(rng.random((60, 70)) > 0.25)
    got = clearance(np.ascontiguousarray(free), 10**6)
    # reference: Dijkstra-free chamfer by repeated relaxation
    ref = np.where(free, 10**6, 0).astype(np.int64)
    pad = np.pad(ref, 1)  # outside the grid: blocked
    for _ in range(200):
        p = np.pad(ref, 1)
        best = ref.copy()
        for dy, dx, c in [
            (0, 1, 12),
            (0, -1, 12),
            (1, 0, 12),
            (-1, 0, 12),
            (1, 1, 17),
            (1, -1, 17),
            (-1, 1, 17),
            (-1, -1, 17),
        ]:
            best = np.minimum(best, p[1 + dy : 61 + dy, 1 + dx : 71 + dx] + c)
        best = np.where(free, best, 0)
        if np.array_equal(best, ref):
            break
        ref = best
    del pad
    assert np.array_equal(np.where(free, got, 0), ref)
    assert np.all(got[~free] == -1)


def test_through_the_stack_unreachable_snapped_and_deterministic() -> None:
    cfg = Config().with_values({"planner.kind": "astar", "mapping.cells_per_m": 10})
    grid = stack.warm_up_grid(cfg)
    req = stack.PlanRequest(start=(-1.0, 0.0), goal=(1.5, 0.5), seed=0, counter=3, scans=3)
    a, b = stack.plan(grid, cfg, req), stack.plan(grid, cfg, req)
    assert a.ok and np.array_equal(a.waypoints, b.waypoints) and a.seed == () and a.attempts == 1
    nav = stack.navigation_free(grid, cfg)
    c = stack.plan(grid, cfg, req, free=nav)
    assert np.array_equal(a.waypoints, c.waypoints)
    free = np.zeros((100, 100), dtype=bool)
    free[10:40, 10:40] = True
    free[10:40, 60:90] = True
    spec = GridSpec((0.0, 0.0), 10.0, 10)
    res = plan_astar(free, spec, (-3.0, -3.0), (3.0, -3.0), CFG)
    assert not res.ok and "no path" in res.reason
    snapped = plan_astar(free, spec, (-3.0, -0.97), (-2.0, -2.0), CFG, snap_radius=0.35)
    assert snapped.ok and "snapped" in snapped.reason
    assert np.array_equal(snapped.waypoints[0], [-3.0, -0.97])
