"""The numpy CDR codec: byte-identical to mcap_ros2's encoder, exact round trips, schemas."""

from __future__ import annotations

import array
import math
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from mcap_ros2.decoder import generate_dynamic
from mcap_ros2.writer import serialize_dynamic

from youbot_logs.errors import InputError
from youbot_logs.log import cdr, schemas
from youbot_logs.log.messages import (
    TOP_LEVEL,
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
    prm_markers,
    prm_node_count,
    to_dict,
)

# --- strategies --------------------------------------------------------------------------------

f64 = st.floats(allow_nan=False, width=64)
f32 = st.floats(allow_nan=False, width=32)
text = st.text(max_size=12)
u32 = st.integers(0, 2**32 - 1)
i32 = st.integers(-(2**31), 2**31 - 1)
# mcap_ros2 encodes builtin Time.sec as uint32 when it ignores the schema's int32; keep sec >= 0
# for the byte comparison (sim time never is negative).
times = st.builds(Time, st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))
durations = st.builds(Duration, st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))
headers = st.builds(Header, times, text)
points = st.builds(Point, f64, f64, f64)
vectors = st.builds(Vector3, f64, f64, f64)
quats = st.builds(Quaternion, f64, f64, f64, f64)
poses = st.builds(Pose, points, quats)
colors = st.builds(ColorRGBA, f32, f32, f32, f32)


def arrays(dtype: Any, tail: tuple[int, ...] = (), max_n: int = 40) -> st.SearchStrategy[Any]:
    elements: Any = None
    if np.dtype(dtype).kind == "f":
        elements = st.floats(allow_nan=False, width=8 * np.dtype(dtype).itemsize)
    return st.integers(0, max_n).flatmap(lambda n: hnp.arrays(dtype, (n, *tail), elements=elements))


pose_stamped = st.builds(PoseStamped, headers, poses)
twist_stamped = st.builds(TwistStamped, headers, st.builds(Twist, vectors, vectors))
transform_stamped = st.builds(TransformStamped, headers, text, st.builds(Transform, vectors, quats))
tf_messages = st.builds(TFMessage, st.lists(transform_stamped, max_size=3).map(tuple))
scans = st.builds(
    LaserScan,
    headers,
    f32,
    f32,
    f32,
    f32,
    f32,
    f32,
    f32,
    arrays(np.float32, max_n=80),
    arrays(np.float32, max_n=5),
)


@st.composite
def grids(draw: st.DrawFn) -> OccupancyGrid:
    w, h = draw(st.integers(0, 9)), draw(st.integers(0, 9))
    info = MapMetaData(draw(times), draw(f32), w, h, draw(poses))
    data = draw(hnp.arrays(np.int8, (h, w)))
    return OccupancyGrid(draw(headers), info, data)


@st.composite
def map_states(draw: st.DrawFn) -> MapState:
    w, h = draw(st.integers(0, 9)), draw(st.integers(0, 9))
    return MapState(
        draw(headers),
        draw(u32),
        draw(f64),
        draw(f64),
        draw(f64),
        draw(u32),
        draw(f64),
        w,
        h,
        draw(hnp.arrays(np.int16, (h, w))),
    )


paths = st.builds(Path, headers, st.lists(pose_stamped, max_size=4).map(tuple))
images = st.builds(CompressedImage, headers, text, arrays(np.uint8, max_n=9))
mesh_files = st.builds(MeshFile, text, arrays(np.uint8, max_n=9))
markers = st.builds(
    Marker,
    header=headers,
    ns=text,
    id=i32,
    type=st.integers(0, 12),
    action=st.integers(0, 3),
    pose=poses,
    scale=vectors,
    color=colors,
    lifetime=durations,
    frame_locked=st.booleans(),
    points=arrays(np.float64, (3,), 7),
    colors=arrays(np.float32, (4,), 7),
    texture_resource=text,
    texture=images,
    uv_coordinates=arrays(np.float32, (2,), 5),
    text=text,
    mesh_resource=text,
    mesh_file=mesh_files,
    mesh_use_embedded_materials=st.booleans(),
)
marker_arrays = st.builds(MarkerArray, st.lists(markers, max_size=3).map(tuple))
covs = st.lists(f64, min_size=36, max_size=36).map(tuple)
pose_covs = st.builds(PoseWithCovariance, poses, covs)
odometries = st.builds(
    Odometry,
    headers,
    text,
    pose_covs,
    st.builds(TwistWithCovariance, st.builds(Twist, vectors, vectors), covs),
)
logs = st.builds(Log, times, st.integers(0, 255), text, text, text, text, u32)

