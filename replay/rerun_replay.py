"""The replay engine's output to Rerun: a :class:`~youbot_logs.replay.engine.Sink` over a
:class:`~youbot_logs.replay.rerun_out.RerunSink`. Where it goes (an ``.rrd``, a served web
viewer, a native viewer) is the CLI's choice; library code passes
``replay_file(..., sink=RerunReplaySink(...))`` and needs no CLI module."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from youbot_logs.mapping import OccupancyGrid
from youbot_logs.replay import rerun_out as ro

if TYPE_CHECKING:
    import pandas as pd


class RerunReplaySink:
    """The engine's :class:`~youbot_logs.replay.engine.Sink` over a
    :class:`~youbot_logs.replay.rerun_out.RerunSink`."""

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


__all__ = ["RerunReplaySink"]
