"""The closed loop: the simulated world, the explore stack and the log writer.

Each control step reads the GPS and (every ``sensor.period_s``) a scan, updates the map, lets the
behaviour decide, drives, and logs everything. What the stack consumes is exactly what the log
holds: scan ranges rounded to float32, ray angles rebuilt from the logged ``angle_min`` and
``angle_increment``, and the yaw recovered from the logged quaternion. A replay that reads the
log therefore feeds the mapping bit for bit the same numbers.
"""

from __future__ import annotations

import math
import platform
import time
import zlib
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, cast

import numpy as np
from numpy.typing import NDArray

import youbot_logs
from youbot_logs import metrics, pmath, stack
from youbot_logs import rng as rngmod
from youbot_logs.config import Config, MappingConfig
from youbot_logs.errors import ConfigError
from youbot_logs.frames import GridSpec, body_increment, canonical_yaw, scan_hits_to_gps
from youbot_logs.localization.localizer import HOLDS_FIX, Localizer, LocalizerState
from youbot_logs.log import cdr, planar
from youbot_logs.log import messages as msg
from youbot_logs.log.topics import CHECKPOINT_TOPIC, CONFIG_TOPIC, SCENE_TOPIC
from youbot_logs.log.writer import LogWriter
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.recorder import checkpoint
from youbot_logs.recorder.behaviour import PlanOutcome, SeedBehaviour
from youbot_logs.recorder.observe import Maker, Progress, SessionObserver, SessionSummary
from youbot_logs.sim import noise
from youbot_logs.sim.groundtruth import ground_truth, reachable_free
from youbot_logs.sim.scenes import Scene

if TYPE_CHECKING:
    from youbot_logs.recorder.frontier import FrontierBehaviour
    from youbot_logs.sim.world import World

FORMAT_VERSION = "1"
SAFETY_SCANS = 20
"""Scans whose hits the safety layer remembers (2 s at 10 Hz: covers the rear blind spot
while the base turns)."""
LASER_HEIGHT_ABOVE_BASE = 0.174 - 0.096
"""The scan plane (0.174 m above the floor) relative to the base centre (0.096 m)."""


@dataclass
class _Tally:
    """:class:`SessionSummary`'s figures while the loop runs (the loop adds to them)."""

    reason: str = "duration"
    sim_time: float = 0.0
    steps: int = 0
    scans: int = 0
    coverage: float = 0.0
    distance: float = 0.0
    collisions: int = 0
    plans_ok: int = 0
    plans_failed: int = 0
    targets: int = 0
    messages: int = 0
    file_size: int = 0
    path: str = ""

    def summary(self) -> SessionSummary:
        return SessionSummary(**asdict(self))


Pose = tuple[float, float, float]


class _Sink(Protocol):
    """What the loop writes to: a :class:`LogWriter`, or :class:`NullSink` while a branch
    steps through a logged stretch."""

    messages_written: int

    def write(self, topic: str, log_time_ns: int, record: Any) -> None: ...

    def write_deferred(
        self, topic: str, log_time_ns: int, make: Callable[..., Any], *args: Any
    ) -> None: ...


class NullSink:
    """A sink that drops everything (the loop re-run over a stretch already logged)."""

    messages_written = 0

    def write(self, topic: str, log_time_ns: int, record: Any) -> None:
        del topic, log_time_ns, record

    def write_deferred(
        self, topic: str, log_time_ns: int, make: Callable[..., Any], *args: Any
    ) -> None:
        del topic, log_time_ns, make, args


@dataclass
class Loop:
    """The closed loop's whole state between two control steps (what a checkpoint holds,
    :func:`capture`): the world, the map, the behaviour, the generators and the counters."""

    cfg: Config
    world: World
    grid: OccupancyGrid
    behaviour: SeedBehaviour | FrontierBehaviour
    reachable: NDArray[np.bool_]
    gps_rng: np.random.Generator
    noise_rng: np.random.Generator
    tally: _Tally
    gps: Pose = (0.0, 0.0, 0.0)
    """The first GPS reading (step 0 uses it; later steps read the GPS)."""
    k: int = 0
    """The next control step."""
    prev_xy: tuple[float, float] | None = None
    recent: deque[NDArray[np.float64]] = field(default_factory=lambda: deque(maxlen=SAFETY_SCANS))
    """Hits (world frame) of the last scans, for the safety layer / the guard."""
    sources: deque[tuple[Pose, Pose, dict[str, Any] | None]] = field(
        default_factory=lambda: deque(maxlen=SAFETY_SCANS)
    )
    """Where those scans were taken (the world's pose, the stack's pose, the noise generator's
    state before the scan): a checkpoint holds these, and the hits are cast again."""
    obstacles: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    last_map_ns: int = -1
    planned: bool = False
    """The step being run (or the last one) made a plan."""
    odom: Pose = (0.0, 0.0, 0.0)
    """The odometry's pose now (a profile with inexact odometry; else the true pose is)."""
    odom_rng: np.random.Generator | None = None
    odom_bias: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    """The session's systematic odometry errors (:func:`youbot_logs.sim.noise.odometry_bias`)."""
    angles: NDArray[np.float64] = field(init=False)
    """The ray angles as a reader of the logged scans computes them."""
    scan_geo: tuple[float, float, float, float, float] = field(init=False)
    profile: noise.WorldProfile = field(init=False)
    fix_every: int = field(init=False)
    """Control steps between two fixes."""
    loc: Localizer = field(init=False)
    """The stack's localization (``localization.kind``)."""
    cos_a: NDArray[np.float64] = field(init=False)
    sin_a: NDArray[np.float64] = field(init=False)
    exact_fix: bool = field(init=False)
    """The fix is the true pose at every step (then /gps is not written: /ground_truth/pose
    holds it)."""

    def __post_init__(self) -> None:
        amin, amax, ainc = stack.scan_geometry(self.cfg)
        self.angles = stack.scan_angles(amin, ainc, self.cfg.sensor.rays)
        self.scan_geo = (amin, amax, ainc, self.cfg.sensor.period_s, self.cfg.sensor.range_m)
        self.profile = noise.profile(self.cfg.world.profile)
        self.fix_every = noise.fix_every(self.profile, self.cfg.sim.dt)
        self.loc = noise.localizer_for(self.cfg, self.cfg, self.grid.spec)
        self.sin_a, self.cos_a = pmath.sincos_array(self.angles)
        self.exact_fix = noise.ideal_inputs(self.cfg)[1]

    @property
    def tracks_state(self) -> bool:
        """Whether the localization or the odometry has a state a checkpoint must hold (not
        in the ideal world with the GPS pose: those checkpoints stay as they were)."""
        return not self.profile.ideal or self.cfg.localization.kind != "gps"