STRATEGIES: dict[type[Record], st.SearchStrategy[Any]] = {
    LaserScan: scans,
    TFMessage: tf_messages,
    PoseStamped: pose_stamped,
    TwistStamped: twist_stamped,
    OccupancyGrid: grids(),
    MapState: map_states(),
    SessionCheckpoint: st.builds(
        SessionCheckpoint, headers, u32, u32, u32, text, arrays(np.uint8, max_n=9)
    ),
    Path: paths,
    MarkerArray: marker_arrays,
    Log: logs,
    String: st.builds(String, text),
    Marker: markers,
    TransformStamped: transform_stamped,
    Header: headers,
    Pose: poses,
    CompressedImage: images,
    MeshFile: mesh_files,
    Odometry: odometries,
    PoseWithCovarianceStamped: st.builds(PoseWithCovarianceStamped, headers, pose_covs),
}

_ENCODERS: dict[str, Any] = {}
_DECODERS: dict[str, Any] = {}


def ref_encode(rec: Record) -> bytes:
    """mcap_ros2's (pure Python) encoder on the record's plain dict."""
    if rec.TYPE not in _ENCODERS:
        _ENCODERS[rec.TYPE] = serialize_dynamic(rec.TYPE, schemas.SCHEMAS[rec.TYPE])[rec.TYPE]
    out: bytes = _ENCODERS[rec.TYPE](to_dict(rec))
    return out


def ref_decode(type_name: str, data: bytes) -> Any:
    if type_name not in _DECODERS:
        _DECODERS[type_name] = generate_dynamic(type_name, schemas.SCHEMAS[type_name])[type_name]
    return _DECODERS[type_name](data)


def plain(v: Any) -> Any:
    """mcap_ros2's decoded objects as plain dicts / lists."""
    if hasattr(v, "__slots__") and hasattr(v, "_type"):
        return {k: plain(getattr(v, k)) for k in v.__slots__}
    if isinstance(v, SimpleNamespace):
        return {k: plain(x) for k, x in vars(v).items()}
    if isinstance(v, list | tuple | array.array):
        return [plain(x) for x in v]
    if isinstance(v, bytes | bytearray):
        return list(v)
    return v


# --- byte identity, decodability, round trips ------------------------------------------------


@pytest.mark.parametrize("cls", list(STRATEGIES), ids=lambda c: c.__name__)
def test_byte_identical_to_mcap_ros2_and_round_trip(cls: type[Record]) -> None:
    @settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(STRATEGIES[cls])
    def check(rec: Record) -> None:
        ours = cdr.encode(rec)
        assert ours == ref_encode(rec)
        back = cdr.decode(rec.TYPE, ours)
        assert back == rec
        assert cdr.encode(back) == ours
        assert plain(ref_decode(rec.TYPE, ours)) == to_dict(rec)

    check()


def test_every_top_level_type_is_covered() -> None:
    assert set(TOP_LEVEL) <= set(STRATEGIES)
    assert {r.TYPE for r in TOP_LEVEL} <= cdr.SUPPORTED_TYPES


def test_edge_values_round_trip_bit_exact() -> None:
    ranges = np.array([np.inf, -np.inf, np.nan, 0.0, -0.0, 1e-45], dtype=np.float32)
    scan = LaserScan(Header.at(0, "laser"), range_max=5.0, ranges=ranges)
    data = cdr.encode(scan)
    back = cdr.decode(LaserScan.TYPE, data)
    assert back.ranges.tobytes() == ranges.tobytes()
    assert back == scan
    s = "ünïcödé ✓"
    log = Log.event(3, "kind", {"s": s, "x": [1, 2]})
    assert cdr.decode(Log.TYPE, cdr.encode(log)) == log
    assert cdr.decode(Log.TYPE, cdr.encode(log)).details() == {"s": s, "x": [1, 2]}  # type: ignore[union-attr]


