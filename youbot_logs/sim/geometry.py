"""Triangle meshes of scene obstacles (numpy only), for the Hokuyo's ray tests.

Bullet ray-casts a static triangle mesh exactly and about twice as fast as a box primitive, and a
finely faceted prism is both faster and closer to a cylinder than Bullet's cylinder primitive
(ray error 2 mm; a 128-sided inscribed prism: 0.3 mm at most). So the world ray-casts meshes and
collision-checks primitives, each in its own pybullet client: ``rayTestBatch`` still ray-casts
bodies outside its collision filter mask (measured), so primitives in the ray client would cost
as much as if they were hit.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from youbot_logs import pmath
from youbot_logs.sim.scene import Box, Cylinder

CYLINDER_SEGMENTS = 128
"""Sides of the prism standing for a cylinder in ray tests (vertices on the circle)."""

# Corners of a unit box, bottom face then top face, counter-clockwise seen from above.
_CORNERS = np.array(
    [
        [-1, -1, 0],
        [1, -1, 0],
        [1, 1, 0],
        [-1, 1, 0],
        [-1, -1, 1],
        [1, -1, 1],
        [1, 1, 1],
        [-1, 1, 1],
    ],
    dtype=np.float64,
)
# Outward-facing triangles of that box.
_BOX_FACES = np.array(
    [
        [0, 2, 1], [0, 3, 2],  # bottom
        [4, 5, 6], [4, 6, 7],  # top
        [0, 1, 5], [0, 5, 4],  # -y
        [1, 2, 6], [1, 6, 5],  # +x
        [2, 3, 7], [2, 7, 6],  # +y
        [3, 0, 4], [3, 4, 7],  # -x
    ],
    dtype=np.int64,
)  # fmt: skip


def box_mesh(boxes: tuple[Box, ...]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Vertices ``(8K, 3)`` and triangle indices ``(12K, 3)`` of ``K`` floor-standing boxes."""
    if not boxes:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    b = np.asarray(boxes, dtype=np.float64)
    half = np.stack([b[:, 2] / 2.0, b[:, 3] / 2.0, b[:, 4]], axis=1)
    centre = np.stack([b[:, 0], b[:, 1], np.zeros(len(b))], axis=1)
    verts = centre[:, np.newaxis, :] + _CORNERS[np.newaxis, :, :] * half[:, np.newaxis, :]
    faces = _BOX_FACES[np.newaxis, :, :] + 8 * np.arange(len(b))[:, np.newaxis, np.newaxis]
    return verts.reshape(-1, 3), faces.reshape(-1, 3)


def cylinder_mesh(
    cylinders: tuple[Cylinder, ...], segments: int = CYLINDER_SEGMENTS
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Closed prisms inscribed in floor-standing cylinders: vertices and triangle indices."""
    if not cylinders:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    n = segments
    a = np.arange(n, dtype=np.float64) * (2.0 * math.pi / n)
    sin_a, cos_a = pmath.sincos_array(a)
    ring = np.stack([cos_a, sin_a], axis=1)
    i = np.arange(n)
    j = (i + 1) % n
    bottom_c, top_c = 2 * n, 2 * n + 1
    local_faces = np.concatenate(
        [
            np.stack([i, j, n + j], axis=1),
            np.stack([i, n + j, n + i], axis=1),
            np.stack([np.full(n, bottom_c), j, i], axis=1),
            np.stack([np.full(n, top_c), n + i, n + j], axis=1),
        ]
    )
    verts: list[NDArray[np.float64]] = []
    faces: list[NDArray[np.int64]] = []
    for k, (cx, cy, r, h) in enumerate(cylinders):
        xy = np.array([cx, cy]) + r * ring
        v = np.zeros((2 * n + 2, 3))
        v[:n, :2] = xy
        v[n : 2 * n, :2] = xy
        v[n : 2 * n, 2] = h
        v[bottom_c] = (cx, cy, 0.0)
        v[top_c] = (cx, cy, h)
        verts.append(v)
        faces.append(local_faces + k * (2 * n + 2))
    return np.concatenate(verts), np.concatenate(faces)


Mesh = tuple[NDArray[np.float64], NDArray[np.int64], tuple[float, float]]
"""``(vertices (V, 3), triangles (T, 3), (x, y))``: a mesh in local coordinates and where its
local origin stands (on the floor) in the world."""


def obstacle_meshes(boxes: tuple[Box, ...], cylinders: tuple[Cylinder, ...]) -> list[Mesh]:
    """One closed triangle mesh per obstacle, boxes then cylinders, centred on the obstacle.

    Separate small meshes ray-cast faster in Bullet than one merged mesh (measured on the TRS
    house: about 0.8 ms against 1.5 ms for 684 rays).
    """
    out: list[Mesh] = []
    for cx, cy, sx, sy, h in boxes:
        verts, faces = box_mesh(((0.0, 0.0, sx, sy, h),))
        out.append((verts, faces, (cx, cy)))
    for cx, cy, r, h in cylinders:
        verts, faces = cylinder_mesh(((0.0, 0.0, r, h),))
        out.append((verts, faces, (cx, cy)))
    return out


__all__ = ["CYLINDER_SEGMENTS", "Mesh", "box_mesh", "cylinder_mesh", "obstacle_meshes"]
