"""Foreign ROS 2 bags in Rerun: ``view`` (what the bag holds) and ``replay`` (A vs B re-mapping).

``view``: LaserScan end points in the fixed frame through TF (``world/scan``), the base pose
(``world/robot``), every TF frame's origin (``world/bag/tf``, labelled), Odometry and PoseStamped
paths (``world/bag/paths/<topic>``), OccupancyGrid topics (the first at ``world/logged/map``, the
others at ``world/bag/maps/<topic>``), Path topics (``world/bag/plans/<topic>``) and MarkerArray
topics, each marker's top-down footprint placed through TF (:mod:`youbot_logs.bag.markers`) at
``world/bag/markers/<topic>/<ns>/<id>`` (DELETE and DELETEALL clear them). Times on ``sim_time``
are seconds since the bag's first message.

``replay``: A's map at ``world/logged/map``, B's at ``world/replayed/map``, the diff A -> B at
``world/diff``, the bag's map topic at ``world/bag/map``, scans and the robot, and the per-instant
series under ``metrics/``.

To keep a long bag's recording small, scans are drawn at most ``SCAN_HZ`` times a second and the
maps at no more than ``MAX_MAP_FRAMES`` instants.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from numpy.typing import NDArray

from youbot_logs import metrics
from youbot_logs.bag import markers
from youbot_logs.bag.mapfile import MapFile
from youbot_logs.bag.remap import (
    LASER_SCAN,
    ODOMETRY,
    POSE_STAMPED,
    PlacedScan,
    Placement,
    RemapOptions,
    load_transforms,
    place,
    tf_topics,
)
from youbot_logs.bag.session import Instant
from youbot_logs.bag.source import Bag
from youbot_logs.bag.tf import TfBuffer, frame_name
from youbot_logs.errors import BagError, TransformError
from youbot_logs.frames import scan_hits_to_gps
from youbot_logs.log import messages as msg
from youbot_logs.log.reader import scan_problem
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.replay.display import rerun_out as ro
from youbot_logs.replay.display.blueprints import (
    Framed,
    Plot,
    Seen,
    diff_key_view,
    explored,
    map_view,
    panels,
    time_series_view,
)

SCAN_HZ = 10.0
MAX_MAP_FRAMES = 120
BAG = "world/bag"
BAG_MAP = "world/bag/map"
PATH_COLOR = (40, 120, 220, 255)
PLAN_COLOR = (230, 120, 20, 255)

VIEW_TOPIC_TYPES = (
    LASER_SCAN,
    "tf2_msgs/msg/TFMessage",
    ODOMETRY,
    POSE_STAMPED,
    "nav_msgs/msg/OccupancyGrid",
    "nav_msgs/msg/Path",
    "visualization_msgs/msg/MarkerArray",
)


def _view(seen: Seen) -> rrb.Blueprint:
    box = explored(seen, [ro.LOGGED_MAP, BAG])
    return panels(map_view("Bag", [ro.LOGGED_MAP, BAG, ro.SCAN, ro.ROBOT], box))


def view_blueprint() -> Framed:
    """One map view: the bag's maps, paths, TF frames, scans and robot."""
    return Framed(_view)


REPLAY_PLOTS = (
    Plot("Cells changed A → B", ("cells_changed",), min_span=10.0),
    Plot("Occupied IoU A / B", ("occupied_iou",)),
    Plot("Max |Δp| A → B", ("max_abs_dp",)),
    Plot(
        "Agreement with the bag's map", ("map_agreement_a", "map_agreement_b"), legend="RightBottom"
    ),
    Plot("Accuracy vs truth", ("accuracy_a", "accuracy_b"), legend="RightBottom"),
    Plot("False-free rate vs truth", ("false_free_a", "false_free_b"), legend="LeftTop"),
)


def _replay(seen: Seen) -> rrb.Blueprint:
    box = explored(seen, [ro.LOGGED_MAP, ro.REPLAYED_MAP])
    overlays = [ro.SCAN, ro.ROBOT]
    return panels(
        rrb.Vertical(
            rrb.Horizontal(
                map_view("A (baseline)", [ro.LOGGED_MAP, *overlays], box),
                map_view("B (changed)", [ro.REPLAYED_MAP, *overlays], box),
                map_view("Diff A → B", [ro.REPLAYED_MAP, ro.DIFF, *overlays], box),
                map_view("Bag's map", [BAG_MAP, *overlays], box),
            ),
            rrb.Horizontal(
                rrb.Grid(*(time_series_view(p, seen) for p in REPLAY_PLOTS), grid_columns=3),
                diff_key_view("A → B"),
                column_shares=[3.0, 1.0],
            ),
            row_shares=[3.0, 2.2],
        )
    )


