"""The project's own messages (``youbot_logs/msg/MapState``,
``youbot_logs/msg/SessionCheckpoint``) and its PRM marker conventions (ROS 2 Jazzy style;
see :mod:`youbot_logs.log.messages`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs.errors import InputError
from youbot_logs.log.msgs._record import Record, _arr, _empty, _f64, _rec, _set, _str, _u32
from youbot_logs.log.msgs.geometry_msgs import Vector3
from youbot_logs.log.msgs.std_msgs import ColorRGBA, Header
from youbot_logs.log.msgs.visualization_msgs import Marker, MarkerArray

I16 = NDArray[np.int16]


@dataclass(frozen=True, slots=True, eq=False)
class MapState(Record):
    """``youbot_logs/msg/MapState``: the exact internal map state (raw int16 log-odds levels,
    row-major ``[iy, ix]``, row 0 = lowest y). A 2-D input is flattened."""

    TYPE: ClassVar[str] = "youbot_logs/msg/MapState"
    header: Header = field(default_factory=Header)
    scans_inserted: int = 0
    origin_x: float = 0.0
    origin_y: float = 0.0
    size_m: float = 0.0
    cells_per_m: int = 0
    logodds_scale: float = 0.0
    width: int = 0
    height: int = 0
    logodds: I16 = field(default_factory=lambda: _empty(np.int16))

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _u32(self, "scans_inserted", "cells_per_m", "width", "height")
        _f64(self, "origin_x", "origin_y", "size_m", "logodds_scale")
        if isinstance(self.logodds, np.ndarray) and self.logodds.ndim > 1:
            _set(self, "logodds", self.logodds.reshape(-1))
        _arr(self, "logodds", np.int16)
        if self.logodds.size != self.width * self.height:
            raise InputError(
                f"MapState.logodds has {self.logodds.size} cells, "
                f"width x height is {self.width} x {self.height}"
            )

    @property
    def grid(self) -> I16:
        """``logodds`` as a read-only ``(height, width)`` view indexed ``[iy, ix]``."""
        out: I16 = self.logodds.reshape(self.height, self.width)
        return out


@dataclass(frozen=True, slots=True, eq=False)
class SessionCheckpoint(Record):
    """``youbot_logs/msg/SessionCheckpoint``: the closed loop's whole state at the start of a
    control step, as data (:mod:`youbot_logs.recorder.checkpoint` documents ``state`` and
    ``data``): ``state`` is JSON, ``data`` the raw array buffers it points into, ``crc32`` the
    CRC-32 of the UTF-8 ``state`` followed by ``data``."""

    TYPE: ClassVar[str] = "youbot_logs/msg/SessionCheckpoint"
    header: Header = field(default_factory=Header)
    version: int = 0
    step: int = 0
    crc32: int = 0
    state: str = ""
    data: NDArray[np.uint8] = field(default_factory=lambda: _empty(np.uint8))

    def __post_init__(self) -> None:
        _rec(self, "header", Header)
        _u32(self, "version", "step", "crc32")
        _str(self, "state")
        _arr(self, "data", np.uint8)


PRM_NODES_NS = "prm/nodes"
PRM_EDGES_NS = "prm/edges"


def prm_markers(
    stamp_ns: int,
    nodes: ArrayLike,
    edges: ArrayLike,
    frame_id: str = "world",
    z: float = 0.05,
    node_size: float = 0.12,
    edge_width: float = 0.03,
) -> MarkerArray:
    """A roadmap as two markers: nodes as a ``SPHERE_LIST`` (ns ``prm/nodes``) and edges as a
    ``LINE_LIST`` (ns ``prm/edges``, two points per edge). ``nodes (M, 2)``, ``edges (E, 2)``
    node indices."""
    nd = np.asarray(nodes, dtype=np.float64).reshape(-1, 2)
    ed = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    pts = np.column_stack([nd, np.full(len(nd), z)])
    seg = pts[ed.reshape(-1)] if len(ed) else np.zeros((0, 3))
    header = Header.at(stamp_ns, frame_id)
    return MarkerArray(
        (
            Marker(
                header=header,
                ns=PRM_NODES_NS,
                id=0,
                type=Marker.SPHERE_LIST,
                scale=Vector3(node_size, node_size, node_size),
                color=ColorRGBA(0.2, 0.6, 1.0, 1.0),
                points=pts,
            ),
            Marker(
                header=header,
                ns=PRM_EDGES_NS,
                id=1,
                type=Marker.LINE_LIST,
                scale=Vector3(edge_width, 0.0, 0.0),
                color=ColorRGBA(0.2, 0.6, 1.0, 0.5),
                points=seg,
            ),
        )
    )


def prm_node_count(markers: MarkerArray) -> int | None:
    """Number of roadmap nodes in a ``/prm`` record (None when it has no node marker)."""
    for m in markers.markers:
        if m.ns == PRM_NODES_NS and m.action == Marker.ADD:
            return int(m.points.shape[0])
    return None


__all__ = ["PRM_EDGES_NS", "PRM_NODES_NS", "MapState", "prm_markers", "prm_node_count"]
