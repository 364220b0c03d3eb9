"""The explore stack's mapping and planning steps, shared by the recorder and the replay.

The recorder runs these on live scans; the replay runs the very same functions on the logged scans.
There is no second copy: that is what makes a replay with the logged configuration bit-exact.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections import deque
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import rng as rngmod
from youbot_logs.config import Config
from youbot_logs.frames import GridSpec
from youbot_logs.mapping import OccupancyGrid, inflation_radius_cells
from youbot_logs.mapping.batch import BatchScanError, MapCopy, Mark, ScanBatch, ScanDone
from youbot_logs.mapping.inflation import traversable_window
from youbot_logs.mapping.pair import MapPair, PairBatch
from youbot_logs.mapping.regions import connected_region
from youbot_logs.planning import PlanResult, plan_prm, snap_to_free
from youbot_logs.planning.astar import plan_astar

F64 = NDArray[np.float64]


def grid_spec(cfg: Config, first_gps: Sequence[float]) -> GridSpec:
    """The map geometry of a session: the first GPS reading at the map centre."""
    return GridSpec(
        (float(first_gps[0]), float(first_gps[1])), cfg.mapping.size_m, cfg.mapping.cells_per_m
    )


def new_map(cfg: Config, first_gps: Sequence[float]) -> OccupancyGrid:
    """A fresh, all-unknown map for a session that started at ``first_gps``."""
    return OccupancyGrid(cfg.mapping, grid_spec(cfg, first_gps))


def scan_angles(angle_min: float, angle_increment: float, n: int) -> F64:
    """Ray angles exactly as a reader of the logged ``LaserScan`` computes them.

    ``angle_min`` and ``angle_increment`` are the float32 values stored in the message.
    """
    i = np.arange(n, dtype=np.float64)
    return np.float64(np.float32(angle_min)) + i * np.float64(np.float32(angle_increment))


def scan_geometry(cfg: Config) -> tuple[float, float, float]:
    """``(angle_min, angle_max, angle_increment)`` of the Hokuyo, rounded to float32."""
    fov = np.deg2rad(cfg.sensor.fov_deg)
    n = cfg.sensor.rays
    amin = np.float32(-fov / 2.0)
    inc = np.float32(fov / (n - 1))
    amax = np.float32(float(amin) + (n - 1) * float(inc))
    return float(amin), float(amax), float(inc)


def insert(
    grid: OccupancyGrid, pose: Sequence[float], ranges: F64, angles: F64, max_range: float
) -> None:
    """Insert one scan taken at ``pose`` (the laser pose in GPS) into ``grid``."""
    grid.insert_scan(tuple(pose) if type(pose) is not tuple else pose, ranges, angles, max_range)


FeedItem = ScanDone | MapCopy | Mark | BatchScanError
"""What a :class:`MapFeed` hands back, in the order it was fed: a scan inserted, a copy of the
map, a mark, or (last) the refusal of a scan."""


SPLIT_WHEN = 4.0
"""While its first band is left out, a feed splits a batch again (at the robot) once the other
band took this many times the first side's time: two bands split at the robot cost about 1.5x
the work of one in all, each 0.75x (bench/bands.py), so the first side's time plus 0.75x of the
other's is below the other's alone from 4x on; a band a few rows from the robot takes its rays'
clipping but little of their cells, so a split pays only where the mapping side is the slower
by far."""

_NO_BAND: tuple[Any, Any] = (None, None)
"""What a feed's empty band gives (it is not run)."""


