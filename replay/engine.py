"""The replay engine: re-map every logged scan, compare maps and plans as they come.

The engine is fed the log's messages in log-time order (``on_pose``, ``on_scan``,
``on_map_state``, ``on_plan``, ``on_event``) and keeps only the current replayed map, the latest
pose and one row per compared instant, so memory does not grow with the log's length beyond those
small tables. A logged map state or plan request says how many scans its map held; the engine
resolves it as soon as the replayed map holds the same number, whatever the order of messages
that share a timestamp.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import metrics, pmath, stack
from youbot_logs.config import Config
from youbot_logs.errors import InputError
from youbot_logs.frames import GridSpec, canonical_yaw
from youbot_logs.localization.localizer import HOLDS_FIX, Localizer
from youbot_logs.localization.trajectory import TrajectoryError, trajectory_error
from youbot_logs.mapping import OccupancyGrid, inflation_radius_cells
from youbot_logs.mapping.batch import MapCopy, Mark, ScanDone
from youbot_logs.mapping.inflation import traversable_window
from youbot_logs.replay.summary import ReplaySummary
from youbot_logs.replay.tally import LOGGED_TRUTH_KEYS, Box, MapTally, union_box
from youbot_logs.sim import noise
from youbot_logs.sim.groundtruth import ground_truth, reachable_free, solid_cells
from youbot_logs.sim.scenes import Scene

if TYPE_CHECKING:
    import pandas as pd

F64 = NDArray[np.float64]


class Sink(Protocol):
    """Where the engine sends what it shows (the Rerun writer implements it)."""

    def maps(
        self,
        t: float,
        logged: OccupancyGrid,
        replayed: OccupancyGrid,
        diff: NDArray[np.uint8],
    ) -> None: ...

    def scans(
        self,
        t: list[float],
        poses: list[tuple[float, float, float]],
        points: list[NDArray[np.float32]],
    ) -> None:
        """A run of scans in order: at ``t[k]`` (s) the robot's pose ``poses[k]`` and the GPS
        points of its scan's returns ``points[k]`` (float32: what Rerun stores)."""

    def plans(self, t: float, logged: F64, replayed: F64, goal: tuple[float, float]) -> None: ...

    def event(self, t: float, kind: str, text: str) -> None: ...

    def metrics(self, t: F64, columns: Mapping[str, F64]) -> None:
        """The per-instant map comparison at the end: its times ``t`` (s) and every other
        column of :attr:`ReplayResult.maps` but ``scans``, as float64 (no pandas needed)."""
        ...


@dataclass
class _Pending:
    scans: int
    t_ns: int
    kind: str
    payload: Any


@dataclass(frozen=True)
class ReplayResult:
    """Everything a replay found: the two tables and the summary.

    The tables are kept as rows and become pandas DataFrames when first asked for
    (:attr:`maps`, :attr:`plans`), so a replay that only prints its summary (``--json``) never
    imports pandas.
    """

    map_rows: list[dict[str, Any]]
    plan_rows: list[dict[str, Any]]
    scans: int
    changes: list[tuple[str, Any, Any]]
    summary: ReplaySummary
    unresolved: int = 0
    """Map states or plans whose scans never arrived (a truncated log)."""
    sim_time_s: float = 0.0
    """Log time of the last pose replayed (how far a truncated log could be read)."""
    _frames: dict[str, pd.DataFrame] = field(default_factory=dict, repr=False, compare=False)

    @property
    def maps(self) -> pd.DataFrame:
        """One row per logged ``/map/state``: the comparison of logged and replayed maps."""
        return self._frame("maps", self.map_rows)

    @property
    def plans(self) -> pd.DataFrame:
        """One row per logged plan request: logged vs replayed plan."""
        return self._frame("plans", self.plan_rows)

    def _frame(self, name: str, rows: list[dict[str, Any]]) -> pd.DataFrame:
        if name not in self._frames:
            import pandas

            self._frames[name] = pandas.DataFrame(rows)
        return self._frames[name]

    @property
    def differs(self) -> bool:
        """Whether any compared map or plan differs from the log."""
        return self.summary.differs


