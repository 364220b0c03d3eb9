"""The seed's planner: a probabilistic roadmap like MATLAB's ``mobileRobotPRM``, and its retries.

Faithful parts: nodes sampled uniformly over the free space, edges between node pairs within the
connection distance whose straight segment is clear, start and goal each linked to the nearest
*visible* node, A* with the Euclidean heuristic on the roadmap; on failure the caller's loop of
the seed ("no path: add 10 nodes, update, retry").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from youbot_logs.config import PlannerConfig
from youbot_logs.frames import GridSpec
from youbot_logs.planning._common import (
    DEFAULT_SNAP_RADIUS,
    F64,
    I64,
    BoolGrid,
    PlanResult,
    check_free,
    check_point,
    dedupe_consecutive,
    from_grid_units,
    polyline_length,
    seed_of,
    snap_to_free,
    to_grid_units,
)
from youbot_logs.planning._kernels import prm_attempt, segments_free_grid

_U_EPS = 1e-9


def plan_prm(
    free: ArrayLike,
    spec: GridSpec,
    start: ArrayLike,
    goal: ArrayLike,
    cfg: PlannerConfig,
    rng: np.random.Generator,
    *,
    snap_radius: float = DEFAULT_SNAP_RADIUS,
) -> PlanResult:
    """Plan from ``start`` to ``goal`` (GPS) on the ``free`` mask with a PRM.

    * **Sampling**: ``cfg.nodes`` points uniform over the free area: a free cell drawn uniformly
      (``rng.integers`` over the row-major free cells), then a uniform point inside it
      (``rng.random``). Retries draw ``cfg.extra_nodes`` more from the same ``rng`` and keep the
      earlier nodes and edges.
    * **Edges**: every pair ``i < j`` within ``cfg.connection_distance`` whose segment is free
      (:func:`~youbot_logs.planning.segment_free`, exact supercover traversal).
    * **Start / goal links**: each to its nearest visible node (any distance, ties to the lower
      index); plus the direct start-goal edge when that segment is free.
    * **Search**: A* with the Euclidean heuristic; the open list breaks ties on the lower index.
    * **Retries**: at most ``cfg.max_retries`` (none when ``cfg.extra_nodes`` is 0); ``attempts``
      counts the queries.
    * **Start or goal in a non-free cell** (the robot brushing an inflated wall, a target next to
      one): the planner plans from / to the centre of the nearest free cell within
      ``snap_radius`` (default the robot radius). The waypoints then begin with the requested
      start followed by its snapped point, and end at the snapped goal (the requested goal's
      own cell is not traversable); ``reason`` says so. The start -> snapped-start leg is the one
      leg not checked against ``free``. No free cell within the radius: ``ok`` False.
    * ``cfg.unknown_is_free`` is the caller's business: it decides how ``free`` is built.

    Deterministic given ``rng``'s state. Never raises for an unreachable goal (``ok`` False,
    ``reason`` says why); bad inputs raise :class:`~youbot_logs.errors.InputError`.
    """
    seed = seed_of(rng)
    grid = check_free(free, spec)
    s_req = check_point(start, "start")
    g_req = check_point(goal, "goal")
    s_snap = snap_to_free(grid, spec, s_req, snap_radius, "start")
    g_snap = snap_to_free(grid, spec, g_req, snap_radius, "goal")
    for snap in (s_snap, g_snap):
        if snap.point is None:
            return PlanResult(ok=False, reason=snap.note, seed=seed)
    assert s_snap.point is not None and g_snap.point is not None
    s_plan, g_plan = s_snap.point, g_snap.point
    notes = [n for n in (s_snap.note, g_snap.note) if n]

    free_cells = np.flatnonzero(grid)
    rm = _Roadmap(grid, spec, cfg.connection_distance)
    pick, u = _draw(rng, free_cells, cfg.nodes)
    s_g = to_grid_units(spec, s_plan)
    g_g = to_grid_units(spec, g_plan)
    direct = bool(segments_free_grid(grid, s_g[None, :], g_g[None, :])[0])

    attempts = 0
    route: list[int] | None = None
    links: list[tuple[int, int]] = []
    for retry in range(cfg.max_retries + 1):
        if retry > 0:
            if cfg.extra_nodes <= 0:
                break
            pick, u = _draw(rng, free_cells, cfg.extra_nodes)
        attempts += 1
        # the nodes drawn added (with their edges), then the query: one compiled call
        route, links = rm.attempt(pick, u, s_g, g_g, direct)
        if route is not None:
            break

    m = rm.count
    nodes = np.vstack([rm.points_gps(), s_plan[None, :], g_plan[None, :]])
    edges = rm.edges_with(links)
    if route is None:
        why = f"no path after {attempts} attempt{'s' if attempts != 1 else ''} ({m} nodes)"
        return PlanResult(
            ok=False,
            nodes=nodes,
            edges=edges,
            attempts=attempts,
            reason="; ".join([why, *notes]),
            seed=seed,
        )
    pts = nodes[np.asarray(route, dtype=np.int64)]
    waypoints = dedupe_consecutive(np.vstack([s_req[None, :], pts]))
    return PlanResult(
        ok=True,
        waypoints=waypoints,
        nodes=nodes,
        edges=edges,
        attempts=attempts,
        length=polyline_length(waypoints),
        reason="; ".join(["ok", *notes]),
        seed=seed,
    )


def _draw(rng: np.random.Generator, free_cells: I64, n: int) -> tuple[I64, F64]:
    """``n`` points uniform over the free cells: a free cell each (flat, row-major) and its
    offset inside it (``[eps, 1 - eps)`` in both axes); no draw without nodes or free cells."""
    if n <= 0 or free_cells.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 2), dtype=np.float64)
    pick = free_cells[rng.integers(0, free_cells.size, size=n)]
    u = _U_EPS + rng.random((n, 2)) * (1.0 - 2.0 * _U_EPS)
    return pick, u


class _Roadmap:
    """Nodes (grid units) and edges of one request; grows on retries."""

    def __init__(self, free: BoolGrid, spec: GridSpec, connection_distance: float) -> None:
        self.free = free
        self.spec = spec
        self.radius = connection_distance * spec.cells_per_m  # grid units
        self.pts = np.zeros((0, 2), dtype=np.float64)
        self.edges = np.zeros((0, 2), dtype=np.int64)

    @property
    def count(self) -> int:
        return int(self.pts.shape[0])

    def attempt(
        self, pick: I64, u: F64, s: F64, g: F64, direct: bool
    ) -> tuple[list[int] | None, list[tuple[int, int]]]:
        """Add the nodes at ``pick`` + ``u`` (cells drawn by :func:`_draw`) and the edges from
        each new node to every earlier or new one within the connection distance whose segment
        is free; then A* from the start (index ``count``) to the goal (``count + 1``), each
        linked to its nearest visible node (ties to the lower index), with the direct edge when
        ``direct``. Returns the route (None: none) and the links."""
        self.pts, self.edges, ns, ng, route, queried = prm_attempt(
            self.free, self.pts, pick, u, self.spec.cells, self.edges, self.radius, s, g, direct
        )
        m = self.count
        links: list[tuple[int, int]] = []
        if ns >= 0:
            links.append((ns, m))
        if ng >= 0:
            links.append((ng, m + 1))
        if direct:
            links.append((m, m + 1))
        if not queried:
            return None, links
        return (route.tolist() if route.size else None), links

    def points_gps(self) -> F64:
        return from_grid_units(self.spec, self.pts)

    def edges_with(self, links: list[tuple[int, int]]) -> I64:
        if not links:
            return self.edges
        return _sorted_edges(np.vstack([self.edges, np.array(links, dtype=np.int64)]))


def _sorted_edges(e: I64) -> I64:
    """Rows sorted lexicographically by ``(i, j)`` (indices are far below 2**31)."""
    order = np.argsort(e[:, 0] * (1 << 31) + e[:, 1], kind="stable")
    return np.ascontiguousarray(e[order], dtype=np.int64)
