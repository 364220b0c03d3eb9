"""The share of each cell that obstacles fill (:func:`solid_share`), and the solid truth a
false-free rate can also be counted against (:func:`solid_truth`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from youbot_logs import metrics
from youbot_logs.cells import FREE, UNKNOWN
from youbot_logs.frames import GridSpec
from youbot_logs.sim.groundtruth import ground_truth, solid_share, solid_truth
from youbot_logs.sim.scene import Scene
from youbot_logs.sim.scenes import load_scene

SPEC = GridSpec((1.0, 1.0), 2.0, 5)  # cells of 0.2 m: [0, 0.2), [0.2, 0.4), ... from (0, 0)
BOUNDS = (0.0, 0.0, 2.0, 2.0)


def _scene(boxes: tuple = (), cylinders: tuple = ()) -> Scene:
    return Scene("t", boxes, cylinders, (1.9, 1.9, 0.0), BOUNDS)


def test_a_box_on_cell_edges_fills_its_cells_and_nothing_else() -> None:
    s = _scene(((0.5, 0.6, 0.2, 0.4, 0.4),))  # [0.4, 0.6] x [0.4, 0.8]: cells ix 2, iy 2-3
    share = solid_share(s, SPEC)
    assert np.argwhere(share > 0).tolist() == [[2, 2], [3, 2]]
    assert share[2, 2] == pytest.approx(1.0) and share[3, 2] == pytest.approx(1.0)
    assert (share > 0).tolist() == ground_truth(s, SPEC).tolist()


def test_a_face_a_millimetre_into_a_cell_is_occupied_but_not_solid() -> None:
    # [0.399, 0.6] x [0.4, 0.6]: the face at x = 0.399 clips cell ix 1 by 1 mm
    s = _scene(((0.4995, 0.5, 0.201, 0.2, 0.4),))
    share = solid_share(s, SPEC)
    assert share[2, 1] == pytest.approx(0.001 / 0.2)
    assert share[2, 2] == pytest.approx(1.0)
    occ = ground_truth(s, SPEC)
    assert occ[2, 1] and occ[2, 2]
    solid = solid_truth(s, SPEC)
    assert not solid[2, 1] and solid[2, 2]
    # a map that calls the clipped cell free: false-free against the truth, not the solid one
    cls = np.full(SPEC.shape, UNKNOWN, dtype=np.int8)
    cls[2, 1] = FREE
    assert metrics.false_free_rate(cls, occ) == pytest.approx(0.5)
    assert metrics.false_free_rate(cls, solid) == 0.0


def test_box_shares_add_up_to_the_box_area() -> None:
    s = _scene(((0.73, 1.11, 0.37, 0.29, 0.4),))
    area = float(solid_share(s, SPEC).sum()) * 0.2 * 0.2
    assert area == pytest.approx(0.37 * 0.29)


def test_a_disc_share_is_its_area_within_the_sampling() -> None:
    r = 0.33
    s = _scene(cylinders=((1.01, 0.97, r, 0.4),))
    share = solid_share(s, SPEC)
    assert float(share.sum()) * 0.04 == pytest.approx(math.pi * r * r, rel=0.03)
    assert not np.any((share > 0) & ~ground_truth(s, SPEC))


def test_on_a_generated_floor_every_filled_cell_is_occupied() -> None:
    scene = load_scene("office:3")
    spec = GridSpec(scene.start[:2], 50.0, 15)
    occ = ground_truth(scene, spec)
    share = solid_share(scene, spec)
    assert share.min() >= 0.0 and share.max() <= 1.0
    assert not np.any((share > 0) & ~occ)
    solid = solid_truth(scene, spec)
    assert np.all(occ[solid]) and 0.9 * occ.sum() < solid.sum() < occ.sum()
