"""PRM planner, grid A* baseline and the exact segment check, on hand-made free masks."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from youbot_logs.config import PlannerConfig
from youbot_logs.errors import InputError
from youbot_logs.frames import GridSpec
from youbot_logs.planning import PlanResult, plan_grid_astar, plan_prm, segment_free

SPEC = GridSpec((0.0, 0.0), 50.0, 5)
CFG = PlannerConfig()


def box(free: np.ndarray, x0: float, x1: float, y0: float, y1: float, value: bool) -> None:
    """Set the cells whose centres lie in ``[x0, x1) x [y0, y1)`` (GPS)."""
    a = SPEC.gps_to_cell((x0, y0))
    b = SPEC.gps_to_cell((x1, y1))
    free[a[1] : b[1], a[0] : b[0]] = value


def block(free: np.ndarray, x: float, y: float) -> None:
    """Block the one cell holding GPS ``(x, y)``."""
    ix, iy = SPEC.gps_to_cell((x, y))
    free[iy, ix] = False


def room(x0: float = -5.0, x1: float = 5.0, y0: float = -5.0, y1: float = 5.0) -> np.ndarray:
    free = np.zeros(SPEC.shape, dtype=bool)
    box(free, x0, x1, y0, y1, True)
    return free


def two_rooms(gap: float | None) -> np.ndarray:
    """Two 10 m x 10 m rooms side by side; the wall between them (0.4 m) has a ``gap`` m door."""
    free = room(-10.0, 10.0, -5.0, 5.0)
    box(free, -0.2, 0.2, -5.0, 5.0, False)
    if gap is not None:
        box(free, -0.2, 0.2, -3.0 - gap / 2, -3.0 + gap / 2, True)
    return free


def dense_free(free: np.ndarray, a: np.ndarray, b: np.ndarray, step: float = 0.005) -> bool:
    """Independent check: sample the segment finely, every sample's cell must be free."""
    n = max(2, math.ceil(float(np.hypot(*(b - a))) / step) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    cells = SPEC.gps_to_cell(a + t * (b - a))
    inside = SPEC.contains(cells)
    if not np.all(inside):
        return False
    return bool(np.all(free[cells[:, 1], cells[:, 0]]))


def assert_path_clear(free: np.ndarray, res: PlanResult, skip_first: bool = False) -> None:
    w = res.waypoints
    for k in range(1 if skip_first else 0, w.shape[0] - 1):
        assert dense_free(free, w[k], w[k + 1]), f"leg {k} {w[k]} -> {w[k + 1]} crosses a wall"


# --- segment_free -------------------------------------------------------------------------


def test_segment_free_basic_cases() -> None:
    free = room()
    assert segment_free(free, SPEC, (-4.0, -4.0), (4.0, 3.0))
    assert segment_free(free, SPEC, (1.0, 1.0), (1.0, 1.0))  # a point in a free cell
    assert not segment_free(free, SPEC, (-4.0, 0.0), (5.5, 0.0))  # leaves the room
    assert not segment_free(free, SPEC, (-4.0, 0.0), (30.0, 0.0))  # leaves the map
    block(free, 0.1, 0.1)  # one blocked cell: [0, 0.2)^2
    assert not segment_free(free, SPEC, (-2.0, 0.1), (2.0, 0.1))
    assert not segment_free(free, SPEC, (0.1, 0.1), (2.0, 2.0))  # starts in the blocked cell
    assert not segment_free(free, SPEC, (-2.0, -2.0), (0.1, 0.15))  # ends in it
    assert segment_free(free, SPEC, (-2.0, 0.3), (2.0, 0.3))  # passes just above it


def test_segment_free_vertex_crossing_is_blocked() -> None:
    """Two diagonal blocked cells touching at a vertex: no squeezing through the vertex."""
    free = room()
    # cells (x in [0, 0.2), y in [0.2, 0.4)) and (x in [0.2, 0.4), y in [0, 0.2)) blocked
    block(free, 0.1, 0.3)
    block(free, 0.3, 0.1)
    # exactly through the shared vertex (0.2, 0.2), on the other diagonal
    assert not segment_free(free, SPEC, (0.1, 0.1), (0.3, 0.3))
    assert not segment_free(free, SPEC, (-0.9, -0.9), (1.1, 1.1))
    # slightly off the vertex the segment touches one of them too
    assert not segment_free(free, SPEC, (0.1, 0.1), (0.3, 0.31))


def test_segment_free_escape() -> None:
    """``escape_m``: the leading non-free run near ``a`` is ignored, nothing else is."""
    free = room()
    box(free, -5.0, 5.0, -5.0, -4.6, False)  # a 0.4 m inflated margin along the bottom wall
    # rows y in [-5, -4.8) and [-4.8, -4.6) are blocked; a stands in the lower one
    a, b = (0.0, -4.9), (0.0, 2.0)
    assert not segment_free(free, SPEC, a, b)
    assert segment_free(free, SPEC, a, b, escape_m=0.35)
    assert segment_free(free, SPEC, a, b, escape_m=0.1)  # the next row is entered 0.1 m away
    assert not segment_free(free, SPEC, a, b, escape_m=0.05)
    assert not segment_free(free, SPEC, a, b, escape_m=0.0)  # own cell only
    assert segment_free(free, SPEC, (0.0, -4.7), b, escape_m=0.0)
    block(free, 0.0, 1.0)
    assert not segment_free(free, SPEC, a, b, escape_m=0.35)  # a later block still counts
    with pytest.raises(InputError):
        segment_free(free, SPEC, a, b, escape_m=-1.0)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    ax=st.floats(-3.0, 3.0),
    ay=st.floats(-3.0, 3.0),
    bx=st.floats(-3.0, 3.0),
    by=st.floats(-3.0, 3.0),
)
def test_segment_free_is_sound(seed: int, ax: float, ay: float, bx: float, by: float) -> None:
    """True means no fine sample of the segment lies in a blocked cell (random clutter)."""
    free = room(-4.0, 4.0, -4.0, 4.0)
    rng = np.random.default_rng(seed)
    free &= rng.random(SPEC.shape) > 0.03
    a, b = np.array([ax, ay]), np.array([bx, by])
    if segment_free(free, SPEC, a, b):
        assert dense_free(free, a, b, step=0.002)