_NOT_STATE = ("path", "file_size", "messages")
"""Figures of the tally that are not the loop's (the output's)."""


def capture(loop: Loop, k: int, t_ns: int) -> dict[str, Any]:
    """The state of ``loop`` at the start of step ``k`` as plain values (for
    :func:`youbot_logs.recorder.checkpoint.encode`); the map is named, not copied: it is the
    ``/map/state`` of step ``k - 1``."""
    grid, world = loop.grid, loop.world
    spec = grid.spec
    return {
        "version": checkpoint.VERSION,
        "step": k,
        "t_ns": t_ns,
        "world": {"pose": world.pose(), "twist": world.velocity(), "steps": world.steps},
        "rng": {
            "gps": loop.gps_rng.bit_generator.state,
            "noise": loop.noise_rng.bit_generator.state,
        },
        "map": {
            "t_ns": loop.last_map_ns,
            "scans": grid.scans_inserted,
            "crc32": zlib.crc32(np.ascontiguousarray(grid.logodds).tobytes()),
            "last_box": grid.last_box,
            "spec": [spec.origin_pos[0], spec.origin_pos[1], spec.size_m, spec.cells_per_m],
        },
        "recent": list(loop.sources),
        "loop": {
            "prev_xy": loop.prev_xy,
            "last_map_ns": loop.last_map_ns,
            "planned": loop.planned,
            "tally": {k: v for k, v in asdict(loop.tally).items() if k not in _NOT_STATE},
        },
        "behaviour": loop.behaviour,
        **({"loc": _loc_state(loop)} if loop.tracks_state else {}),
    }


def _loc_state(loop: Loop) -> dict[str, Any]:
    """The odometry's and the localization's state (``capture``'s ``loc``)."""
    return {
        "fix": loop.gps,
        "odom": loop.odom,
        "odom_bias": loop.odom_bias,
        "odom_rng": None if loop.odom_rng is None else loop.odom_rng.bit_generator.state,
        "localizer": asdict(loop.loc.save()),
    }


