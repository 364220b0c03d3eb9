"""The TF buffer: tf2's interpolation, chains through static and dynamic links, no
extrapolation beyond the timeout, and the generic schema decoder (Odometry)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bag_world import bag, odom_samples

from youbot_logs.bag import open_bag
from youbot_logs.bag.msgdef import Decoder, flatten, parse
from youbot_logs.bag.tf import TfBuffer, Transform, slerp
from youbot_logs.errors import TransformError

S = 1_000_000_000


def _yaw(yaw: float, x: float = 0.0, y: float = 0.0) -> Transform:
    return Transform((x, y, 0.0), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))


def _buffer() -> TfBuffer:
    tf = TfBuffer("test.bag")
    tf.add("odom", "base", 10 * S, _yaw(0.0, 0.0, 0.0), static=False)
    tf.add("odom", "base", 11 * S, _yaw(math.pi / 2, 2.0, 4.0), static=False)
    tf.add("/base", "/laser", 0, _yaw(0.0, 0.1, 0.0), static=True)
    tf.add("map", "odom", 0, _yaw(math.pi, 1.0, 0.0), static=True)
    return tf


def test_interpolation_linear_translation_slerp_rotation() -> None:
    tf = _buffer()
    t = tf.lookup("odom", "base", 10 * S + S // 4)
    assert t.translation[:2] == pytest.approx((0.5, 1.0))
    assert t.yaw == pytest.approx(math.pi / 8)
    laser = tf.lookup("odom", "laser", 10 * S + S // 2)
    yaw = math.pi / 4
    assert laser.planar() == pytest.approx(
        (1.0 + 0.1 * math.cos(yaw), 2.0 + 0.1 * math.sin(yaw), yaw)
    )


def test_chain_through_the_common_ancestor_and_inverse() -> None:
    tf = _buffer()
    a = tf.lookup("map", "laser", 10 * S)
    assert a.planar() == pytest.approx((1.0 - 0.1, 0.0, math.pi), abs=1e-12)
    b = tf.lookup("laser", "map", 10 * S)
    p = (b * a).translation
    assert p == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_no_extrapolation_beyond_the_timeout() -> None:
    tf = _buffer()
    held = tf.lookup("odom", "base", 11 * S + S // 10, timeout_ns=S // 5)
    assert held.translation[:2] == pytest.approx((2.0, 4.0))
    with pytest.raises(TransformError) as exc:
        tf.lookup("odom", "base", 11 * S + S // 2, timeout_ns=S // 5)
    text = str(exc.value)
    assert "test.bag" in text and "odom -> base" in text and "\n" not in text
    with pytest.raises(TransformError):
        tf.lookup("odom", "base", 9 * S, timeout_ns=0)


def test_unknown_frames_and_separate_trees() -> None:
    tf = _buffer()
    tf.add("world", "marker", 0, Transform(), static=True)
    with pytest.raises(TransformError, match="frame 'lazer' does not exist"):
        tf.lookup("odom", "lazer", 10 * S)
    with pytest.raises(TransformError, match="no TF path"):
        tf.lookup("odom", "marker", 10 * S)


def test_slerp_shorter_arc_and_unit_length() -> None:
    a = _yaw(3.0).rotation
    b = _yaw(-3.0).rotation  # 0.28 rad away through pi
    m = slerp(a, b, 0.5)
    assert Transform((0, 0, 0), m).yaw == pytest.approx(math.pi, abs=1e-9) or Transform(
        (0, 0, 0), m
    ).yaw == pytest.approx(-math.pi, abs=1e-9)
    assert sum(v * v for v in m) == pytest.approx(1.0)
    rng = np.random.default_rng(3)
    for _ in range(50):
        y0, y1, f = rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform()
        d = (y1 - y0 + math.pi) % (2 * math.pi) - math.pi
        got = Transform((0, 0, 0), slerp(_yaw(y0).rotation, _yaw(y1).rotation, f)).yaw
        want = (y0 + f * d + math.pi) % (2 * math.pi) - math.pi
        assert abs((got - want + math.pi) % (2 * math.pi) - math.pi) < 1e-9


def test_upside_down_laser() -> None:
    flipped = Transform((0, 0, 0), (1.0, 0.0, 0.0, 0.0))  # roll pi
    assert flipped.upside_down
    assert not _yaw(1.0).upside_down


def test_odometry_decoded_from_the_bag_schema() -> None:
    b = open_bag(bag("short_jazzy", duration_s=6.0))
    first = next(iter(b.messages(["/odom"])))
    assert isinstance(first.value, dict)
    flat = flatten(first.value)
    assert flat["header.frame_id"] == "odom" and flat["child_frame_id"] == "base_footprint"
    yaw = odom_samples()[0][1][2]
    assert flat["pose.pose.orientation.w"] == math.cos(yaw / 2)
    assert first.value["pose"]["covariance"].shape == (36,)


def test_generic_decoder_constants_arrays_strings() -> None:
    text = (
        'uint8 KIND=3\nstring NAME = "a # b"\nint16[] values\nstring<=8 label\n'
        "float64[2] pair\nbool flag  # a comment\n"
    )
    d = parse("pkg/msg/T", text)
    assert [f.name for f in d.types["pkg/T"]] == ["values", "label", "pair", "flag"]
    data = (
        b"\x00\x01\x00\x00" + b"\x02\x00\x00\x00" + b"\x05\x00\xfb\xff" + b"\x03\x00\x00\x00ok\x00"
    )
    data += b"\x00" + np.array([1.5, -2.0]).tobytes() + b"\x01"
    msg = Decoder("pkg/msg/T", text)(data)
    assert msg["values"].tolist() == [5, -5] and msg["label"] == "ok"
    assert msg["pair"].tolist() == [1.5, -2.0] and msg["flag"]


def test_many_samples_out_of_order_and_repeated() -> None:
    tf = TfBuffer("many")
    n = 10_000  # more than one block of samples
    order = np.random.default_rng(0).permutation(n)
    for k in order.tolist():
        tf.add("odom", "base", k * S // 10, _yaw(0.0, k * 0.01, 0.0), static=False)
    tf.add("odom", "base", 5 * S, _yaw(0.0, 99.0, 0.0), static=False)  # the last one wins
    assert tf.lookup("odom", "base", 5 * S).translation[0] == 99.0
    assert tf.lookup("odom", "base", 123 * S + S // 20).translation[0] == pytest.approx(12.305)
    tf.add("odom", "base", n * S // 10, _yaw(0.0, 1e3, 0.0), static=False)  # added after use
    assert tf.lookup("odom", "base", n * S // 10).translation[0] == 1e3