def test_segment_free_inputs() -> None:
    with pytest.raises(InputError):
        segment_free(np.zeros(SPEC.shape, dtype=np.int8), SPEC, (0, 0), (1, 1))
    with pytest.raises(InputError):
        segment_free(np.zeros((10, 10), dtype=bool), SPEC, (0, 0), (1, 1))
    with pytest.raises(InputError):
        segment_free(room(), SPEC, (0, math.nan), (1, 1))


# --- PRM ----------------------------------------------------------------------------------


def test_open_room_succeeds() -> None:
    free = room()
    start, goal = np.array([-4.0, -4.0]), np.array([4.0, 3.5])
    res = plan_prm(free, SPEC, start, goal, CFG, np.random.default_rng(1))
    assert res.ok and res.attempts == 1 and res.reason == "ok"
    np.testing.assert_array_equal(res.waypoints[0], start)
    np.testing.assert_array_equal(res.waypoints[-1], goal)
    # visible start and goal: the direct edge wins
    assert res.waypoints.shape == (2, 2)
    assert res.length == pytest.approx(float(np.hypot(*(goal - start))))
    assert res.nodes.shape == (CFG.nodes + 2, 2)
    np.testing.assert_array_equal(res.nodes[-2], start)
    np.testing.assert_array_equal(res.nodes[-1], goal)


def test_roadmap_structure() -> None:
    free = two_rooms(1.2)
    res = plan_prm(free, SPEC, (-8.0, 3.0), (8.0, 3.0), CFG, np.random.default_rng(3))
    assert res.ok
    m = res.nodes.shape[0] - 2
    assert m == CFG.nodes + (res.attempts - 1) * CFG.extra_nodes
    # every sampled node in a free cell
    cells = SPEC.gps_to_cell(res.nodes)
    assert np.all(free[cells[:, 1], cells[:, 0]])
    # edges: sorted, i < j, clear, roadmap edges within the connection distance
    e = res.edges
    assert np.all(e[:, 0] < e[:, 1])
    assert np.all(np.lexsort((e[:, 1], e[:, 0])) == np.arange(e.shape[0]))
    for i, j in e.tolist():
        assert dense_free(free, res.nodes[i], res.nodes[j])
        if j < m:
            assert np.hypot(*(res.nodes[i] - res.nodes[j])) <= CFG.connection_distance + 1e-9
    # exactly one link each for start and goal (no direct edge through the wall)
    assert int(np.sum(e[:, 1] == m)) == 1
    assert int(np.sum((e[:, 1] == m + 1) & (e[:, 0] < m))) == 1
    # the path is a chain of edges from the start to the goal
    idx = [int(np.flatnonzero(np.all(res.nodes == w, axis=1))[0]) for w in res.waypoints]
    assert idx[0] == m and idx[-1] == m + 1
    pairs = {tuple(p) for p in e.tolist()}
    assert all((min(a, b), max(a, b)) in pairs for a, b in pairwise(idx))