def resample_to(values: NDArray[Any], src: GridSpec, dst: GridSpec, fill: Any) -> NDArray[Any]:
    """Nearest-cell resampling of an ``[iy, ix]`` array from grid ``src`` to grid ``dst``."""
    if src == dst:
        return values
    idx = np.arange(dst.cells)
    centres_x = dst.cell_to_gps(np.stack([idx, np.zeros_like(idx)], axis=1))[:, 0]
    centres_y = dst.cell_to_gps(np.stack([np.zeros_like(idx), idx], axis=1))[:, 1]
    sx = src.gps_to_cell(np.stack([centres_x, np.zeros_like(centres_x) + src.origin_pos[1]], 1))
    sy = src.gps_to_cell(np.stack([np.zeros_like(centres_y) + src.origin_pos[0], centres_y], 1))
    ix, iy = sx[:, 0], sy[:, 1]
    out = np.full(dst.shape, fill, dtype=values.dtype)
    okx, oky = (ix >= 0) & (ix < src.cells), (iy >= 0) & (iy < src.cells)
    out[np.ix_(oky, okx)] = values[np.ix_(iy[oky], ix[okx])]
    return out


class ScanRefused(InputError):
    """A scan's values were refused by the mapper: :attr:`t_ns` is the scan's log time."""

    def __init__(self, message: str, t_ns: int) -> None:
        super().__init__(message)
        self.t_ns = t_ns


Pose = tuple[float, float, float]
Row = tuple[str, int, int, int, str, str, bytes]
"""A message as :meth:`~youbot_logs.log.reader.LogReader.iter_rows` gives it, undecoded."""


@dataclass
class _Step:
    """What a log holds of one control step for localization (the truth and the logged pose
    undecoded: most steps need them only for the comparisons, read in one pass at the end)."""

    t_ns: int
    odom: Pose | None = None
    fix: Pose | None = None
    truth: Row | None = None
    logged: Row | None = None
    scan: tuple[NDArray[np.floating[Any]], F64, float] | None = None


