"""Default Rerun blueprints: views that open on the answer.

A blueprint here is built twice: once when a recording starts (the layout, so a viewer that
watches it live has its views at once) and once when it closes, from what the recording turned
out to hold (:class:`Seen`): map views framed to the explored area with a margin, plot axes with
room for their legends. :class:`Framed` carries the builder;
:class:`youbot_logs.replay.display.rerun_out.RerunSink` calls it with what it logged and sends the
result
last, so it is the active blueprint.

What every default blueprint does:

- **map views** framed to the explored area (known cells of the maps, and the robot's poses)
  plus :data:`MARGIN_M` and :data:`MARGIN_SHARE` on each side; the views of one recording share
  the same bounds, so logged | replayed | diff line up cell for cell;
- **time**: the cursor at the end of the session, nothing playing (``play_state = following``:
  the cursor goes to the last instant as the data arrives and stays there once it is loaded);
- **plots** show the whole session on their time axes (not Rerun's ±30 s window around the
  cursor for data over 60 s), one idea each, coloured from
  :mod:`youbot_logs.replay.display.palette` (a series carries its style in the recording, logged
  with
  it: no blueprint override per series), a legend
  only where a plot has two or more series and in a corner the axis range leaves empty;
- the **diff key**: a small view of the diff classes' colours with their names.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Final

import rerun as rr
import rerun.blueprint as rrb
from rerun.encodings import TimeRange, TimeRangeBoundary

from youbot_logs import metrics
from youbot_logs.replay.display.entities import (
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
    ROBOT,
    SCAN,
    TIMELINE,
)

Box = tuple[float, float, float, float]
"""World-frame ``(x_min, y_min, x_max, y_max)`` in metres."""

MARGIN_M: Final = 0.5
MARGIN_SHARE: Final = 0.04
"""Each side of a framed map view: this many metres plus this share of the larger side."""

PLAY_STATE: Final = "following"
WHOLE_SESSION: Final = TimeRange(
    start=TimeRangeBoundary.infinite(), end=TimeRangeBoundary.infinite()
)


@dataclass
class Seen:
    """What a recording holds, for framing its views: filled by the sink as it logs.

    ``boxes``: entity path → world extent of what it drew (known map cells, poses);
    ``values``: series entity path → (min, max) of its finite values.
    """

    boxes: dict[str, Box] = field(default_factory=dict)
    values: dict[str, tuple[float, float]] = field(default_factory=dict)

    def add_box(self, entity: str, box: Box) -> None:
        old = self.boxes.get(entity)
        self.boxes[entity] = box if old is None else union(old, box)

    def add_values(self, path: str, lo: float, hi: float) -> None:
        old = self.values.get(path)
        self.values[path] = (lo, hi) if old is None else (min(old[0], lo), max(old[1], hi))

    def extent(self, prefixes: Iterable[str]) -> Box | None:
        """The union of the boxes of every entity at or under one of ``prefixes``."""
        pre = tuple(prefixes)
        boxes = [
            b for e, b in self.boxes.items() if any(e == p or e.startswith(f"{p}/") for p in pre)
        ]
        if not boxes:
            return None
        out = boxes[0]
        for b in boxes[1:]:
            out = union(out, b)
        return out

    def value_range(self, paths: Iterable[str]) -> tuple[float, float] | None:
        got = [self.values[p] for p in paths if p in self.values]
        if not got:
            return None
        return min(lo for lo, _ in got), max(hi for _, hi in got)


def union(a: Box, b: Box) -> Box:
    return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))


def framed(box: Box) -> Box:
    """``box`` grown by the margin on every side."""
    m = MARGIN_M + MARGIN_SHARE * max(box[2] - box[0], box[3] - box[1])
    return (box[0] - m, box[1] - m, box[2] + m, box[3] + m)


def visual_bounds(box: Box | None) -> rrb.VisualBounds2D | None:
    """Bounds of a 2-D view with origin ``/`` that show the world ``box`` plus the margin.

    The views draw +y downwards and ``world`` is flipped (y → −y, see
    :mod:`youbot_logs.replay.display.rerun_out`), so world y ∈ [a, b] is view y ∈ [−b, −a].
    """
    if box is None:
        return None
    x0, y0, x1, y1 = framed(box)
    return rrb.VisualBounds2D(x_range=[x0, x1], y_range=[-y1, -y0])


class Framed:
    """A blueprint built from what the recording holds (see the module docstring)."""

    def __init__(self, build: Callable[[Seen], rrb.Blueprint]) -> None:
        self._build = build

    def blueprint(self, seen: Seen | None = None) -> rrb.Blueprint:
        return self._build(seen if seen is not None else Seen())


BlueprintSpec = rrb.Blueprint | Framed
"""What a sink accepts: a fixed blueprint, or one to frame once the data is known."""


def panels(*views: rrb.Container | rrb.View) -> rrb.Blueprint:
    return rrb.Blueprint(
        *views,
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed", play_state=PLAY_STATE),
    )


# ---------------------------------------------------------------------- plots


@dataclass(frozen=True)
class Plot:
    """One time-series view: a title, its series (metric names under ``metrics/``), where the
    legend goes (None: no legend; the title names the one series, or the key the colours), and
    the bounds the axis must include (``[0, 1]`` for rates)."""

    title: str
    series: tuple[str, ...]
    legend: str | None = None  # a Corner2D name, "LeftTop", "RightBottom", ...
    floor: tuple[float, float] | None = None
    min_span: float = 0.02

    def paths(self, prefix: str = METRICS) -> list[str]:
        return [f"{prefix}/{s}" for s in self.series]


_COUNT_CLASSES: Final = tuple(
    metrics.diff_column(c) for c in sorted(metrics.DIFF_LABELS) if c != metrics.DIFF_SAME
)
COUNT_SERIES: Final = ("cells_changed", *_COUNT_CLASSES)
"""The cell-count series of the replay metrics (the rest lie in [0, 1])."""

REPLAY_PLOTS: Final = (
    Plot("Cells changed (colours: diff key)", COUNT_SERIES, min_span=10.0),
    Plot("Occupied IoU logged / replayed", ("occupied_iou",)),
    Plot("Max |Δp| logged → replayed", ("max_abs_dp",)),
    Plot("Coverage", ("coverage_logged", "coverage_replayed"), legend="RightBottom"),
    Plot("False-free rate", ("false_free_logged", "false_free_replayed"), legend="LeftTop"),
    Plot("Accuracy", ("accuracy_logged", "accuracy_replayed"), legend="RightBottom"),
    Plot(
        "Pose error: APE RMSE so far, m",
        ("ape_rmse_m_logged", "ape_rmse_m_replayed"),
        legend="LeftTop",
        min_span=0.01,
    ),
)

_LEGEND_ROOM: Final = 0.6
"""A legend's corner gets this share of the data's span as empty axis room."""


def _axis(plot: Plot, seen: Seen, prefix: str) -> rrb.ScalarAxis | None:
    got = seen.value_range(plot.paths(prefix))
    if got is None:
        return None
    lo, hi = got
    if plot.floor is not None:
        lo, hi = min(lo, plot.floor[0]), max(hi, plot.floor[1])
    span = max(hi - lo, plot.min_span)
    mid = 0.5 * (lo + hi)
    lo, hi = min(lo, mid - 0.5 * span), max(hi, mid + 0.5 * span)
    pad = 0.06 * span
    below = above = pad
    if plot.legend is not None and len(plot.series) > 1:
        if "Bottom" in plot.legend:
            below += _LEGEND_ROOM * span
        else:
            above += _LEGEND_ROOM * span
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return None
    return rrb.ScalarAxis(range=(lo - below, hi + above), zoom_lock=False)


def time_series_view(
    plot: Plot,
    seen: Seen,
    *,
    prefix: str = METRICS,
    styles: Mapping[str, list[rr.AsComponents]] | None = None,
) -> rrb.TimeSeriesView:
    """A plot of ``plot.series`` over the whole session. The series draw in the style their
    recording gives them (:meth:`~youbot_logs.replay.display.rerun_out.RerunSink.log_scalars` logs
    each
    one's palette style with it); ``styles`` overrides that per entity path."""
    overrides = dict(styles) if styles is not None else {}
    legend = (
        rrb.PlotLegend(corner=rrb.components.Corner2D[plot.legend], visible=True)
        if plot.legend is not None and len(plot.series) > 1
        else rrb.PlotLegend(visible=False)
    )
    return rrb.TimeSeriesView(
        origin=f"/{prefix}",
        name=plot.title,
        contents=[f"+ /{p}" for p in plot.paths(prefix)],
        overrides={p: overrides[p] for p in plot.paths(prefix) if p in overrides},  # type: ignore[misc]
        axis_x=rrb.TimeAxis(view_range=WHOLE_SESSION, link="Independent"),
        axis_y=_axis(plot, seen, prefix),
        plot_legend=legend,
        time_ranges=rrb.VisibleTimeRange(
            TIMELINE, start=TimeRangeBoundary.infinite(), end=TimeRangeBoundary.infinite()
        ),
    )


# ---------------------------------------------------------------------- map views


def map_view(name: str, contents: Sequence[str], box: Box | None) -> rrb.Spatial2DView:
    """A 2-D view of world ``contents`` (entity paths) framed to ``box``."""
    return rrb.Spatial2DView(
        origin="/",
        name=name,
        contents=[f"+ /{p}/**" for p in contents],
        visual_bounds=visual_bounds(box),
        background=(255, 255, 255, 255),
    )


KEY_COLUMNS: Final = 2
KEY_COLUMN_WIDTH: Final = 5.5
KEY_LABEL_OFFSET: Final = 2.7
"""The diff key's layout (key units): classes in rows of :data:`KEY_COLUMNS`, each a disc and,
this far to its right, its name."""


def key_positions(n: int) -> list[tuple[float, float]]:
    """Where the key draws the disc of each of ``n`` classes (its name is to the right)."""
    return [(KEY_COLUMN_WIDTH * (k % KEY_COLUMNS), float(k // KEY_COLUMNS)) for k in range(n)]


def diff_key_view(sides: str = "logged → replayed") -> rrb.Spatial2DView:
    """The diff classes' colours with their names (the static discs at :data:`DIFF_KEY`);
    ``sides`` names what the diff goes from and to in the view's title."""
    rows = -(-(len(metrics.DIFF_LABELS) - 1) // KEY_COLUMNS)
    width = KEY_COLUMN_WIDTH * KEY_COLUMNS
    return rrb.Spatial2DView(
        origin=f"/{DIFF_KEY}",
        name=f"Diff key ({sides})",
        contents=[f"+ /{DIFF_KEY}/**"],
        visual_bounds=rrb.VisualBounds2D(x_range=[-0.6, width - 0.4], y_range=[-0.8, rows + 0.1]),
        background=(255, 255, 255, 255),
    )


def explored(seen: Seen, maps: Iterable[str], robot: str = ROBOT) -> Box | None:
    """What the map views of a recording frame: the known cells of ``maps`` and the poses."""
    return seen.extent([*maps, robot])


def events_view(origin: str = f"/{EVENTS}") -> rrb.TextLogView:
    """The event log: time, level and the readable line (the entity path says nothing here)."""
    kind = rrb.encodings.TextLogColumnKind
    return rrb.TextLogView(
        origin=origin,
        name="Events",
        columns=rrb.TextLogColumns(
            text_log_columns=[
                rrb.components.TextLogColumn(kind.EntityPath, visible=False),
                rrb.components.TextLogColumn(kind.LogLevel),
                rrb.components.TextLogColumn(kind.Body),
            ]
        ),
    )


# ---------------------------------------------------------------------- the blueprints


def _replay(seen: Seen) -> rrb.Blueprint:
    box = explored(seen, [LOGGED_MAP, REPLAYED_MAP])
    paths = [LOGGED_PLAN, REPLAYED_PLAN]
    overlays = [SCAN, ROBOT, GOAL, *paths]
    return panels(
        rrb.Vertical(
            rrb.Horizontal(
                map_view("Logged map", [LOGGED_MAP, *overlays], box),
                map_view("Replayed map", [REPLAYED_MAP, *overlays], box),
                map_view("Diff logged → replayed", [REPLAYED_MAP, DIFF, *overlays], box),
            ),
            rrb.Horizontal(
                rrb.Grid(*(time_series_view(p, seen) for p in REPLAY_PLOTS), grid_columns=3),
                rrb.Vertical(
                    diff_key_view(),
                    events_view(),
                    row_shares=[1.25, 2.0],
                ),
                column_shares=[3.0, 1.25],
            ),
            row_shares=[3.0, 2.2],
        )
    )


def replay_blueprint() -> Framed:
    """Logged map | replayed map | diff side by side over ``sim_time``, framed to the explored
    area; below, six plots (cells changed by class, occupied IoU, max |Δp|, coverage, false-free
    rate and accuracy, logged vs replayed), the diff key and the events.

    Each map view overlays the scan, the robot, the goal and the logged and replayed paths; the
    diff view draws the diff over the replayed map ("same" cells are transparent).
    """
    return Framed(_replay)


VIEW_PLOTS: Final = (
    Plot("Velocity command (m/s)", ("cmd_forward", "cmd_lateral"), legend="LeftTop", min_span=0.2),
    Plot("Yaw-rate command (rad/s)", ("cmd_yaw_rate",), min_span=0.2),
)


LIVE_PLOTS: Final = (
    Plot("Coverage of the reachable free area", ("coverage",), floor=(0.0, 1.0)),
    Plot("Distance driven (m)", ("distance",), min_span=1.0),
)
"""What a live recording adds to the view's plots: the session's own figures as they grow."""


def _view(seen: Seen, plots: Sequence[Plot] = VIEW_PLOTS) -> rrb.Blueprint:
    box = explored(seen, [LOGGED_MAP])
    return panels(
        rrb.Horizontal(
            map_view(
                "Map",
                [LOGGED_MAP, LOGGED_PRM, LOGGED_PLAN, SCAN, ROBOT, GOAL],
                box,
            ),
            rrb.Vertical(
                *(time_series_view(p, seen) for p in plots),
                events_view(),
                row_shares=[*([1.0] * len(plots)), 1.6],
            ),
            column_shares=[2.2, 1.0],
        )
    )


def _live(seen: Seen) -> rrb.Blueprint:
    return _view(seen, (*LIVE_PLOTS, *VIEW_PLOTS))


def view_blueprint() -> Framed:
    """Plain log viewing: the map (with roadmap, plan, scan, robot, goal) framed to the explored
    area; the commanded velocities and yaw rate; the events."""
    return Framed(_view)


def live_blueprint() -> Framed:
    """A recording watched live (``record --connect/--serve/--spawn``): :func:`view_blueprint`
    with the session's coverage and distance driven above the command plots."""
    return Framed(_live)


__all__ = [
    "COUNT_SERIES",
    "LIVE_PLOTS",
    "MARGIN_M",
    "MARGIN_SHARE",
    "PLAY_STATE",
    "REPLAY_PLOTS",
    "VIEW_PLOTS",
    "BlueprintSpec",
    "Box",
    "Framed",
    "Plot",
    "Seen",
    "diff_key_view",
    "events_view",
    "explored",
    "framed",
    "live_blueprint",
    "map_view",
    "panels",
    "replay_blueprint",
    "time_series_view",
    "view_blueprint",
    "visual_bounds",
]