def replay_blueprint() -> Framed:
    """A | B | diff A → B | the bag's map, over ``sim_time``; below the A vs B plots."""
    return Framed(_replay)


def _points(
    out: ro.RerunSink, entity: str, t: float, pts: NDArray[np.float64], labels: list[str] | None
) -> None:
    """Points (with labels) at ``t``: TF frame origins, marker points."""
    rec = out.stream
    rec.set_time(ro.TIMELINE, duration=np.timedelta64(round(t * 1e9), "ns"))
    rec.log(
        entity,
        rr.Points2D(
            pts, radii=0.05, colors=[PATH_COLOR], labels=labels, show_labels=labels is not None
        ),
    )
    if len(pts):
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        out.seen.add_box(entity, (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])))


def _markers(
    out: ro.RerunSink,
    root: str,
    t: float,
    array: msg.MarkerArray,
    tf: TfBuffer,
    fixed: str | None,
    placement: Placement | None,
) -> int:
    """A MarkerArray's footprints (:mod:`youbot_logs.bag.markers`), one entity per marker
    (``root/<ns>/<id>``) so that a later DELETE or DELETEALL clears it; returns how many could
    not be placed in the fixed frame (no transform)."""
    rec = out.stream
    rec.set_time(ro.TIMELINE, duration=np.timedelta64(round(t * 1e9), "ns"))
    timeout = placement.timeout_ns if placement is not None else 0
    lost = 0
    for mk in array.markers:
        entity = f"{root}/{mk.ns or '_'}/{mk.id}"
        if mk.action == msg.Marker.DELETEALL:
            rec.log(root, rr.Clear(recursive=True))
            continue
        if mk.action == msg.Marker.DELETE:
            rec.log(entity, rr.Clear(recursive=True))
            continue
        frame = frame_name(mk.header.frame_id) or fixed
        where = (0.0, 0.0, 0.0)
        if fixed is not None and frame is not None and frame != fixed:
            try:
                where = tf.lookup(fixed, frame, mk.header.stamp.to_ns(), timeout).planar()
            except TransformError:
                lost += 1
                continue
        sh = markers.shapes(mk, where)
        if sh.empty:
            continue
        if len(sh.discs):
            rec.log(
                f"{entity}/discs",
                rr.Points2D(sh.discs, radii=sh.radius, colors=sh.disc_colors),
            )
        if sh.lines:
            rec.log(
                f"{entity}/lines",
                rr.LineStrips2D(list(sh.lines), radii=sh.line_width / 2, colors=[sh.line_color]),
            )
        if sh.arrow is not None:
            rec.log(
                f"{entity}/arrow",
                rr.Arrows2D(
                    origins=[sh.arrow[0]],
                    vectors=[sh.arrow[1]],
                    radii=sh.line_width / 2,
                    colors=[sh.line_color],
                ),
            )
        if sh.label is not None:
            rec.log(
                f"{entity}/text",
                rr.Points2D(
                    [sh.label[0]],
                    radii=0.02,
                    colors=[sh.line_color],
                    labels=[sh.label[1]],
                    show_labels=True,
                ),
            )
        every = [*([sh.discs] if len(sh.discs) else []), *sh.lines]
        if sh.arrow is not None:
            every.append(np.stack([sh.arrow[0], sh.arrow[0] + sh.arrow[1]]))
        if sh.label is not None:
            every.append(sh.label[0].reshape(1, 2))
        allp = np.concatenate(every)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        out.seen.add_box(root, (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])))
    return lost


def _ros(classes: NDArray[np.int8]) -> NDArray[np.int8]:
    out = np.full(classes.shape, -1, dtype=np.int8)
    out[classes == 0] = 0
    out[classes == 1] = 100
    return out


