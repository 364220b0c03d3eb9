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

Rows go out as columns. Scans, poses, map and diff images, paths, goals and events are
buffered per entity and sent with ``send_columns`` (:data:`BATCH_ROWS` rows, or
:data:`IMAGE_BATCH_BYTES` of pixels, at a time; everything at :meth:`RerunSink.close`; on a live
stream within :data:`LIVE_LATENCY_S`): the file holds the very rows one ``log`` call per row
would give (same times, components and order of rows sharing an instant), in fewer chunks, at
a fraction of the cost of building each archetype in Python.

Why not ``rr.GridMap`` (rerun-sdk 0.41 has it, with the ``RvizMap`` colormap, and its docs list
the 2-D view)? Its visualizer is a 3-D one: in a ``Spatial2DView`` without a pinhole the viewer
draws nothing and reports "3D visualizers require a pinhole at the origin of the 2D view"
(checked with the 0.41 viewer, headless). It would also need a vertical flip: it draws image row
0 at the top (highest y) of the grid, ROS row 0 is the lowest y.
"""

from __future__ import annotations

import functools
import math
import os
import time
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, Final, Self

import numpy as np
import pyarrow as pa
import rerun as rr
from numpy.typing import ArrayLike, NDArray

from youbot_logs import metrics, pmath
from youbot_logs.errors import RerunOutputError, ViewerUnavailable
from youbot_logs.outputs import fault_cause
from youbot_logs.replay.display import columns as cols
from youbot_logs.replay.display import palette, rrd_file
from youbot_logs.replay.display.blueprints import (
    COUNT_SERIES,
    KEY_LABEL_OFFSET,
    BlueprintSpec,
    Framed,
    Seen,
    key_positions,
    live_blueprint,
    replay_blueprint,
    view_blueprint,
)
from youbot_logs.replay.display.entities import (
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
from youbot_logs.replay.display.events import event_line_of, parse_details
from youbot_logs.replay.display.palette import Rgba
from youbot_logs.replay.display.rrd_file import stuck_recordings
from youbot_logs.replay.display.viewer import (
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
    "live_blueprint",
    "open_recordings",
    "replay_blueprint",
    "stuck_recordings",
    "view_blueprint",
]

_OPEN: set[RerunSink] = set()
"""Every :class:`RerunSink` not closed yet (strong references: a sink dropped unclosed keeps the
process from ending early, see :func:`open_recordings`)."""


def open_recordings() -> int:
    """How many recordings of this process are not closed: while one is, its stream may still
    have rows on their way, so the process must end through the interpreter's teardown (which
    flushes them); with none, every row is written (:meth:`RerunSink.close` waits for that)."""
    return len(_OPEN)


BATCH_ROWS: Final = 1000
"""Scan and pose rows per ``send_columns`` call (100 s of sim time at the Hokuyo's 10 Hz: a
call's cost is mostly the SDK's per-call work, 2-3 ms, so fewer and longer calls; a live stream
sends sooner, after :data:`LIVE_LATENCY_S`); also the most image rows (maps, diffs) or event
rows per call."""

IMAGE_BATCH_BYTES: Final = 4 << 20
"""Image rows of one entity are sent once their pixels reach this many bytes (64 instants of a
250 x 250 grid; 4 of a 1,000 x 1,000 one), or :data:`BATCH_ROWS` rows."""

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


@functools.cache
def _series_style(name: str) -> tuple[Any, ...]:
    """The palette style of the series ``name`` as the static components of its entity: a line
    (colour, width, name), plus markers for a series that has them (both visualizers then draw
    it). A plot draws its series in the style their recording gives them."""
    style = palette.series_style(name)
    line = rr.SeriesLines(colors=[style.colour], widths=[style.width], names=[name])
    if style.marker is None:
        return (line,)
    return (
        line,
        rr.SeriesPoints(
            colors=[style.colour],
            markers=[rr.components.MarkerShape[style.marker]],
            marker_sizes=[style.marker_size],
            names=[name],
        ),
    )


@functools.cache
def _map_palette() -> rr.AnnotationContext:
    """Class per ROS value: 0..100 a white → black ramp, 255 (= int8 -1) unknown (built once
    a process: 102 classes, a few milliseconds; every map entity of every file logs it)."""
    infos = [
        rr.AnnotationInfo(id=v, label=f"occupancy {v}", color=(g, g, g, 255))
        for v, g in ((v, round(255 * (1 - v / 100))) for v in range(101))
    ]
    infos.append(rr.AnnotationInfo(id=255, label="unknown", color=UNKNOWN_COLOR))
    return rr.AnnotationContext(infos)


LIVE_LATENCY_S: Final = 0.5
"""On a live stream (a viewer), the longest a buffered row waits before it is sent (wall clock)."""


def _row_columns(kind: str, payloads: list[Any]) -> list[Any]:
    """The columns of a run of buffered rows of one ``kind``: the components ``log`` would
    have written for each row.

    ``clear``: ``Clear(recursive=False)``. ``path`` (points, rgba, draw order): a line strip
    through the points (radius 0.03) and a dot at each (radius 0.05). ``goal`` (x, y, label): a
    dot of radius 0.14 whose label shows on hover only (a label box drawn on the map hides the
    map). ``text`` (line, level): a ``TextLog``; ``text+details`` (line, level, JSON): the same
    and the JSON as the ``details`` component.
    """
    n = len(payloads)
    if kind == "clear":
        return [*rr.Clear.columns(is_recursive=[False] * n)]
    if kind == "path":
        points = [p for p, _, _ in payloads]
        lengths = [len(p) for p in points]
        colors = np.asarray([c for _, c, _ in payloads], dtype=np.uint8)
        z = np.asarray([d for _, _, d in payloads], dtype=np.float32)
        flat = np.concatenate(points)
        return [
            *rr.LineStrips2D.columns(
                strips=cols.strips(flat, np.concatenate([[0], np.cumsum(lengths)])),
                radii=np.full(n, 0.03, dtype=np.float32),
                colors=colors,
                draw_order=z,
            ),
            *rr.Points2D.columns(positions=flat).partition(lengths),
            *rr.Points2D.columns(
                radii=np.full(n, 0.05, dtype=np.float32), colors=colors, draw_order=z
            ),
        ]
    if kind == "goal":
        return [
            *rr.Points2D.columns(
                positions=np.asarray([(x, y) for x, y, _ in payloads], dtype=np.float64),
                radii=np.full(n, 0.14, dtype=np.float32),
                colors=np.asarray([cols.rgba(GOAL_COLOR)] * n, dtype=np.uint8),
                labels=[label for _, _, label in payloads],
                show_labels=[False] * n,
                draw_order=np.full(n, _Z_GOAL, dtype=np.float32),
            )
        ]
    if kind in ("text", "text+details"):
        out = [*rr.TextLog.columns(text=[p[0] for p in payloads], level=[p[1] for p in payloads])]
        if kind == "text+details":
            out.extend(rr.AnyValues.columns(details=[p[2] for p in payloads]))
        return out
    raise ValueError(f"unknown row kind {kind!r}")


class RerunSink:
    """One Rerun recording with its own stream; build it with :meth:`to_file`, :meth:`spawn` or
    :meth:`serve`.

    A :class:`~youbot_logs.replay.display.blueprints.Framed` blueprint is sent framed to what was
    logged
    (:attr:`seen`) when the recording closes; a live viewer also gets the bare layout when it
    starts (the framed one, sent last, is the active one).
    """

    def __init__(
        self,
        stream: rr.RecordingStream,
        target: str,
        blueprint: BlueprintSpec | None = None,
        *,
        live: bool = True,
    ) -> None:
        """Wrap a stream whose sink is already set; prefer :meth:`to_file` / :meth:`spawn`.

        ``live``: a viewer watches the stream, so buffered rows wait at most
        :data:`LIVE_LATENCY_S` (wall clock); a file alone takes them in full batches."""
        self._rec = stream
        self.target = target
        self._framed = blueprint if isinstance(blueprint, Framed) else None
        self.seen = Seen()
        """What has been logged, for framing the blueprint (map extents, series ranges)."""
        self._annotated: set[str] = set()
        self._series: set[str] = set()
        self._closed = False
        # Per-scan rows (scans, poses) and per-instant images (maps, diffs) are buffered and
        # sent as columns, BATCH_ROWS (or IMAGE_BATCH_BYTES) at a time: one row per instant as
        # with ``log``, at a fraction of the cost of one ``log`` call each.
        self._scan_rows: dict[str, tuple[list[int], list[NDArray[np.floating[Any]]]]] = {}
        self._pose_rows: dict[str, tuple[list[int], list[tuple[float, float, float]]]] = {}
        self._footprints: dict[str, tuple[float, float]] = {}
        self._image_rows: dict[str, cols.ImageRows] = {}
        # Other rows (paths, goals, events), per entity: (time ns, kind, payload).
        self._rows: dict[str, list[tuple[int, str, Any]]] = {}
        self._live = live
        self.latency_s = LIVE_LATENCY_S
        """On a live stream, the longest a buffered row waits (wall seconds): fewer, larger
        sends when longer (a recording watched live sends every second)."""
        self._oldest: float | None = None
        self._file: Path | None = None
        """The ``.rrd`` a :meth:`to_file` sink writes (its write faults are checked on close)."""
        _OPEN.add(self)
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
            raise RerunOutputError(f"{path}: cannot write ({fault_cause(exc)})") from None
        cls._send_blueprint(rec, blueprint, live=serve is not None)
        if name is not None:
            rec.send_recording_name(name)
        sink = cls(rec, str(path), blueprint, live=serve is not None)
        sink._file = Path(path)
        return sink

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
    def connect(cls, blueprint: BlueprintSpec, url: str, *, name: str | None = None) -> RerunSink:
        """Stream the recording to a viewer or proxy already listening at ``url`` (``rerun+http
        ://HOST:PORT/proxy``): the caller checks that something answers there first, the SDK
        would wait for it."""
        rec = cls._new_stream()
        try:
            rec.connect_grpc(url)
        except (RuntimeError, OSError, ValueError) as exc:  # what the bindings raise
            raise ViewerUnavailable(f"cannot stream to {url}: {exc}") from exc
        cls._send_blueprint(rec, blueprint)
        if name is not None:
            rec.send_recording_name(name)
        return cls(rec, url, blueprint)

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
        self._rec.set_time(TIMELINE, duration=cols.ns(t))

    def reframe(self) -> None:
        """Send the :class:`Framed` blueprint framed to what :attr:`seen` holds now (a live
        viewer: e.g. the scene's extent known at the start), and make it the active one."""
        if self._framed is not None and not self._closed:
            self._rec.send_blueprint(
                self._framed.blueprint(self.seen), make_active=True, make_default=True
            )

    def close(self, timeout_s: float | None = None) -> bool:
        """Flush everything and end the stream (an ``.rrd`` gets its footer); idempotent.

        ``timeout_s``: wait at most this long for the rows to go out (a live viewer that is
        slow or gone); whether everything went out."""
        if self._closed:
            return True
        self.flush_rows()
        self._closed = True
        if self._framed is not None:
            # The framed blueprint goes last: the one a viewer ends up with.
            self._rec.send_blueprint(
                self._framed.blueprint(self.seen), make_active=True, make_default=True
            )
        sent = True
        try:
            if self._file is not None:
                rrd_file.flush_to_file(self._rec, self._file)
            elif timeout_s is None:
                self._rec.flush()
            else:
                try:
                    self._rec.flush(timeout_sec=timeout_s)
                except RuntimeError:  # "Flush timed out - not all log messages were sent"
                    sent = False
            self._rec.disconnect()
        finally:
            _OPEN.discard(self)
        return sent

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
        The row is buffered (a copy) and sent with the next ones as columns.
        """
        g = cols.grid(ros_grid, np.int8, "ros_grid")
        if int(g.min()) < -1 or int(g.max()) > 100:
            raise ValueError("ros_grid values must be -1 (unknown) or 0..100")
        self.map_row(entity, t, g.shape, origin_xy, resolution)[...] = g

    def map_row(
        self,
        entity: str,
        t: float,
        shape: tuple[int, ...],
        origin_xy: tuple[float, float] | ArrayLike,
        resolution: float,
    ) -> NDArray[np.int8]:
        """:meth:`log_map` for a caller that writes the grid itself: the row's ROS values,
        ``shape`` (int8, uninitialised), to be filled at once (before the next call on this
        sink) with values -1 or 0..100, which are not checked."""
        if entity not in self._annotated:
            self._annotated.add(entity)
            self._rec.log(entity, _map_palette(), static=True)
        return self._image_row(entity, t, shape, origin_xy, resolution, _Z_MAP, True).view(np.int8)

    def log_diff(
        self,
        entity: str,
        t: float,
        classes: NDArray[np.uint8],
        origin_xy: tuple[float, float] | ArrayLike,
        resolution: float,
    ) -> None:
        """A per-cell diff of :data:`DIFF_CLASSES` ids (uint8, ROS row order), as one image
        (buffered, as :meth:`log_map`)."""
        c = cols.grid(classes, np.uint8, "classes")
        cells = cols.cells_of(origin_xy, resolution)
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
        self._image_row(entity, t, c.shape, cells[:2], cells[2], _Z_DIFF, False)[...] = c

    def _image_row(
        self,
        entity: str,
        t: float,
        shape: tuple[int, ...],
        origin_xy: tuple[float, float] | ArrayLike,
        resolution: float,
        draw_order: float,
        known_box: bool,
    ) -> NDArray[np.uint8]:
        """A new buffered image row, ``shape`` pixels for the caller to write: a
        ``SegmentationImage`` (opacity 1) and its cell transform (translation = ``origin_xy``,
        scale = ``resolution``), the row ``log`` would have written at ``t``. A full buffer is
        sent before the row is added, never after (its pixels are not written yet)."""
        if self._closed:
            raise RuntimeError("RerunSink is closed")
        if len(shape) != 2:
            raise ValueError(f"an image row needs a 2-D shape, got {shape}")
        cells = cols.cells_of(origin_xy, resolution)
        self._buffered()
        rows = self._image_rows.get(entity)
        if rows is not None and (rows.draw_order != draw_order or rows.known_box != known_box):
            self._flush_images(entity)
            rows = None
        if rows is None:
            rows = self._image_rows[entity] = cols.ImageRows(
                draw_order, known_box, IMAGE_BATCH_BYTES
            )
        elif rows.times and (
            len(rows.times) >= BATCH_ROWS or not rows.fits(int(shape[0]) * int(shape[1]))
        ):
            self._flush_images(entity)
        return rows.reserve(cols.ns_int(t), (int(shape[0]), int(shape[1])), cells)

    def _flush_images(self, entity: str) -> None:
        rows = self._image_rows.get(entity)
        if rows is None or not rows.times:
            return
        # The rows' pixels as one arrow list array over the flat buffer (no copy in Python).
        blobs: Any = pa.ListArray.from_arrays(
            pa.array(np.asarray(rows.offsets, dtype=np.int32)),
            pa.array(rows.pixels[: rows.offsets[-1]]),
            type=cols.BLOB_TYPE,
        )
        self._rec.send_columns(
            entity,
            indexes=[cols.time_column(rows.times)],
            columns=cols.image_columns(blobs, rows.shapes, rows.cells, rows.draw_order),
        )
        if rows.known_box:
            self._frame_known(entity, rows)
        rows.clear()

    def _frame_known(self, entity: str, rows: cols.ImageRows) -> None:
        """Add the extent of the known cells of the buffered rows to :attr:`seen`: the union
        of the rows' boxes, from one mask per run of rows on the same grid."""
        start, n = 0, len(rows.times)
        while start < n:
            end = start + 1
            key = (rows.shapes[start], rows.cells[start])
            while end < n and (rows.shapes[end], rows.cells[end]) == key:
                end += 1
            # A cell known in some row: the run's rows lie back to back in the buffer, and the
            # least value over them is 255 (unknown) only where every row has 255.
            h, w = rows.shapes[start]
            block = rows.pixels[rows.offsets[start] : rows.offsets[end]].reshape(end - start, h, w)
            box = cols.known_extent(block.min(axis=0) != 255, rows.cells[start])
            if box is not None:
                self.seen.add_box(entity, box)
            start = end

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

    def log_scan(self, entity: str, t: float, points_xy: ArrayLike, *, copy: bool = True) -> None:
        """Laser end points in world coordinates, (N, 2); non-finite rows are dropped.

        The points are buffered until their batch is sent: ``copy=False`` keeps the caller's
        array itself (which must then stay unchanged)."""
        self.log_scans(entity, (t,), (points_xy,), copy=copy)

    def log_scans(
        self,
        entity: str,
        times: Sequence[float],
        points: Sequence[ArrayLike],
        *,
        copy: bool = True,
    ) -> None:
        """:meth:`log_scan` for a run of scans at once: ``points[k]`` at ``times[k]`` (float64,
        or float32 as Rerun stores them)."""
        if self._closed:
            raise RuntimeError("RerunSink is closed")
        if entity not in self._scan_rows:
            self._scan_rows[entity] = ([], [])
            self._rec.log(
                entity,
                rr.Points2D.from_fields(radii=0.035, colors=[SCAN_COLOR], draw_order=_Z_SCAN),
                static=True,
            )
        buf_t, buf_p = self._scan_rows[entity]
        for t, points_xy in zip(times, points, strict=True):
            p = cols.points_xy(points_xy, "points_xy")
            buf_t.append(cols.ns_int(t))
            # Non-finite rows are dropped when the batch goes out (one check for all its rows).
            buf_p.append(p.copy() if copy and p is points_xy else p)
            if len(buf_t) >= BATCH_ROWS:
                self._flush_scans(entity)  # empties the buffers in place
        self._buffered()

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
        self.log_poses(entity, (t,), ((x, y, yaw),), footprint=footprint)

    def log_poses(
        self,
        entity: str,
        times: Sequence[float],
        poses: Sequence[tuple[float, float, float]],
        *,
        footprint: tuple[float, float] = YOUBOT_FOOTPRINT,
    ) -> None:
        """:meth:`log_pose` for a run of poses at once: ``poses[k]`` (x, y, yaw) at ``times[k]``."""
        if self._closed:
            raise RuntimeError("RerunSink is closed")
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
        buf_t, buf_p = self._pose_rows[entity]
        isfinite = math.isfinite
        for t, (x, y, yaw) in zip(times, poses, strict=True):
            x, y, yaw = float(x), float(y), float(yaw)
            if not (isfinite(x) and isfinite(y) and isfinite(yaw)):
                raise ValueError(f"pose must be finite, got {(x, y, yaw)}")
            buf_t.append(cols.ns_int(t))
            buf_p.append((x, y, yaw))
            if len(buf_t) >= BATCH_ROWS:
                self._flush_poses(entity)  # empties the buffers in place
        self._buffered()

    def flush_rows(self) -> None:
        """Send every buffered row (scans, poses, images) now (:meth:`close` does it too)."""
        for entity in list(self._scan_rows):
            self._flush_scans(entity)
        for entity in list(self._pose_rows):
            self._flush_poses(entity)
        for entity in list(self._image_rows):
            self._flush_images(entity)
        for entity in list(self._rows):
            self._flush_row_buffer(entity)
        self._oldest = None

    def _add_row(self, entity: str, t: float, kind: str, payload: Any) -> None:
        """Buffer one row of ``entity`` (``kind`` and its ``payload``, see :meth:`_row_columns`)."""
        if self._closed:
            raise RuntimeError("RerunSink is closed")
        rows = self._rows.setdefault(entity, [])
        rows.append((cols.ns_int(t), kind, payload))
        if len(rows) >= BATCH_ROWS:
            self._flush_row_buffer(entity)
        else:
            self._buffered()

    def _buffered(self) -> None:
        """A row was buffered: on a live stream, send every buffer once the oldest row has
        waited :data:`LIVE_LATENCY_S` (a viewer shows what happened, a moment later)."""
        if not self._live:
            return
        now = time.monotonic()
        if self._oldest is None:
            self._oldest = now
        elif now - self._oldest > self.latency_s:
            self.flush_rows()

    def _flush_row_buffer(self, entity: str) -> None:
        """Send the buffered rows of ``entity``: one ``send_columns`` per run of rows of one
        kind, in order (so rows at one instant keep their order)."""
        rows = self._rows.get(entity)
        if not rows:
            return
        start = 0
        while start < len(rows):
            kind = rows[start][1]
            end = start + 1
            while end < len(rows) and rows[end][1] == kind:
                end += 1
            run = rows[start:end]
            self._rec.send_columns(
                entity,
                indexes=[cols.time_column([r[0] for r in run])],
                columns=_row_columns(kind, [r[2] for r in run]),
            )
            start = end
        rows.clear()

    def _flush_scans(self, entity: str) -> None:
        times, rows = self._scan_rows[entity]
        if not times:
            return
        flat = np.concatenate(rows)  # one row per time: non-empty whenever times is
        if not math.isfinite(float(flat.sum())):  # a point is not finite (or the sum overflowed)
            rows = [r[np.isfinite(r).all(axis=1)] for r in rows]
            flat = np.concatenate(rows)
        # The positions column partitioned by scan directly: ``Points2D.columns(...)`` would
        # first split it into one-point rows (an offset per point), then ``partition`` again.
        offsets = np.zeros(len(rows) + 1, dtype=np.int32)
        np.cumsum([len(r) for r in rows], dtype=np.int32, out=offsets[1:])
        self._rec.send_columns(
            entity,
            indexes=[cols.time_column(times)],
            columns=[
                rr.ComponentColumn(b.component_descriptor(), b, offsets=offsets)
                for b in rr.Points2D.from_fields(positions=flat).as_component_batches()
            ],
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
        lo, hi = xy.min(axis=0), xy.max(axis=0)  # the union of the poses' point boxes
        self.seen.add_box(entity, (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])))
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
            indexes=[cols.time_column(times)],
            columns=[
                *rr.Arrows2D.columns(origins=xy, vectors=vectors),
                *rr.LineStrips2D.columns(
                    strips=cols.strips(outlines.reshape(-1, 2), np.arange(len(outlines) + 1) * 5)
                ),
            ],
        )
        times.clear()
        rows.clear()

    def log_path(
        self, entity: str, t: float, waypoints: ArrayLike, color: Rgba | tuple[int, int, int]
    ) -> None:
        """A path as one line strip with dots at the waypoints; an empty path clears it
        (buffered, sent with the next rows of ``entity`` as columns)."""
        p = cols.xy(waypoints, "waypoints")
        if len(p) == 0:
            self._add_row(entity, t, "clear", None)
            return
        z = _Z_REPLAYED_PLAN if entity == REPLAYED_PLAN else _Z_LOGGED_PLAN
        self._add_row(entity, t, "path", (p.copy() if p is waypoints else p, cols.rgba(color), z))

    def log_goal(
        self, entity: str, t: float, goal_xy: ArrayLike | None, *, label: str = "goal"
    ) -> None:
        """The current goal as a labelled dot; ``None`` clears it (buffered, as paths)."""
        if goal_xy is None:
            self._add_row(entity, t, "clear", None)
            return
        g = np.asarray(goal_xy, dtype=np.float64).reshape(2)
        self._add_row(entity, t, "goal", (float(g[0]), float(g[1]), str(label)))

    def log_roadmap(self, entity: str, t: float, nodes: ArrayLike, edges: ArrayLike) -> None:
        """A PRM: ``nodes`` (M, 2) world points at ``entity/nodes``, ``edges`` (E, 2) indices at
        ``entity/edges`` (one segment each)."""
        n = cols.xy(nodes, "nodes")
        e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        if e.size and (e.min() < 0 or e.max() >= len(n)):
            raise ValueError(f"edge index out of range for {len(n)} nodes")
        self._at(t)
        self._rec.log(
            f"{entity}/nodes",
            rr.Points2D(n, radii=0.07, colors=[palette.PRM_NODE], draw_order=_Z_PRM_NODES),
        )
        # The edges as one arrow array of two-point strips (the very column a list of (2, 2)
        # arrays gives, without converting each strip in Python: 1,000 edges took ~0.1 s).
        self._rec.log(
            f"{entity}/edges",
            rr.LineStrips2D(
                cols.strips(n[e].reshape(-1, 2), np.arange(0, 2 * len(e) + 1, 2)) if e.size else [],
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
        (:func:`youbot_logs.replay.display.events.event_line`); when ``text`` is a JSON object (the
        logged
        details) it is kept beside the line as the ``details`` component. The level defaults to
        :func:`event_level` of ``kind``. Buffered, sent with the next events as columns."""
        details = parse_details(text)
        line = (event_line_of(kind, text, details), level or event_level(kind))
        if details is None:
            self._add_row(entity, t, "text", line)
        else:
            self._add_row(entity, t, "text+details", (*line, text))

    def log_trajectory(self, entity: str, t: float, xy: ArrayLike, color: Rgba) -> None:
        """The path driven so far, as one line strip (replaces the previous one)."""
        p = cols.xy(xy, "xy")
        if len(p) < 2:
            return
        self._at(t)
        self._rec.log(
            entity, rr.LineStrips2D([p], radii=0.025, colors=[color], draw_order=_Z_LOGGED_PLAN)
        )

    def log_scalars(
        self, entity_prefix: str, times: ArrayLike, columns: Mapping[str, ArrayLike]
    ) -> None:
        """Metric time series: one ``send_columns`` call per series ``entity_prefix/name``,
        whose first call also logs its palette style (line, and markers for some) as static.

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
                self._rec.log(path, *_series_style(name), static=True)
            finite = v[np.isfinite(v)]
            if finite.size:
                self.seen.add_values(path, float(finite.min()), float(finite.max()))
            self._rec.send_columns(path, indexes=[index], columns=rr.Scalars.columns(scalars=v))