def test_narrow_doorway_needs_retries_and_succeeds() -> None:
    """A 1.2 m door between two rooms: few nodes fail at first, the retry loop threads it."""
    free = two_rooms(1.2)
    cfg = PlannerConfig(nodes=10, extra_nodes=10, max_retries=10)
    attempts = []
    for seed in range(30):
        res = plan_prm(free, SPEC, (-8.0, 3.0), (8.0, 3.0), cfg, np.random.default_rng(seed))
        assert res.ok, res.reason
        attempts.append(res.attempts)
        assert_path_clear(free, res)
        assert res.length >= 16.0
    assert max(attempts) > 1
    # the seed's defaults thread it too
    for seed in range(10):
        res = plan_prm(free, SPEC, (-8.0, 3.0), (8.0, 3.0), CFG, np.random.default_rng(seed))
        assert res.ok
        assert_path_clear(free, res)


def test_unreachable_goal_fails_after_bounded_retries() -> None:
    free = two_rooms(None)
    cfg = PlannerConfig(nodes=20, extra_nodes=5, max_retries=4)
    res = plan_prm(free, SPEC, (-8.0, 3.0), (8.0, 3.0), cfg, np.random.default_rng(0))
    assert not res.ok
    assert res.attempts == cfg.max_retries + 1
    assert res.waypoints.shape == (0, 2)
    assert res.length == math.inf
    assert res.nodes.shape == (20 + 4 * 5 + 2, 2)
    assert "no path after 5 attempts" in res.reason
    # no extra nodes: no point retrying
    res0 = plan_prm(
        free, SPEC, (-8, 3), (8, 3), PlannerConfig(extra_nodes=0), np.random.default_rng(0)
    )
    assert not res0.ok and res0.attempts == 1


