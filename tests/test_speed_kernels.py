"""The compiled kernels that keep scipy off the replay path give scipy's results exactly."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from youbot_logs.mapping.inflation import disk, inflate, traversable
from youbot_logs.mapping.regions import connected_region


@pytest.mark.parametrize("seed", range(40))
def test_connected_region_equals_ndimage_label(seed: int) -> None:
    rng = np.random.default_rng(seed)
    h, w = (int(v) for v in rng.integers(1, 50, 2))
    mask = rng.random((h, w)) < rng.uniform(0.3, 0.8)
    for _ in range(5):
        iy, ix = int(rng.integers(0, h)), int(rng.integers(0, w))
        labels, _count = ndimage.label(mask)
        expected = labels == labels[iy, ix] if mask[iy, ix] else np.zeros_like(mask)
        assert np.array_equal(connected_region(mask, iy, ix), expected)


def test_connected_region_outside_the_grid() -> None:
    with pytest.raises(IndexError):
        connected_region(np.ones((3, 3), dtype=np.bool_), 3, 0)


@pytest.mark.parametrize("seed", range(20))
@pytest.mark.parametrize("unknown_is_free", [False, True])
def test_traversable_equals_binary_dilation(seed: int, unknown_is_free: bool) -> None:
    rng = np.random.default_rng(seed)
    h, w = (int(v) for v in rng.integers(1, 40, 2))
    levels = np.array([-5, 0, 7], dtype=np.int16)
    lo = rng.choice(levels, size=(h, w), p=rng.dirichlet([1.0, 1.0, 1.0]))
    blocking = lo > 0 if unknown_is_free else lo >= 0
    for r in range(5):
        grown = (
            ndimage.binary_dilation(blocking, structure=disk(r), border_value=0)
            if r > 0
            else blocking
        )
        assert np.array_equal(traversable(lo, r, unknown_is_free), ~grown)


@pytest.mark.parametrize("seed", range(20))
def test_inflate_equals_the_scipy_maximum_filter(seed: int) -> None:
    rng = np.random.default_rng(seed)
    h, w = (int(v) for v in rng.integers(1, 40, 2))
    p = np.full((h, w), 0.5)
    touched = rng.random((h, w)) < rng.uniform(0.0, 0.5)
    p[touched] = rng.choice(np.array([0.001, 0.2, 0.45, 0.7, 0.999]), size=int(touched.sum()))
    for r in range(6):
        expected = (
            ndimage.maximum_filter(p, footprint=disk(r), mode="constant", cval=-np.inf)
            if r > 0
            else p
        )
        assert np.array_equal(inflate(p, r), expected)
