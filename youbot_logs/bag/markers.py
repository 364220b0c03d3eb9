"""``visualization_msgs/Marker`` as flat shapes in the fixed frame (what ``view`` draws).

RViz draws markers in 3-D; a top-down view draws their footprint: every marker is placed in
the fixed frame (the pose of its ``header.frame_id`` there, then its own ``pose``; only the
heading turns shapes), and becomes

* ``ARROW``: an arrow, from ``points[0]`` to ``points[1]`` when it has two points, else from its
  pose ``scale.x`` long along its heading;
* ``CUBE``: the outline of its ``scale.x`` x ``scale.y`` rectangle, turned with the heading;
* ``SPHERE``, ``CYLINDER``, ``MESH_RESOURCE``: a disc of diameter ``scale.x`` at its pose;
* ``LINE_STRIP``: a line through its points (width ``scale.x``); ``LINE_LIST``: a segment per
  pair of points; ``TRIANGLE_LIST``: the outline of each triangle;
* ``POINTS``, ``CUBE_LIST``, ``SPHERE_LIST``: a disc per point (``scale.x`` wide);
* ``TEXT_VIEW_FACING``: its text at its pose.

Colours: the per-point ``colors`` when there is one per point, else ``color`` (RGBA 0..1 to
0..255). Pure numpy; the Rerun calls are in :mod:`youbot_logs.replay.display.foreign`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from youbot_logs import pmath
from youbot_logs.frames import compose, quaternion_to_yaw, robot_to_gps
from youbot_logs.log.messages import Marker

F64 = NDArray[np.float64]
U8 = NDArray[np.uint8]
Pose2 = tuple[float, float, float]


@dataclass(frozen=True)
class Shapes:
    """One marker's footprint: any of discs, lines, arrows and labels (world ``(x, y)``)."""

    discs: F64 = field(default_factory=lambda: np.zeros((0, 2)))
    disc_colors: U8 = field(default_factory=lambda: np.zeros((0, 4), dtype=np.uint8))
    radius: float = 0.05
    lines: tuple[F64, ...] = ()
    line_color: tuple[int, int, int, int] = (255, 255, 255, 255)
    line_width: float = 0.02
    arrow: tuple[F64, F64] | None = None
    """(origin ``(2,)``, vector ``(2,)``)."""
    label: tuple[F64, str] | None = None
    """(position ``(2,)``, text)."""

    @property
    def empty(self) -> bool:
        return not (len(self.discs) or self.lines or self.arrow is not None or self.label)


def _rgba(c: object) -> tuple[int, int, int, int]:
    vals = [float(getattr(c, k)) for k in ("r", "g", "b", "a")]
    out = [round(min(max(v, 0.0), 1.0) * 255) for v in vals]
    return (out[0], out[1], out[2], out[3])


def marker_pose(m: Marker) -> Pose2:
    """The marker's own ``pose`` as ``(x, y, yaw)`` in its frame."""
    p, q = m.pose.position, m.pose.orientation
    return (float(p.x), float(p.y), quaternion_to_yaw(q.x, q.y, q.z, q.w))


def shapes(m: Marker, frame_in_fixed: Pose2 = (0.0, 0.0, 0.0)) -> Shapes:
    """The footprint of ``m`` (module docstring), its frame at ``frame_in_fixed``."""
    pose = compose(frame_in_fixed, marker_pose(m))
    color = _rgba(m.color)
    width = max(float(m.scale.x), 0.01)
    pts = robot_to_gps(m.points[:, :2], pose) if len(m.points) else np.zeros((0, 2))
    if len(m.colors) == len(m.points) and len(m.points):
        cols = np.clip(np.rint(m.colors.astype(np.float64) * 255), 0, 255).astype(np.uint8)
    else:
        cols = np.tile(np.array(color, dtype=np.uint8), (len(pts), 1))
    centre = np.array(pose[:2], dtype=np.float64)
    kind = m.type
    if kind == Marker.ARROW:
        if len(pts) >= 2:
            return Shapes(arrow=(pts[0], pts[1] - pts[0]), line_color=color, line_width=width)
        s, c = pmath.sincos(pose[2])
        vec = np.array([c * m.scale.x, s * m.scale.x], dtype=np.float64)
        return Shapes(arrow=(centre, vec), line_color=color, line_width=max(m.scale.y, 0.01))
    if kind == Marker.CUBE:
        hx, hy = float(m.scale.x) / 2.0, float(m.scale.y) / 2.0
        box = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
        return Shapes(lines=(robot_to_gps(box, pose),), line_color=color, line_width=0.02)
    if kind in (Marker.SPHERE, Marker.CYLINDER, Marker.MESH_RESOURCE):
        return Shapes(
            discs=centre.reshape(1, 2),
            disc_colors=np.array([color], dtype=np.uint8),
            radius=width / 2.0,
        )
    if kind == Marker.LINE_STRIP:
        return Shapes(lines=(pts,) if len(pts) >= 2 else (), line_color=color, line_width=width)
    if kind == Marker.LINE_LIST:
        n = len(pts) // 2 * 2
        segs = tuple(pts[k : k + 2] for k in range(0, n, 2))
        return Shapes(lines=segs, line_color=color, line_width=width)
    if kind == Marker.TRIANGLE_LIST:
        n = len(pts) // 3 * 3
        tris = tuple(pts[[k, k + 1, k + 2, k]] for k in range(0, n, 3))
        return Shapes(lines=tris, line_color=color, line_width=0.02)
    if kind in (Marker.POINTS, Marker.CUBE_LIST, Marker.SPHERE_LIST):
        return Shapes(discs=pts, disc_colors=cols, radius=width / 2.0)
    if kind == Marker.TEXT_VIEW_FACING:
        return Shapes(label=(centre, m.text), line_color=color)
    return Shapes()


__all__ = ["Shapes", "marker_pose", "shapes"]