class _Feed:
    """Scans into a map in batches (:class:`~youbot_logs.mapping.batch.ScanBatch`), each batch
    mapped in ``bands`` (1 or 2) row bands while the caller decodes the next scans: :meth:`add`
    a scan, :meth:`mark` a point in the sequence; each call returns the items of the batches
    mapped since (:data:`FeedItem`, in feeding order), and :meth:`drain` maps the rest and
    returns all that is left. Until then the map's array belongs to the feed. At most ``depth``
    batches wait, so memory stays bounded whatever the length of the input. After a refused
    scan nothing more is inserted; its :class:`BatchScanError` is the last item.

    With ``caller`` the first band is mapped on the caller's thread when the batch is complete
    and the others on threads of their own (two bands: two threads in all, one a core, where a
    thread per band besides the caller's would make three share two cores); without, every band
    has a thread. A band of a batch starts once every band of the batch before is done, so bands
    that move with the scans never overlap a running one (the caller waits for them only when
    its band holds rows). The split follows the robot and leans
    towards the side that took less time in the batch before (the caller's side counts its
    decoding too), as far as leaving the first band out (the other maps every row) while that
    side stays the slower, and splits at the robot again when the other side takes
    :data:`SPLIT_WHEN` times its time. ``split``: the first batch is split at the robot, else
    (with ``caller``) its first band is left out. Every cell lies in one band and gets its
    updates in order, so any split gives the same maps."""

    _batch: ScanBatch

    def __init__(
        self, rows: int, capacity: int, depth: int, bands: int, caller: bool, split: bool
    ) -> None:
        if bands not in (1, 2):
            raise ValueError(f"{type(self).__name__}: bands must be 1 or 2")
        self.rows = rows
        self.capacity = capacity
        self.depth = max(int(depth), 1)
        self.bands = bands
        self.caller = caller
        self._batch = self._new_batch()
        self._queued: deque[tuple[ScanBatch, list[Future[tuple[Any, Any] | None]]]] = deque()
        self._pools = [
            ThreadPoolExecutor(1, thread_name_prefix=f"youbot-logs-band{k}")
            for k in range(bands - (1 if caller else 0))
        ]
        self._last: list[Future[tuple[Any, Any] | None]] = []
        # CPU seconds of each side per batch (the caller's: its band and the decoding until the
        # next batch), for the split of the next one
        self._times: dict[int, list[float]] = {}
        self._mark: float | None = None
        # split: the first batch at the robot; else the caller's side starts with no band (the
        # other maps as one background thread does) until the times show that side the slower
        self._lean = 0.0 if split or not caller else -2.0
        self._left_out = False  # the first band of the batch before was left out
        self._refused: float = math.inf  # the first batch with a refused scan
        self._seq = 0

    def _new_batch(self) -> ScanBatch:
        raise NotImplementedError

    def add(
        self, pose: Sequence[float], ranges: ArrayLike, angles: F64, max_range: float, tag: Any
    ) -> list[FeedItem]:
        """Feed a scan (checked at once but for its range and angle values). The items of the
        batches mapped since come back when this scan completes a batch (and from
        :meth:`mark`, :meth:`snapshot` and :meth:`drain`); otherwise none."""
        self._batch.add(pose, ranges, angles, max_range, tag)
        if not self._batch.full:
            return []
        self._submit()
        return self._collect(False)

    def mark(self, tag: Any) -> list[FeedItem]:
        """A :class:`~youbot_logs.mapping.batch.Mark` after the scans fed so far."""
        self._batch.mark(tag)
        return self._collect(False)

    def drain(self) -> list[FeedItem]:
        """Map what is fed and return every item left; the map is the caller's again."""
        self._submit()
        self._mark = None  # the caller's time until the next batch is not decoding
        return self._collect(True)

    def close(self) -> None:
        """Stop the threads (after the bands they map, if any); pending batches are dropped."""
        for p in self._pools:
            p.shutdown(wait=False, cancel_futures=True)
        for p in self._pools:
            p.shutdown(wait=True)
        self._pools = []

    def _band(
        self,
        batch: ScanBatch,
        seq: int,
        k: int,
        r0: int,
        r1: int,
        before: list[Future[tuple[Any, Any] | None]],
    ) -> tuple[Any, Any] | None:
        for f in before:
            f.result()  # the other bands of the batch before (this thread ran its own)
        if self._refused < seq:
            return None  # a scan of a batch before was refused
        t = time.thread_time()
        got = batch.run_band(r0, r1, k == self.bands - 1) if r0 < r1 else _NO_BAND
        if self.bands > 1 and not (self.caller and k == 0):
            self._times.setdefault(seq, [math.nan] * self.bands)[k] = time.thread_time() - t
        if got is _NO_BAND:
            return got  # an empty band, not run: the other has every row
        boxes, status = got
        if status[1] != 0:
            self._refused = min(self._refused, seq)
        return boxes, status

    def _cuts(self, batch: ScanBatch) -> list[int]:
        rows = self.rows
        if self.bands == 1:
            return [0, rows]
        # a snapshot: band threads may add the times of a batch they finish meanwhile
        times = list(self._times.items())
        done = [q for q, t in times if not any(math.isnan(v) for v in t)]
        if done:
            t0, t1 = self._times[max(done)]
            for q, _t in times:
                if q <= max(done):
                    del self._times[q]
            if self._left_out:
                if t1 > SPLIT_WHEN * t0:
                    self._lean = 0.0  # split at the robot again
            elif t0 + t1 > 0.0:
                self._lean = min(max(self._lean + 0.5 * (t1 - t0) / (t0 + t1), -2.0), 2.0)
        y0, y1 = batch.rows_spanned()
        mid = batch.split() + round(self._lean * (y1 - y0) / 2)
        # a band that holds no row the batch reaches is left out: the other has every row
        mid = 0 if mid <= y0 else rows if mid >= y1 else mid
        self._left_out = mid == 0
        return [0, mid, rows]

    def _submit(self) -> None:
        if self._batch.empty:
            return
        batch, self._batch = self._batch, self._new_batch()
        batch.seal()
        last = self._last
        if self.caller and self.bands > 1 and self._mark is not None and last:
            t = self._times.setdefault(self._seq - 1, [math.nan] * self.bands)
            t[0] = time.thread_time() - self._mark  # its band and its decoding since
        cuts = self._cuts(batch)
        if self.caller and cuts[0] < cuts[1]:
            # the other bands of the batch before first: they may hold rows of this one
            for f in last[1:]:
                f.result()
        seq = self._seq
        self._seq += 1
        futs: list[Future[tuple[Any, Any] | None]] = []
        own = 1 if self.caller else 0
        for k in range(own, self.bands):
            before = [] if self.caller else [f for j, f in enumerate(last) if j != k]
            pool = self._pools[k - own]
            futs.append(pool.submit(self._band, batch, seq, k, cuts[k], cuts[k + 1], before))
        if self.caller:
            self._mark = time.thread_time()
            done: Future[tuple[Any, Any] | None] = Future()
            done.set_result(self._band(batch, seq, 0, cuts[0], cuts[1], []))
            futs.insert(0, done)
        self._last = futs
        self._queued.append((batch, futs))

    def _collect(self, everything: bool) -> list[FeedItem]:
        out: list[FeedItem] = []
        while self._queued:
            batch, futs = self._queued[0]
            if (
                not everything
                and not all(f.done() for f in futs)
                and (len(self._queued) <= self.depth)
            ):
                break
            got = [f.result() for f in futs]
            self._queued.popleft()
            if any(g is None for g in got):
                continue  # after a refused scan: never run
            first = next(g for g in got if g is not _NO_BAND)
            assert first is not None
            batch.finish(*first)
            out.extend(batch.apply())
            if batch.error is not None:
                out.append(batch.error)
        return out


