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
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

import youbot_logs
from youbot_logs import metrics, pmath, stack
from youbot_logs import rng as rngmod
from youbot_logs.config import Config, MappingConfig
from youbot_logs.errors import ConfigError
from youbot_logs.frames import GridSpec, canonical_yaw, scan_hits_to_gps
from youbot_logs.log import cdr
from youbot_logs.log import messages as msg
from youbot_logs.log.topics import CONFIG_TOPIC, SCENE_TOPIC
from youbot_logs.log.writer import LogWriter
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.recorder.behaviour import PlanOutcome, SeedBehaviour
from youbot_logs.sim.groundtruth import ground_truth, reachable_free
from youbot_logs.sim.scenes import Scene

if TYPE_CHECKING:
    from youbot_logs.recorder.frontier import FrontierBehaviour

FORMAT_VERSION = "1"
SAFETY_SCANS = 20
"""Scans whose hits the safety layer remembers (2 s at 10 Hz: covers the rear blind spot
while the base turns)."""
LASER_HEIGHT_ABOVE_BASE = 0.174 - 0.096
"""The scan plane (0.174 m above the floor) relative to the base centre (0.096 m)."""


@dataclass(frozen=True)
class SessionSummary:
    """What a recording did; printed at the end and logged with the ``session_end`` event."""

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

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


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


@dataclass(frozen=True)
class Progress:
    """A snapshot handed to the progress callback."""

    sim_time: float
    duration: float
    coverage: float
    messages: int
    collisions: int
    plans_ok: int
    plans_failed: int


