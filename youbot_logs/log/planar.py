"""CDR of the localization's messages without their records: the raw odometry (``/odom``), the
fix and the estimate with their covariances (``/gps``, ``/pose/covariance``), byte for byte what
:func:`~youbot_logs.log.cdr.encode` makes of the records, and their poses read back straight off
the bytes (as :func:`~youbot_logs.log.cdr.pose_stamped_values` for a ``PoseStamped``)."""

from __future__ import annotations

from youbot_logs.errors import CdrError
from youbot_logs.frames import yaw_to_quaternion
from youbot_logs.log.cdr import (
    _COV,
    _POSE,
    _TIME,
    _U32,
    _V6,
    ENCAPSULATION_CDR_LE,
    _header_end,
    _layout,
    _stamp,
    encode,
)
from youbot_logs.log.messages import (
    Header,
    Odometry,
    Pose,
    PoseStamped,
    PoseWithCovariance,
    PoseWithCovarianceStamped,
    Twist,
    TwistWithCovariance,
    Vector3,
)


def pose_cov_stamped_planar(
    stamp_ns: int, frame_id: str, x: float, y: float, yaw: float, cov6: tuple[float, ...]
) -> bytes:
    """``encode(PoseWithCovarianceStamped(...))`` of a planar pose and a 6 x 6 covariance."""
    st = _stamp(stamp_ns)
    if st is None or type(frame_id) is not str or len(cov6) != 36:
        hdr = Header.at(stamp_ns, frame_id)
        rec = PoseWithCovarianceStamped(hdr, PoseWithCovariance(Pose.planar(x, y, yaw), cov6))
        return encode(rec)
    _, _, qz, qw = yaw_to_quaternion(yaw)
    before, after = _layout(0, (frame_id,), 8)
    return b"".join(
        (
            ENCAPSULATION_CDR_LE,
            before,
            _TIME.pack(*st),
            after,
            _POSE.pack(float(x), float(y), 0.0, 0.0, 0.0, float(qz), float(qw)),
            _COV.pack(*(float(v) for v in cov6)),
        )
    )


def odometry_planar(
    stamp_ns: int,
    frame_id: str,
    child: str,
    x: float,
    y: float,
    yaw: float,
    cov6: tuple[float, ...],
    twist: tuple[float, float, float],
) -> bytes:
    """``encode(Odometry(...))`` of a planar pose (6 x 6 covariance ``cov6``) and a body twist
    (forward, lateral, yaw rate; zero covariance)."""
    st = _stamp(stamp_ns)
    if st is None or type(frame_id) is not str or type(child) is not str or len(cov6) != 36:
        hdr = Header.at(stamp_ns, frame_id)
        tw = Twist(Vector3(twist[0], twist[1], 0.0), Vector3(0.0, 0.0, twist[2]))
        rec = Odometry(
            hdr,
            child,
            PoseWithCovariance(Pose.planar(x, y, yaw), cov6),
            TwistWithCovariance(tw),
        )
        return encode(rec)
    _, _, qz, qw = yaw_to_quaternion(yaw)
    before, after = _layout(0, (frame_id, child), 8)
    return b"".join(
        (
            ENCAPSULATION_CDR_LE,
            before,
            _TIME.pack(*st),
            after,
            _POSE.pack(float(x), float(y), 0.0, 0.0, 0.0, float(qz), float(qw)),
            _COV.pack(*(float(v) for v in cov6)),
            _V6.pack(float(twist[0]), float(twist[1]), 0.0, 0.0, 0.0, float(twist[2])),
            _ZERO_COV,
        )
    )


_ZERO_COV = _COV.pack(*([0.0] * 36))


def pose_values_of(type_name: str, data: bytes) -> tuple[float, float, float, float, float, float]:
    """:func:`pose_stamped_values` of a ``PoseStamped``, ``PoseWithCovarianceStamped`` (its
    pose) or ``Odometry`` (its pose; the child frame's name is skipped), checked to be as long
    as :func:`decode` needs."""
    o = _header_end(data)
    need = 56
    if type_name == Odometry.TYPE:
        if o + 4 > len(data):
            raise CdrError("string runs past the end of the message")
        o += -(o - 4) % 4
        (n,) = _U32.unpack_from(data, o)
        if o + 4 + n > len(data):
            raise CdrError("string runs past the end of the message")
        if n:
            data[o + 4 : o + 3 + n].decode("utf-8")
        o += 4 + n
        need = 56 + 288 + 48 + 288
    elif type_name == PoseWithCovarianceStamped.TYPE:
        need = 56 + 288
    elif type_name != PoseStamped.TYPE:
        raise CdrError(f"{type_name} holds no pose")
    o += -(o - 4) % 8
    if o + need > len(data):
        raise CdrError("the message ends before its pose does")
    x, y, _z, qx, qy, qz, qw = _POSE.unpack_from(data, o)
    return x, y, qx, qy, qz, qw


def odom_msg(t_ns: int, odom: tuple[float, float, float]) -> bytes:
    """``/odom``: the raw wheel odometry's pose in the odometry frame (no covariance, no
    twist: the increments between two of them are what localization uses)."""
    zero = (0.0,) * 36
    return odometry_planar(
        t_ns, "odom", "base_link", odom[0], odom[1], odom[2], zero, (0.0, 0.0, 0.0)
    )


def fix_msg(t_ns: int, x: float, y: float, yaw: float, cov6: tuple[float, ...]) -> bytes:
    """``/gps``: the raw absolute fix and its noise's covariance."""
    return pose_cov_stamped_planar(t_ns, "world", x, y, yaw, cov6)


__all__ = ["fix_msg", "odom_msg", "odometry_planar", "pose_cov_stamped_planar", "pose_values_of"]