def test_decoded_arrays_are_read_only_zero_copy_views() -> None:
    grid = OccupancyGrid(
        Header.at(1, "world"), MapMetaData(resolution=0.2, width=4, height=3), np.zeros((3, 4))
    )
    data = cdr.encode(grid)
    back = cdr.decode(OccupancyGrid.TYPE, data)
    assert not back.data.flags.writeable
    assert back.data.base is not None
    assert back.grid.shape == (3, 4)
    with pytest.raises(ValueError):
        back.data[0] = 1


def test_records_are_immutable_and_do_not_alias_inputs() -> None:
    ranges = np.ones(5, dtype=np.float32)
    scan = LaserScan(ranges=ranges)
    ranges[0] = 7.0
    assert scan.ranges[0] == 1.0
    assert ranges.flags.writeable
    with pytest.raises(AttributeError):
        scan.range_max = 3.0  # type: ignore[misc]
    assert LaserScan(angle_min=0.1).angle_min == float(np.float32(0.1))
    assert hash(Time(1, 2)) == hash(Time(1, 2))


def test_invalid_values_raise_input_error() -> None:
    with pytest.raises(InputError):
        Time(-(2**31) - 1, 0)
    with pytest.raises(InputError):
        Header(Time(), 3)  # type: ignore[arg-type]
    with pytest.raises(InputError):
        OccupancyGrid(info=MapMetaData(width=2, height=2), data=np.zeros(3))
    with pytest.raises(InputError):
        Marker(points=np.zeros((2, 2)))
    with pytest.raises(cdr.CdrError):
        cdr.decode(LaserScan.TYPE, b"\x00\x01\x00\x00\x01")
    with pytest.raises(cdr.CdrError):
        cdr.decode(LaserScan.TYPE, b"\x00\x00\x00\x00" + bytes(40))
    with pytest.raises(cdr.CdrError):
        cdr.decode("std_msgs/msg/String", b"\x00\x01\x00\x00")


def test_helpers() -> None:
    q = Quaternion.from_yaw(1.2)
    assert math.isclose(q.yaw(), 1.2)
    assert Time.from_ns(1_500_000_001).to_ns() == 1_500_000_001
    ma = prm_markers(5, [[0, 0], [1, 0], [1, 1]], [[0, 1], [1, 2]])
    assert prm_node_count(ma) == 3
    nodes, edges = ma.markers
    assert nodes.type == Marker.SPHERE_LIST and edges.type == Marker.LINE_LIST
    assert edges.points.shape == (4, 3)
    path = Path.from_xy(1, "world", [[0, 0], [3, 4]])
    assert path.xy().tolist() == [[0.0, 0.0], [3.0, 4.0]]


# --- schemas ---------------------------------------------------------------------------------


def test_full_definitions_have_every_dependency_once() -> None:
    sep = "\n" + "=" * 80 + "\nMSG: "
    for name, text in schemas.SCHEMAS.items():
        parts = text.split(sep)
        assert parts[0] == schemas.MSG_TEXTS[schemas.short_name(name)]
        deps = [p.split("\n", 1)[0] for p in parts[1:]]
        assert len(deps) == len(set(deps)), name
        needed: set[str] = set()
        todo = list(schemas.dependencies(name))
        while todo:
            d = todo.pop()
            if d not in needed:
                needed.add(d)
                todo.extend(schemas.dependencies(d))
        assert set(deps) == needed, name
        for p in parts[1:]:
            dep, body = p.split("\n", 1)
            assert body == schemas.MSG_TEXTS[dep]


def test_marker_schema_is_jazzy() -> None:
    text = schemas.SCHEMAS[Marker.TYPE]
    assert schemas.DISTRO == "jazzy"
    assert "int32 ARROW_STRIP=12" in text
    for dep in ("sensor_msgs/CompressedImage", "visualization_msgs/UVCoordinate"):
        assert f"MSG: {dep}\n" in text
    assert "MSG: builtin_interfaces/Time\n" in schemas.SCHEMAS[LaserScan.TYPE]
    assert "\nint32 sec\n" in schemas.SCHEMAS[Header.TYPE]