def _xy_yaw(pose: object) -> tuple[float, float, float]:
    if isinstance(pose, dict):
        p, q = pose["position"], pose["orientation"]
        x, y = float(p["x"]), float(p["y"])
        qx, qy, qz, qw = (float(q[k]) for k in ("x", "y", "z", "w"))
    else:
        p, q = pose.position, pose.orientation  # type: ignore[attr-defined]
        x, y = float(p.x), float(p.y)
        qx, qy, qz, qw = float(q.x), float(q.y), float(q.z), float(q.w)
    from youbot_logs.frames import quaternion_to_yaw

    return x, y, quaternion_to_yaw(qx, qy, qz, qw)


def bag_to_rerun(
    bag: Bag,
    out: ro.RerunSink,
    opts: RemapOptions,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[int, list[str], list[str]]:
    """Draw what ``bag`` holds (module docstring); returns the messages drawn, the topics shown
    and the topics not shown (with why, e.g. ``/scan (no TF to place it)``)."""
    kinds = {t.name: t.type_name for t in bag.topics.values() if t.count}
    shown = [t for t, k in kinds.items() if k in VIEW_TOPIC_TYPES]
    left = [f"{t} ({k})" for t, k in kinds.items() if k not in VIEW_TOPIC_TYPES]
    tf = load_transforms(bag, pose_topic=opts.pose_topic, base_frame=opts.base_frame)
    scans = bag.of_type(LASER_SCAN)
    # a bag with scans must place them: no TF path, an unknown frame, ... is a one-line error
    placement = place(bag, tf, opts) if scans or opts.scan_topic else None
    if placement is not None:
        shown = [t for t in shown if kinds[t] != LASER_SCAN or t == placement.scan_topic]
        left.extend(f"{s} (another LaserScan)" for s in scans if s != placement.scan_topic)
    static_tf, _dynamic = tf_topics(bag)
    fixed = placement.fixed_frame if placement is not None else None
    t0 = bag.start_ns or 0
    total = sum(bag.topics[t].count for t in shown)
    grids = [t for t in shown if kinds[t] == "nav_msgs/msg/OccupancyGrid"]
    paths: dict[str, list[tuple[float, float]]] = {}
    unplaced: dict[str, int] = {}
    last_scan_t = -math.inf
    last_tf_t = -math.inf
    n = 0
    skipped_scans = 0
    for m in bag.messages(shown):
        n += 1
        if progress is not None and n % 500 == 0:
            progress(n, total)
        t = (m.log_time_ns - t0) / 1e9
        v = m.value
        kind = kinds[m.topic]
        if kind == LASER_SCAN and placement is not None and isinstance(v, msg.LaserScan):
            problem = scan_problem(v)
            if problem is not None:
                raise BagError(f"{bag.path}: {m.topic} message at {t:.3f} s: {problem}")
            if t - last_scan_t < 1.0 / SCAN_HZ:
                continue
            stamp = v.header.stamp.to_ns()
            frame = frame_name(v.header.frame_id) or placement.laser_frame
            try:
                laser = tf.lookup(placement.fixed_frame, frame, stamp, placement.timeout_ns)
                base = tf.lookup(
                    placement.fixed_frame, placement.base_frame, stamp, placement.timeout_ns
                )
            except TransformError:
                skipped_scans += 1
                continue
            last_scan_t = t
            r = np.asarray(v.ranges, dtype=np.float64)
            a = np.float64(v.angle_min) + np.arange(r.size) * np.float64(v.angle_increment)
            if laser.upside_down:
                a = -a
            with np.errstate(invalid="ignore"):
                r = np.where((r >= v.range_min) & (r <= v.range_max), r, np.inf)
            out.log_scan(ro.SCAN, t, scan_hits_to_gps(r, a, laser.planar()))
            out.log_pose(ro.ROBOT, t, *base.planar())
        elif isinstance(v, msg.TFMessage) and fixed is not None:
            if m.topic in static_tf or t - last_tf_t < 1.0 / SCAN_HZ:
                continue
            last_tf_t = t
            stamp = v.transforms[0].header.stamp.to_ns() if v.transforms else 0
            names, pts = [], []
            for f in sorted(tf.frames):
                if tf.can_lookup(fixed, f, stamp, placement.timeout_ns if placement else 0):
                    p = tf.lookup(fixed, f, stamp, placement.timeout_ns if placement else 0)
                    names.append(f)
                    pts.append(p.translation[:2])
            if pts:
                _points(out, f"{BAG}/tf", t, np.asarray(pts, dtype=np.float64), names)
        elif kind in (ODOMETRY, POSE_STAMPED):
            pose = v["pose"]["pose"] if isinstance(v, dict) else getattr(v, "pose", None)
            if pose is None:
                continue
            x, y, _yaw = _xy_yaw(pose)
            paths.setdefault(m.topic, []).append((x, y))
        elif isinstance(v, msg.OccupancyGrid):
            o = v.info.origin.position
            entity = ro.LOGGED_MAP if m.topic == grids[0] else f"{BAG}/maps{m.topic}"
            out.log_map(entity, t, v.grid, (o.x, o.y), v.info.resolution)
        elif isinstance(v, msg.Path):
            out.log_path(f"{BAG}/plans{m.topic}", t, v.xy(), PLAN_COLOR)
        elif isinstance(v, msg.MarkerArray):
            lost = _markers(out, f"{BAG}/markers{m.topic}", t, v, tf, fixed, placement)
            if lost:
                unplaced[m.topic] = unplaced.get(m.topic, 0) + lost
    end = (bag.end_ns or t0) - t0
    for topic, xy in paths.items():
        out.log_trajectory(f"{BAG}/paths{topic}", end / 1e9, np.asarray(xy), PATH_COLOR)
    left.extend(f"{n_} markers of {topic} (no transform)" for topic, n_ in unplaced.items())
    if skipped_scans:
        left.append(
            f"{skipped_scans} scans of {placement.scan_topic if placement else ''} (no transform)"
        )
    if progress is not None:
        progress(total, total)
    return n, shown, left


class ForeignReplaySink:
    """:class:`~youbot_logs.bag.session.Observer` drawing a foreign replay into a sink."""

    def __init__(self, out: ro.RerunSink, duration_s: float, every_s: float) -> None:
        self.out = out
        self._last_scan = -math.inf
        expected = max(1.0, duration_s / every_s)
        self._map_every = max(1, math.ceil(expected / MAX_MAP_FRAMES))
        self._instants = 0
        self._rows: list[Instant] = []

    def scan(self, t: float, scan: PlacedScan) -> None:
        if t - self._last_scan < 1.0 / SCAN_HZ:
            return
        self._last_scan = t
        self.out.log_scan(ro.SCAN, t, scan_hits_to_gps(scan.ranges, scan.angles, scan.laser))
        self.out.log_pose(ro.ROBOT, t, *scan.base)

    def instant(
        self, instant: Instant, a: OccupancyGrid, b: OccupancyGrid, other: MapFile | None
    ) -> None:
        self._rows.append(instant)
        self._instants += 1
        if other is not None:
            self.out.log_map(
                BAG_MAP, instant.t, _ros(other.classes), other.origin, other.resolution
            )
        if (self._instants - 1) % self._map_every:
            return
        t = instant.t
        for entity, g in ((ro.LOGGED_MAP, a), (ro.REPLAYED_MAP, b)):
            self.out.log_map(entity, t, g.to_ros(), g.spec.corner, g.spec.resolution)
        if a.spec == b.spec:
            d = metrics.diff_classes(a.classes(), b.classes())
            self.out.log_diff(ro.DIFF, t, d, a.spec.corner, a.spec.resolution)

    def finish(self) -> None:
        """The metric series (one column per instant field)."""
        if not self._rows:
            return
        times = np.array([r.t for r in self._rows])
        cols: dict[str, np.ndarray] = {}
        for name in (
            "cells_changed",
            "occupied_iou",
            "max_abs_dp",
            "map_agreement_a",
            "map_agreement_b",
            "accuracy_a",
            "accuracy_b",
            "false_free_a",
            "false_free_b",
            "coverage_a",
            "coverage_b",
        ):
            vals = [getattr(r, name) for r in self._rows]
            if all(v is None for v in vals):
                continue
            cols[name] = np.array([math.nan if v is None else float(v) for v in vals])
        self.out.log_scalars(ro.METRICS, times, cols)


__all__ = [
    "ForeignReplaySink",
    "bag_to_rerun",
    "replay_blueprint",
    "view_blueprint",
]
