"""Scan smoothing (``mapping.smooth_rays``): what it does to walls, corners and jumps, that the
compiled kernel is the scalar arithmetic written out, and that every insertion path maps the same
smoothed scan."""

from __future__ import annotations

import math

import numpy as np
import pytest

from youbot_logs.config import Config, MappingConfig, validate
from youbot_logs.errors import ConfigError
from youbot_logs.frames import GridSpec
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.mapping.batch import ScanBatch
from youbot_logs.mapping.kernels.smooth import smooth_into
from youbot_logs.mapping.reference import insert_scan_reference
from youbot_logs.mapping.smoothing import smoothed

ANGLES = np.linspace(-2.0944, 2.0944, 684)
TOL = 0.06


def _noisy(true: np.ndarray, seed: int) -> np.ndarray:
    """The URG-04LX's noise (30 mm below 1 m, 3 % beyond) on finite ranges."""
    rng = np.random.default_rng(seed)
    sigma = 0.03 * np.maximum(1.0, np.where(np.isfinite(true), true, 1.0))
    return true + rng.standard_normal(true.size) * sigma


def _error(a: np.ndarray, true: np.ndarray) -> np.ndarray:
    """``a - true``, 0 where both are no returns (``inf - inf``)."""
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(true), a - true, 0.0)


def _wall(d: float, normal: float) -> np.ndarray:
    """Ranges to the infinite line at distance ``d`` with normal angle ``normal``."""
    cos = np.cos(ANGLES - normal)
    with np.errstate(divide="ignore"):
        return np.where(cos > 0.25, d / cos, np.inf)


def test_a_straight_wall_scatters_less() -> None:
    """On a wall 1 m away, the smoothed hits' distance to the wall (median, within 1.75 m) is
    under a third of the measured hits' for 10 rays each side; all but the rare outliers (a
    correction beyond twice the tolerance, 4 sigma here) are smoothed."""
    true = _wall(1.0, 0.3)
    near = np.isfinite(true) & (true < 1.75)
    cos = np.cos(ANGLES - 0.3)[near]
    for seed in range(3):
        r = _noisy(true, seed)
        s = smoothed(r, ANGLES, 5.0, 10, TOL)
        raw = float(np.median(np.abs(_error(r, true)[near] * cos)))
        out = float(np.median(np.abs(_error(s, true)[near] * cos)))
        assert out < raw / 3.0, (seed, raw, out)
        assert np.count_nonzero(s[near] != r[near]) >= 0.98 * np.count_nonzero(near)


def test_corners_and_jumps_stay_sharp() -> None:
    """A box 0.6 m away in front of a wall 1.5 m away: the rays on either side of each jump
    keep their own surface (no smoothed hit lands between the two: each lies within 4.5 sigma
    of its own surface), and a right-angled corner of two walls is not rounded (the smoothed
    hits near the corner within 3 cm of a wall, 1.2 cm RMS over all)."""
    far = _wall(1.5, 0.0)
    box = np.where(np.abs(ANGLES) < 0.2, 0.6 / np.cos(ANGLES), np.inf)
    true = np.minimum(far, box)
    r = _noisy(true, 7)
    s = smoothed(r, ANGLES, 5.0, 10, TOL)
    hit = np.isfinite(true) & (true < 5.0)
    sigma = 0.03 * np.maximum(1.0, true[hit])
    assert np.all(np.abs(_error(s, true))[hit] < 4.5 * sigma)
    on_box = np.abs(ANGLES) < 0.2
    assert np.all(s[on_box] < 0.75) and np.all(s[~on_box & hit] > 1.35)
    # a corner: the walls x = 1 and y = 1 (the laser at the origin, inside the corner)
    corner = np.minimum(_wall(1.0, 0.0), _wall(1.0, math.pi / 2))
    rc = _noisy(corner, 8)
    sc = smoothed(rc, ANGLES, 5.0, 10, TOL)
    px, py = sc * np.cos(ANGLES), sc * np.sin(ANGLES)
    ok = np.isfinite(corner) & (corner < 1.75)
    dist = np.minimum(np.abs(px - 1.0), np.abs(py - 1.0))[ok]
    near_corner = (np.abs(ANGLES - math.pi / 4) < 0.1)[ok]
    assert float(np.max(dist[near_corner])) < 0.03
    assert float(np.sqrt(np.mean(dist**2))) < 0.012


