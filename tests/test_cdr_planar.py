"""cdr's planar encoders (the recorder's busiest topics, built without their records) give the
bytes of ``encode`` on the records they stand for."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from youbot_logs.log import cdr
from youbot_logs.log.messages import (
    Header,
    LaserScan,
    PoseStamped,
    TFMessage,
    TransformStamped,
    TwistStamped,
)

_stamps = st.integers(0, 2**31 * 10**9 - 1)
_frames = st.sampled_from(["", "w", "world", "base_link", "laser", "odom12", "ä/frame"])
_reals = st.floats(allow_nan=True, allow_infinity=True)
_f32 = st.floats(-1e6, 1e6) | st.sampled_from([1e39, -1e39, float("inf"), 3.4028235e38, -0.0])


@given(_stamps, _frames, _reals, _reals, st.floats(-100, 100) | _reals)
@settings(max_examples=400, deadline=None)
def test_pose_stamped(t: int, frame: str, x: float, y: float, yaw: float) -> None:
    want = cdr.encode(PoseStamped.planar(t, frame, x, y, yaw))
    assert cdr.pose_stamped_planar(t, frame, x, y, yaw) == want


@given(_stamps, _frames, _frames, _reals, _reals, st.floats(-100, 100), _reals)
@settings(max_examples=400, deadline=None)
def test_tf(t: int, parent: str, child: str, x: float, y: float, yaw: float, z: float) -> None:
    want = cdr.encode(TFMessage((TransformStamped.planar(t, parent, child, x, y, yaw, z),)))
    assert cdr.tf_planar(t, parent, child, x, y, yaw, z) == want


@given(_stamps, _frames, _reals, _reals, _reals)
@settings(max_examples=300, deadline=None)
def test_twist(t: int, frame: str, f: float, lat: float, w: float) -> None:
    want = cdr.encode(TwistStamped.planar(t, frame, f, lat, w))
    assert cdr.twist_stamped_planar(t, frame, f, lat, w) == want


@given(
    _stamps,
    _frames,
    st.tuples(_f32, _f32, _f32, _f32, _f32, _f32, _f32),
    st.lists(st.floats(0, 30, width=32) | st.just(float("inf")), max_size=40),
)
@settings(max_examples=300, deadline=None)
def test_laser_scan(t: int, frame: str, geometry: tuple[float, ...], ranges: list[float]) -> None:
    r = np.array(ranges, dtype=np.float32)
    want = cdr.encode(LaserScan(Header.at(t, frame), *geometry, r))
    assert cdr.laser_scan(t, frame, geometry, r) == want  # type: ignore[arg-type]


def test_odd_inputs_take_the_record_path() -> None:
    r64 = np.linspace(0.1, 4.0, 9)  # float64: the record casts it
    geo = (-1.0, 1.0, 0.25, 0.0, 0.1, 0.0, 5.0)
    want = cdr.encode(LaserScan(Header.at(7, "laser"), *geo, r64))
    assert cdr.laser_scan(7, "laser", geo, r64) == want
    big = np.int64(3_000_000_000)
    assert cdr.pose_stamped_planar(big, "world", 1.0, 2.0, 0.5) == cdr.encode(  # type: ignore[arg-type]
        PoseStamped.planar(big, "world", 1.0, 2.0, 0.5)  # type: ignore[arg-type]
    )
