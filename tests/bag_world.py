"""A world the project does not otherwise know, and ROS 2 bags of it written by ``rosbags``.

The world: an L-shaped room (the union of [0, 8] x [0, 4] and [0, 4] x [0, 8], shifted by
``SHIFT`` so no wall face lies on a cell edge) with 0.2 m thick walls, a 1 m doorway in the east
wall opening on empty space, and a round pillar. Everything is drawn analytically and the laser
is ray-cast analytically here (slabs for the wall boxes, a quadratic for the pillar): nothing
from ``youbot_logs`` is used to make the bags.

The robot (REP 105 frames): ``/tf`` ``odom -> base_footprint`` at 30 Hz, ``/tf_static``
``base_footprint -> base_scan`` 0.1 m ahead (0.18 m up), ``/odom`` (nav_msgs/Odometry) at 25 Hz,
``/scan`` 360 rays over 270 deg, 12 m, 15 Hz, stamped between TF samples; header stamps near
1.7e9 s, log (receive) times a few ms later. A few rays are NaN, -inf, below ``range_min``; no
returns are +inf or (every other one) 13 m (above ``range_max``).
"""

from __future__ import annotations

import atexit
import functools
import itertools
import math
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

SHIFT = (0.0137, -0.0213)
T0_NS = 1_700_000_000_123_456_789
TF_HZ = 30.0
ODOM_HZ = 25.0
SCAN_HZ = 15.0
SCAN_OFFSET_S = 0.0123
"""First scan stamp after the first TF sample (never on a TF sample)."""
RAYS = 360
FOV = math.radians(270.0)
RANGE_MAX = 12.0
RANGE_MIN = 0.12
LASER_X = 0.1
LASER_Z = 0.18
SPEED = 0.8
TURN_RATE = 1.2


def _box(x0: float, x1: float, y0: float, y1: float) -> tuple[float, float, float, float]:
    return (x0 + SHIFT[0], x1 + SHIFT[0], y0 + SHIFT[1], y1 + SHIFT[1])


BOXES = (
    _box(-0.2, 8.2, -0.2, 0.0),  # south
    _box(8.0, 8.2, -0.2, 1.5),  # east, below the doorway
    _box(8.0, 8.2, 2.5, 4.2),  # east, above the doorway
    _box(4.0, 8.2, 4.0, 4.2),  # the notch, south face
    _box(4.0, 4.2, 4.0, 8.2),  # the notch, west face
    _box(-0.2, 4.2, 8.0, 8.2),  # north
    _box(-0.2, 0.0, -0.2, 8.2),  # west
)
PILLAR = (2.0 + SHIFT[0], 2.0 + SHIFT[1], 0.25)
WAYPOINTS = ((1.0, 1.0), (6.5, 1.0), (6.5, 3.0), (3.0, 3.0), (3.0, 7.0), (1.0, 7.0), (1.0, 1.2))


def _legs() -> list[tuple[str, float, tuple[float, float, float], tuple[float, float, float]]]:
    """``(kind, duration, start pose, end pose)``: rotate in place, then drive, per waypoint."""
    legs = []
    pts = [(x + SHIFT[0], y + SHIFT[1]) for x, y in WAYPOINTS]
    yaw = 0.3
    for (ax, ay), (bx, by) in itertools.pairwise(pts):
        heading = math.atan2(by - ay, bx - ax)
        turn = (heading - yaw + math.pi) % (2 * math.pi) - math.pi
        if abs(turn) > 1e-12:
            legs.append(("turn", abs(turn) / TURN_RATE, (ax, ay, yaw), (ax, ay, yaw + turn)))
        yaw = yaw + turn
        d = math.hypot(bx - ax, by - ay)
        legs.append(("drive", d / SPEED, (ax, ay, yaw), (bx, by, yaw)))
    return legs


LEGS = _legs()
DURATION_S = sum(leg[1] for leg in LEGS)


def true_pose(t: float) -> tuple[float, float, float]:
    """The base pose ``(x, y, yaw)`` at ``t`` seconds after the start (yaw unwrapped)."""
    for _kind, dur, a, b in LEGS:
        if t <= dur:
            f = t / dur if dur > 0 else 1.0
            return (a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f)
        t -= dur
    return LEGS[-1][3]


