"""The project's colours, chosen once: every Rerun view and every plot takes them from here.

Three families that never share a colour, so that nothing drawn over a map can be mistaken for
a diff class:

- **diff classes** (:data:`DIFF`): warm for "became occupied" (red, orange), cool for "became
  free" (green, blue), yellow for "became unknown"; the same colours in the map diff, its key
  and the cell-count plot;
- **overlays** on the maps (paths, goal, scan, robot, roadmap): pink, violet, navy, cyan,
  near-black and grey, none of them a diff colour (:func:`overlays_avoid_diff_classes` checks
  the distance in RGB);
- **series** of the metric plots (:data:`SERIES`): one hue per metric, logged in the dark shade
  and replayed in the light shade of that hue, so the two curves of one figure read as a pair.

Per-log colours for comparisons (:data:`LOG_COLOURS`) are the Okabe–Ito set, distinct for the
common colour-vision deficiencies. Colours are RGBA tuples of 0..255 ints; :func:`hex_rgb` gives
``#rrggbb`` for matplotlib. This module imports nothing from Rerun.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Final

from youbot_logs import metrics

Rgba = tuple[int, int, int, int]

# ---------------------------------------------------------------- the maps

UNKNOWN: Final[Rgba] = (112, 137, 134, 255)
"""Unknown cells (RViz's "map" scheme); free is white, occupied black, p in between grey."""

DIFF: Final[Mapping[int, Rgba]] = {
    metrics.DIFF_SAME: (0, 0, 0, 0),  # transparent: the map below shows through
    metrics.DIFF_FREE_TO_OCC: (225, 25, 35, 255),  # red
    metrics.DIFF_OCC_TO_FREE: (0, 165, 60, 255),  # green
    metrics.DIFF_UNKNOWN_TO_OCC: (255, 145, 0, 255),  # orange
    metrics.DIFF_UNKNOWN_TO_FREE: (40, 110, 255, 255),  # blue
    metrics.DIFF_KNOWN_TO_UNKNOWN: (245, 215, 0, 255),  # yellow
}

# ---------------------------------------------------------------- overlays on the maps

LOGGED_PATH: Final[Rgba] = (235, 60, 190, 255)  # pink
REPLAYED_PATH: Final[Rgba] = (125, 55, 205, 255)  # violet
GOAL: Final[Rgba] = (20, 60, 120, 255)  # navy
SCAN: Final[Rgba] = (0, 205, 215, 255)  # cyan
ROBOT: Final[Rgba] = (25, 25, 25, 255)  # near-black
PRM_NODE: Final[Rgba] = (95, 95, 95, 255)
PRM_EDGE: Final[Rgba] = (120, 120, 120, 150)

OVERLAYS: Final[Mapping[str, Rgba]] = {
    "logged path": LOGGED_PATH,
    "replayed path": REPLAYED_PATH,
    "goal": GOAL,
    "scan": SCAN,
    "robot": ROBOT,
    "roadmap node": PRM_NODE,
}

# ---------------------------------------------------------------- per-log colours

LOG_COLOURS: Final[tuple[Rgba, ...]] = (
    (0, 114, 178, 255),  # blue
    (213, 94, 0, 255),  # vermillion
    (0, 158, 115, 255),  # bluish green
    (204, 121, 167, 255),  # reddish purple
    (230, 159, 0, 255),  # orange
    (86, 180, 233, 255),  # sky blue
    (0, 0, 0, 255),  # black
    (240, 228, 66, 255),  # yellow
)
_MORE_LOG_COLOURS: Final[tuple[Rgba, ...]] = (
    (31, 119, 180, 255),
    (255, 127, 14, 255),
    (44, 160, 44, 255),
    (214, 39, 40, 255),
    (148, 103, 189, 255),
    (140, 86, 75, 255),
    (227, 119, 194, 255),
)


def log_colour(k: int) -> Rgba:
    """The colour of the ``k``-th log of a comparison (Okabe–Ito, then tab10)."""
    if k < len(LOG_COLOURS):
        return LOG_COLOURS[k]
    return _MORE_LOG_COLOURS[(k - len(LOG_COLOURS)) % len(_MORE_LOG_COLOURS)]


# ---------------------------------------------------------------- metric series


@dataclass(frozen=True)
class SeriesStyle:
    """How one metric series is drawn: its colour and line width, and a marker (or none).

    A light series drawn over a dark, wider one of the same hue leaves a dark rim where they
    coincide; the markers make a series visible where another hides its line.
    """

    colour: Rgba
    width: float
    marker: str | None = None
    """A Rerun ``MarkerShape`` name (``"Circle"``, ``"Diamond"``, ...), or None for a line only."""
    marker_size: float = 1.5


_HUES: Final[Mapping[str, tuple[Rgba, Rgba]]] = {
    # metric: (dark = logged, light = replayed)
    "coverage": ((0, 90, 160, 255), (110, 185, 240, 255)),
    "false_free": ((190, 70, 0, 255), (250, 165, 95, 255)),
    "accuracy": ((0, 120, 85, 255), (110, 205, 160, 255)),
    "ape_rmse_m": ((140, 20, 60, 255), (235, 120, 150, 255)),
}
_BAG_HUES: Final[Mapping[str, tuple[Rgba, Rgba]]] = {
    # a foreign replay: the same hue per metric, A (the baseline) dark, B (the change) light
    **_HUES,
    "map_agreement": ((70, 60, 150, 255), (160, 150, 230, 255)),
    "map_iou": ((120, 40, 110, 255), (215, 140, 205, 255)),
}

SERIES: Final[Mapping[str, SeriesStyle]] = {
    **{f"{m}_logged": SeriesStyle(dark, 5.0) for m, (dark, _) in _HUES.items()},
    **{f"{m}_replayed": SeriesStyle(light, 1.5, "Circle") for m, (_, light) in _HUES.items()},
    **{f"{m}_a": SeriesStyle(dark, 5.0) for m, (dark, _) in _BAG_HUES.items()},
    **{f"{m}_b": SeriesStyle(light, 1.5, "Circle") for m, (_, light) in _BAG_HUES.items()},
    "occupied_iou": SeriesStyle((110, 60, 160, 255), 2.0, "Circle"),
    "max_abs_dp": SeriesStyle((150, 110, 0, 255), 2.0, "Circle"),
    "cells_changed": SeriesStyle((70, 70, 70, 255), 4.0),
    **{
        metrics.diff_column(cid): SeriesStyle(DIFF[cid], 1.5, marker)
        for cid, marker in (
            (metrics.DIFF_FREE_TO_OCC, "Up"),
            (metrics.DIFF_OCC_TO_FREE, "Down"),
            (metrics.DIFF_UNKNOWN_TO_OCC, "Diamond"),
            (metrics.DIFF_UNKNOWN_TO_FREE, "Square"),
            (metrics.DIFF_KNOWN_TO_UNKNOWN, "Cross"),
        )
    },
    # `view`: the commanded twist
    "cmd_forward": SeriesStyle((0, 114, 178, 255), 1.5),
    "cmd_lateral": SeriesStyle((213, 94, 0, 255), 1.5),
    "cmd_yaw_rate": SeriesStyle((0, 158, 115, 255), 1.5),
    # `view`: the coverage the recorder reported, and the distance it drove
    "coverage": SeriesStyle((0, 90, 160, 255), 2.0),
    "distance": SeriesStyle((120, 60, 20, 255), 2.0),
}
"""Metric name (the last part of its entity path) → style."""

DEFAULT_SERIES: Final = SeriesStyle((90, 90, 90, 255), 1.5)


def series_style(name: str) -> SeriesStyle:
    """The style of the metric ``name`` (a neutral grey line for one not listed)."""
    return SERIES.get(name, DEFAULT_SERIES)


# ---------------------------------------------------------------- helpers


def hex_rgb(c: Rgba) -> str:
    """``#rrggbb`` (matplotlib, HTML)."""
    return f"#{c[0]:02x}{c[1]:02x}{c[2]:02x}"


def rgb_distance(a: Rgba, b: Rgba) -> float:
    """Euclidean distance in RGB (0..441): a rough measure of how far apart two colours look."""
    return float(sum((x - y) ** 2 for x, y in zip(a[:3], b[:3], strict=True)) ** 0.5)


MIN_OVERLAY_DISTANCE: Final = 90.0
"""No overlay colour lies closer than this (RGB distance) to a diff class colour."""


def overlays_avoid_diff_classes() -> bool:
    """Whether every overlay colour is at least :data:`MIN_OVERLAY_DISTANCE` from every visible
    diff class colour."""
    diff = [c for k, c in DIFF.items() if k != metrics.DIFF_SAME]
    return all(rgb_distance(o, d) >= MIN_OVERLAY_DISTANCE for o in OVERLAYS.values() for d in diff)


__all__ = [
    "DEFAULT_SERIES",
    "DIFF",
    "GOAL",
    "LOGGED_PATH",
    "LOG_COLOURS",
    "MIN_OVERLAY_DISTANCE",
    "OVERLAYS",
    "PRM_EDGE",
    "PRM_NODE",
    "REPLAYED_PATH",
    "ROBOT",
    "SCAN",
    "SERIES",
    "UNKNOWN",
    "Rgba",
    "SeriesStyle",
    "hex_rgb",
    "log_colour",
    "overlays_avoid_diff_classes",
    "rgb_distance",
    "series_style",
]
