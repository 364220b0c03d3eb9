"""Drive a :class:`~youbot_logs.replay.engine.ReplayEngine` from a log file (streaming)."""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from youbot_logs import config as configmod
from youbot_logs import stack
from youbot_logs.errors import InputError, LogError, YoubotLogsError
from youbot_logs.frames import GridSpec
from youbot_logs.localization.localizer import NEEDS_ODOMETRY
from youbot_logs.log import messages as msg
from youbot_logs.log.logged import logged_config, logged_scene
from youbot_logs.log.reader import LogReader, RawMessage, RawRow
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.replay.engine import (
    Relocalizer,
    ReplayEngine,
    ReplayResult,
    ScanRefused,
    Sink,
)
from youbot_logs.replay.summary import ReplayFailure, ReplaySummary
from youbot_logs.sim import noise
from youbot_logs.sim.scenes import Scene

if TYPE_CHECKING:
    import pandas as pd

F64 = NDArray[np.float64]

REQUIRED_TOPICS = ("/scan", "/pose", "/map/state")
REPLAY_TOPICS = ("/pose", "/scan", "/map/state", "/events")


@dataclass
class ReplayInputs:
    """What a replay starts from: the logged configuration, the resolved one, the scene."""

    logged: configmod.Config
    cfg: configmod.Config
    scene: Scene | None
    scans_in_log: int
    damaged: bool
    damage: str | None
    before: tuple[int, configmod.Config] | None = None
    """A branch's log: its branch point (ns) and the configuration its plans before it are
    re-made with (the parent's, changed as ``cfg`` changes ``logged``)."""
    relocalize: bool = False
    """The log has /odom and /gps (or the ideal world's truth, which is both): localization is
    re-run on them (:class:`Relocalizer`)."""


REPLAYED_PREFIXES = ("mapping.", "planner.", "robot.radius", "localization.")
"""Configuration keys a replay re-runs: mapping, planning, the inflation radius and (on a log
with /odom and /gps) localization. Everything else (targets, control, the simulator, the
sensor, the log) is taken from the log as it is."""
LOCALIZATION_TOPICS = ("/odom", "/gps", "/ground_truth/pose")
"""What a replay re-runs localization from (and measures it against)."""


def replayed_key(key: str) -> bool:
    """Whether changing ``key`` can change what a replay computes."""
    return key.startswith(REPLAYED_PREFIXES)


def open_inputs(
    reader: LogReader, path: Path, config_file: str | None, overrides: list[str]
) -> ReplayInputs:
    """Logged configuration, then ``config_file``, then ``overrides``; the scene attachment."""
    reader.require_topics(REQUIRED_TOPICS)
    logged = logged_config(reader, path)
    cfg = logged
    if config_file:
        cfg = configmod.load(config_file, base=cfg)
    cfg = cfg.with_overrides(overrides)
    scene_bytes = logged_scene(reader)
    scene = (
        Scene.from_json(scene_bytes, source=f"{path}:scene.json")
        if scene_bytes is not None
        else None
    )
    summary = reader.summary
    scan_topic = summary.topics.get("/scan")
    scans = scan_topic.count if scan_topic is not None else 0
    topics = {t for t, info in summary.topics.items() if info.count}
    # the ideal world logs neither odometry nor fix: both are its /ground_truth/pose
    exact_odom, exact_fix = noise.ideal_inputs(logged)
    truth = "/ground_truth/pose" in topics
    has_odom = "/odom" in topics or (truth and exact_odom)
    has_fix = "/gps" in topics or (truth and exact_fix)
    kind = cfg.localization.kind
    relocalize = has_fix and (has_odom or kind not in NEEDS_ODOMETRY)
    if kind == "truth":
        if not truth:
            raise InputError(
                f"{path}: localization.kind = truth needs /ground_truth/pose (the simulator's "
                "true pose), which this log does not have"
            )
        relocalize = True
    if kind in NEEDS_ODOMETRY and not has_odom:
        raise InputError(
            f"{path}: localization.kind = {kind} needs /odom (the raw wheel odometry), which "
            "this log does not have"
        )
    before = None
    branch = reader.metadata().get("branch")
    if branch is not None and "parent_config" in branch and "at_ns" in branch:
        parent = configmod.loads(branch["parent_config"], source=f"{path}:branch.parent_config")
        changed = {k: b for k, _a, b in logged.diff(cfg)}
        before = (int(branch["at_ns"]), parent.with_values(changed, source="the replay's changes"))
    return ReplayInputs(
        logged, cfg, scene, scans, reader.damaged, reader.problem, before, relocalize
    )