class Relocalizer:
    """The stack's localization re-run on a log's raw inputs (``/odom``, ``/gps``, ``/scan``)
    with ``cfg.localization``, as the recorder ran it (:mod:`youbot_logs.localization.localizer`):
    the messages of one control step are gathered (:meth:`add`), then :meth:`flush` estimates
    the step's pose and hands it, and the step's scan, to ``engine``. With ``scan_match`` the
    localizer keeps its own map of returns, fed as the recorder fed it. Every step's logged and
    replayed pose and its truth are kept for the trajectory errors.

    ``decode`` reads one pose message (``LogReader.pose_values``), ``decode_many`` a list of
    them into an ``(n, 3)`` array (``LogReader.pose_array``). The logged and true poses are
    decoded when a step needs them (the ideal world's truth is its odometry and fix), the
    others all at once by :meth:`finish`. The engine gets the first step's pose, each scan's
    step's before its scan, and the last step's (as :func:`~youbot_logs.replay.run` feeds a log
    without localization: it maps and plans with nothing else). The ``gps`` kind on exact fixes
    estimates nothing between scans: a step's pose is its fix, its truth."""

    def __init__(
        self,
        cfg: Config,
        logged_cfg: Config,
        engine: ReplayEngine,
        *,
        decode: Callable[[Row], Pose],
        decode_many: Callable[[list[Row]], F64],
        odom_is_truth: bool = False,
        fix_is_truth: bool = False,
    ) -> None:
        self.cfg = cfg
        self.odom_is_truth = odom_is_truth
        """The ideal world: the odometry is /ground_truth/pose (no /odom in the log)."""
        self.fix_is_truth = fix_is_truth
        """The ideal world: the fix is /ground_truth/pose at every step (no /gps)."""
        self.logged_cfg = logged_cfg
        self.engine = engine
        self.decode = decode
        self.decode_many = decode_many
        self.kind = cfg.localization.kind
        self.holds = self.kind in HOLDS_FIX
        """The estimate is the latest fix (``gps``; ``truth``, whose fix is the step's truth)."""
        self.loc: Localizer | None = None
        self.step: _Step | None = None
        self._trig: dict[tuple[int, float, float], tuple[F64, F64]] = {}
        self._held: tuple[int, Pose | None, Row | None] | None = None
        """The latest step's pose (None: its truth, ``Row``), not yet given to the engine."""
        self._logged_rows: list[Row] = []
        self._truth_rows: list[Row | None] = []
        self._poses: list[Pose | None] = []
        """Per step with a logged pose: the replayed pose (None: the step's truth)."""
        self._steps_t: list[int] = []
        self.last_t = 0
        """The log time of the latest step flushed."""
        self.t: list[int] = []
        """After :meth:`finish`: the instants of the steps with a truth and a logged pose..."""
        self.truth: F64 = np.zeros((0, 3), dtype=np.float64)
        """... their true poses,"""
        self.logged: F64 = np.zeros((0, 3), dtype=np.float64)
        """... the poses logged,"""
        self.replayed: F64 = np.zeros((0, 3), dtype=np.float64)
        """... and the poses replayed."""
        self.poses_changed = 0
        self.poses_compared = 0

    def add(self, t_ns: int, what: str, value: Any) -> None:
        """A message of the step at ``t_ns``: ``what`` is odom or fix (a pose), truth or logged
        (the message's row, undecoded) or scan (``(ranges, angles, max_range)``); a later
        ``t_ns`` flushes the step before."""
        if self.step is not None and t_ns != self.step.t_ns:
            self.flush()
        if self.step is None:
            self.step = _Step(t_ns)
        setattr(self.step, what, value)

    def flush(self, final: bool = False) -> None:
        """Estimate the gathered step's pose and feed the engine (its pose, then its scan);
        ``final``: the log's last step, dropped when it is incomplete (a log cut inside it), and
        the last pose goes to the engine."""
        st, self.step = self.step, None
        if st is not None:
            self._estimate(st, final)
        if final and self._held is not None:
            t_ns, pose, row = self._held
            self._held = None
            self.engine.on_pose(t_ns, pose if pose is not None else self.decode(_row(row)))

    def _estimate(self, st: _Step, final: bool) -> None:
        if final and (
            (st.odom is None and not self.odom_is_truth and not self.holds)
            or (st.truth is None and (self.odom_is_truth or self.fix_is_truth))
        ):
            return
        self.last_t = st.t_ns
        engine = self.engine
        first = self.loc is None
        pose: Pose | None = None
        if (
            self.holds
            and self.fix_is_truth
            and st.scan is None
            and st.truth is not None
            and not first
        ):
            pass  # the pose is the step's fix, its truth: read at the end, if ever needed
        else:
            pose = self._pose(st)
            if first:
                engine.on_pose(st.t_ns, pose)
        if st.scan is not None:
            assert pose is not None
            self._held = None
            ranges, angles, rmax = st.scan
            engine.on_pose(st.t_ns, pose)
            engine.on_scan(st.t_ns, ranges, angles, rmax)
            if self.kind == "scan_match":
                trig = self._trig_of(angles)
                loc = self.loc
                assert loc is not None
                loc.add_scan(pose, np.asarray(ranges, dtype=np.float64), trig[1], trig[0])
        elif not first:
            self._held = (st.t_ns, pose, st.truth)
        if st.logged is not None:
            self._logged_rows.append(st.logged)
            self._truth_rows.append(st.truth)
            self._poses.append(pose)
            self._steps_t.append(st.t_ns)

    def _trig_of(self, angles: F64) -> tuple[F64, F64]:
        key = (angles.size, float(angles[0]), float(angles[-1]))
        trig = self._trig.get(key)
        if trig is None:
            trig = self._trig[key] = pmath.sincos_array(angles)
        return trig

    def _pose(self, st: _Step) -> Pose:
        """The step's estimate (the localizer stepped, and corrected by its scan)."""
        truth = None if st.truth is None else self.decode(st.truth)
        raw_fix = st.fix
        if self.odom_is_truth:
            st.odom = truth
        if self.fix_is_truth:
            st.fix = truth
        if self.loc is None:
            # the map is centred on the first fix as the session read it (/gps, or the truth
            # where the fix is exact), whatever the kind: its cells are the logged map's
            first_fix = raw_fix if raw_fix is not None else st.fix
            if first_fix is None:
                raise InputError("the log's first control step has no /gps fix")
            spec = stack.grid_spec(self.cfg, first_fix)
            self.engine.place((first_fix[0], first_fix[1]))
            self.loc = noise.localizer_for(self.cfg, self.logged_cfg, spec)
        loc = self.loc
        if not self.holds and st.odom is None:
            raise InputError("a control step has no /odom message")
        loc.step(st.odom, st.fix)
        if st.scan is not None and loc.uses_scans:
            ranges, angles, _rmax = st.scan
            trig = self._trig_of(angles)
            loc.correct(np.asarray(ranges, dtype=np.float64), trig[1], trig[0])
        x, y, yaw = loc.pose
        # gps: the fix as the log holds it (its yaw already read off a quaternion); else the
        # estimate's yaw as a reader of the logged /pose recovers it
        return (x, y, yaw) if self.holds else (x, y, canonical_yaw(yaw))

    def finish(self) -> None:
        """The last step flushed, then the comparisons: every logged pose (and truth) decoded
        in one pass, :attr:`poses_changed` counted, the trajectories set."""
        self.flush(final=True)
        n = len(self._logged_rows)
        if n == 0:
            return
        logged = self.decode_many(self._logged_rows)
        has_truth = np.fromiter((r is not None for r in self._truth_rows), dtype=np.bool_, count=n)
        truth = np.full((n, 3), np.nan, dtype=np.float64)
        if has_truth.any():
            rows = [r for r in self._truth_rows if r is not None]
            truth[has_truth] = self.decode_many(rows)
        replayed = truth.copy()
        for i, p in enumerate(self._poses):
            if p is not None:
                replayed[i] = p
        self.poses_compared = n
        self.poses_changed = int(np.count_nonzero(np.any(logged != replayed, axis=1)))
        self.t = [t for t, k in zip(self._steps_t, has_truth.tolist(), strict=True) if k]
        self.truth = truth[has_truth]
        self.logged = logged[has_truth]
        self.replayed = replayed[has_truth]
        self._logged_rows, self._truth_rows, self._poses, self._steps_t = [], [], [], []