def map_bands() -> int:
    """The row bands a :class:`MapFeed` of a lone replay maps in: 2 (the caller's thread and
    one more) when this process may run on two CPUs or more, else 1."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return 2 if (cpus or 1) >= 2 else 1


class MapFeed(_Feed):
    """Scans into ``grid`` in batches (:class:`_Feed`), mapped while the caller decodes the next
    ones: in one band on a background thread (``bands=1``), in two row bands, the first on the
    caller's thread and the second on a background thread (``bands=2``: both cores), or in the
    caller's thread when the batch is complete (``background=False``, one band).

    :meth:`snapshot` for a copy of the map after the scans fed so far (read the copies: until a
    :meth:`drain` the grid's array belongs to the feed). ``points``: each
    :class:`~youbot_logs.mapping.batch.ScanDone` carries its scan's GPS points, computed on the
    mapping thread too (the background one).
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        *,
        background: bool = True,
        capacity: int = 128,
        depth: int = 2,
        points: bool = False,
        bands: int = 1,
    ) -> None:
        self.grid = grid
        self.points = points
        if not background:
            bands = 1
        caller = not background or bands > 1
        super().__init__(grid.spec.shape[0], capacity, depth, bands, caller, False)

    def _new_batch(self) -> ScanBatch:
        return ScanBatch(self.grid, self.capacity, self.points)

    def snapshot(self, tag: Any) -> list[FeedItem]:
        """A :class:`~youbot_logs.mapping.batch.MapCopy` of the map after the scans fed so far."""
        self._batch.snapshot(tag)
        return self._collect(False)