def test_determinism() -> None:
    free = two_rooms(1.2)
    cfg = PlannerConfig(nodes=15)
    a = plan_prm(free, SPEC, (-8.0, 3.0), (8.0, -3.0), cfg, np.random.default_rng(42))
    b = plan_prm(free, SPEC, (-8.0, 3.0), (8.0, -3.0), cfg, np.random.default_rng(42))
    c = plan_prm(free, SPEC, (-8.0, 3.0), (8.0, -3.0), cfg, np.random.default_rng(43))
    for f in ("waypoints", "nodes", "edges"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert (a.ok, a.attempts, a.length, a.reason) == (b.ok, b.attempts, b.length, b.reason)
    assert not np.array_equal(a.nodes, c.nodes)
    assert (a.seed, c.seed) == ((42,), (43,))  # the result names the seed it drew from


def test_result_carries_the_session_seed_triple() -> None:
    from youbot_logs import rng as rngmod

    free = two_rooms(1.2)
    gen = rngmod.generator(7, "plan", 3)
    res = plan_prm(free, SPEC, (-8.0, 3.0), (8.0, -3.0), PlannerConfig(nodes=15), gen)
    assert res.seed == (7, rngmod.PURPOSES["plan"], 3)
    # the seed is enough to redraw the same roadmap
    again = plan_prm(
        free,
        SPEC,
        (-8.0, 3.0),
        (8.0, -3.0),
        PlannerConfig(nodes=15),
        rngmod.generator(7, "plan", 3),
    )
    np.testing.assert_array_equal(res.nodes, again.nodes)
    off_map = plan_prm(free, SPEC, (-80.0, 3.0), (8.0, -3.0), PlannerConfig(), gen)
    assert not off_map.ok and off_map.seed == res.seed


def test_start_in_inflated_margin_is_snapped() -> None:
    free = room()
    box(free, -5.0, 5.0, -5.0, -4.6, False)  # inflated margin along the bottom wall
    start = np.array([0.05, -4.65])
    res = plan_prm(free, SPEC, start, (2.0, 3.0), CFG, np.random.default_rng(0))
    assert res.ok
    assert "start snapped" in res.reason
    np.testing.assert_array_equal(res.waypoints[0], start)
    snapped = res.waypoints[1]
    assert np.hypot(*(snapped - start)) <= 0.35
    c = SPEC.gps_to_cell(snapped)
    assert free[c[1], c[0]]
    np.testing.assert_allclose(SPEC.cell_to_gps(c), snapped)
    assert_path_clear(free, res, skip_first=True)
    # a goal in the margin: the path ends at the snapped goal
    res_g = plan_prm(free, SPEC, (2.0, 3.0), start, CFG, np.random.default_rng(0))
    assert res_g.ok and "goal snapped" in res_g.reason
    assert np.hypot(*(res_g.waypoints[-1] - start)) <= 0.35
    assert_path_clear(free, res_g)


def test_start_deep_in_a_wall_or_off_the_map_fails() -> None:
    free = room()
    res = plan_prm(free, SPEC, (0.0, -6.0), (2.0, 3.0), CFG, np.random.default_rng(0))
    assert not res.ok and "start cell is not free" in res.reason and res.attempts == 0
    res = plan_prm(free, SPEC, (0.0, 0.0), (40.0, 3.0), CFG, np.random.default_rng(0))
    assert not res.ok and "goal" in res.reason and "outside the map" in res.reason


def test_bad_inputs_raise() -> None:
    with pytest.raises(InputError):
        plan_prm(room().astype(np.int8), SPEC, (0, 0), (1, 1), CFG, np.random.default_rng(0))
    with pytest.raises(InputError):
        plan_prm(room(), SPEC, (0, math.inf), (1, 1), CFG, np.random.default_rng(0))


# --- grid A* baseline ---------------------------------------------------------------------


def test_grid_astar_baseline() -> None:
    free = two_rooms(1.2)
    res = plan_grid_astar(free, SPEC, (-8.0, 3.0), (8.0, 3.0))
    assert res.ok and res.attempts == 1
    assert_path_clear(free, res)
    assert 20.0 < res.length < 21.5  # via the door at y = -3: 2 * hypot(8, 6) = 20
    np.testing.assert_array_equal(res.waypoints[0], (-8.0, 3.0))
    np.testing.assert_array_equal(res.waypoints[-1], (8.0, 3.0))
    assert not plan_grid_astar(two_rooms(None), SPEC, (-8.0, 3.0), (8.0, 3.0)).ok
    straight = plan_grid_astar(room(), SPEC, (-3.0, 0.1), (3.0, 0.1))
    assert straight.length == pytest.approx(6.0)


def test_the_prm_attempt_kernel_pieces() -> None:
    """The compiled attempt's parts: the edge merge is the sorted union, the nearest visible
    node breaks distance ties to the lower index and skips hidden nodes, and the route is a
    shortest one (against Dijkstra in Python)."""
    import heapq

    from youbot_logs.planning import _kernels as k

    rng = np.random.default_rng(5)
    for _ in range(30):
        pairs = sorted({(int(i), int(j)) for i, j in rng.integers(0, 40, (60, 2)) if i < j})
        side = rng.random(len(pairs)) < 0.5
        a = np.array([p for p, s in zip(pairs, side, strict=True) if s], np.int64).reshape(-1, 2)
        b = np.array([p for p, s in zip(pairs, side, strict=True) if not s], np.int64)
        merged = k._merge_edges(a, b.reshape(-1, 2))
        assert merged.tolist() == [list(p) for p in pairs]

    free = np.ones((20, 20), dtype=np.bool_)
    pts = np.array([[8.5, 5.5], [2.5, 5.5], [5.5, 8.5], [5.5, 1.5]])
    assert k._nearest_visible(free, pts, 5.5, 5.5) == 0  # 0, 1 and 2 tie at 3 cells
    free[5, 7] = False  # hides node 0
    assert k._nearest_visible(free, pts, 5.5, 5.5) == 1
    assert k._nearest_visible(free, pts[:0], 5.5, 5.5) == -1

    pos = rng.uniform(0, 10, (30, 2))
    edges = np.array(sorted({(int(i), int(j)) for i, j in rng.integers(0, 30, (90, 2)) if i < j}))
    route = k._graph_route(pos, edges, 0, 29)
    adj: dict[int, list[int]] = {v: [] for v in range(30)}
    for i, j in edges.tolist():
        adj[i].append(j)
        adj[j].append(i)
    best = {0: 0.0}
    heap = [(0.0, 0)]
    while heap:
        d, v = heapq.heappop(heap)
        if d > best.get(v, math.inf):
            continue
        for n in adj[v]:
            nd = d + math.hypot(*(pos[n] - pos[v]))
            if nd < best.get(n, math.inf):
                best[n] = nd
                heapq.heappush(heap, (nd, n))
    if 29 in best:
        assert route[0] == 0 and route[-1] == 29
        cost = sum(math.hypot(*(pos[q] - pos[p])) for p, q in pairwise(route.tolist()))
        assert cost == pytest.approx(best[29], rel=1e-12)
    else:
        assert route.size == 0