def _row(row: Row | None) -> Row:
    assert row is not None
    return row


def trajectory_rows(
    t_ns: list[int], truth: ArrayLike, est: dict[str, ArrayLike]
) -> dict[str, TrajectoryError]:
    """APE / RPE (:mod:`youbot_logs.localization.trajectory`) of each estimate."""
    q = np.asarray(truth, dtype=np.float64).reshape(-1, 3)
    return {
        name: trajectory_error(np.asarray(p, dtype=np.float64).reshape(-1, 3), q)
        for name, p in est.items()
    }


def _running_ape(t_ns: list[int], truth: ArrayLike, est: ArrayLike) -> tuple[F64, F64]:
    """Each step's time (s) and the APE translation RMSE of the steps up to it."""
    p = np.asarray(est, dtype=np.float64).reshape(-1, 3)
    q = np.asarray(truth, dtype=np.float64).reshape(-1, 3)
    e = pmath.hypot_array(p[:, 0] - q[:, 0], p[:, 1] - q[:, 1])
    run = np.sqrt(np.cumsum(e * e) / np.arange(1, len(e) + 1))
    return np.asarray(t_ns, dtype=np.float64) / 1e9, run


class ReplayEngine:
    """Re-maps and re-plans a log with ``cfg``; compares against what was logged with
    ``logged_cfg``.

    The scans are mapped in batches while the caller decodes the next messages
    (:class:`~youbot_logs.stack.MapFeed`): in two row bands, the caller's thread and a
    background one, on a machine of two CPUs or more (:func:`~youbot_logs.stack.map_bands`),
    else on a background thread (``background=False``: in the caller's); the
    comparisons run on copies of the map taken at their instants, in log order, so the tables
    and the sink's calls are those of a scan-by-scan replay."""

    def __init__(
        self,
        cfg: Config,
        logged_cfg: Config,
        scene: Scene | None,
        sink: Sink | None = None,
        progress: Callable[[int], None] | None = None,
        background: bool = True,
        before: tuple[int, Config] | None = None,
    ) -> None:
        self.cfg = cfg
        self.logged_cfg = logged_cfg
        self.before = before
        """A branch's log (``branch``): ``(t_ns, cfg)``, plans logged before ``t_ns`` (its
        branch point) are re-made with ``cfg`` (its parent's configuration, changed as
        ``cfg`` changes the logged one)."""
        self.scene = scene
        self.sink = sink
        self.progress = progress
        self.background = background
        self.grid: OccupancyGrid | None = None
        """The replayed map; its array belongs to the mapping thread until :meth:`finish`."""
        self._feed: stack.MapFeed | None = None
        self.inserted = 0
        """Scans the mapping thread has inserted and the engine has handled."""
        self.pose: tuple[float, float, float] | None = None
        self.scans = 0
        self._pending: list[_Pending] = []
        self._pending_lost = 0
        self._map_rows: list[dict[str, Any]] = []
        self._plan_rows: list[dict[str, Any]] = []
        self._gt: dict[GridSpec, tuple[NDArray[np.bool_], NDArray[np.bool_]]] = {}
        self._start: tuple[float, float] | None = None
        self._last_t = 0.0
        self._tally: MapTally | None = None
        self._own_tally: MapTally | None = None
        """The logged map's truth figures on its own grid, when the replay's grid differs
        (:meth:`_logged_on_its_grid`)."""
        self._nav: NDArray[np.bool_] | None = None
        self._nav_key: tuple[float, bool] | None = None
        self._no_diff: dict[tuple[int, int], NDArray[np.uint8]] = {}
        """A read-only all-:data:`~youbot_logs.metrics.DIFF_SAME` diff per grid shape."""
        """The replayed map's navigation mask at the last plan (:meth:`_navigation_free`)."""
        self._nav_dirty: Box | None = None
        """The cells the scans since the last plan changed (None: none)."""

    # -- inputs ------------------------------------------------------------------------------

    def place(self, xy: tuple[float, float]) -> None:
        """Centre the map on ``xy`` (the session's first fix) before the first pose comes; the
        first pose places it otherwise (the sessions whose first pose is that fix)."""
        if self.grid is None:
            self.grid = stack.new_map(self.cfg, xy)
            # With a sink, the scans' points for it are computed on the mapping thread too.
            self._feed = stack.MapFeed(
                self.grid,
                background=self.background,
                points=self.sink is not None,
                bands=stack.map_bands() if self.background else 1,
            )

    def on_pose(self, t_ns: int, pose: tuple[float, float, float]) -> None:
        """A logged ``/pose`` (the GPS reading the stack used)."""
        if self._start is None:
            self.place((pose[0], pose[1]))
            self._start = (pose[0], pose[1])
            self._resolve()
        self.pose = pose
        self._last_t = t_ns / 1e9

    def on_scan(
        self, t_ns: int, ranges: NDArray[np.floating[Any]], angles: F64, max_range: float
    ) -> None:
        """A logged ``/scan`` (float32 or float64 ranges): inserted at the latest logged pose."""
        if self._feed is None or self.pose is None:
            return  # no pose yet: nothing to anchor the map to (never happens in our logs)
        tag: Any = t_ns if self.sink is None else (t_ns, self.pose)
        items = self._feed.add(self.pose, ranges, angles, max_range, tag)
        if items:
            self._handle(items)
        self.scans += 1
        self._resolve()

    def on_map_state(self, t_ns: int, scans: int, logged: OccupancyGrid) -> None:
        """A logged ``/map/state``: compared once the replayed map holds ``scans`` scans."""
        self._pending.append(_Pending(scans, t_ns, "map", logged))
        self._resolve()

    def on_plan(self, t_ns: int, details: dict[str, Any], ok: bool) -> None:
        """A logged ``plan_ok`` / ``plan_failed`` event (its JSON details)."""
        self._pending.append(_Pending(int(details["scans"]), t_ns, "plan", (details, ok)))
        self._resolve()

    def on_event(self, t_ns: int, kind: str, text: str) -> None:
        """Any logged event, forwarded to the sink's event log (after the scans before it)."""
        if self.sink is None:
            return
        if self._feed is None:
            self.sink.event(t_ns * 1e-9, kind, text)
        else:
            self._handle(self._feed.mark((t_ns, kind, text)))

    def close(self) -> None:
        """Stop the mapping thread (:meth:`finish` does; call it when a replay is abandoned)."""
        if self._feed is not None:
            self._feed.close()

    # -- work --------------------------------------------------------------------------------

    def _handle(self, items: list[stack.FeedItem]) -> None:
        """What the mapping thread finished, in feeding order: scans (the boxes they changed,
        the sink's scan and pose), copies of the map for the comparisons, marks (events).

        A run of scans is handled at once: the union of their boxes goes to the tally and to
        the re-planning's mask (:meth:`_touch`) when the next copy or the end of the items
        comes (neither reads the boxes before that)."""
        sink, progress = self.sink, self.progress
        y0 = x0 = 1 << 62
        y1 = x1 = -1
        # the sink's poses and scans of a run of scans, sent before whatever comes next
        ts: list[float] = []
        poses: list[tuple[float, float, float]] = []
        points: list[NDArray[np.float32]] = []
        for it in items:
            if type(it) is ScanDone:
                self.inserted += 1
                b0, b1, b2, b3 = it.box
                if b1 > b0 and b3 > b2:  # an empty box changes nothing
                    y0, y1 = min(y0, b0), max(y1, b1)
                    x0, x1 = min(x0, b2), max(x1, b3)
                if sink is not None:
                    t_ns, pose = it.tag
                    assert it.points is not None
                    ts.append(t_ns * 1e-9)
                    poses.append(pose)
                    points.append(it.points)
                if progress is not None:
                    progress(self.inserted)
                continue
            if ts:
                assert sink is not None
                sink.scans(ts, poses, points)
                ts, poses, points = [], [], []
            if y1 >= 0:
                self._touch((y0, y1, x0, x1))
                y0 = x0 = 1 << 62
                y1 = x1 = -1
            if isinstance(it, MapCopy):
                p = it.tag
                if p.kind == "map":
                    self._compare_map(p.t_ns, p.payload, it.grid)
                else:
                    details, ok = p.payload
                    self._compare_plan(p.t_ns, details, ok, it.grid)
            elif isinstance(it, Mark):
                assert self.sink is not None
                t_ns, kind, text = it.tag
                self.sink.event(t_ns * 1e-9, kind, text)
            else:
                t_ns = it.tag if self.sink is None else it.tag[0]
                raise ScanRefused(str(it), t_ns)
        if ts:
            assert sink is not None
            sink.scans(ts, poses, points)
        if y1 >= 0:
            self._touch((y0, y1, x0, x1))

    def _touch(self, box: Box) -> None:
        """The replayed map may have changed in ``box`` (a union of scans' boxes, non-empty)."""
        if self._tally is not None:
            self._tally.touch(box)
        self._nav_dirty = box if self._nav_dirty is None else union_box(self._nav_dirty, box)

    def _resolve(self) -> None:
        if self._feed is None or not self._pending:
            return
        ready = [p for p in self._pending if p.scans <= self.scans]
        if not ready:
            return
        self._pending = [p for p in self._pending if p.scans > self.scans]
        for p in ready:
            if p.scans != self.scans:
                # Its scans were inserted past it: messages out of order beyond one timestamp.
                self._pending_lost += 1
                continue
            self._handle(self._feed.snapshot(p))

    def _truth(self, spec: GridSpec) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        if spec not in self._gt:
            assert self.scene is not None and self._start is not None
            occ = ground_truth(self.scene, spec)
            start_cell = spec.gps_to_cell(np.array(self._start))
            self._gt[spec] = (occ, reachable_free(occ, (int(start_cell[0]), int(start_cell[1]))))
        return self._gt[spec]

    def _new_tally(self, spec: GridSpec) -> MapTally:
        """A tally on grid ``spec``, with the ground truth there when the log has a scene."""
        scene = self.scene
        truth = self._truth(spec) if scene is not None else None
        return MapTally(
            spec,
            truth,
            None if truth is None or scene is None else truth[0] & solid_cells(scene, spec),
        )

    def _logged_on_its_grid(self, logged: OccupancyGrid) -> dict[str, float]:
        """The logged map's coverage, accuracy and false-free rates on its own grid, against
        the ground truth there: what the recording scored. Its cells are compared with the
        replayed map's on the replayed grid (resampled), but a map resampled to another grid
        loses or gains wall cells, so its truth figures are taken before that."""
        own = self._own_tally
        if own is None or own.spec != logged.spec:
            own = self._own_tally = self._new_tally(logged.spec)
        # the logged map against itself: only its "logged" figures are read
        figures = own.compare(logged.spec, logged.logodds, logged.logodds)
        return {k: v for k, v in figures.items() if k in LOGGED_TRUTH_KEYS}

    def _compare_map(self, t_ns: int, logged: OccupancyGrid, rep: OccupancyGrid) -> None:
        spec = rep.spec
        if self._tally is None:
            # Kept per tile and refreshed only where either map changed since the last instant
            # (youbot_logs.replay.tally): the same figures as the whole-grid metrics.
            self._tally = self._new_tally(spec)
        row: dict[str, Any] = {"t": t_ns / 1e9, "scans": rep.scans_inserted}
        row.update(self._tally.compare(logged.spec, logged.logodds, rep.logodds))
        if logged.spec != spec and self.scene is not None:
            row.update(self._logged_on_its_grid(logged))
        self._map_rows.append(row)
        if self.sink is not None:
            if row["cells_changed"] == 0:
                # No cell changed class (the tally counts them over the whole grid): every
                # diff class is DIFF_SAME (0), so the diff is all zeros, not computed.
                diff = self._no_diff.get(rep.spec.shape)
                if diff is None:
                    diff = np.zeros(rep.spec.shape, dtype=np.uint8)
                    diff.setflags(write=False)
                    self._no_diff[rep.spec.shape] = diff
            else:
                lo = self._tally.logged
                logged_cls = (lo > 0).view(np.int8) - (lo == 0).view(np.int8)
                diff = metrics.diff_classes(logged_cls, rep.classes())
            self.sink.maps(row["t"], logged, rep, diff)

    def _compare_plan(
        self, t_ns: int, details: dict[str, Any], ok: bool, grid: OccupancyGrid
    ) -> None:
        req = stack.PlanRequest(
            start=(float(details["start"][0]), float(details["start"][1])),
            goal=(float(details["goal"][0]), float(details["goal"][1])),
            seed=int(details["seed"][0]),
            counter=int(details["counter"]),
            scans=int(details["scans"]),
        )
        cfg = self.cfg
        if self.before is not None and t_ns < self.before[0]:
            cfg = self.before[1]
        result = stack.plan(grid, cfg, req, free=self._navigation_free(grid, cfg))
        logged_wp = np.asarray(details.get("waypoints", []), dtype=np.float64).reshape(-1, 2)
        rep_wp = result.waypoints
        same_wp = np.array_equal(logged_wp, rep_wp)
        same = ok == result.ok and same_wp
        length_logged = metrics.path_length(logged_wp)
        # Equal waypoints (values: array_equal) have the same length; computed once.
        length_replayed = length_logged if same_wp else metrics.path_length(rep_wp)
        self._plan_rows.append(
            {
                "t": t_ns / 1e9,
                "counter": req.counter,
                "scans": req.scans,
                "ok_logged": ok,
                "ok_replayed": result.ok,
                "success_flip": ok != result.ok,
                "length_logged": length_logged,
                "length_replayed": length_replayed,
                "hausdorff": 0.0 if same else metrics.hausdorff(logged_wp, rep_wp),
                "identical": bool(same),
            }
        )
        if self.sink is not None:
            self.sink.plans(t_ns * 1e-9, logged_wp, rep_wp, req.goal)

    def _navigation_free(self, grid: OccupancyGrid, cfg: Config) -> NDArray[np.bool_]:
        """``stack.navigation_free(grid, cfg)`` of a copy of the replayed map, kept from the
        last plan's and refreshed only in the window the scans since then can change: the box
        they changed grown by the inflation radius (what the recorder's
        :class:`~youbot_logs.stack.NavigationGrid` does scan by scan; the same array)."""
        r = inflation_radius_cells(cfg.robot.radius, grid.spec.cells_per_m)
        key = (cfg.robot.radius, cfg.planner.unknown_is_free)
        if self._nav_key != key:
            self._nav, self._nav_key = None, key
        if self._nav is None or r <= 0:
            nav = stack.navigation_free(grid, cfg)
            if r > 0:
                self._nav = nav.copy()
                self._nav_dirty = None
            return nav
        if self._nav_dirty is not None:
            h, w = grid.spec.shape
            y0, y1, x0, x1 = self._nav_dirty
            window = (max(y0 - r, 0), min(y1 + r, h), max(x0 - r, 0), min(x1 + r, w))
            traversable_window(grid.logodds, self._nav, r, cfg.planner.unknown_is_free, window)
            self._nav_dirty = None
        return self._nav.copy()

    # -- output ------------------------------------------------------------------------------

    def finish(self, reloc: Relocalizer | None = None) -> ReplayResult:
        """The tables and the summary (pending items whose scans never came are counted);
        ``reloc``: the localization re-run, whose pose comparison and trajectory errors join
        them."""
        if reloc is not None:
            reloc.finish()
        if self._feed is not None:
            try:
                self._handle(self._feed.drain())
            finally:
                self._feed.close()
        changes = self.logged_cfg.diff(self.cfg)
        unresolved = len(self._pending) + self._pending_lost
        extra = _trajectory_summary(reloc, self._map_rows)
        res = ReplayResult(
            map_rows=self._map_rows,
            plan_rows=self._plan_rows,
            scans=self.scans,
            changes=changes,
            summary=summarize(
                self._map_rows, self._plan_rows, self.scans, self._last_t, unresolved, changes
            ).replace(**extra),
            unresolved=unresolved,
            sim_time_s=self._last_t,
        )
        if self.sink is not None and self._map_rows:
            cols = float_columns(self._map_rows)
            t = cols.pop("t")
            cols.pop("scans", None)
            self.sink.metrics(t, cols)
        return res