def logged_grid(logged_cfg: configmod.Config, state: msg.MapState) -> OccupancyGrid:
    """A logged ``/map/state`` as an occupancy grid of the logged configuration."""
    spec = GridSpec((state.origin_x, state.origin_y), state.size_m, state.cells_per_m)
    mcfg = logged_cfg.mapping
    if spec.size_m != mcfg.size_m or spec.cells_per_m != mcfg.cells_per_m:
        raise LogError("a /map/state does not match the logged mapping configuration")
    return OccupancyGrid.from_state(mcfg, spec, state.grid, state.scans_inserted)


def replay_log(
    reader: LogReader,
    inputs: ReplayInputs,
    sink: Sink | None = None,
    progress: Callable[[int], None] | None = None,
    background: bool = True,
) -> ReplayResult:
    """Feed every needed message of ``reader`` to a fresh engine, in log-time order
    (``background``: the scans are mapped on a second thread; off where several replays
    already share the cores)."""
    engine = ReplayEngine(
        inputs.cfg,
        inputs.logged,
        inputs.scene,
        sink=sink,
        progress=progress,
        background=background,
        before=inputs.before,
    )
    # Decoding and preparing the messages runs here while the engine maps the scans in batches
    # on a second thread (youbot_logs.stack.MapFeed: the kernel releases the GIL).
    reloc = None
    if inputs.relocalize:
        exact_odom, exact_fix = noise.ideal_inputs(inputs.logged)
        topics = reader.summary.topics
        reloc = Relocalizer(
            inputs.cfg,
            inputs.logged,
            engine,
            decode=reader.pose_values,
            decode_many=reader.pose_array,
            odom_is_truth=exact_odom and "/odom" not in topics,
            fix_is_truth=(exact_fix and "/gps" not in topics)
            or inputs.cfg.localization.kind == "truth",
        )
    try:
        if reloc is None:
            _feed(reader, inputs, engine)
        else:
            _feed_relocalized(reader, inputs, engine, reloc)
        try:
            return engine.finish(reloc)
        except ScanRefused as exc:
            raise _message_error(reader, "/scan", exc.t_ns, exc) from None
    finally:
        engine.close()


def _message_error(reader: LogReader, topic: str, t_ns: int, exc: Exception) -> LogError:
    return LogError(f"{reader.path}: {topic} message at t = {t_ns / 1e9:.3f} s: {exc}")


def _state_or_event(
    reader: LogReader, engine: ReplayEngine, grids: _LoggedGrids, row: RawRow
) -> None:
    """A ``/map/state`` row (the logged grid it names) or an ``/events`` row (a plan event's
    details, then every event but ``waypoint_reached``) into ``engine``."""
    t_ns = row[1]
    rec = reader.decode(RawMessage(*row))
    if row[0] == "/map/state":
        assert isinstance(rec, msg.MapState)
        engine.on_map_state(t_ns, rec.scans_inserted, grids.get(rec))
        return
    assert isinstance(rec, msg.Log)
    if rec.name in ("plan_ok", "plan_failed"):
        engine.on_plan(t_ns, rec.details(), rec.name == "plan_ok")
    if rec.name != "waypoint_reached":
        engine.on_event(t_ns, rec.name, rec.msg)


