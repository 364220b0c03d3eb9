"""Map and path metrics on hand-made cases."""

from __future__ import annotations

import math

import numpy as np

from youbot_logs import metrics as m


def test_diff_classes_and_counts() -> None:
    logged = np.array([[0, 1, -1, 1, 0]], dtype=np.int8)
    replayed = np.array([[0, 1, 0, 0, -1]], dtype=np.int8)
    d = m.diff_classes(logged, replayed)
    assert d.tolist() == [
        [
            m.DIFF_SAME,
            m.DIFF_SAME,
            m.DIFF_UNKNOWN_TO_FREE,
            m.DIFF_OCC_TO_FREE,
            m.DIFF_KNOWN_TO_UNKNOWN,
        ]
    ]
    assert m.diff_column(m.DIFF_OCC_TO_FREE) == "n_occupied_to_free"
    assert m.cells_changed(logged, replayed) == 3
    assert m.cells_changed(logged, logged) == 0


def test_iou() -> None:
    a = np.array([1, 1, 0, -1], dtype=np.int8)
    b = np.array([1, 0, 1, -1], dtype=np.int8)
    assert m.occupied_iou(a, b) == 1 / 3
    assert m.occupied_iou(a, a) == 1.0
    empty = np.zeros(4, dtype=np.int8)
    assert m.occupied_iou(empty, empty) == 1.0


def test_ground_truth_metrics() -> None:
    gt = np.array([True, True, False, False, False])
    cls = np.array([1, 0, 0, -1, 1], dtype=np.int8)
    assert m.accuracy(cls, gt) == 2 / 4
    assert m.false_free_rate(cls, gt) == 1 / 2
    reach = np.array([False, False, True, True, False])
    assert m.coverage(cls, reach) == 1 / 2


def test_paths() -> None:
    a = np.array([[0.0, 0.0], [3.0, 4.0]])
    assert m.path_length(a) == 5.0
    assert m.hausdorff(a, a) == 0.0
    b = a + np.array([0.0, 1.0])
    # b's far endpoint (3, 5) is 1 m from a's end (3, 4); the lines are 0.6 m apart.
    assert abs(m.hausdorff(a, b) - 1.0) < 1e-9
    assert math.isnan(m.hausdorff(a, np.zeros((0, 2))))
    assert m.hausdorff(np.zeros((0, 2)), np.zeros((0, 2))) == 0.0


def test_hausdorff_is_the_dense_numpy_formula_bit_for_bit() -> None:
    """The compiled pass gives the very floats of the N x M matrix it replaced."""

    def dense(a: np.ndarray, b: np.ndarray) -> float:
        da, db = m._densify(a, 0.05), m._densify(b, 0.05)
        d2 = np.sum((da[:, None, :] - db[None, :, :]) ** 2, axis=-1)
        return float(math.sqrt(max(float(d2.min(axis=1).max()), float(d2.min(axis=0).max()))))

    rng = np.random.default_rng(15)
    for k in range(400):
        a = rng.normal(size=(int(rng.integers(1, 6)), 2)) * 3
        b = a.copy() if k % 5 == 0 else rng.normal(size=(int(rng.integers(1, 6)), 2)) * 3
        if k % 3 == 0:  # ties on a grid
            a, b = np.round(a, 1), np.round(b, 1)
        assert m.hausdorff(a, b) == dense(a, b)