def cast(x: float, y: float, yaw: float) -> NDArray[np.float64]:
    """True ranges of the 360 rays from the laser at ``(x, y, yaw)`` (+inf: nothing hit)."""
    ang = yaw + (-FOV / 2 + np.arange(RAYS) * (FOV / (RAYS - 1)))
    dx, dy = np.cos(ang), np.sin(ang)
    best = np.full(RAYS, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for x0, x1, y0, y1 in BOXES:
            tx0, tx1 = (x0 - x) / dx, (x1 - x) / dx
            ty0, ty1 = (y0 - y) / dy, (y1 - y) / dy
            tmin = np.maximum(np.minimum(tx0, tx1), np.minimum(ty0, ty1))
            tmax = np.minimum(np.maximum(tx0, tx1), np.maximum(ty0, ty1))
            hit = (tmax >= tmin) & (tmin > 0) & np.isfinite(tmin)
            best = np.where(hit & (tmin < best), tmin, best)
    cx, cy, r = PILLAR
    ox, oy = x - cx, y - cy
    b = ox * dx + oy * dy
    c = ox * ox + oy * oy - r * r
    disc = b * b - c
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    hit = (disc >= 0) & (t > 0)
    best = np.where(hit & (t < best), t, best)
    best[best > RANGE_MAX] = np.inf
    return best


def truth_occupied(corner: tuple[float, float], cells: int, cells_per_m: int) -> NDArray[np.bool_]:
    """Cells (``[iy, ix]``, lower-left ``corner``) whose closed square meets a wall or the
    pillar."""
    res = 1.0 / cells_per_m
    lo_x = corner[0] + np.arange(cells) * res
    lo_y = corner[1] + np.arange(cells) * res
    gx0, gy0 = np.meshgrid(lo_x, lo_y)
    gx1, gy1 = gx0 + res, gy0 + res
    occ = np.zeros((cells, cells), dtype=np.bool_)
    for x0, x1, y0, y1 in BOXES:
        occ |= (gx1 >= x0) & (gx0 <= x1) & (gy1 >= y0) & (gy0 <= y1)
    cx, cy, r = PILLAR
    nx = np.clip(cx, gx0, gx1) - cx
    ny = np.clip(cy, gy0, gy1) - cy
    occ |= nx * nx + ny * ny <= r * r
    return occ


# -- the bags ---------------------------------------------------------------------------------


def _stamp(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


Drift = tuple[float, float, float]
"""Wheel odometry's systematic errors: ``(scale, yaw_scale, yaw_per_m)``: the distance driven
read ``1 + scale`` times too long, the angle turned ``1 + yaw_scale`` times too large, and
``yaw_per_m`` rad of heading gained per metre driven."""


@functools.cache
def _drifted(drift: Drift, step_s: float = 1.0 / 300.0) -> NDArray[np.float64]:
    """``(t, x, y, yaw)`` of the odometry with ``drift``, the true motion integrated in steps of
    ``step_s`` (each step's increment in the base frame, biased, composed onto the odometry)."""
    scale, yaw_scale, yaw_per_m = drift
    n = int(DURATION_S / step_s) + 2
    out = np.empty((n, 4))
    prev = true_pose(0.0)
    x, y, yaw = prev
    out[0] = (0.0, x, y, yaw)
    for k in range(1, n):
        t = k * step_s
        cur = true_pose(t)
        c, s = math.cos(prev[2]), math.sin(prev[2])
        ex, ey = cur[0] - prev[0], cur[1] - prev[1]
        fx, fy = (c * ex + s * ey) * (1 + scale), (c * ey - s * ex) * (1 + scale)
        dyaw = (cur[2] - prev[2]) * (1 + yaw_scale) + yaw_per_m * math.hypot(ex, ey)
        cy, sy = math.cos(yaw), math.sin(yaw)
        x, y, yaw = x + cy * fx - sy * fy, y + sy * fx + cy * fy, yaw + dyaw
        out[k] = (t, x, y, yaw)
        prev = cur
    return out


def odom_pose(t: float, drift: Drift | None = None) -> tuple[float, float, float]:
    """The pose the odometry reports at ``t`` (the truth without ``drift``)."""
    if drift is None:
        return true_pose(t)
    d = _drifted(drift)
    return (
        float(np.interp(t, d[:, 0], d[:, 1])),
        float(np.interp(t, d[:, 0], d[:, 2])),
        float(np.interp(t, d[:, 0], d[:, 3])),
    )


def tf_samples(drift: Drift | None = None) -> list[tuple[int, tuple[float, float, float]]]:
    """``(stamp_ns, (x, y, yaw))`` of the ``odom -> base_footprint`` samples."""
    n = int(DURATION_S * TF_HZ) + 1
    return [(T0_NS + round(k / TF_HZ * 1e9), odom_pose(k / TF_HZ, drift)) for k in range(n)]


def odom_samples(drift: Drift | None = None) -> list[tuple[int, tuple[float, float, float]]]:
    n = int(DURATION_S * ODOM_HZ) + 1
    off = 0.007
    return [
        (T0_NS + round((off + k / ODOM_HZ) * 1e9), odom_pose(off + k / ODOM_HZ, drift))
        for k in range(n)
        if off + k / ODOM_HZ <= DURATION_S
    ]


def scan_stamps(duration_s: float = DURATION_S) -> list[int]:
    n = int((duration_s - SCAN_OFFSET_S) * SCAN_HZ)
    return [T0_NS + round((SCAN_OFFSET_S + j / SCAN_HZ) * 1e9) for j in range(n)]


def scan_ranges(j: int, stamp_ns: int) -> NDArray[np.float32]:
    """The ranges of scan ``j``: the true ones with a few invalid rays (REP 117)."""
    x, y, yaw = true_pose((stamp_ns - T0_NS) / 1e9)
    lx, ly = x + LASER_X * math.cos(yaw), y + LASER_X * math.sin(yaw)
    r = cast(lx, ly, yaw).astype(np.float32)
    nr = np.flatnonzero(~np.isfinite(r))
    r[nr[1::2]] = np.float32(13.0)  # above range_max: a no-return too
    r[(7 * j) % RAYS] = np.nan
    r[(7 * j + 101) % RAYS] = np.nan
    r[(11 * j + 50) % RAYS] = -np.inf
    r[(13 * j + 200) % RAYS] = np.float32(0.05)  # below range_min
    return r


def _quat(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


@dataclass
class Spec:
    """What a test bag holds (variations for the error cases)."""

    duration_s: float = DURATION_S
    distro: str = "jazzy"
    scans: bool = True
    static_tf: bool = True
    static_parent: str = "base_footprint"
    zero_rays_at: int | None = None
    tf_until_s: float | None = None
    map_every_s: float | None = None
    """Publish the ground truth as a /map OccupancyGrid this often (as a map_server would)."""
    map_frame: str = "odom"
    """The /map's frame; with ``map_offset`` its grid origin is placed (and turned) so that it
    shows the same world."""
    map_offset: tuple[float, float, float] | None = None
    """``(x, y, yaw)`` of ``odom`` in ``map_frame``, published on /tf (``map_frame -> odom``)
    with every odom sample."""
    splits: int = 1
    markers: bool = False
    """A /markers MarkerArray at 2 s (a sphere, a line strip, a text in odom; an arrow in
    base_footprint, placed through TF) and at 4 s (the sphere deleted), jazzy only."""
    drift: Drift | None = None
    """/tf and /odom from wheel odometry with these systematic errors (:data:`Drift`); the
    scans stay those of the true poses."""


MARKER_AT_S = (2.0, 4.0)


def write_bag(out: Path, spec: Spec) -> Path:
    """A rosbag2 folder ``out`` written by rosbags (``spec.splits`` mcap files + metadata)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = Stores.ROS2_JAZZY if spec.distro == "jazzy" else Stores.ROS2_HUMBLE
    ts = get_typestore(store)
    T = ts.types
    Time = T["builtin_interfaces/msg/Time"]
    Header = T["std_msgs/msg/Header"]
    Vec = T["geometry_msgs/msg/Vector3"]
    Quat = T["geometry_msgs/msg/Quaternion"]
    Point = T["geometry_msgs/msg/Point"]

    def header(ns: int, frame: str) -> object:
        s, n = _stamp(ns)
        return Header(stamp=Time(sec=s, nanosec=n), frame_id=frame)

    def tfs(ns: int, parent: str, child: str, x: float, y: float, z: float, yaw: float) -> object:
        q = _quat(yaw)
        return T["geometry_msgs/msg/TransformStamped"](
            header=header(ns, parent),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=Vec(x=x, y=y, z=z), rotation=Quat(x=q[0], y=q[1], z=q[2], w=q[3])
            ),
        )

    msgs: list[tuple[int, str, str, object]] = []  # (log time, topic, type, message)
    end_ns = T0_NS + round(spec.duration_s * 1e9)
    if spec.static_tf:
        st = tfs(T0_NS, spec.static_parent, "base_scan", LASER_X, 0.0, LASER_Z, 0.0)
        msgs.append(
            (
                T0_NS,
                "/tf_static",
                "tf2_msgs/msg/TFMessage",
                T["tf2_msgs/msg/TFMessage"](transforms=[st]),
            )
        )
    tf_end = end_ns if spec.tf_until_s is None else T0_NS + round(spec.tf_until_s * 1e9)
    for ns, (x, y, yaw) in tf_samples(spec.drift):
        if ns > tf_end:
            break
        m = T["tf2_msgs/msg/TFMessage"](
            transforms=[tfs(ns, "odom", "base_footprint", x, y, 0.0, yaw)]
        )
        msgs.append((ns + 1_000_000, "/tf", "tf2_msgs/msg/TFMessage", m))
        if spec.map_offset is not None:
            mx, my, myaw = spec.map_offset
            m = T["tf2_msgs/msg/TFMessage"](
                transforms=[tfs(ns, spec.map_frame, "odom", mx, my, 0.0, myaw)]
            )
            msgs.append((ns + 1_500_000, "/tf", "tf2_msgs/msg/TFMessage", m))
    cov = np.zeros(36, dtype=np.float64)
    for ns, (x, y, yaw) in odom_samples(spec.drift):
        if ns > end_ns:
            break
        q = _quat(yaw)
        m = T["nav_msgs/msg/Odometry"](
            header=header(ns, "odom"),
            child_frame_id="base_footprint",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=T["geometry_msgs/msg/Pose"](
                    position=Point(x=x, y=y, z=0.0),
                    orientation=Quat(x=q[0], y=q[1], z=q[2], w=q[3]),
                ),
                covariance=cov,
            ),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](
                    linear=Vec(x=SPEED, y=0.0, z=0.0), angular=Vec(x=0.0, y=0.0, z=0.0)
                ),
                covariance=cov,
            ),
        )
        msgs.append((ns + 2_000_000, "/odom", "nav_msgs/msg/Odometry", m))
    if spec.scans:
        inc = FOV / (RAYS - 1)
        for j, ns in enumerate(scan_stamps(spec.duration_s)):
            ranges = scan_ranges(j, ns)
            if spec.zero_rays_at == j:
                ranges = np.zeros(0, dtype=np.float32)
            m = T["sensor_msgs/msg/LaserScan"](
                header=header(ns, "base_scan"),
                angle_min=-FOV / 2,
                angle_max=FOV / 2,
                angle_increment=inc,
                time_increment=0.0,
                scan_time=1 / SCAN_HZ,
                range_min=RANGE_MIN,
                range_max=RANGE_MAX,
                ranges=ranges,
                intensities=np.zeros(0, dtype=np.float32),
            )
            msgs.append((ns + 5_000_000, "/scan", "sensor_msgs/msg/LaserScan", m))
    if spec.map_every_s is not None:
        n = 240
        occ = truth_occupied((-1.0, -1.0), n, 20)
        data = np.where(occ, 100, 0).astype(np.int8).ravel()
        ox, oy, oyaw = -1.0, -1.0, 0.0  # the grid's corner in odom
        if spec.map_offset is not None:  # the same corner, in map_frame
            mx, my, myaw = spec.map_offset
            c, sn = math.cos(myaw), math.sin(myaw)
            ox, oy, oyaw = mx + c * ox - sn * oy, my + sn * ox + c * oy, myaw
        oq = _quat(oyaw)
        k = 0
        while (ns := T0_NS + round((k + 1) * spec.map_every_s * 1e9)) <= end_ns:
            m = T["nav_msgs/msg/OccupancyGrid"](
                header=header(ns, spec.map_frame),
                info=T["nav_msgs/msg/MapMetaData"](
                    map_load_time=Time(sec=0, nanosec=0),
                    resolution=0.05,
                    width=n,
                    height=n,
                    origin=T["geometry_msgs/msg/Pose"](
                        position=Point(x=ox, y=oy, z=0.0),
                        orientation=Quat(x=oq[0], y=oq[1], z=oq[2], w=oq[3]),
                    ),
                ),
                data=data,
            )
            msgs.append((ns, "/map", "nav_msgs/msg/OccupancyGrid", m))
            k += 1
    if spec.markers:
        msgs.extend(_markers(T, header))
    msgs.sort(key=lambda r: r[0])
    version = 9 if spec.distro == "jazzy" else 8
    parts: list[Path] = []
    bounds = np.linspace(0, len(msgs), spec.splits + 1).astype(int)
    tmp = Path(tempfile.mkdtemp(prefix="bagparts", dir=out.parent))
    for k in range(spec.splits):
        part = tmp / f"part{k}"
        with Writer(part, version=version, storage_plugin=StoragePlugin.MCAP) as w:
            conns: dict[str, object] = {}
            for log_ns, topic, typ, m in msgs[bounds[k] : bounds[k + 1]]:
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, typ, typestore=ts)
                w.write(conns[topic], log_ns, ts.serialize_cdr(m, typ))  # type: ignore[arg-type]
        parts.append(part)
    _join(parts, out)
    shutil.rmtree(tmp)
    return out


def _markers(T: Any, header: Any) -> list[tuple[int, str, str, object]]:
    Point, Quat, Vec = (
        T["geometry_msgs/msg/Point"],
        T["geometry_msgs/msg/Quaternion"],
        T["geometry_msgs/msg/Vector3"],
    )
    Color, Marker = T["std_msgs/msg/ColorRGBA"], T["visualization_msgs/msg/Marker"]

    def marker(ns: int, name: str, mid: int, kind: int, frame: str, **kw: Any) -> object:
        x, y = kw.pop("at", (0.0, 0.0))
        return Marker(
            header=header(ns, frame),
            ns=name,
            id=mid,
            type=kind,
            action=kw.pop("action", 0),
            pose=T["geometry_msgs/msg/Pose"](
                position=Point(x=x, y=y, z=0.0), orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)
            ),
            scale=Vec(x=kw.pop("scale", 0.1), y=0.1, z=0.1),
            color=Color(r=1.0, g=0.0, b=0.0, a=1.0),
            lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            frame_locked=False,
            points=[Point(x=px, y=py, z=0.0) for px, py in kw.pop("points", [])],
            colors=[],
            texture_resource="",
            texture=T["sensor_msgs/msg/CompressedImage"](
                header=header(ns, frame), format="", data=np.zeros(0, dtype=np.uint8)
            ),
            uv_coordinates=[],
            text=kw.pop("text", ""),
            mesh_resource="",
            mesh_file=T["visualization_msgs/msg/MeshFile"](
                filename="", data=np.zeros(0, dtype=np.uint8)
            ),
            mesh_use_embedded_materials=False,
        )

    a, b = (T0_NS + round(s * 1e9) for s in MARKER_AT_S)
    first = [
        marker(a, "goal", 0, 2, "odom", at=(1.0, 2.0), scale=0.4),
        marker(a, "path", 1, 4, "odom", points=[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)]),
        marker(a, "robot", 2, 0, "base_footprint", scale=0.5),
        marker(a, "label", 3, 9, "odom", at=(2.0, 2.0), text="kitchen"),
    ]
    then = [marker(b, "goal", 0, 2, "odom", action=2)]
    kind = "visualization_msgs/msg/MarkerArray"
    array = T[kind]
    return [(a, "/markers", kind, array(markers=first)), (b, "/markers", kind, array(markers=then))]


def _join(parts: list[Path], out: Path) -> None:
    """One rosbag2 folder from the single-file bags ``parts`` (metadata merged as rosbag2's
    splitting writer lays it out)."""
    import yaml

    out.mkdir()
    infos = []
    for k, part in enumerate(parts):
        meta = yaml.safe_load((part / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        (mcap,) = meta["relative_file_paths"]
        name = f"{out.name}_{k}.mcap"
        shutil.move(part / mcap, out / name)
        meta["files"][0]["path"] = name
        infos.append((name, meta))
    first = infos[0][1]
    merged = dict(first)
    merged["relative_file_paths"] = [n for n, _m in infos]
    merged["files"] = [m["files"][0] for _n, m in infos]
    merged["message_count"] = sum(m["message_count"] for _n, m in infos)
    start = min(m["starting_time"]["nanoseconds_since_epoch"] for _n, m in infos)
    end = max(
        m["starting_time"]["nanoseconds_since_epoch"] + m["duration"]["nanoseconds"]
        for _n, m in infos
    )
    merged["starting_time"] = {"nanoseconds_since_epoch": start}
    merged["duration"] = {"nanoseconds": end - start}
    topics: dict[str, dict[str, object]] = {}
    for _n, m in infos:
        for t in m["topics_with_message_count"]:
            name = t["topic_metadata"]["name"]
            if name in topics:
                topics[name]["message_count"] = (
                    int(topics[name]["message_count"]) + t["message_count"]
                )  # type: ignore[call-overload]
            else:
                topics[name] = dict(t)
    merged["topics_with_message_count"] = list(topics.values())
    text = yaml.safe_dump({"rosbag2_bagfile_information": merged}, sort_keys=False)
    (out / "metadata.yaml").write_text(text)


_ROOT: list[Path] = []


def _root() -> Path:
    if not _ROOT:
        d = Path(tempfile.mkdtemp(prefix="bagworld"))
        atexit.register(shutil.rmtree, d, True)
        _ROOT.append(d)
    return _ROOT[0]


@functools.cache
def bag(name: str = "world", **kw: object) -> Path:
    """A bag of the world (made once per test process)."""
    spec = Spec(**kw)  # type: ignore[arg-type]
    return write_bag(_root() / name, spec)


def write_truth(folder: Path, cells_per_m: int = 20) -> Path:
    """The world's ground truth as a map_server ``truth.yaml`` + trinary ``truth.pgm`` in
    ``folder`` (free 254, occupied 0; unknown 205 outside the room and its walls), written here
    from the analytic world, as a map_server user would draw it."""
    res = 1.0 / cells_per_m
    x0, y0, n = -1.0, -1.0, 12 * cells_per_m
    occ = truth_occupied((x0, y0), n, cells_per_m)
    c = x0 + (np.arange(n) + 0.5) * res
    cx, cy = np.meshgrid(c - SHIFT[0], c - SHIFT[1])
    inside = ((cx > -0.2) & (cx < 8.2) & (cy > -0.2) & (cy < 4.2)) | (
        (cx > -0.2) & (cx < 4.2) & (cy > -0.2) & (cy < 8.2)
    )
    img = np.where(occ, 0, 254).astype(np.uint8)
    img[~inside] = 205
    img = img[::-1]  # PGM rows run from the top (+y) down
    (folder / "truth.pgm").write_bytes(b"P5\n%d %d\n255\n" % (n, n) + img.tobytes())
    (folder / "truth.yaml").write_text(
        f"image: truth.pgm\nresolution: {res}\norigin: [{x0}, {y0}, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return folder / "truth.yaml"


def path_length(duration_s: float = DURATION_S, step_s: float = 0.01) -> float:
    """Distance the base drives in the first ``duration_s`` seconds (fine sampling)."""
    ts = np.arange(0.0, duration_s + step_s / 2, step_s)
    xy = np.array([true_pose(float(t))[:2] for t in ts])
    return float(np.hypot(*np.diff(xy, axis=0).T).sum())