def test_what_is_not_a_hit_is_copied() -> None:
    """No-return rays, ranges beyond the limit, zeros, NaN and negative ranges come out as they
    went in, and so does every ray with ``smooth_rays = 0``; the output is float64."""
    r = _noisy(_wall(1.0, 0.0), 3)
    r[100:104] = np.inf
    r[300] = np.nan
    r[301] = -1.0
    r[302] = 0.0
    r[400] = 6.0
    s = smoothed(r.astype(np.float32), ANGLES, 5.0, 10, TOL)
    assert s.dtype == np.float64
    for k in (100, 101, 102, 103, 300, 301, 302, 400):
        assert s[k] == np.float32(r[k]) or (np.isnan(s[k]) and np.isnan(r[k]))
    assert np.array_equal(smoothed(r, ANGLES, 5.0, 0, TOL), r, equal_nan=True)
    # a ray whose every window holds a non-hit is not smoothed
    assert s[99] == np.float32(r[99]) or abs(s[99] - r[99]) < TOL


def test_the_kernel_is_its_scalar_arithmetic() -> None:
    """Bit for bit the kernel's own source run by the Python interpreter (numba's ``py_func``:
    IEEE double operations in the written order, no fused multiply-add, no reordering), on a
    scan with walls, a box, no-return rays and a lost return."""
    true = np.minimum(_wall(1.2, 0.4), np.where(np.abs(ANGLES + 0.5) < 0.1, 0.7, np.inf))
    r = _noisy(true, 11)
    r[500:503] = np.inf
    got = smoothed(r, ANGLES, 5.0, 6, TOL)
    want = np.empty_like(r)
    smooth_into.py_func(r, ANGLES, 5.0, 6, TOL, want)
    assert np.count_nonzero(got != r) > 300
    assert np.array_equal(got.view(np.int64), want.view(np.int64))


def _cfg(**kw: object) -> MappingConfig:
    base = {
        "size_m": 8.0,
        "cells_per_m": 15,
        "update": "per_cell",
        "p_free": 0.4,
        "p_occ": 0.7,
        "smooth_rays": 8,
        "min_chord_m": 0.05,
    }
    base.update(kw)
    return MappingConfig(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize("extra", [{}, {"scan_stride": 3}, {"dropout_max_rays": 3}])
def test_every_insertion_path_maps_the_same_smoothed_scans(extra: dict[str, object]) -> None:
    """:class:`OccupancyGrid`, :class:`ScanBatch` (float32 ranges, shared angles) and the
    reference insertion give the same levels with smoothing on, and smoothing changes them."""
    cfg = _cfg(**extra)
    spec = GridSpec((0.0, 0.0), cfg.size_m, cfg.cells_per_m)
    true = np.minimum(_wall(1.1, 0.2), _wall(1.4, 2.0))
    poses = [(0.0, 0.0, 0.0), (0.05, -0.02, 0.1), (0.1, 0.03, -0.2)]
    scans = []
    for i in range(3):
        r = _noisy(true, 20 + i).astype(np.float32)
        r[200 + i : 202 + i] = np.inf
        scans.append(r)
    grid = OccupancyGrid(cfg, spec)
    ref = np.zeros(spec.shape, dtype=np.int16)
    for pose, r in zip(poses, scans, strict=True):
        grid.insert_scan(pose, r, ANGLES, 5.0)
        ref = insert_scan_reference(ref, cfg, spec, pose, r, ANGLES, 5.0)
    batched = OccupancyGrid(cfg, spec)
    batch = ScanBatch(batched, 3)
    for i, (pose, r) in enumerate(zip(poses, scans, strict=True)):
        batch.add(pose, r, ANGLES, 5.0, i)
    batch.run()
    batch.apply()
    assert np.array_equal(grid.logodds, ref)
    assert np.array_equal(grid.logodds, batched.logodds)
    raw = OccupancyGrid(_cfg(smooth_rays=0, **extra), spec)
    for pose, r in zip(poses, scans, strict=True):
        raw.insert_scan(pose, r, ANGLES, 5.0)
    assert not np.array_equal(raw.logodds, grid.logodds)


def test_bad_values_are_refused() -> None:
    """A negative window or a tolerance that is not positive is a ConfigError naming the key."""
    for key, value in (("smooth_rays", -1), ("smooth_tol_m", 0.0)):
        with pytest.raises(ConfigError, match=f"mapping.{key}"):
            validate(Config().with_values({f"mapping.{key}": value}))
