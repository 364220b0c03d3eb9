"""The replay engine's output to Rerun: a :class:`~replay.engine.Sink` over a
:class:`~replay.rerun_out.RerunSink`, and how a replay opens one (an ``.rrd``, a served web
viewer, or a native viewer). Library code: ``replay_file(..., sink=RerunReplaySink(...))``
needs no CLI module, and the CLI imports this (and rerun) only when a view is asked for."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from rich.console import Console

from replay import rerun_out as ro
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.terminal import warn

if TYPE_CHECKING:
    import pandas as pd


class RerunReplaySink:
    """The engine's :class:`~replay.engine.Sink` over a :class:`~replay.rerun_out.RerunSink`."""

    def __init__(self, out: ro.RerunSink) -> None:
        self.out = out

    def maps(
        self, t: float, logged: OccupancyGrid, replayed: OccupancyGrid, diff: NDArray[np.uint8]
    ) -> None:
        self.out.log_map(
            ro.LOGGED_MAP, t, logged.to_ros(), logged.spec.corner, logged.spec.resolution
        )
        rs = replayed.spec
        self.out.log_map(ro.REPLAYED_MAP, t, replayed.to_ros(), rs.corner, rs.resolution)
        self.out.log_diff(ro.DIFF, t, diff, rs.corner, rs.resolution)

    def scan(self, t: float, points_xy: NDArray[np.float64]) -> None:
        self.out.log_scan(ro.SCAN, t, points_xy)

    def pose(self, t: float, pose: tuple[float, float, float]) -> None:
        self.out.log_pose(ro.ROBOT, t, *pose)

    def plans(
        self,
        t: float,
        logged: NDArray[np.float64],
        replayed: NDArray[np.float64],
        goal: tuple[float, float],
    ) -> None:
        self.out.log_path(ro.LOGGED_PLAN, t, logged, ro.LOGGED_COLOR)
        self.out.log_path(ro.REPLAYED_PLAN, t, replayed, ro.REPLAYED_COLOR)
        self.out.log_goal(ro.GOAL, t, goal)

    def event(self, t: float, kind: str, text: str) -> None:
        self.out.log_event(t, kind, text)

    def metrics(self, table: pd.DataFrame) -> None:
        cols = {
            c: table[c].to_numpy(dtype=np.float64) for c in table.columns if c not in ("t", "scans")
        }
        self.out.log_scalars(ro.METRICS, table["t"].to_numpy(dtype=np.float64), cols)


def open_sink(
    args: argparse.Namespace, console: Console, rrd: Path | None, viewer: ro.WebViewer | None
) -> ro.RerunSink | None:
    if rrd is not None:
        return ro.RerunSink.to_file(
            rrd, ro.replay_blueprint(), name=Path(args.log).stem, serve=viewer
        )
    if viewer is not None:
        return ro.RerunSink.serve(ro.replay_blueprint(), viewer, name=Path(args.log).stem)
    if args.json:
        return None
    try:
        return ro.RerunSink.spawn(ro.replay_blueprint(), name=Path(args.log).stem)
    except ro.ViewerUnavailable as exc:
        warn(
            console,
            f"{exc}; the summary follows: use --rrd OUT.rrd and open it with `rerun OUT.rrd` "
            "where there is a display",
        )
        return None


__all__ = ["RerunReplaySink", "open_sink"]
