"""The replay engine's output to Rerun: a :class:`~youbot_logs.replay.engine.Sink` over a
:class:`~youbot_logs.replay.display.rerun_out.RerunSink`. Where it goes (an ``.rrd``, a served web
viewer, a native viewer) is the CLI's choice; library code passes
``replay_file(..., sink=RerunReplaySink(...))`` and needs no CLI module."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from youbot_logs.mapping import OccupancyGrid
from youbot_logs.mapping.levels import ros_table
from youbot_logs.replay.display import rerun_out as ro
from youbot_logs.replay.tally import changed_box


def _ros_by_u16() -> NDArray[np.int8]:
    """:func:`~youbot_logs.mapping.levels.ros_table` indexed by a level's uint16 bits (level
    ``v`` at ``v & 0xFFFF``): ``np.take`` of it over ``logodds.view(np.uint16)`` is
    :meth:`OccupancyGrid.to_ros` without the int32 index array."""
    table = ros_table()
    out: NDArray[np.int8] = np.concatenate([table[32768:], table[:32768]])
    out.setflags(write=False)
    return out


class RerunReplaySink:
    """The engine's :class:`~youbot_logs.replay.engine.Sink` over a
    :class:`~youbot_logs.replay.display.rerun_out.RerunSink`."""

    def __init__(self, out: ro.RerunSink) -> None:
        self.out = out
        self._ros_u16: NDArray[np.int8] | None = None
        self._fast_ros: bool | None = None
        """Whether the uint16 lookup gives :meth:`OccupancyGrid.to_ros` (checked once)."""
        self._last_ros: dict[str, tuple[NDArray[np.int16], NDArray[np.int8]]] = {}
        """Per series of grids, the last one's levels and ROS values (:meth:`_write_ros`)."""

    def _write_ros(self, grid: OccupancyGrid, out: NDArray[np.int8], key: str) -> None:
        """``out[...] = grid.to_ros()``, computed as a ``np.take`` over the level bits
        (checked against ``to_ros`` on the first grid; ``to_ros`` itself if they ever
        differed). ``key`` names a series of grids (logged, replayed): after its first, a
        grid's values are the last one's but where the levels changed, which alone are looked
        up again (a few scans change a few thousand of the grid's cells)."""
        lo = grid.logodds
        if self._fast_ros is False or lo.dtype != np.int16 or lo.shape != out.shape:
            out[...] = grid.to_ros()
            return
        if self._ros_u16 is None:
            self._ros_u16 = _ros_by_u16()
        last = self._last_ros.get(key)
        if last is not None and last[0].shape == lo.shape:
            prev_lo, prev_ros = last  # prev_ros is the lookup of prev_lo
            box = changed_box(prev_lo, lo)
            if box is not None:
                y0, y1, x0, x1 = box
                sub = lo[y0:y1, x0:x1]
                prev_ros[y0:y1, x0:x1] = np.take(self._ros_u16, sub.view(np.uint16))
                prev_lo[y0:y1, x0:x1] = sub
            out[...] = prev_ros
            return
        out[...] = np.take(self._ros_u16, lo.view(np.uint16))
        if self._fast_ros is None:
            ros = grid.to_ros()
            self._fast_ros = bool(np.array_equal(out, ros))
            if not self._fast_ros:
                out[...] = ros
                return
        self._last_ros[key] = (lo.copy(), out.copy())

    def maps(
        self, t: float, logged: OccupancyGrid, replayed: OccupancyGrid, diff: NDArray[np.uint8]
    ) -> None:
        ls, rs = logged.spec, replayed.spec
        logged_ros = self.out.map_row(ro.LOGGED_MAP, t, ls.shape, ls.corner, ls.resolution)
        self._write_ros(logged, logged_ros, ro.LOGGED_MAP)
        replayed_ros = self.out.map_row(ro.REPLAYED_MAP, t, rs.shape, rs.corner, rs.resolution)
        # The same levels give the same ROS values: a replay that reproduces the log converts
        # one grid per instant, not two.
        if (
            ls == rs
            and logged.cfg == replayed.cfg
            and np.array_equal(logged.logodds, replayed.logodds)
        ):
            replayed_ros[...] = logged_ros
        else:
            self._write_ros(replayed, replayed_ros, ro.REPLAYED_MAP)
        self.out.log_diff(ro.DIFF, t, diff, rs.corner, rs.resolution)

    def scans(
        self,
        t: list[float],
        poses: list[tuple[float, float, float]],
        points: list[NDArray[np.float32]],
    ) -> None:
        self.out.log_poses(ro.ROBOT, t, poses)
        self.out.log_scans(ro.SCAN, t, points, copy=False)  # the engine's own arrays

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

    def metrics(self, t: NDArray[np.float64], columns: Mapping[str, NDArray[np.float64]]) -> None:
        self.out.log_scalars(ro.METRICS, t, columns)


__all__ = ["RerunReplaySink"]
