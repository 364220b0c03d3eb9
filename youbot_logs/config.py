"""Configuration: frozen dataclasses whose defaults are the seed's parameters.

A :class:`Config` is built from defaults, then TOML files, then ``key=value`` overrides (the form
``--set mapping.p_free=0.35`` uses). Unknown keys and ill-typed values raise
:class:`~youbot_logs.errors.ConfigError` with a "did you mean" suggestion. A config serializes to
TOML (for the log's attachment) and to a flat ``{"section.key": value}`` dict (for metadata and
diffs), and both round-trip exactly.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, get_type_hints

from youbot_logs.errors import ConfigError

Scalar = bool | int | float | str


@dataclass(frozen=True)
class MappingConfig:
    """Probabilistic occupancy grid (seed: 50 m x 50 m, 5 cells/m, insertRay [0.3 0.5])."""

    size_m: float = 50.0
    """Side of the square map in metres; the first GPS reading sits at its centre."""
    cells_per_m: int = 5
    """Grid resolution in cells per metre."""
    p_free: float = 0.3
    """Probability integrated into every cell a ray traverses (insertRay's first value)."""
    p_end: float = 0.5
    """Probability integrated into every ray endpoint (insertRay's second value)."""
    p_occ: float = 0.7
    """Probability integrated into endpoints whose ray hit something (updateOccupancy)."""
    p_min: float = 0.001
    """Lower saturation limit."""
    p_max: float = 0.999
    """Upper saturation limit."""
    update: str = "per_ray"
    """'per_ray': MATLAB insertRay semantics, repeats counted; 'per_cell': each cell at most
    once per scan, a hit wins over a free traversal."""
    scan_stride: int = 1
    """Use every n-th ray of a scan (the seed's endpoint downsampling)."""
    min_chord_m: float = 0.0
    """A ray frees only the cells it crosses over at least this length (0: the seed's, every
    cell it touches). A ray that clips the corner of a cell an obstacle's rim fills (a table,
    a box corner) says little about that cell, and many such rays would free it."""
    hit_offset_m: float = 0.0
    """Place a hit's endpoint this much further along its ray (0: the seed's; negative: nearer,
    down to the laser, and above ``-HIT_OFFSET_NEAREST_M``). A wall face lying exactly on a cell
    edge then marks the cell behind the face, not the free one in front of it (which rounding of
    the range would pick for about half of the rays)."""
    dropout_max_rays: int = 0
    """Runs of at most this many no-return rays between rays that returned are taken for lost
    returns (a dark or grazing surface) and change no cell, where a no-return ray otherwise
    frees the cells along the whole range, through the wall it missed (0: the seed's, every
    ray counts)."""
    max_laser_range_m: float = 0.0
    """Map the rays only up to this range (slam_toolbox's ``max_laser_range``, Cartographer's
    ``max_range``): a return beyond it frees the cells up to it and marks none, as a no-return
    ray does at the scanner's limit (0: the seed's, the scan's own ``range_max``). A range
    error that grows with the range (the URG-04LX: 3 % beyond 1 m) and a heading error both
    move far hits by most of a cell; nearer views of the same walls then make the map."""
    smooth_rays: int = 0
    """Smooth each hit's range along the scan before it is mapped: the range at which its ray
    meets the line fitted to ``2 n + 1`` neighbouring hits (the window centred on it, or one
    ending at it where that fits clearly better, so corners and wall ends stay sharp;
    :mod:`youbot_logs.mapping.smoothing`). A straight wall's hits then scatter a few times
    less than the scanner's range noise (3-4 times at n = 10), and fewer of them land in the
    free cell in front of the wall (0: the seed's, the ranges as measured)."""
    smooth_tol_m: float = 0.06
    """A smoothed hit keeps its measured range where the chosen window's RMS range residual
    exceeds this much times ``max(1, range in m)`` (``sqrt(2)`` times that for the window
    centred on the hit), or the correction twice that (the URG-04LX's noise: a constant below
    1 m, a share of the range beyond)."""

    def mapped_range(self, max_range: float) -> float:
        """The range limit the map takes for a scan whose own is ``max_range``:
        :attr:`max_laser_range_m` where it is positive and shorter, else ``max_range``."""
        limit = self.max_laser_range_m
        return limit if 0.0 < limit < max_range else max_range


@dataclass(frozen=True)
class RobotConfig:
    """The youBot base."""

    radius: float = 0.35
    """Inflation radius for navigation (half the base diagonal, rounded up)."""
    length: float = 0.57
    width: float = 0.36
    max_speed: float = 0.8
    """Drive limit on the planar speed, m/s (the real robot does about 0.8 m/s)."""
    max_yaw_rate: float = 1.0
    """Drive limit on the yaw rate, rad/s."""
    max_accel: float = 2.0
    """Drive limit on the planar acceleration, m/s^2."""
    max_yaw_accel: float = 4.0
    """Drive limit on the yaw acceleration, rad/s^2."""


@dataclass(frozen=True)
class SensorConfig:
    """The Hokuyo (two 120 deg URG-04LX in the original: 684 points over 240 deg)."""

    rays: int = 684
    fov_deg: float = 240.0
    range_m: float = 5.0
    height_m: float = 0.174
    period_s: float = 0.1
    """Time between scans (the URG-04LX scans at 10 Hz); a multiple of sim.dt."""
    noise: bool = False
    """Range noise with the URG-04LX figures (30 mm below 1 m, 3 % beyond)."""


@dataclass(frozen=True)
class GpsConfig:
    """The exact-pose 'GPS' of the TRS project."""

    noise_xy: float = 0.0
    """Standard deviation of the position noise, m."""
    noise_yaw: float = 0.0
    """Standard deviation of the yaw noise, rad."""


@dataclass(frozen=True)
class SimConfig:
    """The pybullet world."""

    dt: float = 0.05
    """Control period, s."""


@dataclass(frozen=True)
class ExploreConfig:
    """Choice of exploration targets."""

    strategy: str = "seed"
    """'seed': a random known-free cell 3-4 m ahead within +-30 deg; 'frontier': the best
    frontier by information gain, travel, corners and already visited places."""
    d_min: float = 3.0
    d_max: float = 4.0
    half_angle_deg: float = 30.0
    widen_deg: float = 10.0
    """Added to the half angle each time no candidate is found, up to 180 deg."""
    shrink_min: bool = True
    """Beyond the seed: when nothing lies between d_min and d_max even at 360 deg (a small
    room), halve d_min (down to 0.5 m) before giving up."""
    reachable_only: bool = True
    """Beyond the seed: 'seed' targets must lie in the navigation-free region 4-connected to
    the robot (where a plan could start), so no target the planner cannot reach on the current
    map is drawn again and again (false: the seed's known-free cells, reachable or not)."""
    frontier_min_m: float = 0.6
    """frontier: clusters shorter than this are dropped as noise."""
    frontier_min_unknown_m2: float = 0.2
    """frontier: unknown regions smaller than this make no frontier (holes no ray crossed)."""
    frontier_split_m: float = 3.0
    """frontier: clusters wider than this are cut into tiles of at most this size; 0 = never."""
    frontier_reach_m: float = 1.0
    """frontier: a goal lies within this distance of, and in sight of, its frontier. Goals
    stand clear of the unknown by robot.radius, so below a floor no frontier has one
    (:func:`frontier_reach_floor`: 0.316 m at 10 cells/m with the 0.35 m radius); a lower value
    is refused."""
    frontier_min_travel_m: float = 0.5
    """frontier: goals lie at least this far (travel) from the robot when any does."""
    frontier_gain_weight: float = 1.0
    """frontier: metres of travel that one metre of frontier is worth."""
    frontier_corner_radius_m: float = 1.5
    """frontier: how far the corner measure looks for walls around a goal."""
    frontier_corner_bonus_m: float = 1.0
    """frontier: score bonus (metres of travel) of a perfect corner."""
    frontier_visited_radius_m: float = 1.0
    """frontier: radius of the penalty around each previous target."""
    frontier_visited_penalty_m: float = 4.0
    """frontier: penalty (metres of travel) of a goal right on a previous target, per visit."""
    frontier_visit_limit: int = 2
    """frontier: goals with this many previous targets within the radius are dropped; 0 = never."""
    frontier_info_weight: float = 0.0
    """frontier: metres of travel that one square metre of information gain is worth (the
    unknown area a full turn of rays from the goal would see on the current map); 0 = off."""
    frontier_gain_rays: int = 90
    """frontier: rays of the information-gain count (only with frontier_info_weight > 0)."""
    frontier_hysteresis_m: float = 1.0
    """frontier: a new target must beat the current one's score by this much (metres of
    travel) to replace it, so the robot does not dither between two goals."""
    frontier_period_s: float = 0.0
    """frontier: how often the targets are re-scored while driving, s (0 = only on arrival;
    with the seed's random PRM and pure pursuit, switching targets on the way costs more than it
    saves)."""
    frontier_progress_s: float = 10.0
    """frontier: a target the robot gets no closer to (by 0.3 m along its path) for this long
    is set aside, s."""
    frontier_retry_s: float = 30.0
    """frontier: how long a set-aside target stays aside before it is retried (doubled at each
    retry); all are retried at once when nothing else is left, s."""
    frontier_aside_radius_m: float = 1.0
    """frontier: candidates whose goal lies this close to a set-aside target are set aside too;
    and a candidate this close to the target just reached is that target still there, which
    sets it aside as unresolved. A visit moves a frontier by about the map range less
    frontier_reach_m: with a radius not clearly below that, visits read as unresolved."""
    frontier_verify_radius_m: float = 0.0
    """frontier: before the session ends ``explored`` while frontiers are left that no path
    reaches, look for ways to them over the map inflated by this radius instead of
    robot.radius (a noisy scanner's phantom hits narrow doors); the robot drives to the last
    place on such a way it can reach and looks at what blocks it, so that close scans can free
    it. 0: claim at once."""
    frontier_probe_tries: int = 3
    """frontier: how often one such place is looked from before it is given up."""


@dataclass(frozen=True)
class PlannerConfig:
    """PRM on the inflated map (seed: 50 nodes, 5 m connection distance, add 10 on failure)."""

    nodes: int = 50
    connection_distance: float = 5.0
    extra_nodes: int = 10
    max_retries: int = 10
    """How many times the seed's 'add nodes and retry' loop runs before the plan fails."""
    unknown_is_free: bool = False
    """Plan through unknown cells too (MATLAB's PRM treats only p > 0.65 as an obstacle); off,
    the robot only drives where it has seen free floor."""
    kind: str = "prm"
    """'prm': the seed's roadmap; 'astar': clearance-weighted grid A* with path smoothing."""
    clearance_m: float = 0.5
    """astar: distance from obstacles (beyond the inflation) over which a cell costs extra."""
    clearance_weight: float = 2.0
    """astar: extra cost factor of a cell right beside an obstacle (0 = plain shortest path)."""
    smooth: bool = True
    """astar: shortcut the cell path where that keeps at least its clearance."""
    narrow_radius_m: float = 0.0
    """astar: when no path exists over the map inflated by robot.radius, plan over the map
    inflated by this smaller radius (a door that a noisy scanner's phantom hits narrowed);
    the collision guard keeps the real footprint clear. 0: no such second try."""


@dataclass(frozen=True)
class ControlConfig:
    """Pure pursuit and the waypoint FIFO (seed: 1 m/s, 1 rad/s, look-ahead 1 m)."""

    speed: float = 1.0
    max_yaw_rate: float = 1.0
    lookahead: float = 1.0
    waypoint_radius: float = 0.25
    replan_remaining: int = 1
    """'Nearly empty': re-plan when this many waypoints or fewer remain after a pop."""
    safety: bool = True
    """Check each command's predicted footprint against recent scan hits (not in the seed)."""
    safety_margin: float = 0.05
    """Clearance the safety layer keeps around the base, m."""
    safety_horizon: float = 0.2
    """How far ahead the safety layer predicts the footprint, s."""
    mode: str = "seed"
    """'seed': pure pursuit and the seed's omni composition; 'holonomic': the body velocity
    follows the path's look-ahead point while the heading turns toward the travel direction
    (toward the frontier near the goal), with a speed profile for corners and the goal."""
    corner_speed: float = 0.3
    """holonomic: speed at a 90 degree turn of the path, m/s (sharper turns slower)."""
    decel: float = 1.5
    """holonomic: deceleration the speed profile plans with, m/s^2 (below robot.max_accel)."""
    heading_gain: float = 2.0
    """holonomic: yaw rate per radian of heading error, 1/s."""
    guard: bool = False
    """Before each command, simulate it for one period and then full braking with the base's
    own limits, and send it only if that whole footprint sweep stays clear of scan hits,
    occupied and unseen cells; else a gentler command or braking (never a collision)."""
    guard_margin: float = 0.05
    """guard: clearance kept around the base, m."""
    guard_memory_p: float = 0.5
    """guard: a cell is remembered as an obstacle (blocked to the guard even once rays have
    freed it again) when its probability rises above this; 0.5: at its first hit. Higher, a
    free cell that one noisy range made occupied is not remembered."""
    guard_forget_p: float = 0.0
    """guard: a remembered cell whose probability falls to this or below is forgotten (rays
    have crossed it many times since); 0: never."""


@dataclass(frozen=True)
class LogConfig:
    """What the recorder writes."""

    map_period_s: float = 2.0
    """Period of /map and /map/state (they are also written at every plan)."""
    chunk_size: int = 262144
    """Target uncompressed chunk size in bytes."""
    chunk_max_s: float = 1.0
    """A chunk is closed after at most this much sim time: the loss bound of a killed recorder."""
    checkpoint_period_s: float = 10.0
    """Period of the closed loop's checkpoints on /youbot_logs/checkpoint (0: none), from which
    ``branch`` resumes; a multiple of log.map_period_s is exact, others round up to one."""
    checkpoint_plans: bool = True
    """Also a checkpoint right after every control step that planned."""


@dataclass(frozen=True)
class WorldConfig:
    """How imperfect the simulated world is (docs/configuration.md#world-profiles)."""

    profile: str = "ideal"
    """'ideal': exact ranges, odometry and fixes (the TRS project's world; sensor.noise and
    gps.noise_* still apply); 'realistic': datasheet noise on the Hokuyo, the wheel odometry
    and a 5 Hz GPS-like fix; 'realistic_x2': every figure of 'realistic' doubled."""


@dataclass(frozen=True)
class LocalizationConfig:
    """Where the stack thinks the robot is."""

    kind: str = "gps"
    """'gps': the latest absolute fix (the TRS project's); 'ekf': wheel odometry fused with the
    fix by an extended Kalman filter; 'scan_match': the EKF's prediction corrected by matching
    each scan against the current map; 'truth': the simulator's true pose at every step (an
    oracle: what the map and plans would be with a perfect localization; a replay takes it
    from /ground_truth/pose)."""
    match_cells_per_m: int = 20
    """scan_match: resolution of the matcher's own map of scan returns, cells per metre."""
    match_xy_m: float = 0.1
    """scan_match: half-width of the translation search window, m."""
    match_yaw_rad: float = 0.05
    """scan_match: half-width of the rotation search window, rad."""
    match_stride: int = 8
    """scan_match: match every n-th return of a scan."""
    match_range_m: float = 3.5
    """scan_match: returns beyond this range are neither matched nor mapped by the matcher
    (the range noise and the heading's lever arm grow with the range), m."""
    match_sigma_m: float = 0.1
    """scan_match: standard deviation the EKF gives a match's position, m."""
    match_sigma_rad: float = 0.03
    """scan_match: standard deviation the EKF gives a match's yaw, rad."""
    match_min_score: float = 0.4
    """scan_match: mean look-up value a match needs to be used (0-1)."""
    estimate_odometry_bias: bool = False
    """ekf, scan_match: the filter also estimates the wheel odometry's systematic errors (its
    forward, lateral and yaw scale errors and its yaw drift per metre) from the fixes, starting
    from the world profile's figures for them, and predicts with the odometry corrected by them;
    a scan match corrects the pose but teaches the biases nothing (a simulated world other than
    'ideal'; a foreign bag's odometry has no such figures)."""
    structure_heading: bool = False
    """ekf, scan_match: at each scan, the orientation of its walls corrects the yaw, in a
    building whose walls meet at right angles (a Manhattan world): they run along
    ``structure_walls_deg`` or across it (the other kinds ignore it)."""
    structure_walls_deg: float = 0.0
    """structure_heading: the direction of the building's walls in the fixed frame, modulo 90
    degrees (0: along the map's axes)."""
    structure_sigma_rad: float = 0.004
    """structure_heading: standard deviation the EKF gives the yaw a scan's walls show, rad
    (one that lies beyond 3 standard deviations of the innovation is refused)."""


@dataclass(frozen=True)
class Config:
    """The whole resolved configuration of a session or a replay."""

    mapping: MappingConfig = field(default_factory=MappingConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    gps: GpsConfig = field(default_factory=GpsConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    explore: ExploreConfig = field(default_factory=ExploreConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    log: LogConfig = field(default_factory=LogConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)

    def flat(self) -> dict[str, Scalar]:
        """``{"section.key": value}`` for every key, in declaration order."""
        out: dict[str, Scalar] = {}
        for sec in fields(self):
            section = getattr(self, sec.name)
            for f in fields(section):
                out[f"{sec.name}.{f.name}"] = getattr(section, f.name)
        return out

    def to_toml(self) -> str:
        """The whole configuration as TOML; :func:`loads` reads it back to an equal Config."""
        lines: list[str] = []
        for sec in fields(self):
            section = getattr(self, sec.name)
            if lines:
                lines.append("")
            lines.append(f"[{sec.name}]")
            for f in fields(section):
                lines.append(f"{f.name} = {_toml_value(getattr(section, f.name))}")
        return "\n".join(lines) + "\n"

    def with_overrides(self, assignments: Iterable[str]) -> Config:
        """Apply ``key=value`` strings (values parsed as TOML, else taken as a bare string)."""
        cfg = self
        for text in assignments:
            key, sep, raw = text.partition("=")
            if not sep:
                raise ConfigError(f"--set {text!r}: expected key=value, e.g. mapping.p_free=0.35")
            cfg = cfg.with_values({key.strip(): _parse_value(raw.strip())}, source="--set")
        return cfg

    def with_values(self, values: Mapping[str, Any], source: str = "config") -> Config:
        """Apply ``{"section.key": value}``; unknown keys and ill-typed values raise."""
        sections: dict[str, dict[str, Any]] = {}
        for key, value in values.items():
            sec_name, _, name = key.partition(".")
            section = self._section(sec_name, key, source)
            hints = _hints(type(section))
            if name not in hints:
                raise ConfigError(
                    f"{source}: unknown key {key!r}{_suggest(key, self.flat().keys())}"
                )
            sections.setdefault(sec_name, {})[name] = _coerce(value, hints[name], key, source)
        cfg = replace(
            self,
            **{sec: replace(getattr(self, sec), **changes) for sec, changes in sections.items()},
        )
        validate(cfg)
        return cfg

    def diff(self, other: Config) -> list[tuple[str, Scalar, Scalar]]:
        """``(key, self_value, other_value)`` for every key whose value differs."""
        a, b = self.flat(), other.flat()
        return [(k, a[k], b[k]) for k in a if a[k] != b[k]]

    def _section(self, sec_name: str, key: str, source: str) -> Any:
        names = [f.name for f in fields(self)]
        if sec_name not in names:
            raise ConfigError(f"{source}: unknown key {key!r}{_suggest(key, self.flat().keys())}")
        return getattr(self, sec_name)


def loads(text: str, base: Config | None = None, source: str = "<string>") -> Config:
    """Parse TOML text into a Config layered over ``base`` (default: the seed's defaults)."""
    import tomllib  # on first use: the commands that never read TOML skip its import

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc})") from None
    flat: dict[str, Any] = {}
    for sec_name, body in data.items():
        if not isinstance(body, dict):
            raise ConfigError(
                f"{source}: top-level key {sec_name!r} must be a [section]"
                f"{_suggest(sec_name, [f.name for f in fields(Config)])}"
            )
        for name, value in body.items():
            flat[f"{sec_name}.{name}"] = value
    return (base or Config()).with_values(flat, source=source)


def load(path: str | Path, base: Config | None = None) -> Config:
    """Read a TOML file into a Config layered over ``base``."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such config file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read config ({exc})") from None
    return loads(text, base=base, source=str(p))


def from_flat(values: Mapping[str, Any], source: str = "config") -> Config:
    """Inverse of :meth:`Config.flat`."""
    return Config().with_values(values, source=source)


HIT_OFFSET_NEAREST_M = 0.05
"""``mapping.hit_offset_m`` lies above minus this, m: 5 cm nearer is past any range offset."""

CHOICES: dict[str, tuple[str, ...]] = {
    "mapping.update": ("per_ray", "per_cell"),
    "explore.strategy": ("seed", "frontier"),
    "planner.kind": ("prm", "astar"),
    "control.mode": ("seed", "holonomic"),
    "world.profile": ("ideal", "realistic", "realistic_x2"),
    "localization.kind": ("gps", "ekf", "scan_match", "truth"),
}


def validate(cfg: Config) -> None:
    """Check ranges and choices; raise ConfigError naming the key."""
    for key, choices in CHOICES.items():
        value = cfg.flat()[key]
        if value not in choices:
            raise ConfigError(
                f"{key} = {value!r} is not one of {', '.join(choices)}"
                f"{_suggest(str(value), choices, prefix='')}"
            )
    m = cfg.mapping
    for name in ("p_free", "p_end", "p_occ"):
        p = getattr(m, name)
        if not 0.0 < p < 1.0:
            raise ConfigError(f"mapping.{name} = {p} must lie strictly between 0 and 1")
    if not 0.001 <= m.p_min < 0.5 < m.p_max <= 0.999:
        raise ConfigError(
            "mapping.p_min and mapping.p_max must satisfy 0.001 <= p_min < 0.5 < p_max <= 0.999"
        )
    _check_mapping_order(m)
    positive = {
        "mapping.size_m": m.size_m,
        "mapping.cells_per_m": m.cells_per_m,
        "mapping.scan_stride": m.scan_stride,
        "robot.radius": cfg.robot.radius,
        "robot.max_speed": cfg.robot.max_speed,
        "robot.max_yaw_rate": cfg.robot.max_yaw_rate,
        "robot.max_accel": cfg.robot.max_accel,
        "robot.max_yaw_accel": cfg.robot.max_yaw_accel,
        "sensor.rays": cfg.sensor.rays,
        "sensor.fov_deg": cfg.sensor.fov_deg,
        "sensor.range_m": cfg.sensor.range_m,
        "sim.dt": cfg.sim.dt,
        "sensor.period_s": cfg.sensor.period_s,
        "planner.nodes": cfg.planner.nodes,
        "planner.connection_distance": cfg.planner.connection_distance,
        "control.speed": cfg.control.speed,
        "control.max_yaw_rate": cfg.control.max_yaw_rate,
        "control.lookahead": cfg.control.lookahead,
        "control.waypoint_radius": cfg.control.waypoint_radius,
        "control.safety_horizon": cfg.control.safety_horizon,
        "log.map_period_s": cfg.log.map_period_s,
        "log.chunk_size": cfg.log.chunk_size,
        "log.chunk_max_s": cfg.log.chunk_max_s,
        "explore.d_max": cfg.explore.d_max,
        "explore.widen_deg": cfg.explore.widen_deg,
    }
    for key, value in positive.items():
        if not value > 0:
            raise ConfigError(f"{key} = {value} must be positive")
    if cfg.explore.d_min >= cfg.explore.d_max or cfg.explore.d_min < 0:
        raise ConfigError("explore.d_min must satisfy 0 <= d_min < d_max")
    e = cfg.explore
    for key in (
        "frontier_min_m",
        "frontier_reach_m",
        "frontier_corner_radius_m",
        "frontier_visited_radius_m",
    ):
        if not getattr(e, key) > 0:
            raise ConfigError(f"explore.{key} = {getattr(e, key)} must be positive")
    for key in (
        "frontier_min_unknown_m2",
        "frontier_split_m",
        "frontier_min_travel_m",
        "frontier_gain_weight",
        "frontier_corner_bonus_m",
        "frontier_visited_penalty_m",
        "frontier_visit_limit",
    ):
        if getattr(e, key) < 0:
            raise ConfigError(f"explore.{key} = {getattr(e, key)} must not be negative")
    if cfg.sensor.fov_deg > 360.0:
        raise ConfigError("sensor.fov_deg must be at most 360")
    _check_better_stack(cfg)
    _check_frontier_reach(cfg)
    _check_semantics(cfg)
    _check_localization(cfg)
    for key in ("planner.extra_nodes", "planner.max_retries", "control.replan_remaining"):
        if int(cfg.flat()[key]) < 0:
            raise ConfigError(f"{key} must not be negative")


_LEVEL = math.log(0.999 / 0.001) / 32767
"""One int16 log-odds level (youbot_logs.mapping.levels.LOGODDS_SCALE; kept here so that the
configuration does not import the mapping)."""


def _check_mapping_order(m: MappingConfig) -> None:
    """``p_min < p_free < 0.5 < p_occ < p_max`` and ``p_min < p_end < p_max``: a traversed cell
    must become more free, a hit more occupied, and every update must lie inside the saturation
    limits. Each violation is one line saying what would happen."""
    if not m.p_free < 0.5:
        raise ConfigError(
            f"mapping.p_free = {m.p_free} must lie below 0.5: a ray would make the cells it "
            "crosses more occupied, so free space would read as occupied "
            "(p_min < p_free < 0.5 < p_occ < p_max)"
        )
    if not m.p_occ > 0.5:
        raise ConfigError(
            f"mapping.p_occ = {m.p_occ} must lie above 0.5: a hit would make its cell more "
            "free, so walls would never appear (p_min < p_free < 0.5 < p_occ < p_max)"
        )
    if not m.p_min < m.p_free:
        raise ConfigError(
            f"mapping.p_free = {m.p_free} must lie above mapping.p_min = {m.p_min} "
            "(p_min < p_free < 0.5 < p_occ < p_max)"
        )
    if not m.p_occ < m.p_max:
        raise ConfigError(
            f"mapping.p_occ = {m.p_occ} must lie below mapping.p_max = {m.p_max} "
            "(p_min < p_free < 0.5 < p_occ < p_max)"
        )
    if not m.p_min < m.p_end < m.p_max:
        raise ConfigError(
            f"mapping.p_end = {m.p_end} must lie between mapping.p_min = {m.p_min} and "
            f"mapping.p_max = {m.p_max}"
        )
    for name in ("p_free", "p_occ"):
        p = getattr(m, name)
        if round(math.log(p / (1.0 - p)) / _LEVEL) == 0:
            raise ConfigError(
                f"mapping.{name} = {p} is so close to 0.5 that it rounds to 0 log-odds levels: "
                "the map would never change"
            )


def _check_semantics(cfg: Config) -> None:
    """Values each section needs to mean anything (one line each)."""
    for key in (
        "gps.noise_xy",
        "gps.noise_yaw",
        "control.safety_margin",
        "sensor.height_m",
        "log.checkpoint_period_s",
    ):
        value = cfg.flat()[key]
        if isinstance(value, float) and value < 0:
            raise ConfigError(f"{key} = {value} must not be negative")
    for key in ("robot.length", "robot.width"):
        value = cfg.flat()[key]
        if isinstance(value, float) and not value > 0:
            raise ConfigError(f"{key} = {value} must be positive")
    if cfg.sensor.rays < 2:
        raise ConfigError(f"sensor.rays = {cfg.sensor.rays} must be at least 2 (a fan of rays)")
    if not 0.0 < cfg.explore.half_angle_deg <= 180.0:
        raise ConfigError(
            f"explore.half_angle_deg = {cfg.explore.half_angle_deg} must lie in (0, 180]"
        )
    cells = cfg.mapping.size_m * cfg.mapping.cells_per_m
    if abs(cells - round(cells)) > 1e-9:
        raise ConfigError(
            f"mapping.size_m = {cfg.mapping.size_m} times mapping.cells_per_m = "
            f"{cfg.mapping.cells_per_m} must be a whole number of cells (it is {cells:g})"
        )
    if cfg.robot.radius * cfg.mapping.cells_per_m * 2 >= cells:
        raise ConfigError(
            f"robot.radius = {cfg.robot.radius} inflates past the whole "
            f"{cfg.mapping.size_m:g} m map"
        )


def _check_localization(cfg: Config) -> None:
    """The world profile and the localization's keys (one line each)."""
    if cfg.world.profile != "ideal":
        for key in ("sensor.noise", "gps.noise_xy", "gps.noise_yaw"):
            if cfg.flat()[key] != Config().flat()[key]:
                raise ConfigError(
                    f"{key} applies to the ideal world only: world.profile = "
                    f"{cfg.world.profile!r} sets its own noise"
                )
    loc = cfg.localization
    for key in ("match_xy_m", "match_yaw_rad"):
        if getattr(loc, key) < 0:
            raise ConfigError(f"localization.{key} = {getattr(loc, key)} must not be negative")
    for key in (
        "match_cells_per_m",
        "match_stride",
        "match_range_m",
        "match_sigma_m",
        "match_sigma_rad",
        "structure_sigma_rad",
    ):
        if not getattr(loc, key) > 0:
            raise ConfigError(f"localization.{key} = {getattr(loc, key)} must be positive")
    if not math.isfinite(loc.structure_walls_deg):
        raise ConfigError(
            f"localization.structure_walls_deg = {loc.structure_walls_deg} must be finite"
        )
    if not 0.0 <= loc.match_min_score <= 1.0:
        raise ConfigError(
            f"localization.match_min_score = {loc.match_min_score} must lie in [0, 1]"
        )


def _check_better_stack(cfg: Config) -> None:
    """The frontier strategy's, the A* planner's and the holonomic controller's keys."""
    e, pl, c = cfg.explore, cfg.planner, cfg.control
    if not 0.5 <= c.guard_memory_p < 1.0:
        raise ConfigError(f"control.guard_memory_p = {c.guard_memory_p} must lie in [0.5, 1)")
    if not c.guard_forget_p < 0.5:
        raise ConfigError(
            f"control.guard_forget_p = {c.guard_forget_p} must lie below 0.5 (0: never forget)"
        )
    for key, value in (
        ("explore.frontier_info_weight", e.frontier_info_weight),
        ("explore.frontier_hysteresis_m", e.frontier_hysteresis_m),
        ("explore.frontier_period_s", e.frontier_period_s),
        ("explore.frontier_verify_radius_m", e.frontier_verify_radius_m),
        ("explore.frontier_probe_tries", e.frontier_probe_tries),
        ("planner.clearance_weight", pl.clearance_weight),
        ("planner.narrow_radius_m", pl.narrow_radius_m),
        ("control.guard_margin", c.guard_margin),
        ("control.guard_forget_p", c.guard_forget_p),
        ("mapping.min_chord_m", cfg.mapping.min_chord_m),
        ("mapping.dropout_max_rays", cfg.mapping.dropout_max_rays),
        ("mapping.max_laser_range_m", cfg.mapping.max_laser_range_m),
        ("mapping.smooth_rays", cfg.mapping.smooth_rays),
    ):
        if value < 0:
            raise ConfigError(f"{key} = {value} must not be negative")
    if not cfg.mapping.hit_offset_m > -HIT_OFFSET_NEAREST_M:
        raise ConfigError(
            f"mapping.hit_offset_m = {cfg.mapping.hit_offset_m} must lie above "
            f"-{HIT_OFFSET_NEAREST_M} (a hit placed nearer than its range by that much is not "
            "a range offset)"
        )
    for key, value in (
        ("explore.frontier_gain_rays", e.frontier_gain_rays),
        ("explore.frontier_progress_s", e.frontier_progress_s),
        ("explore.frontier_retry_s", e.frontier_retry_s),
        ("explore.frontier_aside_radius_m", e.frontier_aside_radius_m),
        ("planner.clearance_m", pl.clearance_m),
        ("control.corner_speed", c.corner_speed),
        ("control.decel", c.decel),
        ("control.heading_gain", c.heading_gain),
        ("mapping.smooth_tol_m", cfg.mapping.smooth_tol_m),
    ):
        if not value > 0:
            raise ConfigError(f"{key} = {value} must be positive")


def frontier_reach_floor(radius_m: float, cells_per_m: int) -> float:
    """The shortest ``explore.frontier_reach_m`` that lets any frontier have a goal, m.

    A goal is a cell of the navigation-free map (inflated by ``radius_m``, unknown cells
    blocked) whose centre lies within the reach of a frontier cell's. A frontier cell has an
    unknown 4-neighbour, and the inflation blocks every cell whose centre lies within ``R =
    ceil(radius_m * cells_per_m)`` cells of that neighbour's (the disk of
    :func:`youbot_logs.mapping.inflation.inflation_radius_cells`, rounded the same way), so the
    nearest goal there can be is the nearest cell offset ``(dx, dy)`` from the frontier cell
    with ``(dx - 1)^2 + dy^2 > R^2``. Integer arithmetic, then one square root."""
    x = radius_m * cells_per_m
    r = math.ceil(x - 1e-9 * max(1.0, x))
    best = min(
        dx * dx + dy * dy
        for dx in range(-r - 1, r + 2)
        for dy in range(0, r + 2)
        if (dx - 1) * (dx - 1) + dy * dy > r * r
    )
    return math.sqrt(best) / cells_per_m


def _check_frontier_reach(cfg: Config) -> None:
    """Frontier goals must be possible: a reach below :func:`frontier_reach_floor` leaves every
    frontier without a goal (the explorer then turns in place or claims ``explored`` at once)."""
    if cfg.explore.strategy != "frontier" or cfg.planner.unknown_is_free:
        return
    floor = frontier_reach_floor(cfg.robot.radius, cfg.mapping.cells_per_m)
    reach = cfg.explore.frontier_reach_m
    if reach < floor - 1e-9:
        raise ConfigError(
            f"explore.frontier_reach_m = {reach} must be at least {floor:.3f} m: goals stand "
            f"clear of the unknown by robot.radius = {cfg.robot.radius} m (at "
            f"{cfg.mapping.cells_per_m} cells/m), so no frontier would get one"
        )


def _hints(cls: type) -> dict[str, type]:
    """The public fields' types of a section class, computed once per class
    (``get_type_hints`` evaluates every annotation string, and loading a log's configuration
    asks for each section's); the result is shared: read it, do not change it."""
    hints = _HINTS.get(cls)
    if hints is None:
        hints = {k: v for k, v in get_type_hints(cls).items() if not k.startswith("_")}
        _HINTS[cls] = hints
    return hints


_HINTS: dict[type, dict[str, type]] = {}


def _coerce(value: Any, typ: type, key: str, source: str) -> Scalar:
    ok: bool
    if typ is bool:
        ok = isinstance(value, bool)
    elif typ is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif typ is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if ok:
            value = float(value)
            ok = math.isfinite(value)
    elif typ is str:
        ok = isinstance(value, str)
    else:  # pragma: no cover - every field is a scalar
        ok = False
    if not ok:
        raise ConfigError(
            f"{source}: {key} = {value!r} has the wrong type (expected {typ.__name__})"
        )
    result: Scalar = value
    return result


def _parse_value(raw: str) -> Any:
    import tomllib

    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


def _toml_value(value: Scalar) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    escaped = value.replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'


def _suggest(word: str, candidates: Iterable[str], prefix: str = " (did you mean ") -> str:
    cands = list(candidates)
    match = difflib.get_close_matches(word, cands, n=1, cutoff=0.5)
    if not match:
        # Compare the part after the section too: "mapping.pfree" vs "p_free".
        tail = word.rpartition(".")[2]
        by_tail = {c.rpartition(".")[2]: c for c in cands}
        close = difflib.get_close_matches(tail, list(by_tail), n=1, cutoff=0.6)
        match = [by_tail[close[0]]] if close else []
    if not match:
        return ""
    if prefix:
        return f"{prefix}{match[0]}?)"
    return f" (did you mean {match[0]!r}?)"


__all__ = [
    "CHOICES",
    "Config",
    "ControlConfig",
    "ExploreConfig",
    "GpsConfig",
    "LocalizationConfig",
    "LogConfig",
    "MappingConfig",
    "PlannerConfig",
    "RobotConfig",
    "SensorConfig",
    "SimConfig",
    "WorldConfig",
    "from_flat",
    "load",
    "loads",
    "validate",
]
