"""Offline re-mapping of a foreign bag with known poses (what slam_toolbox / Cartographer's
offline nodes do with an odometry source, minus the scan matching).

For every LaserScan of ``scan_topic``:

* **the laser pose** at the scan's *header stamp* in ``fixed_frame``: from TF (the chain
  ``fixed_frame`` -> laser frame, every dynamic link interpolated at the stamp, static links
  composed, see :mod:`youbot_logs.bag.tf`), or with ``pose_topic`` from an
  ``nav_msgs/Odometry`` / ``geometry_msgs/PoseStamped`` topic (its samples are the dynamic link
  ``header.frame_id`` -> ``child_frame_id`` (Odometry) or -> ``base_frame`` (PoseStamped);
  ``/tf`` is then not used, ``/tf_static`` still is). A laser mounted upside down (its z axis
  pointing down) has its ray angles mirrored.
* **the rays** by REP 117: NaN (invalid), ``-inf`` (too close) and values below ``range_min``
  are skipped; ``+inf`` and values above ``range_max`` are no-returns (free up to
  ``range_max``, no endpoint); the range limit is the message's ``range_max``.
* **the map**: the project's mapper (:class:`~youbot_logs.mapping.OccupancyGrid`, the same
  kernels as the recorder and the replay), geometry from the configuration
  (``mapping.size_m``, ``mapping.cells_per_m``), centred on the first base pose
  (``extent="first"``) or sized to the trajectory (``extent="trajectory"``: the bounding box of
  the base poses grown by the largest ``range_max``, centred on its middle).

Memory: the scans are streamed (one at a time); the transforms are read first, in one pass, and
kept as arrays (64 bytes a sample); the poses of the scans are kept (48 bytes a scan).
Several configurations can be re-mapped in the same pass (A vs B on one bag).
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from youbot_logs.bag.source import Bag, BagMessage
from youbot_logs.bag.tf import TfBuffer, Transform, frame_name
from youbot_logs.config import Config
from youbot_logs.errors import BagError, ConfigError, TransformError
from youbot_logs.frames import GridSpec
from youbot_logs.log.messages import LaserScan, PoseStamped, TFMessage
from youbot_logs.log.reader import scan_problem
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.mapping.batch import BatchScanError
from youbot_logs.mapping.kernels import rays
from youbot_logs.mapping.pair import MapPair, pairable
from youbot_logs.stack import FeedItem, MapFeed, PairFeed, scan_angles

F64 = NDArray[np.float64]

LASER_SCAN = "sensor_msgs/msg/LaserScan"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
EXTENTS = ("first", "trajectory")


@dataclass(frozen=True)
class RemapOptions:
    """What to re-map and how to place it (names as slam_toolbox's parameters)."""

    scan_topic: str | None = None
    """Default: the only LaserScan topic of the bag."""
    fixed_frame: str | None = None
    """Default: ``map`` when the bag's TF has it, else ``odom``, else the root of the laser's
    tree."""
    base_frame: str | None = None
    """Default: the frame the laser hangs from through static transforms, below the first
    dynamic link (``base_footprint`` / ``base_link``); with an Odometry pose topic its
    ``child_frame_id``."""
    transform_timeout_s: float = 0.1
    """A stamp may lie this far before the first / after the last sample of a link (never
    extrapolated: the nearest sample is used)."""
    pose_topic: str | None = None
    """Odometry or PoseStamped topic giving the base pose instead of ``/tf``."""
    extent: str = "first"
    """``first``: the map is centred on the first base pose; ``trajectory``: sized to the
    trajectory."""


@dataclass(frozen=True)
class Placement:
    """The resolved frames of a re-mapping."""

    scan_topic: str
    laser_frame: str
    fixed_frame: str
    base_frame: str
    pose_topic: str | None
    timeout_ns: int
    note: str = ""
    """One line when a default frame had to be guessed (no ``map`` or ``odom`` frame), for the
    command to print; empty otherwise."""


@dataclass(frozen=True)
class RayCounts:
    """What happened to the rays of the scans (REP 117)."""

    used: int = 0
    """Rays inserted (hits and no-returns)."""
    no_return: int = 0
    """``+inf`` or above ``range_max``: free up to ``range_max``."""
    nan: int = 0
    too_close: int = 0
    """``-inf``."""
    below_min: int = 0

    def __add__(self, o: RayCounts) -> RayCounts:
        return RayCounts(
            self.used + o.used,
            self.no_return + o.no_return,
            self.nan + o.nan,
            self.too_close + o.too_close,
            self.below_min + o.below_min,
        )


@dataclass(frozen=True)
class PlacedScan:
    """One scan ready for the mapper: laser pose in the fixed frame and the usable rays."""

    log_time_ns: int
    stamp_ns: int
    laser: tuple[float, float, float]
    base: tuple[float, float, float]
    ranges: F64
    angles: F64
    max_range: float
    rays: RayCounts


@dataclass(frozen=True)
class RemapResult:
    """Maps re-made from one bag (one per configuration) and the poses used."""

    placement: Placement
    grids: tuple[OccupancyGrid, ...]
    log_times_ns: NDArray[np.int64]
    stamps_ns: NDArray[np.int64]
    laser_poses: F64
    """``(N, 3)``: ``(x, y, yaw)`` of the laser in the fixed frame at each scan's stamp."""
    base_poses: F64
    rays: RayCounts = field(default_factory=RayCounts)

    @property
    def scans(self) -> int:
        return int(self.stamps_ns.size)


# -- transforms -----------------------------------------------------------------------------------


def _stamp(header: Any) -> int:
    if isinstance(header, dict):
        st = header["stamp"]
        return int(st["sec"]) * 1_000_000_000 + int(st["nanosec"])
    return int(header.stamp.to_ns())


def _pose_transform(pose: Any) -> Transform:
    if isinstance(pose, dict):
        p, q = pose["position"], pose["orientation"]
        return Transform(
            (float(p["x"]), float(p["y"]), float(p["z"])),
            (float(q["x"]), float(q["y"]), float(q["z"]), float(q["w"])),
        )
    p, q = pose.position, pose.orientation
    return Transform((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))


def tf_topics(bag: Bag) -> tuple[list[str], list[str]]:
    """``(static, dynamic)`` TFMessage topics (a static one's name ends in ``tf_static``)."""
    topics = bag.of_type(TF_MESSAGE)
    static = [t for t in topics if t.rstrip("/").endswith("tf_static")]
    return static, [t for t in topics if t not in static]


def load_transforms(
    bag: Bag, *, pose_topic: str | None = None, base_frame: str | None = None
) -> TfBuffer:
    """Every transform of the bag in one buffer (one pass over the TF topics).

    With ``pose_topic`` the dynamic ``/tf`` is left out and the pose topic's samples take its
    place (PoseStamped needs ``base_frame``, the frame whose pose it gives).
    """
    static, dynamic = tf_topics(bag)
    buf = TfBuffer(str(bag.path))
    wanted = list(static)
    if pose_topic is None:
        wanted += dynamic
    else:
        info = bag.require(pose_topic, ODOMETRY, POSE_STAMPED)
        if info.type_name.endswith("PoseStamped") and not base_frame:
            raise BagError(
                f"{bag.path}: {pose_topic} is a PoseStamped: name the frame it places with "
                "--base-frame"
            )
        wanted.append(pose_topic)
    static_set = set(static)
    for m in bag.messages(wanted):
        if m.topic == pose_topic:
            _add_pose(buf, m, base_frame)
        elif isinstance(m.value, TFMessage):
            buf.add_message(m.value.transforms, static=m.topic in static_set)
    return buf


def _add_pose(buf: TfBuffer, m: BagMessage, base_frame: str | None) -> None:
    v = m.value
    if isinstance(v, PoseStamped):
        buf.add(
            v.header.frame_id,
            base_frame or "",
            _stamp(v.header),
            _pose_transform(v.pose),
            static=False,
        )
    elif isinstance(v, dict) and "child_frame_id" in v:
        child = base_frame or str(v["child_frame_id"])
        buf.add(
            str(v["header"]["frame_id"]),
            child,
            _stamp(v["header"]),
            _pose_transform(v["pose"]["pose"]),
            static=False,
        )


def _first_scan(bag: Bag, topic: str) -> tuple[int, LaserScan]:
    for m in bag.messages([topic]):
        if isinstance(m.value, LaserScan):
            return m.log_time_ns, m.value
    raise BagError(f"{bag.path}: no LaserScan message on {topic}")


def scan_topic_of(bag: Bag, requested: str | None) -> str:
    """The scan topic: ``requested`` (checked) or the bag's only LaserScan topic."""
    if requested:
        bag.require(requested, LASER_SCAN)
        return requested
    scans = bag.of_type(LASER_SCAN)
    if not scans:
        have = ", ".join(f"{t.name} ({t.type_name})" for t in bag.topics.values() if t.count)
        raise BagError(f"{bag.path}: no LaserScan topic; it has: {have or 'no messages'}")
    if len(scans) > 1:
        raise BagError(
            f"{bag.path}: several LaserScan topics ({', '.join(scans)}): choose one with "
            "--scan-topic"
        )
    return scans[0]


def place(bag: Bag, tf: TfBuffer, opts: RemapOptions) -> Placement:
    """Resolve the scan topic and the frames (defaults as :class:`RemapOptions` says)."""
    if not (math.isfinite(opts.transform_timeout_s) and opts.transform_timeout_s >= 0):
        raise ConfigError(f"transform timeout {opts.transform_timeout_s} must be >= 0 s")
    topic = scan_topic_of(bag, opts.scan_topic)
    _t, first = _first_scan(bag, topic)
    laser = frame_name(first.header.frame_id)
    if not laser:
        raise BagError(f"{bag.path}: {topic} has an empty header.frame_id")
    frames = tf.frames
    if not frames:
        raise TransformError(
            f"{bag.path}: no transforms (no /tf, /tf_static or pose topic message): "
            f"cannot place frame {laser!r}"
        )
    # the static tree the laser hangs from, and the first dynamic link above it
    static_top = laser
    while (p := tf.static_parent(static_top)) is not None and p != laser:
        static_top = p
    if opts.fixed_frame:
        fixed = frame_name(opts.fixed_frame)
    elif "map" in frames:
        fixed = "map"
    elif "odom" in frames:
        fixed = "odom"
    else:
        root = laser
        while (p := tf.parent(root)) is not None and p != laser:
            root = p
        fixed = root
    base = frame_name(opts.base_frame) if opts.base_frame else static_top
    timeout = round(opts.transform_timeout_s * 1e9)
    tf.chain(fixed, laser)  # unknown frame / no path: one line now
    tf.chain(fixed, base)
    note = ""
    if not opts.fixed_frame and fixed not in ("map", "odom"):
        if fixed == laser and base == laser:
            note = (
                f"{bag.path}: no 'map' or 'odom' frame in TF and the laser frame {laser!r} has "
                "no parent: it is the fixed and the base frame, every scan at its origin"
            )
        else:
            note = (
                f"{bag.path}: no 'map' or 'odom' frame in TF: the fixed frame is {fixed!r}, "
                f"the root of the laser frame {laser!r}"
            )
        note += "; choose with --fixed-frame and --base-frame (or --pose-topic)"
    return Placement(topic, laser, fixed, base, opts.pose_topic, timeout, note)


# -- scans ----------------------------------------------------------------------------------------


def usable_rays(
    scan: LaserScan, flipped: bool = False, angles: F64 | None = None
) -> tuple[F64, F64, RayCounts]:
    """REP 117: the ranges and angles to insert (``+inf`` for a no-return) and the counts
    (one compiled pass, :func:`youbot_logs.mapping.kernels.rays.usable_rays`). ``angles``: the
    scan's ray angles when the caller has them (:func:`scan_angles` of its geometry)."""
    return _usable(scan, bool(flipped), angles, np.zeros(5, dtype=np.int64), {})


def _usable(
    scan: LaserScan,
    flipped: bool,
    angles: F64 | None,
    counts: NDArray[np.int64],
    known: dict[tuple[int, ...], RayCounts],
) -> tuple[F64, F64, RayCounts]:
    """:func:`usable_rays` with a scratch ``counts`` (every entry written by the kernel) and
    the :class:`RayCounts` made so far (``known``, by their values: scans mostly repeat them)."""
    r = np.ascontiguousarray(scan.ranges, dtype=np.float64)
    a = scan_angles(scan.angle_min, scan.angle_increment, int(r.size)) if angles is None else angles
    rk, ak = rays.usable_rays(r, a, float(scan.range_min), float(scan.range_max), flipped, counts)
    key = tuple(counts.tolist())
    got = known.get(key)
    if got is None:
        if len(known) >= 4096:
            known.clear()
        got = known[key] = RayCounts(*key)
    return rk, ak, got


def placed_scans(
    bag: Bag, tf: TfBuffer, pl: Placement, extra_topics: Sequence[str] = ()
) -> Iterator[PlacedScan | BagMessage]:
    """The scans of ``pl.scan_topic`` placed in the fixed frame, in log-time order, with the
    messages of ``extra_topics`` (as :class:`BagMessage`) at their instants."""
    extras = set(extra_topics) - {pl.scan_topic}
    angles_of: dict[tuple[float, float, int], F64] = {}
    counts = np.zeros(5, dtype=np.int64)
    known: dict[tuple[int, ...], RayCounts] = {}
    for m in bag.messages([pl.scan_topic, *extras]):
        if m.topic != pl.scan_topic:
            yield m
            continue
        scan = m.value
        if not isinstance(scan, LaserScan):
            raise BagError(
                f"{bag.path}: {m.topic} message at {m.log_time_ns / 1e9:.3f} s is not a LaserScan"
            )
        problem = scan_problem(scan)
        if problem is not None:
            raise BagError(
                f"{bag.path}: {m.topic} message at {_rel(bag, m.log_time_ns)}: {problem}"
            )
        stamp = _stamp(scan.header)
        frame = frame_name(scan.header.frame_id) or pl.laser_frame
        laser, base, flipped = tf.planar_pair(
            pl.fixed_frame, frame, pl.base_frame, stamp, pl.timeout_ns
        )
        key = (scan.angle_min, scan.angle_increment, len(scan.ranges))
        angles = angles_of.get(key)
        if angles is None:
            angles = angles_of[key] = scan_angles(*key)
        r, a, rays = _usable(scan, flipped, angles, counts, known)
        yield PlacedScan(
            m.log_time_ns,
            stamp,
            laser,
            base,
            r,
            a,
            float(scan.range_max),
            rays,
        )


def _rel(bag: Bag, t_ns: int) -> str:
    return f"{(t_ns - (bag.start_ns or 0)) / 1e9:.3f} s"


# -- maps -----------------------------------------------------------------------------------------


def map_spec(cfg: Config, centre: Sequence[float]) -> GridSpec:
    """The map of ``cfg`` centred on ``centre``."""
    return GridSpec(
        (float(centre[0]), float(centre[1])), cfg.mapping.size_m, cfg.mapping.cells_per_m
    )


def trajectory_extent(
    base_poses: F64, max_range: float, cells_per_m: int
) -> tuple[tuple[float, float], float]:
    """``(centre, size_m)`` of a square map holding every base pose grown by ``max_range``,
    a whole number of cells."""
    lo = base_poses[:, :2].min(axis=0) - max_range
    hi = base_poses[:, :2].max(axis=0) + max_range
    size = float(max(hi - lo)) + 2.0 / cells_per_m
    size = math.ceil(size * cells_per_m) / cells_per_m
    mid = (lo + hi) / 2.0
    return (float(mid[0]), float(mid[1])), size


def remap(
    bag: Bag,
    configs: Sequence[Config],
    opts: RemapOptions = RemapOptions(),
    *,
    tf: TfBuffer | None = None,
) -> RemapResult:
    """Re-map ``bag`` with each configuration of ``configs`` (module docstring)."""
    if not configs:
        raise ConfigError("remap needs at least one configuration")
    if opts.extent not in EXTENTS:
        raise ConfigError(f"map extent {opts.extent!r} is not one of {', '.join(EXTENTS)}")
    if tf is None:
        tf = load_transforms(bag, pose_topic=opts.pose_topic, base_frame=opts.base_frame)
    pl = place(bag, tf, opts)
    cfgs = list(configs)
    if opts.extent == "trajectory":
        poses = [
            (s.base, s.max_range) for s in placed_scans(bag, tf, pl) if isinstance(s, PlacedScan)
        ]
        if poses:
            base = np.array([p for p, _r in poses], dtype=np.float64)
            rmax = max(r for _p, r in poses)
            sized = []
            for c in cfgs:
                centre, size = trajectory_extent(base, rmax, c.mapping.cells_per_m)
                sized.append((c.with_values({"mapping.size_m": size}, source="trajectory"), centre))
            return _run(bag, tf, pl, sized)
    return _run(bag, tf, pl, [(c, None) for c in cfgs])


def _run(
    bag: Bag,
    tf: TfBuffer,
    pl: Placement,
    cfgs: Sequence[tuple[Config, tuple[float, float] | None]],
) -> RemapResult:
    grids: list[OccupancyGrid] = []
    feeds: list[MapFeed | PairFeed] = []
    pairs: list[MapPair] = []
    # compact columns (8 bytes a value), not a tuple per scan: memory stays flat on long bags
    times, stamps = array("q"), array("q")
    lasers, bases = array("d"), array("d")
    rays = RayCounts()
    # decoding and placing (Python) run here while the maps are made in batches on threads of
    # their own (the kernel releases the GIL): two that differ only in their levels in one walk
    # in two row bands (this thread maps one of them), else a thread per map
    try:
        for s in placed_scans(bag, tf, pl):
            if not isinstance(s, PlacedScan):
                continue
            if not grids:
                grids = [
                    OccupancyGrid(c.mapping, map_spec(c, centre or s.base[:2]))
                    for c, centre in cfgs
                ]
                if len(grids) == 2 and pairable(*grids):
                    pairs = [MapPair(*grids)]
                feeds = [PairFeed(p) for p in pairs] or [MapFeed(g) for g in grids]
            for f in feeds:
                _raise_refused(f.add(s.laser, s.ranges, s.angles, s.max_range, s.log_time_ns))
            times.append(s.log_time_ns)
            stamps.append(s.stamp_ns)
            lasers.extend(s.laser)
            bases.extend(s.base)
            rays = rays + s.rays
        for f in feeds:
            _raise_refused(f.drain())
    finally:
        for f in feeds:
            f.close()
        for p in pairs:
            p.release()
    if not grids:
        raise BagError(f"{bag.path}: no scan on {pl.scan_topic} to re-map")
    return RemapResult(
        pl,
        tuple(grids),
        np.frombuffer(times, dtype=np.int64).copy(),
        np.frombuffer(stamps, dtype=np.int64).copy(),
        np.frombuffer(lasers, dtype=np.float64).reshape(-1, 3).copy(),
        np.frombuffer(bases, dtype=np.float64).reshape(-1, 3).copy(),
        rays,
    )


def _raise_refused(items: list[FeedItem]) -> None:
    """A scan the mapper refused (its values), raised as the :class:`InputError` it is."""
    for it in items:
        if isinstance(it, BatchScanError):
            raise it


__all__ = [
    "EXTENTS",
    "PlacedScan",
    "Placement",
    "RayCounts",
    "RemapOptions",
    "RemapResult",
    "load_transforms",
    "map_spec",
    "place",
    "placed_scans",
    "remap",
    "scan_topic_of",
    "tf_topics",
    "trajectory_extent",
    "usable_rays",
]