def _feed(reader: LogReader, inputs: ReplayInputs, engine: ReplayEngine) -> None:
    """The replay topics' messages into ``engine`` as it takes them: a scan as float64 ranges,
    its angles (one array per distinct geometry, shared) and its range limit; a pose as
    ``(x, y, yaw)``; a map state as a grid; a plan event as its details, then every event but
    ``waypoint_reached`` as ``(kind, text)``.

    The messages come as rows (:meth:`LogReader.iter_rows`: no object per message) and scans
    and poses are read straight off their bytes (:meth:`LogReader.scan_values`,
    :meth:`~LogReader.pose_values`: the values and checks of :meth:`LogReader.decode`)."""
    angles_of: dict[tuple[float, float, int], F64] = {}
    grids = _LoggedGrids(inputs.logged)
    # Only the last /pose before a scan is used (and the first, which places the map, and the
    # last, the replay's end): the others are passed over undecoded (2 poses a scan at 20 Hz).
    held: RawRow | None = None
    first_pose = True
    on_scan = engine.on_scan
    # A replay stops at the first damaged chunk: past a gap in the scans the replayed map could
    # never be compared with the logged one again.
    for row in reader.iter_rows(REPLAY_TOPICS, on_damage="stop"):
        topic = row[0]
        if topic == "/pose" and not first_pose:
            held = row
            continue
        t_ns = row[1]
        try:
            if topic == "/scan":
                if held is not None:
                    topic, t_ns = "/pose", held[1]
                    engine.on_pose(t_ns, reader.pose_values(held))
                    held = None
                    topic, t_ns = "/scan", row[1]
                # float32 ranges: the batch widens them (exactly) as it copies them in
                amin, inc, rmax, ranges = reader.scan_values(row)
                key = (amin, inc, ranges.size)
                angles = angles_of.get(key)
                if angles is None:
                    angles = stack.scan_angles(amin, inc, ranges.size)
                    angles_of[key] = angles
                on_scan(t_ns, ranges, angles, rmax)
            elif topic == "/pose":
                pose = reader.pose_values(row)
                first_pose = False
                engine.on_pose(t_ns, pose)
            else:
                _state_or_event(reader, engine, grids, row)
        except ScanRefused as exc:
            raise _message_error(reader, "/scan", exc.t_ns, exc) from None
        except InputError as exc:
            raise _message_error(reader, topic, t_ns, exc) from None
    if held is not None:
        t_ns = held[1]
        try:
            engine.on_pose(t_ns, reader.pose_values(held))
        except ScanRefused as exc:
            raise _message_error(reader, "/scan", exc.t_ns, exc) from None
        except InputError as exc:
            raise _message_error(reader, "/pose", t_ns, exc) from None


def _feed_relocalized(
    reader: LogReader, inputs: ReplayInputs, engine: ReplayEngine, reloc: Relocalizer
) -> None:
    """:func:`_feed` for a log with /odom and /gps: the messages of each control step go to
    ``reloc``, which estimates its pose and feeds the engine; map states and events go to the
    engine as they come (it resolves them by their scan counts)."""
    angles_of: dict[tuple[float, float, int], F64] = {}
    grids = _LoggedGrids(inputs.logged)
    topics = (*REPLAY_TOPICS, *LOCALIZATION_TOPICS)
    add = reloc.add
    for row in reader.iter_rows(topics, on_damage="stop"):
        topic, t_ns = row[0], row[1]
        try:
            if topic == "/scan":
                amin, inc, rmax, ranges = reader.scan_values(row)
                key = (amin, inc, ranges.size)
                angles = angles_of.get(key)
                if angles is None:
                    angles = stack.scan_angles(amin, inc, ranges.size)
                    angles_of[key] = angles
                add(t_ns, "scan", (ranges, angles, rmax))
            elif topic == "/pose":
                add(t_ns, "logged", row)  # decoded when needed (Relocalizer)
            elif topic == "/ground_truth/pose":
                add(t_ns, "truth", row)
            elif topic == "/odom":
                add(t_ns, "odom", reader.pose_values(row))
            elif topic == "/gps":
                add(t_ns, "fix", reader.pose_values(row))
            else:
                _state_or_event(reader, engine, grids, row)
        except ScanRefused as exc:
            raise _message_error(reader, "/scan", exc.t_ns, exc) from None
        except InputError as exc:
            raise _message_error(reader, topic, t_ns, exc) from None
    try:
        reloc.flush(final=True)
    except ScanRefused as exc:
        raise _message_error(reader, "/scan", exc.t_ns, exc) from None
    except InputError as exc:
        raise _message_error(reader, "/odom", reloc.last_t, exc) from None