@dataclass
class Session:
    """One recording: build it, then :meth:`run`."""

    scene: Scene
    cfg: Config
    out_path: Path
    seed: int = 0
    duration: float = 300.0
    until_coverage: float | None = None
    scene_spec: str = "house"
    preset: str = ""
    """The ``--preset`` the configuration was built from ("" for none), named in the metadata."""
    progress: Callable[[Progress], None] | None = None
    stop_requested: Callable[[], bool] = field(default=lambda: False)
    background_writer: bool = True
    """Encode and write the log in a writer process (:class:`LogWriter` ``background``), off
    the loop's critical path; the same bytes either way."""
    observers: Sequence[SessionObserver] = ()
    """Shown every message as it is logged, and the progress (:mod:`.observe`): they only
    read, so the log is the same with or without them."""
    realtime: float | None = None
    """Pace sim time to wall time: ``1.0`` runs as on the robot, ``4.0`` four times faster
    (None: as fast as it can). Wall time never reaches the log."""
    observer_failures: list[str] = field(default_factory=list, init=False)
    """One line per observer that failed and was dropped (the recording went on)."""
    ran: bool = field(default=False, init=False)
    """:meth:`run` was called (it closes the observers, however it ends)."""
    final_map: OccupancyGrid | None = field(default=None, init=False)
    """The map as it was at the end of :meth:`run` (for benchmarks and tests)."""

    def __post_init__(self) -> None:
        if self.seed < 0:
            raise ConfigError(f"--seed {self.seed}: must be a non-negative integer")
        if not self.duration > 0 or not math.isfinite(self.duration):
            raise ConfigError(f"--duration {self.duration}: must be a positive number of seconds")
        if self.until_coverage is not None and not 0.0 < self.until_coverage <= 1.0:
            raise ConfigError(f"--until-coverage {self.until_coverage}: must lie in (0, 1]")
        if self.realtime is not None and not (math.isfinite(self.realtime) and self.realtime > 0):
            raise ConfigError(f"--realtime {self.realtime}: must be a positive factor, e.g. 1")
        ratio = self.cfg.sensor.period_s / self.cfg.sim.dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(
                f"sensor.period_s = {self.cfg.sensor.period_s} must be a multiple of "
                f"sim.dt = {self.cfg.sim.dt}"
            )
        self.scan_every = round(ratio)
        self._tap = _Tap(self.observers, self.observer_failures)
        self._pace = _Pacer(self.cfg.sim.dt, self.realtime) if self.realtime is not None else None

    # -- the loop ----------------------------------------------------------------------------

    def run(self) -> SessionSummary:
        """Record until the duration, the coverage goal, no target, or a stop request."""
        self.ran = True
        # the observers and the pace as they are now (a caller may set them after building)
        tap = self._tap = _Tap(self.observers, self.observer_failures)
        self._pace = _Pacer(self.cfg.sim.dt, self.realtime) if self.realtime is not None else None
        try:
            summary = self._run(tap)
        except BaseException:
            tap.close(None)
            raise
        tap.close(summary)
        return summary

    def _run(self, tap: _Tap) -> SessionSummary:
        from youbot_logs.sim.world import World  # the simulator only when recording

        cfg = self.cfg
        noise_rng = rngmod.generator(self.seed, "sensor_noise")
        with (
            World(self.scene, cfg, noise_rng=noise_rng) as world,
            LogWriter.from_config(
                self.out_path, cfg.log, background=self.background_writer
            ) as log_writer,
        ):
            writer = tap.wrap(log_writer)
            self._write_header(writer)
            loop = self.begin(world, writer, noise_rng)
            self.steps(loop, writer)
            summary = self.end(loop, writer)
        return self.finished(summary)

    def begin(self, world: World, writer: _Sink, noise_rng: np.random.Generator) -> Loop:
        """The loop at step 0: the first GPS reading, the map, the behaviour (the ground truth
        and ``/tf_static`` written)."""
        cfg = self.cfg
        gps_rng = rngmod.generator(self.seed, "gps_noise")
        first = world.fix(gps_rng)
        spec = stack.grid_spec(cfg, first)
        grid = OccupancyGrid(cfg.mapping, spec)
        gt = ground_truth(self.scene, spec)
        writer.write("/ground_truth/map", 0, _grid_msg(0, spec, np.where(gt, 100, 0)))
        writer.write(
            "/tf_static",
            0,
            msg.TFMessage(
                (
                    msg.TransformStamped.planar(
                        0, "base_link", "laser", 0.0, 0.0, 0.0, LASER_HEIGHT_ABOVE_BASE
                    ),
                )
            ),
        )
        prof = world.profile
        bias = (0.0, 0.0, 0.0, 0.0)
        if not prof.odometry_exact:
            bias = noise.odometry_bias(prof, rngmod.generator(self.seed, "odometry_bias"))
        return Loop(
            cfg=cfg,
            world=world,
            grid=grid,
            behaviour=make_behaviour(cfg, self.seed),
            reachable=self._reachable(spec),
            gps_rng=gps_rng,
            noise_rng=noise_rng,
            tally=_Tally(path=str(self.out_path)),
            gps=first,
            odom=world.pose(),
            odom_rng=rngmod.generator(self.seed, "odometry"),
            odom_bias=bias,
        )

    def _reachable(self, spec: GridSpec) -> NDArray[np.bool_]:
        gt = ground_truth(self.scene, spec)
        start_cell = spec.gps_to_cell(np.array(spec.origin_pos[:2]))
        return reachable_free(gt, (int(start_cell[0]), int(start_cell[1])))

    @property
    def n_steps(self) -> int:
        """The last step of the session (sensed and logged, not acted on)."""
        return math.floor(self.duration / self.cfg.sim.dt + 1e-9)

    def steps(self, loop: Loop, writer: _Sink, until: int | None = None) -> bool:
        """Run control steps from ``loop.k`` until the session ends (True) or, with ``until``,
        up to the start of step ``until`` (False: ``loop.k == until``)."""
        n_steps = self.n_steps
        while until is None or loop.k < until:
            if self._step(loop, writer, loop.k, n_steps):
                return True
            loop.k += 1
        return False

    def _step(self, loop: Loop, writer: _Sink, k: int, n_steps: int) -> bool:
        """Control step ``k``; True when the session ends with it."""
        cfg = loop.cfg
        world, grid, behaviour, summary = loop.world, loop.grid, loop.behaviour, loop.tally
        t_ns = k * round(cfg.sim.dt * 1e9)
        map_every = max(1, round(cfg.log.map_period_s / cfg.sim.dt))
        gps = loop.gps
        if self._pace is not None:
            self._pace(k)
        fresh = k == 0
        if k > 0:
            if self._checkpoint_due(loop, k, map_every):
                self._write_checkpoint(loop, writer, k, t_ns)
            if k % loop.fix_every == 0:
                gps = loop.gps = world.fix(loop.gps_rng)
                fresh = True
        loop.planned = False
        gx, gy, gyaw = float(gps[0]), float(gps[1]), float(gps[2])
        truth = world.pose()
        prof, loc = loop.profile, loop.loc
        odom = truth if prof.odometry_exact else loop.odom
        kind = loc.kind
        if kind == "truth":  # the oracle: an exact fix at every step, the simulator's pose
            exact = (truth[0], truth[1], canonical_yaw(truth[2]))
            loc.step((odom[0], odom[1], canonical_yaw(odom[2])), exact)
        elif kind != "gps" or not prof.ideal:
            fix_in = (gx, gy, canonical_yaw(gyaw)) if fresh else None
            loc.step((odom[0], odom[1], canonical_yaw(odom[2])), fix_in)
        scanned = k % self.scan_every == 0
        if scanned:
            before = dict(loop.noise_rng.bit_generator.state) if world.noisy_scans else None
            scan = world.scan()
            ranges32 = scan.ranges.astype(np.float32)
            ranges64 = ranges32.astype(np.float64)
            if loc.uses_scans:
                loc.correct(ranges64, loop.cos_a, loop.sin_a)
        if kind == "gps":
            ex, ey, eyaw = gx, gy, gyaw
        elif kind == "truth":  # logged as /ground_truth/pose is: a replay reads it from there
            ex, ey, eyaw = float(truth[0]), float(truth[1]), float(truth[2])
        else:
            ex, ey, eyaw = loc.pose
        pose = (ex, ey, canonical_yaw(eyaw))
        writer.write_deferred("/pose", t_ns, _pose_msg, t_ns, ex, ey, eyaw)
        writer.write_deferred("/tf", t_ns, _tf_msg, t_ns, ex, ey, eyaw)
        if kind not in HOLDS_FIX:
            cov6 = msg.planar_covariance(loc.covariance)
            writer.write_deferred(
                "/pose/covariance",
                t_ns,
                planar.pose_cov_stamped_planar,
                t_ns,
                "world",
                ex,
                ey,
                eyaw,
                cov6,
            )
        writer.write_deferred(
            "/ground_truth/pose", t_ns, cdr.pose_stamped_planar, t_ns, "world", *truth
        )
        if not prof.odometry_exact:  # else the odometry is the truth (ideal_inputs)
            writer.write_deferred("/odom", t_ns, planar.odom_msg, t_ns, odom)
        if fresh and not loop.exact_fix:
            writer.write_deferred("/gps", t_ns, planar.fix_msg, t_ns, gx, gy, gyaw, loc.fix_cov6)
        if loop.prev_xy is not None:
            summary.distance += pmath.hypot(pose[0] - loop.prev_xy[0], pose[1] - loop.prev_xy[1])
        loop.prev_xy = (pose[0], pose[1])
        if scanned:
            loop.sources.append((truth, pose, before))
            writer.write_deferred("/scan", t_ns, _scan_msg, t_ns, loop.scan_geo, ranges32)
            stack.insert(grid, pose, ranges64, loop.angles, cfg.sensor.range_m)
            if kind == "scan_match":
                loc.add_scan(pose, ranges64, loop.cos_a, loop.sin_a)
            summary.scans += 1
            loop.recent.append(scan_hits_to_gps(scan.ranges, loop.angles, pose))
            loop.obstacles = np.concatenate(loop.recent)  # changes with a scan only
        if k == n_steps:
            return True  # the last instant is sensed and logged, not acted on
        if k % map_every == 0:
            self._write_map(loop, writer, t_ns, grid)
            summary.coverage = metrics.coverage(grid.classes(), loop.reachable)
            if self.until_coverage is not None and summary.coverage >= self.until_coverage:
                summary.reason = "coverage"
                return True
        # the held fix lags the base between fixes: the safety layers check from it moved on
        ahead = None
        if kind == "gps" and not prof.ideal:
            ahead = loc.ahead((odom[0], odom[1], canonical_yaw(odom[2])))
        out = behaviour.step(grid, pose, scanned, loop.obstacles, guard_pose=ahead)
        self._write_decisions(loop, writer, t_ns, grid, out.events, out.goal, out.plans)
        if out.done is not None:
            summary.reason = out.done
            return True
        fwd, lat, yaw_rate = out.command
        writer.write_deferred("/cmd_vel", t_ns, _cmd_msg, t_ns, fwd, lat, yaw_rate)
        res = world.drive(fwd, lat, yaw_rate)
        if not prof.odometry_exact:
            assert loop.odom_rng is not None
            inc = body_increment(truth, world.pose())
            reading = noise.odometry_step(inc, loop.odom_bias, prof, loop.odom_rng)
            loop.odom = noise.compose(loop.odom, reading)
        if res.collided:
            summary.collisions += 1
            col = behaviour.on_collision(grid, pose)
            col.events.insert(
                0, ("collision", {"pose": list(pose), "command": [fwd, lat, yaw_rate]})
            )
            self._write_decisions(loop, writer, t_ns, grid, col.events, col.goal, col.plans)
            if col.done is not None:
                summary.reason = col.done
                return True
        tap = self._tap
        if k % map_every == 0 and (self.progress is not None or tap.observers):
            now = self._progress(k, cfg, summary, behaviour, writer)
            if self.progress is not None:
                self.progress(now)
            tap.progress(now)
        if self.stop_requested():
            summary.reason = "interrupted"
            return True
        return False

    def end(self, loop: Loop, writer: _Sink) -> _Tally:
        """The final map and the ``session_end`` event, after the last step."""
        cfg = loop.cfg
        summary, grid, behaviour = loop.tally, loop.grid, loop.behaviour
        t_ns = loop.k * round(cfg.sim.dt * 1e9)
        summary.steps = loop.k
        summary.sim_time = loop.k * cfg.sim.dt
        summary.coverage = metrics.coverage(grid.classes(), loop.reachable)
        summary.plans_ok = behaviour.plans_ok
        summary.plans_failed = behaviour.plans_failed
        summary.targets = behaviour.target_counter
        self.final_map = grid
        self._write_map(loop, writer, t_ns, grid)
        end = asdict(summary)
        for key in ("path", "file_size", "messages"):
            end.pop(key)
        writer.write("/events", t_ns, msg.Log.event(t_ns, "session_end", end))
        summary.messages = writer.messages_written
        self._tap.progress(self._progress(loop.k, cfg, summary, behaviour, writer))
        return summary

    def finished(self, summary: _Tally) -> SessionSummary:
        """The summary of a closed log."""
        summary.path = str(self.out_path)
        summary.file_size = self.out_path.stat().st_size
        return summary.summary()

    # -- checkpoints -------------------------------------------------------------------------

    def _checkpoint_due(self, loop: Loop, k: int, map_every: int) -> bool:
        """A checkpoint at the start of step ``k``: the step before logged its map (which the
        checkpoint names) and was a periodic one or planned."""
        log = loop.cfg.log
        if loop.last_map_ns != (k - 1) * round(loop.cfg.sim.dt * 1e9):
            return False
        if loop.planned and log.checkpoint_plans:
            return True
        if log.checkpoint_period_s <= 0:
            return False
        every = max(1, round(log.checkpoint_period_s / loop.cfg.sim.dt))
        every = -(-every // map_every) * map_every
        return (k - 1) % every == 0

    def _write_checkpoint(self, loop: Loop, writer: _Sink, k: int, t_ns: int) -> None:
        state, data = checkpoint.encode(capture(loop, k, t_ns), loop.cfg)
        writer.write_deferred(CHECKPOINT_TOPIC, t_ns, _checkpoint_msg, t_ns, k, state, data)

    # -- writing -----------------------------------------------------------------------------

    def _write_header(
        self, writer: LogWriter, extra: dict[str, str] | None = None, latched: bool = True
    ) -> None:
        """Metadata and attachments: everything a replay needs, nothing wall-clock (``extra``:
        more metadata; ``latched``: also the configuration and scene topics)."""
        from youbot_logs.sim import pybullet_version

        cfg = self.cfg
        writer.add_metadata(
            "youbot_logs",
            {
                "format_version": FORMAT_VERSION,
                "package_version": youbot_logs.__version__,
                "pybullet_version": pybullet_version(),
                "numpy_version": np.__version__,
                "python_version": platform.python_version(),
                "scene": self.scene_spec,
                "scene_name": self.scene.name,
                "strategy": cfg.explore.strategy,
                "seed": str(self.seed),
                "duration": repr(self.duration),
                "until_coverage": "" if self.until_coverage is None else repr(self.until_coverage),
                **({"preset": self.preset} if self.preset else {}),
                **(extra or {}),
            },
        )
        writer.add_metadata("config", {k: str(v) for k, v in cfg.flat().items()})
        writer.add_attachment("config.toml", "application/toml", cfg.to_toml().encode("utf-8"))
        writer.add_attachment("scene.json", "application/json", self.scene.to_json().encode())
        # the same on latched topics: rosbag2 tools keep messages, not metadata or attachments
        if latched:
            writer.write(CONFIG_TOPIC, 0, msg.String(cfg.to_toml()))
            writer.write(SCENE_TOPIC, 0, msg.String(self.scene.to_json()))

    def _progress(
        self,
        k: int,
        cfg: Config,
        summary: _Tally,
        behaviour: SeedBehaviour | FrontierBehaviour,
        writer: _Sink,
    ) -> Progress:
        return Progress(
            sim_time=k * cfg.sim.dt,
            duration=self.duration,
            coverage=summary.coverage,
            messages=writer.messages_written,
            collisions=summary.collisions,
            plans_ok=behaviour.plans_ok,
            plans_failed=behaviour.plans_failed,
            distance=summary.distance,
        )

    def _write_map(self, loop: Loop, writer: _Sink, t_ns: int, grid: OccupancyGrid) -> None:
        """``/map`` and ``/map/state``, at most once per instant (periodic and plan maps of one
        step are the same map)."""
        if loop.last_map_ns == t_ns:
            return
        loop.last_map_ns = t_ns
        # built (and encoded) where the log is written, from a copy of the map as it is now
        logodds = grid.logodds.copy()
        writer.write_deferred("/map", t_ns, _ros_map_msg, t_ns, grid.cfg, grid.spec, logodds)
        writer.write_deferred(
            "/map/state", t_ns, _map_state_msg, t_ns, grid.spec, grid.scans_inserted, logodds
        )

    def _write_decisions(
        self,
        loop: Loop,
        writer: _Sink,
        t_ns: int,
        grid: OccupancyGrid,
        events: list[tuple[str, dict[str, Any]]],
        goal: tuple[float, float] | None,
        plans: list[PlanOutcome],
    ) -> None:
        if goal is not None:
            gx, gy = float(goal[0]), float(goal[1])
            make = cdr.pose_stamped_planar
            writer.write_deferred("/goal", t_ns, make, t_ns, "world", gx, gy, 0.0)
        if plans:
            loop.planned = True
            self._write_map(loop, writer, t_ns, grid)
        plan_iter = iter(plans)
        for kind, details in events:
            if kind in ("plan_ok", "plan_failed"):
                outcome = next(plan_iter)
                details = dict(details)
                details["waypoints"] = outcome.result.waypoints.tolist()
                self._write_plan(writer, t_ns, grid, outcome)
            level = (
                msg.Log.WARN
                if kind in ("collision", "plan_failed", "no_target")
                else (msg.Log.INFO)
            )
            writer.write("/events", t_ns, msg.Log.event(t_ns, kind, details, level))

    def _write_plan(
        self, writer: _Sink, t_ns: int, grid: OccupancyGrid, outcome: PlanOutcome
    ) -> None:
        res = outcome.result
        logodds = grid.logodds.copy()
        radius = self.cfg.robot.radius
        writer.write_deferred(
            "/map/inflated", t_ns, _inflated_msg, t_ns, grid.cfg, grid.spec, logodds, radius
        )
        writer.write_deferred("/plan", t_ns, msg.Path.from_xy, t_ns, "world", res.waypoints)
        writer.write_deferred("/prm", t_ns, msg.prm_markers, t_ns, res.nodes, res.edges)


_Writer = LogWriter
"""What the session writes through: the log writer, or :class:`_Tap`'s stand-in for it."""


class _Tee:
    """The log writer's stand-in while observers watch: every message goes to the writer, then
    to each observer (which only reads, :mod:`.observe`)."""

    def __init__(self, writer: LogWriter, tap: _Tap) -> None:
        self._writer = writer
        self._tap = tap

    @property
    def messages_written(self) -> int:
        return self._writer.messages_written

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.add_metadata(name, data)

    def add_attachment(self, name: str, media_type: str, data: bytes) -> None:
        self._writer.add_attachment(name, media_type, data)

    def write(self, topic: str, log_time_ns: int, record: msg.Record) -> None:
        self._writer.write(topic, log_time_ns, record)
        self._tap.message(topic, log_time_ns, None, (record,))

    def write_deferred(self, topic: str, log_time_ns: int, make: Maker, *args: Any) -> None:
        self._writer.write_deferred(topic, log_time_ns, make, *args)
        self._tap.message(topic, log_time_ns, make, args)


class _Tap:
    """The session's observers; one that raises is dropped and named in ``failures``."""

    def __init__(self, observers: Sequence[SessionObserver], failures: list[str]) -> None:
        self.observers = list(observers)
        self.failures = failures

    def wrap(self, writer: LogWriter) -> LogWriter:
        """``writer`` itself without observers (nothing in the way), else a :class:`_Tee`."""
        return cast(LogWriter, _Tee(writer, self)) if self.observers else writer

    def _call(self, what: str, *args: Any) -> None:
        for obs in list(self.observers):
            try:
                getattr(obs, what)(*args)
            except Exception as exc:  # an observer never stops the recording
                self.observers.remove(obs)
                name = getattr(obs, "name", type(obs).__name__)
                self.failures.append(f"{name} stopped ({type(exc).__name__}: {exc})")

    def message(self, topic: str, t_ns: int, make: Maker | None, args: tuple[Any, ...]) -> None:
        self._call("message", topic, t_ns, make, args)

    def progress(self, p: Progress) -> None:
        self._call("progress", p)

    def close(self, summary: SessionSummary | None) -> None:
        self._call("close", summary)


class _Pacer:
    """``--realtime``: step ``k`` waits until ``k * dt / factor`` wall seconds after step 0."""

    def __init__(self, dt: float, factor: float) -> None:
        self.period = dt / factor
        self.start: float | None = None

    def __call__(self, k: int) -> None:
        now = time.monotonic()
        if self.start is None:
            self.start = now
            return
        delay = self.start + k * self.period - now
        if delay > 0:
            time.sleep(delay)


def make_behaviour(cfg: Config, seed: int) -> SeedBehaviour | FrontierBehaviour:
    """The explore behaviour of ``cfg.explore.strategy``: the seed's, or the frontier stack."""
    if cfg.explore.strategy == "frontier":
        from youbot_logs.recorder.frontier import FrontierBehaviour  # only for that strategy

        return FrontierBehaviour(cfg, seed)
    return SeedBehaviour(cfg, seed)


def restore(
    session: Session,
    world: World,
    tree: dict[str, Any],
    data: bytes,
    map_state: msg.MapState,
    map_ns: int,
) -> Loop:
    """The loop a checkpoint describes (``tree``: its checked JSON, :func:`checkpoint.peek`;
    ``map_state`` the ``/map/state`` it names, logged at ``map_ns``), under ``session.cfg``
    (the configuration it was recorded with); ``world`` is built from the session's scene and
    is put back where the checkpoint says. CheckpointError when anything does not fit."""
    from youbot_logs.recorder.frontier import FrontierBehaviour

    cfg = session.cfg
    bad = checkpoint.CheckpointError
    try:
        head = {k: v for k, v in tree.items() if k != "behaviour"}
        values = checkpoint.decode(head, data, cfg, None)
        m = values["map"]
        ox, oy, size, cpm = m["spec"]
        spec = GridSpec((float(ox), float(oy)), float(size), int(cpm))
        if spec != stack.grid_spec(cfg, (float(ox), float(oy))):
            raise bad("its map geometry is not the configuration's")
        levels = np.ascontiguousarray(map_state.logodds, dtype=np.int16)
        if (
            int(m["t_ns"]) != map_ns
            or int(m["scans"]) != map_state.scans_inserted
            or zlib.crc32(levels.tobytes()) != int(m["crc32"])
            or (map_state.origin_x, map_state.origin_y) != spec.origin_pos
        ):
            raise bad(f"the /map/state it names (at {map_ns / 1e9:.3f} s) does not match it")
        grid = OccupancyGrid.from_state(cfg.mapping, spec, levels, map_state.scans_inserted)
        y0, y1, x0, x1 = (int(v) for v in m["last_box"])
        grid.last_box = (y0, y1, x0, x1)
        body = {"behaviour": tree.get("behaviour")}
        behaviour = checkpoint.decode(body, data, cfg, grid)["behaviour"]
        want = FrontierBehaviour if cfg.explore.strategy == "frontier" else SeedBehaviour
        if type(behaviour) is not want:
            raise bad(f"its behaviour is not a {want.__name__}")
        w = values["world"]
        world.restore(w["pose"], w["twist"], int(w["steps"]))
        noise_rng = world.noise_rng if world.noise_rng is not None else np.random.default_rng(0)
        gps_rng = np.random.default_rng(0)
        for g, st in ((noise_rng, values["rng"]["noise"]), (gps_rng, values["rng"]["gps"])):
            if not isinstance(st, dict) or st.get("bit_generator") != "PCG64":
                raise bad("a generator state is not a PCG64 one")
            g.bit_generator.state = st
        lp = values["loop"]
        tally = _Tally(path=str(session.out_path), **lp["tally"])
        k = int(values["step"])
        loop = Loop(
            cfg=cfg,
            world=world,
            grid=grid,
            behaviour=behaviour,
            reachable=session._reachable(spec),
            gps_rng=gps_rng,
            noise_rng=noise_rng,
            tally=tally,
            k=k,
            prev_xy=None if lp["prev_xy"] is None else tuple(lp["prev_xy"]),
            last_map_ns=int(lp["last_map_ns"]),
            planned=bool(lp["planned"]),
        )
        if "loc" in values:
            st = values["loc"]
            fx = st["fix"]
            loop.gps = (float(fx[0]), float(fx[1]), float(fx[2]))
            o = st["odom"]
            loop.odom = (float(o[0]), float(o[1]), float(o[2]))
            b = st["odom_bias"]
            loop.odom_bias = (float(b[0]), float(b[1]), float(b[2]), float(b[3]))
            if st["odom_rng"] is not None:
                gen_o = np.random.default_rng(0)
                gen_o.bit_generator.state = st["odom_rng"]
                loop.odom_rng = gen_o
            loop.loc.load(LocalizerState(**st["localizer"]))
        elif loop.tracks_state:
            raise bad("it holds no localization state, which its configuration needs")
        for wpose, spose, before in values["recent"]:
            gen: np.random.Generator | None = None
            if before is not None:
                gen = np.random.default_rng(0)
                gen.bit_generator.state = before
            scan = world.scan(gen, pose=(float(wpose[0]), float(wpose[1]), float(wpose[2])))
            loop.sources.append((tuple(wpose), tuple(spose), before))
            loop.recent.append(scan_hits_to_gps(scan.ranges, loop.angles, spose))
        if loop.recent:
            loop.obstacles = np.concatenate(loop.recent)
        return loop
    except checkpoint.CheckpointError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise bad(
            f"the checkpoint does not hold a loop state ({type(exc).__name__}: {exc})"
        ) from None


FIXED_KEYS = (
    "sim.",
    "sensor.",
    "mapping.",
    "world.",
    "localization.",
    "robot.length",
    "robot.width",
    "explore.strategy",
)
"""Keys a branch cannot change at its branch point: the state's shape depends on them (the
simulator, the sensor but its noise, the base's size, the strategy), or a replay of the branch
could not re-make its map with one mapping configuration (``mapping.*``)."""
_FREE_KEYS = ("sensor.noise",)


def reconfigure(loop: Loop, cfg: Config, seed: int) -> None:
    """From now on the loop runs with ``cfg``: the map's update levels, the world's limits, the
    behaviour's settings. What ``cfg`` changes in a fresh behaviour it changes in this one (its
    state kept); the current path keeps its follower until the next plan, which uses ``cfg``."""
    old = loop.cfg
    if cfg == old:
        return
    for key, _a, _b in old.diff(cfg):
        if key.startswith(FIXED_KEYS) and key not in _FREE_KEYS:
            raise ConfigError(f"{key} cannot change at a branch point (the state depends on it)")
    loop.cfg = cfg
    loop.world.cfg = cfg
    g = loop.grid
    grid = OccupancyGrid.from_state(cfg.mapping, g.spec, g.logodds, g.scans_inserted)
    grid.last_box = g.last_box
    loop.grid = grid
    b = loop.behaviour
    fresh_old, fresh_new = make_behaviour(old, seed), make_behaviour(cfg, seed)
    for name, value in vars(fresh_new).items():
        if name != "cfg" and not _same(getattr(fresh_old, name, None), value):
            setattr(b, name, value)
    _swap_sections(b, old, cfg, set())
    if b.nav is not None:
        b.nav = stack.NavigationGrid(grid, cfg)


def _same(a: Any, b: Any) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return bool(a.shape == b.shape and np.array_equal(a, b))
    try:
        return bool(a == b)
    except Exception:
        return False


def _swap_sections(obj: Any, old: Config, new: Config, seen: set[int]) -> None:
    """Point every attribute of ``obj`` (and of the objects it holds) that is a section of
    ``old`` at ``new``'s."""
    if id(obj) in seen or not hasattr(obj, "__dict__"):
        return
    seen.add(id(obj))
    sections = {id(getattr(old, f.name)): getattr(new, f.name) for f in fields(old)}
    sections[id(old)] = new
    for name, value in list(vars(obj).items()):
        if id(value) in sections:
            setattr(obj, name, sections[id(value)])
        elif type(value).__name__ in checkpoint.CLASSES:
            _swap_sections(value, old, new, seen)


def _checkpoint_msg(t_ns: int, k: int, state: str, data: bytes) -> msg.SessionCheckpoint:
    """``/youbot_logs/checkpoint``: the loop's state at the start of step ``k``."""
    return checkpoint.message(t_ns, k, state, data)


def _pose_msg(t_ns: int, x: float, y: float, yaw: float) -> bytes:
    """``/pose``: the GPS reading (encoded where the log is written)."""
    return cdr.pose_stamped_planar(t_ns, "world", x, y, yaw)


def _tf_msg(t_ns: int, x: float, y: float, yaw: float) -> bytes:
    """``/tf``: world -> base_link at the GPS reading."""
    return cdr.tf_planar(t_ns, "world", "base_link", x, y, yaw)


def _cmd_msg(t_ns: int, forward: float, lateral: float, yaw_rate: float) -> bytes:
    """``/cmd_vel``: the body twist sent."""
    return cdr.twist_stamped_planar(t_ns, "base_link", forward, lateral, yaw_rate)


def _scan_msg(
    t_ns: int, geometry: tuple[float, float, float, float, float], ranges32: NDArray[np.float32]
) -> bytes:
    """``/scan``: ``geometry`` is ``(angle_min, angle_max, angle_increment, scan_time,
    range_max)``."""
    amin, amax, ainc, period, range_max = geometry
    return cdr.laser_scan(t_ns, "laser", (amin, amax, ainc, 0.0, period, 0.0, range_max), ranges32)


def _ros_map_msg(
    t_ns: int, cfg: MappingConfig, spec: GridSpec, logodds: NDArray[np.int16]
) -> msg.OccupancyGrid:
    """``/map``: the ROS values of the map state ``logodds``."""
    grid = OccupancyGrid.from_state(cfg, spec, logodds, 0)
    return _grid_msg(t_ns, spec, grid.to_ros())


def _map_state_msg(
    t_ns: int, spec: GridSpec, scans: int, logodds: NDArray[np.int16]
) -> msg.MapState:
    """``/map/state``: the map's integer log-odds after ``scans`` scans."""
    return msg.MapState(
        header=msg.Header.at(t_ns, "world"),
        scans_inserted=scans,
        origin_x=spec.origin_pos[0],
        origin_y=spec.origin_pos[1],
        size_m=spec.size_m,
        cells_per_m=spec.cells_per_m,
        logodds_scale=_scale(),
        width=spec.cells,
        height=spec.cells,
        logodds=logodds,
    )


def _inflated_msg(
    t_ns: int, cfg: MappingConfig, spec: GridSpec, logodds: NDArray[np.int16], radius: float
) -> msg.OccupancyGrid:
    """``/map/inflated``: the map state ``logodds`` inflated by ``radius`` (what plans see)."""
    grid = OccupancyGrid.from_state(cfg, spec, logodds, 0)
    return _grid_msg(t_ns, spec, _ros_values(grid.inflated(radius)))


def _scale() -> float:
    from youbot_logs.mapping import LOGODDS_SCALE

    return float(LOGODDS_SCALE)


def _grid_msg(t_ns: int, spec: GridSpec, values: NDArray[Any]) -> msg.OccupancyGrid:
    return msg.OccupancyGrid(
        header=msg.Header.at(t_ns, "world"),
        info=msg.MapMetaData(
            map_load_time=msg.Time.from_ns(t_ns),
            resolution=spec.resolution,
            width=spec.cells,
            height=spec.cells,
            origin=msg.Pose.planar(spec.corner[0], spec.corner[1], 0.0),
        ),
        data=np.asarray(values, dtype=np.int8).reshape(-1),
    )


def _ros_values(prob: NDArray[np.float64]) -> NDArray[np.int8]:
    """Probabilities as ROS occupancy values (0..100, -1 exactly unknown)."""
    out = np.rint(prob * 100.0).astype(np.int8)
    out[prob == 0.5] = -1
    return out


__all__ = [
    "Loop",
    "NullSink",
    "Progress",
    "Session",
    "SessionSummary",
    "capture",
    "make_behaviour",
    "reconfigure",
    "restore",
]