class PairFeed(_Feed):
    """:class:`MapFeed` for the two maps of a :class:`~youbot_logs.mapping.pair.MapPair` (A vs
    B on the same scans): each batch is inserted into both maps in ``bands`` (1 or 2) row bands
    (:class:`~youbot_logs.mapping.pair.PairBatch`), while the caller decodes the next scans;
    ``caller``: the first band on the caller's thread (:class:`_Feed`). No copies: read the maps
    after a drain."""

    def __init__(
        self,
        maps: MapPair,
        *,
        capacity: int = 128,
        depth: int = 2,
        bands: int = 2,
        caller: bool = True,
    ) -> None:
        self.maps = maps
        super().__init__(maps.rows, capacity, depth, bands, caller, True)

    def _new_batch(self) -> ScanBatch:
        return PairBatch(self.maps, self.capacity)


def navigation_free(grid: OccupancyGrid, cfg: Config) -> NDArray[np.bool_]:
    """Cells the robot may drive through: the map inflated by the robot radius, then free
    (inflated probability below 0.5; unknown cells count as free only with
    ``planner.unknown_is_free``)."""
    return grid.traversable(cfg.robot.radius, cfg.planner.unknown_is_free)


class NavigationGrid:
    """:func:`navigation_free` of a growing map, kept up to date scan by scan.

    A scan changes only cells in the box its rays span (:attr:`OccupancyGrid.last_box`), so
    only those, grown by the inflation radius, can change in the traversable mask; :meth:`update`
    recomputes that window (from the blocking cells within twice the radius, so the window is
    exact) and leaves the rest. :attr:`free` is always equal to ``navigation_free(grid, cfg)``
    (a test checks it scan by scan); the recorder passes it to :func:`plan`, a replay recomputes
    it from scratch.
    """

    def __init__(self, grid: OccupancyGrid, cfg: Config) -> None:
        self.cfg = cfg
        self.radius_cells = inflation_radius_cells(cfg.robot.radius, grid.spec.cells_per_m)
        self.free = navigation_free(grid, cfg)

    def update(self, grid: OccupancyGrid, pose: Sequence[float]) -> tuple[int, int, int, int]:
        """After a scan taken at ``pose`` was inserted: refresh the window it can change (the
        box of the cells the insertion touched, :attr:`OccupancyGrid.last_box`, grown by the
        inflation radius; ``pose`` is accepted for callers without that box and unused).

        Returns that window ``(y0, y1, x0, x1)`` (half-open cell ranges, clipped to the map)."""
        del pose
        h, w = grid.spec.shape
        r = self.radius_cells
        by0, by1, bx0, bx1 = grid.last_box
        if by0 >= by1 or bx0 >= bx1:
            return (0, 0, 0, 0)
        y0, y1, x0, x1 = max(by0 - r, 0), min(by1 + r, h), max(bx0 - r, 0), min(bx1 + r, w)
        if y0 >= y1 or x0 >= x1:
            return (y0, y0, x0, x0)
        traversable_window(
            grid.logodds, self.free, r, self.cfg.planner.unknown_is_free, (y0, y1, x0, x1)
        )
        return (y0, y1, x0, x1)


def reachable_region(
    nav: NDArray[np.bool_], spec: GridSpec, position: Sequence[float], snap_radius: float
) -> NDArray[np.bool_]:
    """The cells of ``nav`` 4-connected to where a plan from ``position`` starts (its cell, or the
    nearest free cell within ``snap_radius``: the planners' snap rule); all False when there is
    none. A PRM edge needs every cell its segment touches to be free, so no plan leaves this
    region: a goal outside it is unreachable on this map."""
    free = np.asarray(nav, dtype=np.bool_)
    snap = snap_to_free(
        free, spec, np.asarray(position[:2], dtype=np.float64), snap_radius, "start"
    )
    if snap.point is None:
        return np.zeros_like(free)
    ix, iy = (int(v) for v in spec.gps_to_cell(snap.point))
    return connected_region(free, iy, ix)


@dataclass(frozen=True)
class PlanRequest:
    """Everything needed to redo one plan: logged with the plan event."""

    start: tuple[float, float]
    goal: tuple[float, float]
    seed: int
    counter: int
    scans: int
    """How many scans the map held when the plan was made."""


NARROW = "over the narrow inflation"
"""How a plan's ``reason`` begins when the A* found its path only over the map inflated by
``planner.narrow_radius_m``."""


