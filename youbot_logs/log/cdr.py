"""A numpy CDR codec for the log's records (XCDR1, little endian, plain CDR).

Wire format, as ``mcap_ros2`` and the ROS 2 middlewares write it: a 4-byte encapsulation header
``00 01 00 00`` (CDR_LE), then the fields in declaration order, each primitive aligned to its
size **relative to the end of the header**; strings are a ``uint32`` length that counts the
terminating NUL, the UTF-8 bytes and the NUL; sequences are a ``uint32`` element count, then
(only when not empty) the alignment of the element type and the elements. Bulk arrays go through
``numpy.frombuffer`` / ``tobytes`` (no per-element Python loop); decoded arrays are zero-copy
read-only views of the message bytes.

The output is byte-identical to ``mcap_ros2``'s encoder on the same messages (tested).
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from youbot_logs.errors import CdrError, InputError, LogError
from youbot_logs.frames import yaw_to_quaternion
from youbot_logs.log.messages import (
    ColorRGBA,
    CompressedImage,
    Duration,
    Header,
    LaserScan,
    Log,
    MapMetaData,
    MapState,
    Marker,
    MarkerArray,
    MeshFile,
    OccupancyGrid,
    Odometry,
    Path,
    Point,
    Pose,
    PoseStamped,
    PoseWithCovariance,
    PoseWithCovarianceStamped,
    Quaternion,
    Record,
    SessionCheckpoint,
    String,
    TFMessage,
    Time,
    Transform,
    TransformStamped,
    Twist,
    TwistStamped,
    TwistWithCovariance,
    Vector3,
    unchecked,
)
from youbot_logs.log.schemas import full_name

ENCAPSULATION_CDR_LE = b"\x00\x01\x00\x00"

_ZEROS = tuple(b"\x00" * i for i in range(8))
_U8 = struct.Struct("<B")
_I32 = struct.Struct("<i")
_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")
_TIME = struct.Struct("<iI")
_V3 = struct.Struct("<3d")
_V6 = struct.Struct("<6d")
_POSE = struct.Struct("<7d")
_RGBA = struct.Struct("<4f")
_SCAN = struct.Struct("<7f")
_SCAN_N = struct.Struct("<7fI")
_HDR = struct.Struct("<iII")
_META = struct.Struct("<iIfII")
_III = struct.Struct("<3i")
_Q4 = struct.Struct("<4d")
_COV = struct.Struct("<36d")


# ---------------------------------------------------------------------------------------------
# writer


class _Writer:
    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION_CDR_LE)

    def align(self, n: int) -> None:
        pad = -(len(self.buf) - 4) % n
        if pad:
            self.buf += _ZEROS[pad]

    def pack(self, st: struct.Struct, align: int, *values: Any) -> None:
        self.align(align)
        self.buf += st.pack(*values)

    def u8(self, v: int) -> None:
        self.buf += _U8.pack(v)

    def u32(self, v: int) -> None:
        self.align(4)
        self.buf += _U32.pack(v)

    def f64(self, v: float) -> None:
        self.align(8)
        self.buf += _F64.pack(v)

    def string(self, s: str) -> None:
        b = s.encode("utf-8")
        self.align(4)
        self.buf += _U32.pack(len(b) + 1)
        self.buf += b
        self.buf += b"\x00"

    def array(self, a: np.ndarray[Any, Any], align: int, count: int) -> None:
        self.align(4)
        self.buf += _U32.pack(count)
        if count:
            self.align(align)
            self.buf += a.tobytes()


def _w_time(w: _Writer, t: Time | Duration) -> None:
    w.pack(_TIME, 4, t.sec, t.nanosec)


def _w_header(w: _Writer, h: Header) -> None:
    w.pack(_TIME, 4, h.stamp.sec, h.stamp.nanosec)
    w.string(h.frame_id)


def _w_pose(w: _Writer, p: Pose) -> None:
    a, q = p.position, p.orientation
    w.pack(_POSE, 8, a.x, a.y, a.z, q.x, q.y, q.z, q.w)


def _w_vec3(w: _Writer, v: Vector3 | Point) -> None:
    w.pack(_V3, 8, v.x, v.y, v.z)


def _w_transform(w: _Writer, t: Transform) -> None:
    a, q = t.translation, t.rotation
    w.pack(_POSE, 8, a.x, a.y, a.z, q.x, q.y, q.z, q.w)


def _w_transform_stamped(w: _Writer, t: TransformStamped) -> None:
    _w_header(w, t.header)
    w.string(t.child_frame_id)
    _w_transform(w, t.transform)


def _w_pose_stamped(w: _Writer, p: PoseStamped) -> None:
    _w_header(w, p.header)
    _w_pose(w, p.pose)


def _w_twist(w: _Writer, t: Twist) -> None:
    a, b = t.linear, t.angular
    w.pack(_V6, 8, a.x, a.y, a.z, b.x, b.y, b.z)


def _w_pose_cov(w: _Writer, p: PoseWithCovariance) -> None:
    _w_pose(w, p.pose)
    w.pack(_COV, 8, *p.covariance)


def _w_pose_cov_stamped(w: _Writer, p: PoseWithCovarianceStamped) -> None:
    _w_header(w, p.header)
    _w_pose_cov(w, p.pose)


def _w_twist_cov(w: _Writer, t: TwistWithCovariance) -> None:
    _w_twist(w, t.twist)
    w.pack(_COV, 8, *t.covariance)


def _w_odometry(w: _Writer, o: Odometry) -> None:
    _w_header(w, o.header)
    w.string(o.child_frame_id)
    _w_pose_cov(w, o.pose)
    _w_twist_cov(w, o.twist)


def _w_twist_stamped(w: _Writer, t: TwistStamped) -> None:
    _w_header(w, t.header)
    _w_twist(w, t.twist)


def _w_tf(w: _Writer, m: TFMessage) -> None:
    w.u32(len(m.transforms))
    for t in m.transforms:
        _w_transform_stamped(w, t)


def _w_scan(w: _Writer, s: LaserScan) -> None:
    _w_header(w, s.header)
    w.pack(
        _SCAN,
        4,
        s.angle_min,
        s.angle_max,
        s.angle_increment,
        s.time_increment,
        s.scan_time,
        s.range_min,
        s.range_max,
    )
    w.array(s.ranges, 4, s.ranges.shape[0])
    w.array(s.intensities, 4, s.intensities.shape[0])


def _w_meta(w: _Writer, m: MapMetaData) -> None:
    t = m.map_load_time
    w.pack(_META, 4, t.sec, t.nanosec, m.resolution, m.width, m.height)
    _w_pose(w, m.origin)


def _w_grid(w: _Writer, g: OccupancyGrid) -> None:
    _w_header(w, g.header)
    _w_meta(w, g.info)
    w.array(g.data, 1, g.data.shape[0])


def _w_path(w: _Writer, p: Path) -> None:
    _w_header(w, p.header)
    w.u32(len(p.poses))
    for ps in p.poses:
        _w_pose_stamped(w, ps)


def _w_color(w: _Writer, c: ColorRGBA) -> None:
    w.pack(_RGBA, 4, c.r, c.g, c.b, c.a)


def _w_image(w: _Writer, m: CompressedImage) -> None:
    _w_header(w, m.header)
    w.string(m.format)
    w.array(m.data, 1, m.data.shape[0])


def _w_mesh_file(w: _Writer, m: MeshFile) -> None:
    w.string(m.filename)
    w.array(m.data, 1, m.data.shape[0])


def _w_marker(w: _Writer, m: Marker) -> None:
    _w_header(w, m.header)
    w.string(m.ns)
    w.pack(_III, 4, m.id, m.type, m.action)
    _w_pose(w, m.pose)
    _w_vec3(w, m.scale)
    _w_color(w, m.color)
    _w_time(w, m.lifetime)
    w.u8(1 if m.frame_locked else 0)
    w.array(m.points, 8, m.points.shape[0])
    w.array(m.colors, 4, m.colors.shape[0])
    w.string(m.texture_resource)
    _w_image(w, m.texture)
    w.array(m.uv_coordinates, 4, m.uv_coordinates.shape[0])
    w.string(m.text)
    w.string(m.mesh_resource)
    _w_mesh_file(w, m.mesh_file)
    w.u8(1 if m.mesh_use_embedded_materials else 0)


def _w_marker_array(w: _Writer, m: MarkerArray) -> None:
    w.u32(len(m.markers))
    for mk in m.markers:
        _w_marker(w, mk)


def _w_log(w: _Writer, m: Log) -> None:
    _w_time(w, m.stamp)
    w.u8(m.level)
    w.string(m.name)
    w.string(m.msg)
    w.string(m.file)
    w.string(m.function)
    w.u32(m.line)


def _w_string_msg(w: _Writer, m: String) -> None:
    w.string(m.data)


def _w_map_state(w: _Writer, m: MapState) -> None:
    _w_header(w, m.header)
    w.u32(m.scans_inserted)
    w.f64(m.origin_x)
    w.f64(m.origin_y)
    w.f64(m.size_m)
    w.u32(m.cells_per_m)
    w.f64(m.logodds_scale)
    w.u32(m.width)
    w.u32(m.height)
    w.array(m.logodds, 2, m.logodds.shape[0])


def _w_checkpoint(w: _Writer, m: SessionCheckpoint) -> None:
    _w_header(w, m.header)
    w.u32(m.version)
    w.u32(m.step)
    w.u32(m.crc32)
    w.string(m.state)
    w.array(m.data, 1, m.data.shape[0])


def _w_point(w: _Writer, p: Point) -> None:
    _w_vec3(w, p)


def _w_quat(w: _Writer, q: Quaternion) -> None:
    w.pack(_Q4, 8, q.x, q.y, q.z, q.w)


_ENCODERS: dict[type[Record], Callable[[_Writer, Any], None]] = {
    Time: _w_time,
    Duration: _w_time,
    Header: _w_header,
    ColorRGBA: _w_color,
    Point: _w_point,
    Vector3: _w_vec3,
    Quaternion: _w_quat,
    Pose: _w_pose,
    PoseStamped: _w_pose_stamped,
    Twist: _w_twist,
    TwistStamped: _w_twist_stamped,
    Transform: _w_transform,
    TransformStamped: _w_transform_stamped,
    TFMessage: _w_tf,
    LaserScan: _w_scan,
    MapMetaData: _w_meta,
    OccupancyGrid: _w_grid,
    Path: _w_path,
    CompressedImage: _w_image,
    MeshFile: _w_mesh_file,
    Marker: _w_marker,
    MarkerArray: _w_marker_array,
    Log: _w_log,
    String: _w_string_msg,
    MapState: _w_map_state,
    SessionCheckpoint: _w_checkpoint,
    PoseWithCovariance: _w_pose_cov,
    PoseWithCovarianceStamped: _w_pose_cov_stamped,
    TwistWithCovariance: _w_twist_cov,
    Odometry: _w_odometry,
}


def encode(record: Record) -> bytes:
    """The CDR bytes (with the encapsulation header) of a record."""
    fn = _ENCODERS.get(type(record))
    if fn is None:
        raise CdrError(f"no CDR encoder for {type(record).__name__}")
    w = _Writer()
    try:
        fn(w, record)
    except struct.error as exc:
        raise CdrError(f"cannot encode {record.TYPE}: {exc}") from None
    return bytes(w.buf)


# ---------------------------------------------------------------------------------------------
# planar messages without their records (the recorder's busiest topics)
#
# ``encode(PoseStamped.planar(...))`` and friends, byte for byte, from plain values: the bytes
# around the stamp and the frame names depend on the frame names only, so they are laid out
# once per name (by the writer above) and the values are packed into them.


_INT32 = range(-(2**31), 2**31)


@functools.lru_cache(maxsize=64)
def _layout(lead: int, frames: tuple[str, ...], align: int) -> tuple[bytes, bytes]:
    """``(before, after)``: the bytes between the encapsulation header and a stamp (``lead``
    uint32 counts of 1 first), and the frame-name strings after it up to the alignment of what
    follows."""
    w = _Writer()
    for _ in range(lead):
        w.u32(1)
    w.align(4)
    before = bytes(w.buf[4:])
    w.buf += _TIME.pack(0, 0)
    start = len(w.buf)
    for f in frames:
        w.string(f)
    w.align(align)
    return before, bytes(w.buf[start:])


def _stamp(stamp_ns: int) -> tuple[int, int] | None:
    if type(stamp_ns) is not int:
        return None
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return (sec, nanosec) if sec in _INT32 else None


def pose_stamped_planar(stamp_ns: int, frame_id: str, x: float, y: float, yaw: float) -> bytes:
    """``encode(PoseStamped.planar(stamp_ns, frame_id, x, y, yaw))``."""
    st = _stamp(stamp_ns)
    if st is None or type(frame_id) is not str:
        return encode(PoseStamped.planar(stamp_ns, frame_id, x, y, yaw))
    _, _, qz, qw = yaw_to_quaternion(yaw)
    before, after = _layout(0, (frame_id,), 8)
    return b"".join(
        (
            ENCAPSULATION_CDR_LE,
            before,
            _TIME.pack(*st),
            after,
            _POSE.pack(float(x), float(y), 0.0, 0.0, 0.0, float(qz), float(qw)),
        )
    )


def tf_planar(
    stamp_ns: int, parent: str, child: str, x: float, y: float, yaw: float, z: float = 0.0
) -> bytes:
    """``encode(TFMessage((TransformStamped.planar(stamp_ns, parent, child, x, y, yaw, z),)))``."""
    st = _stamp(stamp_ns)
    if st is None or type(parent) is not str or type(child) is not str:
        ts = TransformStamped.planar(stamp_ns, parent, child, x, y, yaw, z)
        return encode(TFMessage((ts,)))
    _, _, qz, qw = yaw_to_quaternion(yaw)
    before, after = _layout(1, (parent, child), 8)
    return b"".join(
        (
            ENCAPSULATION_CDR_LE,
            before,
            _TIME.pack(*st),
            after,
            _POSE.pack(float(x), float(y), float(z), 0.0, 0.0, float(qz), float(qw)),
        )
    )


def twist_stamped_planar(
    stamp_ns: int, frame_id: str, forward: float, lateral: float, yaw_rate: float
) -> bytes:
    """``encode(TwistStamped.planar(stamp_ns, frame_id, forward, lateral, yaw_rate))``."""
    st = _stamp(stamp_ns)
    if st is None or type(frame_id) is not str:
        return encode(TwistStamped.planar(stamp_ns, frame_id, forward, lateral, yaw_rate))
    before, after = _layout(0, (frame_id,), 8)
    twist = _V6.pack(float(forward), float(lateral), 0.0, 0.0, 0.0, float(yaw_rate))
    return b"".join((ENCAPSULATION_CDR_LE, before, _TIME.pack(*st), after, twist))


def laser_scan(
    stamp_ns: int,
    frame_id: str,
    geometry: tuple[float, float, float, float, float, float, float],
    ranges: np.ndarray[Any, Any],
) -> bytes:
    """``encode(LaserScan(Header.at(stamp_ns, frame_id), *geometry, ranges))``: ``geometry`` is
    ``(angle_min, angle_max, angle_increment, time_increment, scan_time, range_min,
    range_max)``, ``ranges`` float32 (no intensities)."""
    st = _stamp(stamp_ns)
    if (
        st is not None
        and type(frame_id) is str
        and type(ranges) is np.ndarray
        and ranges.dtype == np.float32
        and ranges.ndim == 1
    ):
        try:
            fields = _SCAN_N.pack(*(float(v) for v in geometry), ranges.shape[0])
        except (OverflowError, struct.error):
            pass  # beyond float32: the record rounds to infinity
        else:
            before, after = _layout(0, (frame_id,), 4)
            return b"".join(
                (
                    ENCAPSULATION_CDR_LE,
                    before,
                    _TIME.pack(*st),
                    after,
                    fields,
                    ranges.tobytes(),
                    _ZERO_COUNT,
                )
            )
    return encode(LaserScan(Header.at(stamp_ns, frame_id), *geometry, ranges))


_ZERO_COUNT = _U32.pack(0)


# ---------------------------------------------------------------------------------------------
# reader


class _Reader:
    __slots__ = ("data", "o")

    def __init__(self, data: bytes) -> None:
        if len(data) < 4:
            raise CdrError(f"CDR data of {len(data)} bytes has no encapsulation header")
        if data[0] != 0 or data[1] != 1:
            raise CdrError(
                f"unsupported CDR encapsulation {data[:2].hex()} (only CDR_LE 0001 is read)"
            )
        self.data = data
        self.o = 4

    def align(self, n: int) -> None:
        self.o += -(self.o - 4) % n

    def unpack(self, st: struct.Struct, align: int) -> tuple[Any, ...]:
        self.align(align)
        v = st.unpack_from(self.data, self.o)
        self.o += st.size
        return v

    def u8(self) -> int:
        v: int = self.data[self.o]
        self.o += 1
        return v

    def u32(self) -> int:
        self.align(4)
        v: int = _U32.unpack_from(self.data, self.o)[0]
        self.o += 4
        return v

    def f64(self) -> float:
        self.align(8)
        v: float = _F64.unpack_from(self.data, self.o)[0]
        self.o += 8
        return v

    def string(self) -> str:
        n = self.u32()
        if n == 0:
            return ""
        end = self.o + n
        if end > len(self.data):
            raise CdrError("string runs past the end of the message")
        s = self.data[self.o : end - 1].decode("utf-8")
        self.o = end
        return s

    def array(self, dtype: np.dtype[Any], align: int) -> Any:
        """A sequence of ``dtype`` elements as a zero-copy read-only view."""
        count = self.u32()
        if count:
            self.o += -(self.o - 4) % align
        end = self.o + count * dtype.itemsize
        if end > len(self.data):
            raise CdrError(f"sequence of {count} elements runs past the end of the message")
        a = np.frombuffer(self.data, dtype=dtype, count=count, offset=self.o)
        self.o = end
        return a

    def structs(self, dtype: np.dtype[Any], align: int, width: int) -> Any:
        """A sequence of structs of ``width`` ``dtype`` members as an ``(N, width)`` view."""
        count = self.u32()
        if count:
            self.o += -(self.o - 4) % align
        end = self.o + count * width * dtype.itemsize
        if end > len(self.data):
            raise CdrError(f"sequence of {count} structs runs past the end of the message")
        a = np.frombuffer(self.data, dtype=dtype, count=count * width, offset=self.o)
        self.o = end
        return a.reshape(count, width)


_DT_F32 = np.dtype("<f4")
_DT_F64 = np.dtype("<f8")
_DT_I8 = np.dtype("i1")
_DT_U8 = np.dtype("u1")
_DT_I16 = np.dtype("<i2")


# Decoders build records through the unchecked constructors: every value comes straight off the
# wire with the right type and range, so __post_init__'s coercion would only cost time.
_Time = unchecked(Time)
_Duration = unchecked(Duration)
_Header = unchecked(Header)
_Point = unchecked(Point)
_Vector3 = unchecked(Vector3)
_Quaternion = unchecked(Quaternion)
_Pose = unchecked(Pose)
_PoseStamped = unchecked(PoseStamped)
_Twist = unchecked(Twist)
_TwistStamped = unchecked(TwistStamped)
_Transform = unchecked(Transform)
_TransformStamped = unchecked(TransformStamped)
_TFMessage = unchecked(TFMessage)
_LaserScan = unchecked(LaserScan)
_MapMetaData = unchecked(MapMetaData)
_OccupancyGrid = unchecked(OccupancyGrid)
_Path = unchecked(Path)
_ColorRGBA = unchecked(ColorRGBA)
_CompressedImage = unchecked(CompressedImage)
_MeshFile = unchecked(MeshFile)
_Marker = unchecked(Marker)
_MarkerArray = unchecked(MarkerArray)
_Log = unchecked(Log)
_MapState = unchecked(MapState)
_SessionCheckpoint = unchecked(SessionCheckpoint)
_PoseWithCovariance = unchecked(PoseWithCovariance)
_PoseWithCovarianceStamped = unchecked(PoseWithCovarianceStamped)
_TwistWithCovariance = unchecked(TwistWithCovariance)
_Odometry = unchecked(Odometry)


def _r_time(r: _Reader) -> Time:
    return _Time(*r.unpack(_TIME, 4))


def _r_duration(r: _Reader) -> Duration:
    return _Duration(*r.unpack(_TIME, 4))


def _r_header(r: _Reader) -> Header:
    r.align(4)
    data, o = r.data, r.o
    sec, nanosec, n = _HDR.unpack_from(data, o)
    o += 12
    end = o + n
    if end > len(data):
        raise CdrError("string runs past the end of the message")
    r.o = end
    return _Header(_Time(sec, nanosec), data[o : end - 1].decode("utf-8") if n else "")


def _r_pose(r: _Reader) -> Pose:
    x, y, z, qx, qy, qz, qw = r.unpack(_POSE, 8)
    return _Pose(_Point(x, y, z), _Quaternion(qx, qy, qz, qw))


def _r_vec3(r: _Reader) -> Vector3:
    return _Vector3(*r.unpack(_V3, 8))


def _r_point(r: _Reader) -> Point:
    return _Point(*r.unpack(_V3, 8))


def _r_quat(r: _Reader) -> Quaternion:
    return _Quaternion(*r.unpack(_Q4, 8))


def _r_transform(r: _Reader) -> Transform:
    x, y, z, qx, qy, qz, qw = r.unpack(_POSE, 8)
    return _Transform(_Vector3(x, y, z), _Quaternion(qx, qy, qz, qw))


def _r_transform_stamped(r: _Reader) -> TransformStamped:
    h = _r_header(r)
    child = r.string()
    return _TransformStamped(h, child, _r_transform(r))


def _r_pose_stamped(r: _Reader) -> PoseStamped:
    h = _r_header(r)
    return _PoseStamped(h, _r_pose(r))


def _r_pose_cov(r: _Reader) -> PoseWithCovariance:
    p = _r_pose(r)
    return _PoseWithCovariance(p, r.unpack(_COV, 8))


def _r_pose_cov_stamped(r: _Reader) -> PoseWithCovarianceStamped:
    h = _r_header(r)
    return _PoseWithCovarianceStamped(h, _r_pose_cov(r))


def _r_twist_cov(r: _Reader) -> TwistWithCovariance:
    t = _r_twist(r)
    return _TwistWithCovariance(t, r.unpack(_COV, 8))


def _r_odometry(r: _Reader) -> Odometry:
    h = _r_header(r)
    child = r.string()
    return _Odometry(h, child, _r_pose_cov(r), _r_twist_cov(r))


def _r_twist(r: _Reader) -> Twist:
    a, b, c, d, e, f = r.unpack(_V6, 8)
    return _Twist(_Vector3(a, b, c), _Vector3(d, e, f))


def _r_twist_stamped(r: _Reader) -> TwistStamped:
    h = _r_header(r)
    return _TwistStamped(h, _r_twist(r))


def _r_tf(r: _Reader) -> TFMessage:
    n = r.u32()
    return _TFMessage(tuple(_r_transform_stamped(r) for _ in range(n)))


def _scan_fields(
    data: bytes, o: int
) -> tuple[float, float, float, float, float, float, float, NDArray[np.float32], int, int]:
    """A ``LaserScan``'s fields after its header (which ends at ``o``): ``(angle_min,
    angle_max, angle_increment, time_increment, scan_time, range_min, range_max, ranges,
    len(intensities), offset of the intensities)``, ``ranges`` a read-only view of ``data``;
    sequences running past the end are refused."""
    o += -(o - 4) % 4
    a0, a1, da, dt, st, r0, r1, n = _SCAN_N.unpack_from(data, o)
    o += 32
    end = o + 4 * n
    if end + 4 > len(data):
        raise CdrError(f"sequence of {n} ranges runs past the end of the message")
    ranges = np.frombuffer(data, _DT_F32, n, o)
    (m,) = _U32.unpack_from(data, end)
    o = end + 4
    if o + 4 * m > len(data):
        raise CdrError(f"sequence of {m} intensities runs past the end of the message")
    return a0, a1, da, dt, st, r0, r1, ranges, m, o


def _r_scan(r: _Reader) -> LaserScan:
    # The busiest message (every scan): straight-line code, no per-field method calls.
    h = _r_header(r)
    a0, a1, da, dt, st, r0, r1, ranges, m, o = _scan_fields(r.data, r.o)
    intens = np.frombuffer(r.data, _DT_F32, m, o)
    r.o = o + 4 * m
    return _LaserScan(h, a0, a1, da, dt, st, r0, r1, ranges, intens)


def _header_end(data: bytes) -> int:
    """Where the ``std_msgs/Header`` at the start of a message's CDR bytes ends (its frame
    name decoded and dropped, so that bytes :func:`decode` refuses are refused here too)."""
    if len(data) < 4 or data[0] != 0 or data[1] != 1:
        raise CdrError("not CDR_LE data")
    _sec, _nanosec, n = _HDR.unpack_from(data, 4)
    end: int = 16 + n
    if end > len(data):
        raise CdrError("string runs past the end of the message")
    if n:
        data[16 : end - 1].decode("utf-8")
    return end


def scan_values(
    data: bytes,
) -> tuple[tuple[float, float, float, float, float, int, int], NDArray[np.float32]]:
    """What a replay takes from a ``LaserScan``'s CDR bytes, without building the record:
    ``((angle_min, angle_max, angle_increment, range_min, range_max, len(ranges),
    len(intensities)), ranges)``, the values :func:`decode` gives (``ranges`` a read-only view
    of ``data``). Raises :class:`CdrError`, ``struct.error`` or ``ValueError`` where
    :func:`decode` would raise (the caller then decodes for the error's wording)."""
    a0, a1, da, _dt, _st, r0, r1, ranges, m, _o = _scan_fields(data, _header_end(data))
    return (a0, a1, da, r0, r1, int(ranges.size), m), ranges


def pose_stamped_values(data: bytes) -> tuple[float, float, float, float, float, float]:
    """``(x, y, qx, qy, qz, qw)`` of a ``PoseStamped``'s CDR bytes, without building the record
    (the values :func:`decode` gives). Raises where :func:`decode` would (as
    :func:`scan_values`)."""
    o = _header_end(data)
    o += -(o - 4) % 8
    x, y, _z, qx, qy, qz, qw = _POSE.unpack_from(data, o)
    return x, y, qx, qy, qz, qw


def pose_stamped_columns(datas: list[bytes]) -> NDArray[np.float64] | None:
    """``(x, y, qx, qy, qz, qw)`` of many ``PoseStamped`` CDR messages at once, as an ``(n, 6)``
    array whose row ``i`` is :func:`pose_stamped_values` of ``datas[i]``, bit for bit. For
    messages of one layout only (the same length and frame name, as one topic's are): None when
    they are not, or when any would make :func:`pose_stamped_values` raise (the caller then
    reads them one by one, for the values or for the error)."""
    n = len(datas)
    if n == 0:
        return np.zeros((0, 6), dtype=np.float64)
    first = datas[0]
    size = len(first)
    if size < 16 or any(len(d) != size for d in datas):
        return None
    try:
        end = _header_end(first)
    except (CdrError, struct.error, ValueError):
        return None
    o = end + (-(end - 4) % 8)
    if o + _POSE.size > size:
        return None
    rows = np.frombuffer(b"".join(datas), dtype=np.uint8).reshape(n, size)
    # every message: CDR_LE and the first one's frame name (its length field and its bytes)
    if not (np.all(rows[:, 0] == 0) and np.all(rows[:, 1] == 1)):
        return None
    head = np.frombuffer(first, dtype=np.uint8, count=end)[12:end]
    if not np.array_equal(rows[:, 12:end], np.broadcast_to(head, (n, end - 12))):
        return None
    pose = np.ascontiguousarray(rows[:, o : o + _POSE.size]).view("<f8").reshape(n, 7)
    out: NDArray[np.float64] = pose[:, [0, 1, 3, 4, 5, 6]].astype(np.float64)
    return out


def _r_meta(r: _Reader) -> MapMetaData:
    s, n, res, w, h = r.unpack(_META, 4)
    return _MapMetaData(_Time(s, n), res, w, h, _r_pose(r))


def _r_grid(r: _Reader) -> OccupancyGrid:
    h = _r_header(r)
    info = _r_meta(r)
    data = r.array(_DT_I8, 1)
    if data.size != info.width * info.height:
        raise CdrError(f"OccupancyGrid has {data.size} cells for {info.width} x {info.height}")
    return _OccupancyGrid(h, info, data)


def _r_path(r: _Reader) -> Path:
    h = _r_header(r)
    n = r.u32()
    return _Path(h, tuple(_r_pose_stamped(r) for _ in range(n)))


def _r_color(r: _Reader) -> ColorRGBA:
    return _ColorRGBA(*r.unpack(_RGBA, 4))


def _r_image(r: _Reader) -> CompressedImage:
    h = _r_header(r)
    fmt = r.string()
    return _CompressedImage(h, fmt, r.array(_DT_U8, 1))


def _r_mesh_file(r: _Reader) -> MeshFile:
    name = r.string()
    return _MeshFile(name, r.array(_DT_U8, 1))


def _r_marker(r: _Reader) -> Marker:
    header = _r_header(r)
    ns = r.string()
    mid, mtype, action = r.unpack(_III, 4)
    pose = _r_pose(r)
    scale = _r_vec3(r)
    color = _r_color(r)
    lifetime = _r_duration(r)
    frame_locked = r.u8() != 0
    points = r.structs(_DT_F64, 8, 3)
    colors = r.structs(_DT_F32, 4, 4)
    texture_resource = r.string()
    texture = _r_image(r)
    uv = r.structs(_DT_F32, 4, 2)
    text = r.string()
    mesh_resource = r.string()
    mesh_file = _r_mesh_file(r)
    embedded = r.u8() != 0
    return _Marker(
        header,
        ns,
        mid,
        mtype,
        action,
        pose,
        scale,
        color,
        lifetime,
        frame_locked,
        points,
        colors,
        texture_resource,
        texture,
        uv,
        text,
        mesh_resource,
        mesh_file,
        embedded,
    )


def _r_marker_array(r: _Reader) -> MarkerArray:
    n = r.u32()
    return _MarkerArray(tuple(_r_marker(r) for _ in range(n)))


def _r_log(r: _Reader) -> Log:
    stamp = _r_time(r)
    level = r.u8()
    name = r.string()
    msg = r.string()
    file = r.string()
    function = r.string()
    return _Log(stamp, level, name, msg, file, function, r.u32())


def _r_string_msg(r: _Reader) -> String:
    return String(r.string())


def _r_map_state(r: _Reader) -> MapState:
    h = _r_header(r)
    scans = r.u32()
    ox = r.f64()
    oy = r.f64()
    size = r.f64()
    cpm = r.u32()
    scale = r.f64()
    width = r.u32()
    height = r.u32()
    levels = r.array(_DT_I16, 2)
    if levels.size != width * height:
        raise CdrError(f"MapState has {levels.size} cells for {width} x {height}")
    return _MapState(h, scans, ox, oy, size, cpm, scale, width, height, levels)


def _r_checkpoint(r: _Reader) -> SessionCheckpoint:
    h = _r_header(r)
    version = r.u32()
    step = r.u32()
    crc = r.u32()
    state = r.string()
    return _SessionCheckpoint(h, version, step, crc, state, r.array(_DT_U8, 1))


_DECODERS: dict[str, Callable[[_Reader], Record]] = {
    Time.TYPE: _r_time,
    Duration.TYPE: _r_duration,
    Header.TYPE: _r_header,
    ColorRGBA.TYPE: _r_color,
    Point.TYPE: _r_point,
    Vector3.TYPE: _r_vec3,
    Quaternion.TYPE: _r_quat,
    Pose.TYPE: _r_pose,
    PoseStamped.TYPE: _r_pose_stamped,
    Twist.TYPE: _r_twist,
    TwistStamped.TYPE: _r_twist_stamped,
    Transform.TYPE: _r_transform,
    TransformStamped.TYPE: _r_transform_stamped,
    TFMessage.TYPE: _r_tf,
    LaserScan.TYPE: _r_scan,
    MapMetaData.TYPE: _r_meta,
    OccupancyGrid.TYPE: _r_grid,
    Path.TYPE: _r_path,
    CompressedImage.TYPE: _r_image,
    MeshFile.TYPE: _r_mesh_file,
    Marker.TYPE: _r_marker,
    MarkerArray.TYPE: _r_marker_array,
    Log.TYPE: _r_log,
    String.TYPE: _r_string_msg,
    MapState.TYPE: _r_map_state,
    SessionCheckpoint.TYPE: _r_checkpoint,
    PoseWithCovariance.TYPE: _r_pose_cov,
    PoseWithCovarianceStamped.TYPE: _r_pose_cov_stamped,
    TwistWithCovariance.TYPE: _r_twist_cov,
    Odometry.TYPE: _r_odometry,
}

SUPPORTED_TYPES: frozenset[str] = frozenset(_DECODERS)
"""Full type names (``pkg/msg/Type``) the codec decodes."""


def _normalize(type_name: str) -> str:
    try:
        return full_name(type_name)
    except LogError:
        return type_name


def supports(type_name: str) -> bool:
    """Whether the codec decodes ``type_name`` (``pkg/msg/Type`` or ``pkg/Type``)."""
    return _normalize(type_name) in _DECODERS


def decode(type_name: str, data: bytes) -> Record:
    """Decode CDR bytes of ``type_name`` (``pkg/msg/Type`` or ``pkg/Type``) into a record."""
    fn = _DECODERS.get(type_name) or _DECODERS.get(_normalize(type_name))
    if fn is None:
        raise CdrError(f"no CDR decoder for {type_name!r}")
    try:
        return fn(_Reader(bytes(data)))
    except CdrError:
        raise
    except (struct.error, ValueError, IndexError, UnicodeDecodeError, InputError) as exc:
        raise CdrError(f"cannot decode {type_name}: {exc}") from None


__all__ = [
    "ENCAPSULATION_CDR_LE",
    "SUPPORTED_TYPES",
    "CdrError",
    "decode",
    "encode",
    "pose_stamped_columns",
    "pose_stamped_values",
    "scan_values",
]
