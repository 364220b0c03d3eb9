"""Rerun output: one recording, written to an ``.rrd`` file or streamed to a spawned viewer.

:class:`RerunSink` owns its own :class:`rerun.RecordingStream` (application id ``youbot-logs``,
never the global stream) and turns plain numpy arrays into Rerun archetypes. Every ``log_*``
method takes the sim time ``t`` in seconds and stamps it on the ``sim_time`` duration timeline
(converted to integer nanoseconds once, the same way for single rows and for columns). The
built-in ``log_time`` / ``log_tick`` timelines are switched off, so ``sim_time`` is the only one.

Entity paths (module constants; the README copies this table):

=========================  ==================  ===========================================
path                       constant            content
=========================  ==================  ===========================================
``world``                  ``WORLD``           static y-flip transform (see *Frames*)
``world/logged/map``       ``LOGGED_MAP``      logged grid (palette image)
``world/replayed/map``     ``REPLAYED_MAP``    re-mapped grid (palette image)
``world/diff``             ``DIFF``            class diff logged → replayed
                                               (``SegmentationImage``, :data:`DIFF_CLASSES`)
``world/scan``             ``SCAN``            laser end points in the world (``Points2D``)
``world/robot``            ``ROBOT``           pose: heading arrow + footprint outline
``world/goal``             ``GOAL``            current exploration target (``Points2D``)
``world/logged/plan``      ``LOGGED_PLAN``     logged PRM path (``LineStrips2D``)
``world/replayed/plan``    ``REPLAYED_PLAN``   re-planned path (``LineStrips2D``)
``world/logged/prm``       ``LOGGED_PRM``      logged roadmap: ``…/nodes``, ``…/edges``
``world/replayed/prm``     ``REPLAYED_PRM``    re-planned roadmap: ``…/nodes``, ``…/edges``
``metrics/<name>``         ``METRICS``         one scalar series per metric (``Scalars``)
``events``                 ``EVENTS``          event log (``TextLog`` with a level)
=========================  ==================  ===========================================

Frames. Everything under ``world`` is in GPS/world metres, REP-103 (x forward, y left). A
Rerun 2-D view draws +y *downwards* (image convention), which would mirror the house, so a
static ``Transform3D(scale=[1, -1, 1])`` is logged at ``world``; the views have origin ``/``
and therefore show world +y upwards (checked in the 0.41 viewer).

Grids are palette images. The logged and replayed maps are ``SegmentationImage`` s of the ROS
values (int8 viewed as uint8, so -1 is 255) with a static ``AnnotationContext`` per map entity:
0..100 a white → black ramp, 255 unknown in RViz blue-grey, and hovering shows the value. The
diff is a ``SegmentationImage`` of :data:`DIFF_CLASSES` ids, whose context labels and colours the
classes ("same" is transparent, so the map under it shows). An image draws pixel row ``v`` at
local ``y = v``, so grids are logged in ROS row order (no flip), with a ``Transform3D``
(translation = world corner of cell (0, 0), scale = resolution) in the same row of the entity.

Why not ``rr.GridMap`` (rerun-sdk 0.41 has it, with the ``RvizMap`` colormap, and its docs list
the 2-D view)? Its visualizer is a 3-D one: in a ``Spatial2DView`` without a pinhole the viewer
draws nothing and reports "3D visualizers require a pinhole at the origin of the 2D view"
(checked with the 0.41 viewer, headless). It would also need a vertical flip: it draws image row
0 at the top (highest y) of the grid, ROS row 0 is the lowest y.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any, Final, Self

import numpy as np
import rerun as rr
from numpy.typing import ArrayLike, NDArray

from youbot_logs import metrics, pmath
from youbot_logs.errors import RerunOutputError, ViewerUnavailable
from youbot_logs.replay import palette
from youbot_logs.replay.blueprints import (
    COUNT_SERIES,
    KEY_LABEL_OFFSET,
    BlueprintSpec,
    Framed,
    Seen,
    key_positions,
    replay_blueprint,
    view_blueprint,
)
from youbot_logs.replay.entities import (
    APPLICATION_ID,
    DIFF,
    DIFF_KEY,
    EVENTS,
    GOAL,
    LOGGED_MAP,
    LOGGED_PLAN,
    LOGGED_PRM,
    METRICS,
    REPLAYED_MAP,
    REPLAYED_PLAN,
    REPLAYED_PRM,
    ROBOT,
    SCAN,
    TIMELINE,
    WORLD,
)
from youbot_logs.replay.events import event_line, parse_details
from youbot_logs.replay.palette import Rgba
from youbot_logs.replay.viewer import (
    DEFAULT_WEB_PORT,
    WebViewer,
    check_display,
    viewer_executable,
)

__all__ = [
    "APPLICATION_ID",
    "COUNT_SERIES",
    "DEFAULT_WEB_PORT",
    "DIFF",
    "DIFF_CLASSES",
    "DIFF_KEY",
    "EVENTS",
    "GOAL",
    "LOGGED_COLOR",
    "LOGGED_MAP",
    "LOGGED_PLAN",
    "LOGGED_PRM",
    "METRICS",
    "REPLAYED_COLOR",
    "REPLAYED_MAP",
    "REPLAYED_PLAN",
    "REPLAYED_PRM",
    "ROBOT",
    "SCAN",
    "TIMELINE",
    "WORLD",
    "BlueprintSpec",
    "Framed",
    "RerunOutputError",
    "RerunSink",
    "Seen",
    "ViewerUnavailable",
    "WebViewer",
    "event_level",
    "replay_blueprint",
    "view_blueprint",
]

BATCH_ROWS: Final = 100
"""Scan and pose rows per ``send_columns`` call (10 s of sim time at the Hokuyo's 10 Hz)."""

LOGGED_COLOR: Final[Rgba] = palette.LOGGED_PATH
REPLAYED_COLOR: Final[Rgba] = palette.REPLAYED_PATH
SCAN_COLOR: Final[Rgba] = palette.SCAN
ROBOT_COLOR: Final[Rgba] = palette.ROBOT
GOAL_COLOR: Final[Rgba] = palette.GOAL
UNKNOWN_COLOR: Final[Rgba] = palette.UNKNOWN

DIFF_CLASSES: Final[Mapping[int, tuple[str, Rgba]]] = {
    cid: (label, palette.DIFF[cid]) for cid, label in metrics.DIFF_LABELS.items()
}
"""Class id → (label, RGBA) of the map diff; id 0 (no change) is transparent."""

# Draw order in the 2-D views (higher is drawn on top).
_Z_MAP = -20.0
_Z_DIFF = -10.0
_Z_PRM_EDGES = 5.0
_Z_PRM_NODES = 6.0
_Z_LOGGED_PLAN = 20.0
_Z_REPLAYED_PLAN = 21.0
_Z_SCAN = 30.0
_Z_ROBOT = 40.0
_Z_GOAL = 45.0

_EVENT_LEVELS: Final[Mapping[str, str]] = {
    "collision": "WARN",
    "plan_failed": "WARN",
    "no_target": "WARN",
    "nodes_added": "DEBUG",
    "waypoint_reached": "DEBUG",
}

#: youBot base outline (length along x, width along y), metres, for the pose footprint.
YOUBOT_FOOTPRINT: Final = (0.58, 0.38)


def event_level(kind: str) -> str:
    """The ``TextLog`` level of an event kind: ERROR for ``*error*``, WARN for failures and
    collisions, DEBUG for the frequent ones, else INFO."""
    if "error" in kind:
        return "ERROR"
    return _EVENT_LEVELS.get(kind, "INFO")


def _map_palette() -> rr.AnnotationContext:
    """Class per ROS value: 0..100 a white → black ramp, 255 (= int8 -1) unknown."""
    infos = [
        rr.AnnotationInfo(id=v, label=f"occupancy {v}", color=(g, g, g, 255))
        for v, g in ((v, round(255 * (1 - v / 100))) for v in range(101))
    ]
    infos.append(rr.AnnotationInfo(id=255, label="unknown", color=UNKNOWN_COLOR))
    return rr.AnnotationContext(infos)


def _cell_transform(origin_xy: tuple[float, float] | ArrayLike, resolution: float) -> Any:
    """Image pixel ``(col, row)`` → world: the corner of cell (0, 0) at ``origin_xy``, one cell
    per pixel. An image draws row ``v`` at local ``y = v``, so ROS row order needs no flip."""
    ox, oy = (float(v) for v in np.asarray(origin_xy, dtype=np.float64).reshape(2))
    res = float(resolution)
    if not res > 0.0:
        raise ValueError(f"resolution must be positive, got {resolution}")
    return rr.Transform3D(translation=[ox, oy, 0.0], scale=[res, res, 1.0])


def _known_box(
    ros_grid: NDArray[np.int8], origin_xy: tuple[float, float] | ArrayLike, resolution: float
) -> tuple[float, float, float, float] | None:
    """World extent of the known cells (not -1) of a ROS grid, or None when all are unknown."""
    known = ros_grid != -1
    rows = np.flatnonzero(known.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(known.any(axis=0))
    ox, oy = (float(v) for v in np.asarray(origin_xy, dtype=np.float64).reshape(2))
    r = float(resolution)
    return (
        ox + r * float(cols[0]),
        oy + r * float(rows[0]),
        ox + r * float(cols[-1] + 1),
        oy + r * float(rows[-1] + 1),
    )


def _ns(t: float) -> np.timedelta64:
    """Seconds → ``timedelta64[ns]``, rounded (``rr.TimeColumn`` would truncate float seconds)."""
    return np.timedelta64(_ns_int(t), "ns")


def _ns_int(t: float) -> int:
    """Seconds → integer nanoseconds, rounded (the one rounding rule of this module)."""
    return round(float(t) * 1e9)


def _time_column(times_ns: list[int]) -> rr.TimeColumn:
    return rr.TimeColumn(TIMELINE, duration=np.asarray(times_ns, dtype="timedelta64[ns]"))


def _xy(points: ArrayLike, what: str) -> NDArray[np.float64]:
    p = np.asarray(points, dtype=np.float64)
    if p.size == 0:
        return np.zeros((0, 2), dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{what} must have shape (N, 2), got {p.shape}")
    return p


def _grid(arr: ArrayLike, dtype: type[np.generic], what: str) -> NDArray[Any]:
    g = np.asarray(arr)
    if g.ndim != 2 or g.size == 0:
        raise ValueError(f"{what} must be a non-empty 2-D array, got shape {g.shape}")
    if g.dtype != np.dtype(dtype):
        raise ValueError(f"{what} must be {np.dtype(dtype)}, got {g.dtype}")
    return g


class RerunSink:
    """One Rerun recording with its own stream; build it with :meth:`to_file`, :meth:`spawn` or
    :meth:`serve`.

    A :class:`~youbot_logs.replay.blueprints.Framed` blueprint is sent framed to what was logged
    (:attr:`seen`) when the recording closes; a live viewer also gets the bare layout when it
    starts (the framed one, sent last, is the active one).
    """

    def __init__(
        self, stream: rr.RecordingStream, target: str, blueprint: BlueprintSpec | None = None
    ) -> None:
        """Wrap a stream whose sink is already set; prefer :meth:`to_file` / :meth:`spawn`."""
        self._rec = stream
        self.target = target
        self._framed = blueprint if isinstance(blueprint, Framed) else None
        self.seen = Seen()
        """What has been logged, for framing the blueprint (map extents, series ranges)."""
        self._annotated: set[str] = set()
        self._series: set[str] = set()
        self._closed = False
        # Per-scan rows (scans, poses) are buffered and sent as columns, BATCH_ROWS at a time:
        # one row per instant as before, at a fraction of the cost of one ``log`` call each.
        self._scan_rows: dict[str, tuple[list[int], list[NDArray[np.float64]]]] = {}
        self._pose_rows: dict[str, tuple[list[int], list[tuple[float, float, float]]]] = {}
        self._footprints: dict[str, tuple[float, float]] = {}
        stream.set_log_time_enabled(False)
        stream.set_log_tick_enabled(False)
        stream.log(WORLD, rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)

    @staticmethod
    def _new_stream() -> rr.RecordingStream:
        return rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())

    @staticmethod
    def _send_blueprint(
        rec: rr.RecordingStream, blueprint: BlueprintSpec, *, live: bool = True
    ) -> None:
        """Send ``blueprint`` now; a framed one only to a live viewer (``live``): a file gets
        it once, framed, when it closes."""
        if isinstance(blueprint, Framed) and not live:
            return
        bp = blueprint.blueprint() if isinstance(blueprint, Framed) else blueprint
        # `save(default_blueprint=...)` stores it with make_active=False: a blueprint the viewer
        # remembers for the application id would win. send_blueprint marks it active.
        rec.send_blueprint(bp, make_active=True, make_default=True)

    @classmethod
    def to_file(
        cls,
        path: str | os.PathLike[str],
        blueprint: BlueprintSpec,
        *,
        name: str | None = None,
        serve: WebViewer | None = None,
    ) -> RerunSink:
        """Write the recording, with ``blueprint`` stored in it and made active, to ``path``
        (and stream it to the running ``serve`` viewer too, when given)."""
        if Path(path).exists() and not Path(path).is_file():
            raise RerunOutputError(f"{path}: exists and is not a regular file; choose another .rrd")
        rec = cls._new_stream()
        try:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            if serve is None:
                rec.save(Path(path))
            else:
                rec.set_sinks(rr.FileSink(Path(path)), rr.GrpcSink(serve.grpc_url))
        except (OSError, RuntimeError) as exc:  # the bindings raise RuntimeError
            raise RerunOutputError(f"cannot write the Rerun recording {path}: {exc}") from exc
        cls._send_blueprint(rec, blueprint, live=serve is not None)
        if name is not None:
            rec.send_recording_name(name)
        return cls(rec, str(path), blueprint)

    @classmethod
    def serve(
        cls, blueprint: BlueprintSpec, viewer: WebViewer, *, name: str | None = None
    ) -> RerunSink:
        """Stream the recording to a started :class:`WebViewer` (``--serve``)."""
        if not viewer.running:
            raise ViewerUnavailable("the Rerun web viewer is not running")
        rec = cls._new_stream()
        try:
            rec.connect_grpc(viewer.grpc_url)
        except (RuntimeError, OSError) as exc:  # what the bindings raise
            raise ViewerUnavailable(f"cannot reach the Rerun web viewer: {exc}") from exc
        cls._send_blueprint(rec, blueprint)
        if name is not None:
            rec.send_recording_name(name)
        return cls(rec, viewer.url, blueprint)

    @classmethod
    def spawn(
        cls, blueprint: BlueprintSpec, *, port: int = 9876, name: str | None = None
    ) -> RerunSink:
        """Start (or reuse, on ``port``) a native viewer and stream to it.

        Raises :class:`ViewerUnavailable` before starting anything when no viewer can show up
        (Linux without ``DISPLAY`` / ``WAYLAND_DISPLAY``: the viewer would not start and the data
        would be dropped silently), or when spawning fails.
        """
        check_display()
        exe = viewer_executable()
        rec = cls._new_stream()
        try:
            rr.spawn(port=port, connect=True, executable_path=exe, recording=rec)
        except (RuntimeError, OSError) as exc:  # what the bindings raise
            raise ViewerUnavailable(f"cannot start the Rerun viewer: {exc}") from exc
        cls._send_blueprint(rec, blueprint)
        if name is not None:
            rec.send_recording_name(name)
        return cls(rec, f"viewer on port {port}", blueprint)

    # ------------------------------------------------------------------ plumbing

    @property
    def stream(self) -> rr.RecordingStream:
        """The underlying stream (for callers that need an archetype not wrapped here)."""
        return self._rec

    def _at(self, t: float) -> None:
        if self._closed:
            raise RuntimeError("RerunSink is closed")
        self._rec.set_time(TIMELINE, duration=_ns(t))

    def close(self) -> None:
        """Flush everything and end the stream (an ``.rrd`` gets its footer); idempotent."""
        if self._closed:
            return
        self.flush_rows()
        self._closed = True
        if self._framed is not None:
            # The framed blueprint goes last: the one a viewer ends up with.
            self._rec.send_blueprint(
                self._framed.blueprint(self.seen), make_active=True, make_default=True
            )
        self._rec.flush()
        self._rec.disconnect()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # ------------------------------------------------------------------ maps

    def log_map(
        self,
        entity: str,
        t: float,
        ros_grid: NDArray[np.int8],
        origin_xy: tuple[float, float] | ArrayLike,
        resolution: float,
    ) -> None:
        """An occupancy grid in ROS values (int8, 0..100, -1 unknown; row 0 = lowest y).

        ``origin_xy`` is the world position of the outer corner of cell ``(0, 0)``;
        ``resolution`` the cell side in metres. Drawn as a palette image (see the module
        docstring): white free … black occupied, unknown blue-grey, hover shows the value.
        """
        g = _grid(ros_grid, np.int8, "ros_grid")
        if int(g.min()) < -1 or int(g.max()) > 100:
            raise ValueError("ros_grid values must be -1 (unknown) or 0..100")
        if entity not in self._annotated:
            self._annotated.add(entity)
            self._rec.log(entity, _map_palette(), static=True)
        self._at(t)
        transform = _cell_transform(origin_xy, resolution)
        self._rec.log(
            entity,
            rr.SegmentationImage(g.view(np.uint8), opacity=1.0, draw_order=_Z_MAP),
            transform,
        )
        box = _known_box(g, origin_xy, resolution)
        if box is not None:
            self.seen.add_box(entity, box)

    def log_diff(
        self,
        entity: str,
        t: float,
        classes: NDArray[np.uint8],
        origin_xy: tuple[float, float] | ArrayLike,
        resolution: float,
    ) -> None:
        """A per-cell diff of :data:`DIFF_CLASSES` ids (uint8, ROS row order), as one image."""
        c = _grid(classes, np.uint8, "classes")
        if entity not in self._annotated:
            self._annotated.add(entity)
            self._rec.log(
                entity,
                rr.AnnotationContext(
                    [
                        rr.AnnotationInfo(id=k, label=label, color=rgba)
                        for k, (label, rgba) in DIFF_CLASSES.items()
                    ]
                ),
                static=True,
            )
            self.log_diff_key()
        self._at(t)
        self._rec.log(
            entity,
            rr.SegmentationImage(np.ascontiguousarray(c), opacity=1.0, draw_order=_Z_DIFF),
            _cell_transform(origin_xy, resolution),
        )

    def log_diff_key(self, entity: str = DIFF_KEY) -> None:
        """The colour key of the diff classes: one labelled disc per class (static; the
        blueprints show it beside the plots). Logged with the first diff."""
        shown = [(label, rgba) for k, (label, rgba) in DIFF_CLASSES.items() if k != 0]
        at = np.asarray(key_positions(len(shown)), dtype=np.float64)
        colours = [rgba for _, rgba in shown]
        self._rec.log(entity, rr.Points2D(at, radii=0.35, colors=colours), static=True)
        # The names on points too small to see, to the right of the discs (a point's label is
        # drawn over the point): text in the class colour.
        self._rec.log(
            f"{entity}/names",
            rr.Points2D(
                at + np.array([KEY_LABEL_OFFSET, 0.0]),
                radii=0.001,
                colors=colours,
                labels=[label for label, _ in shown],
                show_labels=True,
            ),
            static=True,
        )

    # ------------------------------------------------------------------ geometry

    def log_scan(self, entity: str, t: float, points_xy: ArrayLike) -> None:
        """Laser end points in world coordinates, (N, 2); non-finite rows are dropped."""
        p = _xy(points_xy, "points_xy")
        p = p[np.isfinite(p).all(axis=1)]
        if self._closed:
            raise RuntimeError("RerunSink is closed")
        if entity not in self._scan_rows:
            self._scan_rows[entity] = ([], [])
            self._rec.log(
                entity,
                rr.Points2D.from_fields(radii=0.035, colors=[SCAN_COLOR], draw_order=_Z_SCAN),
                static=True,
            )
        times, rows = self._scan_rows[entity]
        times.append(_ns_int(t))
        rows.append(p)
        if len(times) >= BATCH_ROWS:
            self._flush_scans(entity)

    def log_pose(
        self,
        entity: str,
        t: float,
        x: float,
        y: float,
        yaw: float,
        *,
        footprint: tuple[float, float] = YOUBOT_FOOTPRINT,
    ) -> None:
        """The robot: a heading arrow from its centre plus its rectangular footprint outline."""
        if self._closed:
            raise RuntimeError("RerunSink is closed")
        if not all(np.isfinite((x, y, yaw))):
            raise ValueError(f"pose must be finite, got {(x, y, yaw)}")
        if self._footprints.get(entity, footprint) != footprint:
            self._flush_poses(entity)
        if entity not in self._pose_rows:
            self._pose_rows[entity] = ([], [])
            self._rec.log(
                entity,
                rr.Arrows2D.from_fields(radii=0.03, colors=[ROBOT_COLOR], draw_order=_Z_ROBOT),
                rr.LineStrips2D.from_fields(radii=0.015, colors=[ROBOT_COLOR], draw_order=_Z_ROBOT),
                static=True,
            )
        self._footprints[entity] = footprint
        times, rows = self._pose_rows[entity]
        times.append(_ns_int(t))
        rows.append((float(x), float(y), float(yaw)))
        self.seen.add_box(entity, (float(x), float(y), float(x), float(y)))
        if len(times) >= BATCH_ROWS:
            self._flush_poses(entity)

    def flush_rows(self) -> None:
        """Send every buffered scan and pose row now (:meth:`close` does it too)."""
        for entity in list(self._scan_rows):
            self._flush_scans(entity)
        for entity in list(self._pose_rows):
            self._flush_poses(entity)

    def _flush_scans(self, entity: str) -> None:
        times, rows = self._scan_rows[entity]
        if not times:
            return
        flat = np.concatenate(rows)  # one row per time: non-empty whenever times is
        self._rec.send_columns(
            entity,
            indexes=[_time_column(times)],
            columns=rr.Points2D.columns(positions=flat).partition([len(r) for r in rows]),
        )
        times.clear()
        rows.clear()

    def _flush_poses(self, entity: str) -> None:
        times, rows = self._pose_rows[entity]
        if not times:
            return
        length, width = self._footprints[entity]
        pose = np.asarray(rows, dtype=np.float64)
        sn, c = pmath.sincos_array(pose[:, 2])
        xy = pose[:, :2]
        hl, hw = length / 2.0, width / 2.0
        corners = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw], [hl, hw]])
        # R(yaw) p + pos for every pose at once: (T, 5, 2)
        outlines = (
            np.stack(
                [
                    corners[None, :, 0] * c[:, None] - corners[None, :, 1] * sn[:, None],
                    corners[None, :, 0] * sn[:, None] + corners[None, :, 1] * c[:, None],
                ],
                axis=2,
            )
            + xy[:, None, :]
        )
        arrow = length  # reaches half a body length past the front edge
        vectors = np.stack([arrow * c, arrow * sn], axis=1)
        self._rec.send_columns(
            entity,
            indexes=[_time_column(times)],
            columns=[
                *rr.Arrows2D.columns(origins=xy, vectors=vectors),
                *rr.LineStrips2D.columns(strips=list(outlines)),
            ],
        )
        times.clear()
        rows.clear()

    def log_path(
        self, entity: str, t: float, waypoints: ArrayLike, color: Rgba | tuple[int, int, int]
    ) -> None:
        """A path as one line strip with dots at the waypoints; an empty path clears it."""
        p = _xy(waypoints, "waypoints")
        self._at(t)
        if len(p) == 0:
            self._rec.log(entity, rr.Clear(recursive=False))
            return
        z = _Z_REPLAYED_PLAN if entity == REPLAYED_PLAN else _Z_LOGGED_PLAN
        self._rec.log(
            entity,
            rr.LineStrips2D([p], radii=0.03, colors=[color], draw_order=z),
            rr.Points2D(p, radii=0.05, colors=[color], draw_order=z),
        )

    def log_goal(
        self, entity: str, t: float, goal_xy: ArrayLike | None, *, label: str = "goal"
    ) -> None:
        """The current goal as a labelled dot; ``None`` clears it."""
        self._at(t)
        if goal_xy is None:
            self._rec.log(entity, rr.Clear(recursive=False))
            return
        g = np.asarray(goal_xy, dtype=np.float64).reshape(1, 2)
        self._rec.log(
            entity,
            # The label shows on hover only: a label box drawn on the map hides the map.
            rr.Points2D(
                g,
                radii=0.14,
                colors=[GOAL_COLOR],
                labels=[label],
                show_labels=False,
                draw_order=_Z_GOAL,
            ),
        )

    def log_roadmap(self, entity: str, t: float, nodes: ArrayLike, edges: ArrayLike) -> None:
        """A PRM: ``nodes`` (M, 2) world points at ``entity/nodes``, ``edges`` (E, 2) indices at
        ``entity/edges`` (one segment each)."""
        n = _xy(nodes, "nodes")
        e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        if e.size and (e.min() < 0 or e.max() >= len(n)):
            raise ValueError(f"edge index out of range for {len(n)} nodes")
        self._at(t)
        self._rec.log(
            f"{entity}/nodes",
            rr.Points2D(n, radii=0.07, colors=[palette.PRM_NODE], draw_order=_Z_PRM_NODES),
        )
        self._rec.log(
            f"{entity}/edges",
            rr.LineStrips2D(
                list(n[e]) if e.size else [],
                radii=0.012,
                colors=[palette.PRM_EDGE],
                draw_order=_Z_PRM_EDGES,
            ),
        )

    # ------------------------------------------------------------------ events, metrics

    def log_event(
        self, t: float, kind: str, text: str, *, level: str | None = None, entity: str = EVENTS
    ) -> None:
        """An event at ``entity`` (``events``) as one readable line, ``kind: summary``
        (:func:`youbot_logs.replay.events.event_line`); when ``text`` is a JSON object (the logged
        details) it is kept beside the line as the ``details`` component. The level defaults to
        :func:`event_level` of ``kind``."""
        self._at(t)
        line = rr.TextLog(event_line(kind, text), level=level or event_level(kind))
        if parse_details(text) is None:
            self._rec.log(entity, line)
        else:
            self._rec.log(entity, line, rr.AnyValues(details=text))

    def log_trajectory(self, entity: str, t: float, xy: ArrayLike, color: Rgba) -> None:
        """The path driven so far, as one line strip (replaces the previous one)."""
        p = _xy(xy, "xy")
        if len(p) < 2:
            return
        self._at(t)
        self._rec.log(
            entity, rr.LineStrips2D([p], radii=0.025, colors=[color], draw_order=_Z_LOGGED_PLAN)
        )

    def log_scalars(
        self, entity_prefix: str, times: ArrayLike, columns: Mapping[str, ArrayLike]
    ) -> None:
        """Metric time series: one ``send_columns`` call per series ``entity_prefix/name``.

        ``times`` (T,) in seconds; each column (T,) of floats (NaN leaves a gap).
        """
        tt = np.asarray(times, dtype=np.float64).reshape(-1)
        if not np.isfinite(tt).all():
            raise ValueError("times must be finite")
        index = rr.TimeColumn(
            TIMELINE, duration=np.rint(tt * 1e9).astype(np.int64).astype("timedelta64[ns]")
        )
        if self._closed:
            raise RuntimeError("RerunSink is closed")
        for name, values in columns.items():
            v = np.asarray(values, dtype=np.float64).reshape(-1)
            if v.shape != tt.shape:
                raise ValueError(f"series {name!r} has {v.size} values for {tt.size} times")
            path = f"{entity_prefix}/{name}"
            if path not in self._series:
                self._series.add(path)
                style = palette.series_style(name)
                self._rec.log(
                    path,
                    rr.SeriesLines(colors=[style.colour], widths=[style.width], names=[name]),
                    static=True,
                )
            finite = v[np.isfinite(v)]
            if finite.size:
                self.seen.add_values(path, float(finite.min()), float(finite.max()))
            self._rec.send_columns(path, indexes=[index], columns=rr.Scalars.columns(scalars=v))