def plan(
    grid: OccupancyGrid,
    cfg: Config,
    req: PlanRequest,
    free: NDArray[np.bool_] | None = None,
) -> PlanResult:
    """Plan ``req`` on ``grid`` with ``cfg.planner.kind``: the seed's PRM (with the generator
    the request names) or the clearance-weighted A* (no randomness); an A* that finds no path
    tries again over the map inflated by ``planner.narrow_radius_m`` when that is set (its
    ``reason`` then begins with :data:`NARROW`).

    ``free`` is :func:`navigation_free` of ``grid`` when the caller already has it (the
    recorder's :class:`NavigationGrid` keeps it up to date); it must be exactly that array.
    """
    nav = navigation_free(grid, cfg) if free is None else free
    if cfg.planner.kind == "astar":
        result = plan_astar(
            nav, grid.spec, req.start, req.goal, cfg.planner, snap_radius=cfg.robot.radius
        )
        r = cfg.planner.narrow_radius_m
        if result.ok or not 0.0 < r < cfg.robot.radius:
            return result
        narrow = grid.traversable(r, cfg.planner.unknown_is_free)
        alt = plan_astar(
            narrow, grid.spec, req.start, req.goal, cfg.planner, snap_radius=cfg.robot.radius
        )
        if not alt.ok:
            return result
        return dataclasses.replace(alt, reason=f"{NARROW}; {alt.reason}")
    rng = rngmod.generator(req.seed, "plan", req.counter)
    return plan_prm(
        nav,
        grid.spec,
        req.start,
        req.goal,
        cfg.planner,
        rng,
        snap_radius=cfg.robot.radius,
    )


WARM_UP_NOTE = "loading the compiled kernels (the first run after an install compiles them: ~10 s)"
"""What a CLI shows while :func:`warm_up` runs."""


def warm_up_grid(cfg: Config, batched: bool = False) -> OccupancyGrid:
    """A 12 m map around the origin after a few scans with ``cfg``'s sensor geometry (hits at
    3.5 m; every 7th ray and an open sector ahead without return). Building it compiles the
    mapping kernel of ``cfg.mapping.update`` (numba, the first time after an install) or loads it
    from its cache, so the wait happens before a progress bar starts rather than inside it.
    numba's target is started first without the scipy import it would make
    (:func:`youbot_logs._numba_init.start_target`). ``batched``: the scans go in through a
    :class:`~youbot_logs.mapping.batch.ScanBatch` (the kernel a replay uses), the same map."""
    from youbot_logs._numba_init import start_target

    start_target()
    small = dataclasses.replace(cfg.mapping, size_m=12.0)
    grid = OccupancyGrid(small, GridSpec((0.0, 0.0), 12.0, small.cells_per_m))
    amin, _amax, inc = scan_geometry(cfg)
    angles = scan_angles(amin, inc, cfg.sensor.rays)
    ranges = np.full(cfg.sensor.rays, 3.5)
    ranges[::7] = np.inf
    n = cfg.sensor.rays
    ranges[(4 * n) // 10 : (6 * n) // 10] = np.inf  # an open sector: a frontier at the range limit
    batch = ScanBatch(grid, 3)
    for yaw in (0.0, 2.1, 4.2):
        if batched:
            batch.add((0.0, 0.0, yaw), ranges, angles, cfg.sensor.range_m, yaw)
        else:
            insert(grid, (0.0, 0.0, yaw), ranges, angles, cfg.sensor.range_m)
    if batched:
        batch.run()
        batch.apply()
    return grid


def warm_up(cfg: Config, batched: bool = False) -> OccupancyGrid:
    """:func:`warm_up_grid`, then one plan across it: the planner's kernels too."""
    grid = warm_up_grid(cfg, batched)
    plan(grid, cfg, PlanRequest(start=(-1.0, 0.0), goal=(1.5, 0.5), seed=0, counter=0, scans=3))
    return grid


__all__ = [
    "SPLIT_WHEN",
    "WARM_UP_NOTE",
    "FeedItem",
    "MapFeed",
    "NavigationGrid",
    "PlanRequest",
    "grid_spec",
    "insert",
    "map_bands",
    "navigation_free",
    "new_map",
    "plan",
    "reachable_region",
    "scan_angles",
    "scan_geometry",
    "warm_up",
    "warm_up_grid",
]