class _LoggedGrids:
    """:func:`logged_grid` of a replay's map states: the first of a geometry is built by it;
    the next ones share that grid's checked configuration and hold their message's log-odds
    (a read-only view), the same grid as :func:`logged_grid` builds."""

    def __init__(self, logged_cfg: configmod.Config) -> None:
        self.cfg = logged_cfg
        self._made: dict[tuple[float, float, float, int], OccupancyGrid] = {}

    def get(self, state: msg.MapState) -> OccupancyGrid:
        key = (state.origin_x, state.origin_y, state.size_m, state.cells_per_m)
        first = self._made.get(key)
        levels = state.grid
        if first is None or levels.dtype != np.int16 or levels.size != first.logodds.size:
            grid = logged_grid(self.cfg, state)
            self._made.setdefault(key, grid)
            return grid
        grid = copy.copy(first)
        grid.logodds = levels.reshape(first.logodds.shape)
        grid.scans_inserted = int(state.scans_inserted)
        return grid


def log_summary(
    result: ReplayResult, inputs: ReplayInputs, path: Path, reader: LogReader
) -> ReplaySummary:
    """``result``'s summary with the file's facts: its path, its scans, whether (and where) it
    is damaged, and which changed keys a replay does not re-run."""
    return result.summary.replace(
        log=str(path),
        scans_in_log=inputs.scans_in_log,
        damaged=reader.damaged,
        damage=reader.problem if reader.damaged else None,
        changes_without_effect=tuple(
            sorted(k for k, _, _ in result.summary.changes if not replayed_key(k))
        ),
    )


def replay_file(
    path: str | Path,
    overrides: list[str] | tuple[str, ...] = (),
    config_file: str | None = None,
    sink: Sink | None = None,
    background: bool = True,
) -> ReplayResult:
    """Replay the log at ``path`` from Python: its configuration, then ``config_file``, then the
    ``key=value`` ``overrides``; returns the per-instant and per-plan tables and the
    :class:`~youbot_logs.replay.summary.ReplaySummary` (``result.summary.as_dict()`` is the
    ``replay --json`` object). ``background``: map on a second thread (:func:`replay_log`)."""
    p = Path(path)
    with LogReader(p) as reader:
        inputs = open_inputs(reader, p, config_file, list(overrides))
        result = replay_log(reader, inputs, sink=sink, background=background)
        return replace(result, summary=log_summary(result, inputs, p, reader))


Outcome = tuple["ReplaySummary | ReplayFailure", "pd.DataFrame | None", "pd.DataFrame | None"]
"""One log of a batch: its summary and tables, or its failure and no tables."""


def replay_one(
    path: str, config_file: str | None, overrides: list[str], background: bool = True
) -> Outcome:
    """Replay one log of a batch; a known failure becomes a :class:`ReplayFailure`."""
    try:
        result = replay_file(path, overrides, config_file, background=background)
    except YoubotLogsError as exc:
        return ReplayFailure(path, str(exc)), None, None
    return result.summary, result.maps, result.plans