TRUTH_MISSING = "unavailable: the log has no /ground_truth/pose"
NOT_RELOCALIZED = "unavailable: the log has no /gps and /odom (its poses are replayed as logged)"


def _trajectory_summary(reloc: Relocalizer | None, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The summary's localization fields, and the trajectory columns of the map ``rows`` (the
    APE translation RMSE of the steps up to each row's instant, logged and replayed)."""
    if reloc is None:
        return {"trajectory": NOT_RELOCALIZED}
    out: dict[str, Any] = {
        "localization": reloc.kind,
        "poses_compared": reloc.poses_compared,
        "poses_changed": reloc.poses_changed,
    }
    if len(reloc.truth) == 0:
        out["trajectory"] = TRUTH_MISSING
        return out
    errs = trajectory_rows(
        reloc.t, reloc.truth, {"logged": reloc.logged, "replayed": reloc.replayed}
    )
    out["trajectory"] = "against /ground_truth/pose"
    for side, e in errs.items():
        out[f"ape_rmse_m_{side}"] = e.ape_rmse_m
        out[f"ape_max_m_{side}"] = e.ape_max_m
        out[f"ape_yaw_rmse_rad_{side}"] = e.ape_yaw_rmse_rad
        out[f"rpe_rmse_m_{side}"] = math.nan if e.rpe_rmse_m is None else e.rpe_rmse_m
        out[f"rpe_yaw_rmse_rad_{side}"] = (
            math.nan if e.rpe_yaw_rmse_rad is None else e.rpe_yaw_rmse_rad
        )
    if rows:
        for side, est in (("logged", reloc.logged), ("replayed", reloc.replayed)):
            ts, run = _running_ape(reloc.t, reloc.truth, est)
            idx = np.searchsorted(ts, np.array([r["t"] for r in rows]), side="right") - 1
            for r, i in zip(rows, idx.tolist(), strict=True):
                r[f"ape_rmse_m_{side}"] = float(run[i]) if i >= 0 else math.nan
    return out


def float_columns(rows: list[dict[str, Any]]) -> dict[str, F64]:
    """``rows`` as float64 columns: ``pandas.DataFrame(rows)[c].to_numpy(dtype=np.float64)``
    for every column ``c``, in its order (first appearance), without pandas. A value a row
    lacks, or None, is NaN."""
    keys: dict[str, None] = {}
    for row in rows:
        keys.update(dict.fromkeys(row))
    nan = math.nan
    return {
        k: np.array([nan if (v := row.get(k)) is None else v for row in rows], dtype=np.float64)
        for k in keys
    }


def _last(rows: list[dict[str, Any]], col: str) -> float:
    if not rows or col not in rows[-1]:
        return math.nan
    return float(rows[-1][col])


def summarize(
    m: list[dict[str, Any]],
    p: list[dict[str, Any]],
    scans: int,
    sim_time_s: float,
    unresolved: int,
    changes: list[tuple[str, Any, Any]],
) -> ReplaySummary:
    """The replay's headline numbers (the keys of ``replay --json``), from the rows."""
    changed = [int(r["cells_changed"]) for r in m]
    return ReplaySummary(
        scans=scans,
        sim_time_s=sim_time_s,
        maps_compared=len(m),
        cells_changed_max=max(changed, default=0),
        cells_changed_final=changed[-1] if changed else 0,
        occupied_iou_final=_last(m, "occupied_iou"),
        max_abs_dp_max=max((float(r["max_abs_dp"]) for r in m), default=0.0),
        plans_compared=len(p),
        plans_changed=sum(1 for r in p if not r["identical"]),
        plan_success_flips=sum(1 for r in p if r["success_flip"]),
        plans_ok_logged=sum(1 for r in p if r["ok_logged"]),
        plans_ok_replayed=sum(1 for r in p if r["ok_replayed"]),
        coverage_logged=_last(m, "coverage_logged"),
        coverage_replayed=_last(m, "coverage_replayed"),
        accuracy_logged=_last(m, "accuracy_logged"),
        accuracy_replayed=_last(m, "accuracy_replayed"),
        false_free_logged=_last(m, "false_free_logged"),
        false_free_replayed=_last(m, "false_free_replayed"),
        false_free_solid_logged=_last(m, "false_free_solid_logged"),
        false_free_solid_replayed=_last(m, "false_free_solid_replayed"),
        unresolved=unresolved,
        changes=tuple(changes),
    )