@dataclass
class _Clock:
    dt_ns: int
    step: int = 0

    @property
    def ns(self) -> int:
        return self.step * self.dt_ns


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
    final_map: OccupancyGrid | None = field(default=None, init=False)
    """The map as it was at the end of :meth:`run` (for benchmarks and tests)."""

    def __post_init__(self) -> None:
        if self.seed < 0:
            raise ConfigError(f"--seed {self.seed}: must be a non-negative integer")
        if not self.duration > 0 or not math.isfinite(self.duration):
            raise ConfigError(f"--duration {self.duration}: must be a positive number of seconds")
        if self.until_coverage is not None and not 0.0 < self.until_coverage <= 1.0:
            raise ConfigError(f"--until-coverage {self.until_coverage}: must lie in (0, 1]")
        ratio = self.cfg.sensor.period_s / self.cfg.sim.dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(
                f"sensor.period_s = {self.cfg.sensor.period_s} must be a multiple of "
                f"sim.dt = {self.cfg.sim.dt}"
            )
        self.scan_every = round(ratio)
        self._last_map_ns = -1

    # -- the loop ----------------------------------------------------------------------------

    def run(self) -> SessionSummary:
        """Record until the duration, the coverage goal, no target, or a stop request."""
        from youbot_logs.sim.world import World  # the simulator only when recording

        cfg = self.cfg
        self._last_map_ns = -1
        summary = _Tally(path=str(self.out_path))
        clock = _Clock(dt_ns=round(cfg.sim.dt * 1e9))
        n_steps = math.floor(self.duration / cfg.sim.dt + 1e-9)
        map_every = max(1, round(cfg.log.map_period_s / cfg.sim.dt))
        noise_rng = rngmod.generator(self.seed, "sensor_noise")
        gps_rng = rngmod.generator(self.seed, "gps_noise")
        amin, amax, ainc = stack.scan_geometry(cfg)
        angles = stack.scan_angles(amin, ainc, cfg.sensor.rays)
        scan_geo = (amin, amax, ainc, cfg.sensor.period_s, cfg.sensor.range_m)

        with (
            World(self.scene, cfg, noise_rng=noise_rng) as world,
            LogWriter.from_config(
                self.out_path, cfg.log, background=self.background_writer
            ) as writer,
        ):
            self._write_header(writer)
            first = world.gps(gps_rng)
            spec = stack.grid_spec(cfg, first)
            grid = OccupancyGrid(cfg.mapping, spec)
            gt = ground_truth(self.scene, spec)
            start_cell = spec.gps_to_cell(np.array(first[:2]))
            reachable = reachable_free(gt, (int(start_cell[0]), int(start_cell[1])))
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
            behaviour = make_behaviour(cfg, self.seed)
            recent: deque[NDArray[np.float64]] = deque(maxlen=SAFETY_SCANS)
            obstacles = np.zeros((0, 2), dtype=np.float64)
            prev_xy: tuple[float, float] | None = None
            gps = first
            for k in range(n_steps + 1):
                clock.step = k
                t_ns = clock.ns
                if k > 0:
                    gps = world.gps(gps_rng)
                pose = (float(gps[0]), float(gps[1]), canonical_yaw(float(gps[2])))
                gx, gy, gyaw = float(gps[0]), float(gps[1]), float(gps[2])
                writer.write_deferred("/pose", t_ns, _pose_msg, t_ns, gx, gy, gyaw)
                writer.write_deferred("/tf", t_ns, _tf_msg, t_ns, gx, gy, gyaw)
                if prev_xy is not None:
                    summary.distance += pmath.hypot(pose[0] - prev_xy[0], pose[1] - prev_xy[1])
                prev_xy = (pose[0], pose[1])
                scanned = k % self.scan_every == 0
                if scanned:
                    scan = world.scan()
                    ranges32 = scan.ranges.astype(np.float32)
                    writer.write_deferred("/scan", t_ns, _scan_msg, t_ns, scan_geo, ranges32)
                    stack.insert(
                        grid, pose, ranges32.astype(np.float64), angles, cfg.sensor.range_m
                    )
                    summary.scans += 1
                    recent.append(scan_hits_to_gps(scan.ranges, angles, pose))
                    obstacles = np.concatenate(recent)  # changes with a scan only
                if k == n_steps:
                    break  # the last instant is sensed and logged, not acted on
                if k % map_every == 0:
                    self._write_map(writer, t_ns, grid)
                    summary.coverage = metrics.coverage(grid.classes(), reachable)
                    if self.until_coverage is not None and summary.coverage >= self.until_coverage:
                        summary.reason = "coverage"
                        break
                out = behaviour.step(grid, pose, scanned, obstacles)
                self._write_decisions(writer, t_ns, grid, out.events, out.goal, out.plans)
                if out.done is not None:
                    summary.reason = out.done
                    break
                fwd, lat, yaw_rate = out.command
                writer.write_deferred("/cmd_vel", t_ns, _cmd_msg, t_ns, fwd, lat, yaw_rate)
                res = world.drive(fwd, lat, yaw_rate)
                if res.collided:
                    summary.collisions += 1
                    col = behaviour.on_collision(grid, pose)
                    col.events.insert(
                        0, ("collision", {"pose": list(pose), "command": [fwd, lat, yaw_rate]})
                    )
                    self._write_decisions(writer, t_ns, grid, col.events, col.goal, col.plans)
                    if col.done is not None:
                        summary.reason = col.done
                        break
                if self.progress is not None and k % map_every == 0:
                    self.progress(self._progress(k, cfg, summary, behaviour, writer))
                if self.stop_requested():
                    summary.reason = "interrupted"
                    break
            summary.steps = clock.step
            summary.sim_time = clock.step * cfg.sim.dt
            summary.coverage = metrics.coverage(grid.classes(), reachable)
            summary.plans_ok = behaviour.plans_ok
            summary.plans_failed = behaviour.plans_failed
            summary.targets = behaviour.target_counter
            self.final_map = grid
            self._write_map(writer, clock.ns, grid)
            end = asdict(summary)
            for key in ("path", "file_size", "messages"):
                end.pop(key)
            writer.write("/events", clock.ns, msg.Log.event(clock.ns, "session_end", end))
            summary.messages = writer.messages_written
        summary.file_size = self.out_path.stat().st_size
        return summary.summary()

    # -- writing -----------------------------------------------------------------------------

    def _write_header(self, writer: LogWriter) -> None:
        """Metadata and attachments: everything a replay needs, nothing wall-clock."""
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
            },
        )
        writer.add_metadata("config", {k: str(v) for k, v in cfg.flat().items()})
        writer.add_attachment("config.toml", "application/toml", cfg.to_toml().encode("utf-8"))
        writer.add_attachment("scene.json", "application/json", self.scene.to_json().encode())
        # the same on latched topics: rosbag2 tools keep messages, not metadata or attachments
        writer.write(CONFIG_TOPIC, 0, msg.String(cfg.to_toml()))
        writer.write(SCENE_TOPIC, 0, msg.String(self.scene.to_json()))

    def _progress(
        self,
        k: int,
        cfg: Config,
        summary: _Tally,
        behaviour: SeedBehaviour | FrontierBehaviour,
        writer: LogWriter,
    ) -> Progress:
        return Progress(
            sim_time=k * cfg.sim.dt,
            duration=self.duration,
            coverage=summary.coverage,
            messages=writer.messages_written,
            collisions=summary.collisions,
            plans_ok=behaviour.plans_ok,
            plans_failed=behaviour.plans_failed,
        )

    def _write_map(self, writer: LogWriter, t_ns: int, grid: OccupancyGrid) -> None:
        """``/map`` and ``/map/state``, at most once per instant (periodic and plan maps of one
        step are the same map)."""
        if self._last_map_ns == t_ns:
            return
        self._last_map_ns = t_ns
        # built (and encoded) where the log is written, from a copy of the map as it is now
        logodds = grid.logodds.copy()
        writer.write_deferred("/map", t_ns, _ros_map_msg, t_ns, grid.cfg, grid.spec, logodds)
        writer.write_deferred(
            "/map/state", t_ns, _map_state_msg, t_ns, grid.spec, grid.scans_inserted, logodds
        )

    def _write_decisions(
        self,
        writer: LogWriter,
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
            self._write_map(writer, t_ns, grid)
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
        self, writer: LogWriter, t_ns: int, grid: OccupancyGrid, outcome: PlanOutcome
    ) -> None:
        res = outcome.result
        logodds = grid.logodds.copy()
        radius = self.cfg.robot.radius
        writer.write_deferred(
            "/map/inflated", t_ns, _inflated_msg, t_ns, grid.cfg, grid.spec, logodds, radius
        )
        writer.write_deferred("/plan", t_ns, msg.Path.from_xy, t_ns, "world", res.waypoints)
        writer.write_deferred("/prm", t_ns, msg.prm_markers, t_ns, res.nodes, res.edges)


def make_behaviour(cfg: Config, seed: int) -> SeedBehaviour | FrontierBehaviour:
    """The explore behaviour of ``cfg.explore.strategy``: the seed's, or the frontier stack."""
    if cfg.explore.strategy == "frontier":
        from youbot_logs.recorder.frontier import FrontierBehaviour  # only for that strategy

        return FrontierBehaviour(cfg, seed)
    return SeedBehaviour(cfg, seed)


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


__all__ = ["Progress", "Session", "SessionSummary", "make_behaviour"]
