"""Frames: the seed's formulas, round trips, rotation by 2 pi, cell centres."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from youbot_logs import frames, pmath, stack

coord = st.floats(-100, 100, allow_nan=False)
yaw = st.floats(-10, 10, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(coord, coord, coord, coord, yaw)
def test_robot_gps_round_trip(px: float, py: float, rx: float, ry: float, th: float) -> None:
    pose = (rx, ry, th)
    g = frames.robot_to_gps([[px, py]], pose)
    back = frames.gps_to_robot(g, pose)
    np.testing.assert_allclose(back, [[px, py]], atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(coord, coord, yaw)
def test_rotation_by_two_pi(px: float, py: float, th: float) -> None:
    a = frames.robot_to_gps([[px, py]], (1.0, 2.0, th))
    b = frames.robot_to_gps([[px, py]], (1.0, 2.0, th + 2 * math.pi))
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_rep103_forward_and_left() -> None:
    pose = (1.0, 2.0, math.pi / 2)  # facing world +y
    np.testing.assert_allclose(frames.robot_to_gps([[1.0, 0.0]], pose), [[1.0, 3.0]], atol=1e-12)
    np.testing.assert_allclose(frames.robot_to_gps([[0.0, 1.0]], pose), [[0.0, 2.0]], atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(coord, coord, coord, coord)
def test_gps_map_round_trip(px: float, py: float, ox: float, oy: float) -> None:
    m = frames.gps_to_map([px, py], [ox, oy], 50.0)
    np.testing.assert_allclose(frames.map_to_gps(m, [ox, oy], 50.0), [px, py], atol=1e-9)


def test_origin_is_map_centre() -> None:
    spec = frames.GridSpec((-2.125, -4.975), 50.0, 5)
    assert spec.shape == (250, 250)
    np.testing.assert_array_equal(spec.gps_to_cell([[-2.125, -4.975]]), [[125, 125]])
    np.testing.assert_allclose(spec.corner, (-27.125, -29.975))


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 249), st.integers(0, 249))
def test_cell_centres_map_back_to_their_cell(ix: int, iy: int) -> None:
    spec = frames.GridSpec((0.3, -1.7), 50.0, 5)
    centre = spec.cell_to_gps([[ix, iy]])
    np.testing.assert_array_equal(spec.gps_to_cell(centre), [[ix, iy]])


def test_grid_spec_immutable_and_hashable() -> None:
    a = frames.GridSpec((0.0, 0.0), 50.0, 5)
    assert a == frames.GridSpec((0.0, 0.0), 50.0, 5)
    assert len({a, frames.GridSpec((0.0, 0.0), 50.0, 5)}) == 1
    try:
        a.size_m = 3.0  # type: ignore[misc]
    except AttributeError:
        pass
    else:  # pragma: no cover
        raise AssertionError("GridSpec must be immutable")


@settings(max_examples=200, deadline=None)
@given(yaw)
def test_canonical_yaw_is_what_a_reader_recovers(th: float) -> None:
    c = frames.canonical_yaw(th)
    q = frames.yaw_to_quaternion(th)  # what the recorder writes
    assert frames.quaternion_to_yaw(*q) == c  # what the replay reads: bit for bit
    assert abs(frames.wrap_angle(c - th)) < 1e-12


def _reference_scan_hits(ranges: np.ndarray, angles: np.ndarray, pose: tuple[float, ...]) -> Any:
    """scan_hits_to_gps as first written (robot-frame points, then robot_to_gps's formula)."""
    s, c = pmath.sincos_array(angles)
    hit = np.isfinite(ranges)
    rh = ranges[hit]
    local = np.empty((rh.size, 2))
    local[:, 0] = rh * c[hit]
    local[:, 1] = rh * s[hit]
    sy, cy = pmath.sincos(float(pose[2]))
    out = np.empty(local.shape)
    out[:, 0] = (cy * local[:, 0] - sy * local[:, 1]) + float(pose[0])
    out[:, 1] = (sy * local[:, 0] + cy * local[:, 1]) + float(pose[1])
    return out


@settings(max_examples=300, deadline=None)
@given(
    st.integers(0, 700),
    st.integers(0, 2**32 - 1),
    coord,
    coord,
    yaw,
    st.sampled_from([0.0, 0.3, 1.0]),
)
def test_scan_hits_bit_identical_to_the_reference(
    n: int, seed: int, x: float, y: float, th: float, no_return: float
) -> None:
    """The vectorized scan_hits_to_gps / robot_to_gps give the very bits of the formulas
    written out (same operations in the same order), NaN / inf rays dropped, any pose form."""
    rng = np.random.default_rng(seed)
    angles = stack.scan_angles(float(rng.uniform(-3, 0)), float(rng.uniform(1e-4, 0.01)), n)
    ranges = rng.uniform(0.0, 6.0, n) * 10.0 ** float(rng.integers(-3, 3))
    ranges[rng.random(n) < no_return] = np.inf
    if n:
        ranges[rng.integers(n)] = np.nan
    want = _reference_scan_hits(ranges, angles, (x, y, th))
    for pose in ((x, y, th), [x, y, th], np.array([x, y, th])):
        got = frames.scan_hits_to_gps(ranges, angles, pose)
        assert got.shape == want.shape and got.tobytes() == want.tobytes()
    q = rng.normal(size=(n, 2)) * 50.0
    sy, cy = pmath.sincos(th)
    ref = np.stack([(cy * q[:, 0] - sy * q[:, 1]) + x, (sy * q[:, 0] + cy * q[:, 1]) + y], 1)
    assert frames.robot_to_gps(q, (x, y, th)).tobytes() == ref.tobytes()
