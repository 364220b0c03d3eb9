"""The CLI on bags this tool did not write: info, export, view, replay (issue 10)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest
import rrd_readback as rb
from bag_world import bag

from youbot_logs.cli.codes import EXIT_DIFF
from youbot_logs.cli.main import main
from youbot_logs.sim.scenes import load_scene

FINE = ["--base-set", "mapping.cells_per_m=20", "--base-set", "mapping.size_m=20"]


@pytest.fixture(scope="module")
def room() -> Path:
    return bag("cli_room", duration_s=8.0, map_every_s=4.0, splits=2)


def _run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    capsys.readouterr()
    rc = main(args)
    got = capsys.readouterr()
    return rc, got.out, got.err


def test_info_json(room: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _err = _run(["info", str(room), "--json"], capsys)
    assert rc == 0
    d = json.loads(out)
    assert len(d["files"]) == 2 and d["scan_topics"] == ["/scan"]
    rates = {t["topic"]: t["rate_hz"] for t in d["topics"]}
    assert rates["/scan"] == pytest.approx(15.0, rel=1e-3)
    assert ["odom", "base_footprint", d["tf"][0][2]] == d["tf"][0]
    rc, out, _err = _run(["info", str(room / "metadata.yaml")], capsys)
    assert rc == 0 and "/odom" in out and "nav_msgs/Odometry" in out


def test_export_says_what_it_skipped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from youbot_logs.log import messages as msg
    from youbot_logs.log.writer import LogWriter

    p = tmp_path / "pose_and_events.mcap"
    with LogWriter(p) as w:
        for k in range(3):
            w.write("/pose", k * 10**8, msg.PoseStamped.planar(k * 10**8, "map", k, 0.0, 0.0))
        w.write("/events", 0, msg.Log(name="x", msg="{}"))
    rc, out, err = _run(["export", str(p), "-o", str(tmp_path / "t"), "--format", "csv"], capsys)
    assert rc == 0, err
    assert "wrote" in out and "skipped /events" in err
    assert len(pd.read_csv(tmp_path / "t" / "pose.csv")) == 3


def test_view_rrd(room: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:

    rrd = tmp_path / "v.rrd"
    rc, _out, err = _run(["view", str(room), "--rrd", str(rrd)], capsys)
    assert rc == 0, err
    counts = rb.rrd_entity_counts(rrd)
    assert counts["world/scan"] > 0 and counts["world/logged/map"] == 2
    assert counts["world/bag/paths/odom"] == 1 and counts["world/bag/tf"] > 0
    assert rb.rrd_has_blueprint(rrd)


def test_replay_a_vs_b(room: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    same = ["replay", str(room), "--json", "--fail-on-diff", *FINE]
    rc, out, err = _run(same, capsys)
    assert rc == 0, err
    s = json.loads(out)
    assert s["cells_changed"] == 0 and s["max_abs_dp"] == 0.0 and s["scans"] > 100
    assert s["fixed_frame"] == "odom" and s["pose_source"] == "tf"
    rrd, met, plan = tmp_path / "r.rrd", tmp_path / "m.parquet", tmp_path / "room.yaml"
    changed = [
        *same,
        "--set",
        "mapping.p_free=0.4",
        "--map-topic",
        "/map",
        "--rrd",
        str(rrd),
        "--metrics",
        str(met),
        "--save-map",
        str(plan),
    ]
    rc, out, err = _run(changed, capsys)
    assert rc == EXIT_DIFF, err
    s = json.loads(out)
    assert s["cells_changed"] > 0 and s["changes"] == ["mapping.p_free: 0.3 -> 0.4"]
    assert s["map_agreement_a"] > 0.95
    df = pd.read_parquet(met)
    assert df["t"].iloc[0] == 4.0 and len(df) >= 2
    assert rrd.is_file() and plan.is_file() and plan.with_suffix(".pgm").is_file()
    assert len(load_scene(str(plan)).boxes) > 5


def test_replay_with_a_pose_topic_and_truth(
    room: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import numpy as np
    from bag_world import truth_occupied

    n = 240
    img = np.where(truth_occupied((-1.0, -1.0), n, 20), 0, 254).astype(np.uint8)[::-1]
    (tmp_path / "t.pgm").write_bytes(b"P5\n%d %d\n255\n" % (n, n) + img.tobytes())
    (tmp_path / "t.yaml").write_text(
        "image: t.pgm\nresolution: 0.05\norigin: [-1.0, -1.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    args = [
        "replay",
        str(room),
        "--json",
        "--pose-topic",
        "/odom",
        "--truth",
        str(tmp_path / "t.yaml"),
    ]
    rc, out, err = _run([*args, *FINE], capsys)
    assert rc == 0, err
    s = json.loads(out)
    assert s["pose_source"] == "/odom" and s["accuracy_a"] > 0.95


@pytest.mark.parametrize(
    ("kind", "words"),
    [
        ("noscan", "no LaserScan topic"),
        ("nopath", "no TF path between 'base_scan'"),
        ("zero", "LaserScan has no ranges"),
        ("badframe", "frame 'mapp' does not exist"),
    ],
)
@pytest.mark.parametrize("command", ["replay", "view"])
def test_bad_foreign_input_is_one_line_and_leaves_nothing(
    kind: str, words: str, command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if kind == "noscan" and command == "view":
        pytest.skip("view draws a bag without scans (its TF, paths, maps)")
    p = {
        "noscan": lambda: bag("noscan", scans=False, duration_s=2.0),
        "nopath": lambda: bag("nopath", static_parent="base_link", duration_s=2.0),
        "zero": lambda: bag("zero", zero_rays_at=4, duration_s=2.0),
        "badframe": lambda: bag("short_jazzy", duration_s=6.0),
    }[kind]()
    extra = ["--fixed-frame", "mapp"] if kind == "badframe" else []
    out = tmp_path / "out"
    out.mkdir()
    if command == "view":
        args = ["view", str(p), "--rrd", str(out / "v.rrd"), *extra]
    else:
        args = ["replay", str(p), "--rrd", str(out / "r.rrd"), "--metrics", str(out / "m.csv")]
        args += ["--save-map", str(out / "m.yaml"), "--json", *extra]
    rc, _out, err = _run(args, capsys)
    lines = err.strip().splitlines()
    assert rc == 1 and len(lines) == 1, err
    assert str(p) in lines[0] and words in lines[0]
    assert not list(out.iterdir())


def test_a_folder_without_metadata(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for command in (["info"], ["replay"], ["view"], ["export"]):
        args = [*command, str(tmp_path)]
        if command == ["export"]:
            args += ["-o", str(tmp_path / "x")]
        rc, _out, err = _run(args, capsys)
        assert rc == 1 and "without metadata.yaml" in err and len(err.strip().splitlines()) == 1


def test_view_draws_markers_by_type_in_the_fixed_frame(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A MarkerArray: a sphere (a disc), a line strip, a text, and an arrow in base_footprint
    placed at the robot's pose through TF; a later DELETE clears the sphere."""
    from bag_world import MARKER_AT_S, true_pose

    path = bag("markers", duration_s=5.0, markers=True)
    rrd = tmp_path / "m.rrd"
    rc, _out, err = _run(["view", str(path), "--rrd", str(rrd)], capsys)
    assert rc == 0, err
    rows = rb.rrd_rows(rrd)
    root = "world/bag/markers/markers"
    disc = rows[f"{root}/goal/0/discs"]
    assert disc[0][1]["Points2D:positions"] == [[1.0, 2.0]]
    assert disc[0][1]["Points2D:radii"] == [pytest.approx(0.2)]
    assert disc[0][1]["Points2D:colors"] == [0xFF0000FF]
    line = rows[f"{root}/path/1/lines"][0][1]["LineStrips2D:strips"]
    assert line == [[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]]
    text = rows[f"{root}/label/3/text"][0][1]
    assert text["Points2D:labels"] == ["kitchen"] and text["Points2D:positions"] == [[2.0, 2.0]]
    arrow = rows[f"{root}/robot/2/arrow"][0][1]
    x, y, yaw = true_pose(MARKER_AT_S[0])
    (ox, oy), (vx, vy) = arrow["Arrows2D:origins"][0], arrow["Arrows2D:vectors"][0]
    assert (ox, oy) == (pytest.approx(x, abs=1e-3), pytest.approx(y, abs=1e-3))
    assert math.atan2(vy, vx) == pytest.approx(yaw, abs=1e-3)
    assert math.hypot(vx, vy) == pytest.approx(0.5)
    # the DELETE at 4 s: a clear of the sphere's entity (recursive)
    cleared = rows[f"{root}/goal/0"]
    clears = [t for t, r in cleared if any("Clear" in k for k in r)]
    assert clears == [round(MARKER_AT_S[1] * 1e9)]


def _sick_bag(out: Path, *, scans: bool) -> Path:
    """A rosbag2 folder as a stationary SICK scanner driver writes it: LaserScan in frame
    ``cloud``, which is the root of its TF tree (``cloud -> imu``); no ``map``, no ``odom``.
    Without ``scans`` it holds only an Imu topic."""
    import numpy as np
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types

    def header(ns: int, frame: str) -> object:
        return T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
            frame_id=frame,
        )

    quat = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    static = T["tf2_msgs/msg/TFMessage"](
        transforms=[
            T["geometry_msgs/msg/TransformStamped"](
                header=header(10**9, "cloud"),
                child_frame_id="imu",
                transform=T["geometry_msgs/msg/Transform"](
                    translation=T["geometry_msgs/msg/Vector3"](x=0.1, y=0.0, z=0.0),
                    rotation=quat,
                ),
            )
        ]
    )
    rays = 181
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        if scans:
            c_tf = w.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=ts)
            w.write(c_tf, 10**9, ts.serialize_cdr(static, "tf2_msgs/msg/TFMessage"))
            c = w.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=ts)
            for k in range(20):
                ns = 10**9 + k * 10**8
                m = T["sensor_msgs/msg/LaserScan"](
                    header=header(ns, "cloud"),
                    angle_min=-math.pi / 2,
                    angle_max=math.pi / 2,
                    angle_increment=math.pi / (rays - 1),
                    time_increment=0.0,
                    scan_time=0.1,
                    range_min=0.05,
                    range_max=10.0,
                    ranges=np.full(rays, 3.0, dtype=np.float32),
                    intensities=np.zeros(0, dtype=np.float32),
                )
                w.write(c, ns, ts.serialize_cdr(m, "sensor_msgs/msg/LaserScan"))
        else:
            c = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=ts)
            for k in range(5):
                ns = 10**9 + k * 10**8
                m = T["sensor_msgs/msg/Imu"](
                    header=header(ns, "imu"),
                    orientation=quat,
                    orientation_covariance=np.zeros(9),
                    angular_velocity=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                    angular_velocity_covariance=np.zeros(9),
                    linear_acceleration=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=9.8),
                    linear_acceleration_covariance=np.zeros(9),
                )
                w.write(c, ns, ts.serialize_cdr(m, "sensor_msgs/msg/Imu"))
    return out


def test_replay_says_which_frames_it_guessed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """No map and no odom frame: the replay says in one line that the laser frame is used as
    the fixed and the base frame (README: the default is map, else odom)."""
    sick = _sick_bag(tmp_path / "sick", scans=True)
    rc, out, err = _run(["replay", str(sick), "--json"], capsys)
    assert rc == 0, err
    s = json.loads(out)
    assert s["fixed_frame"] == "cloud" and s["base_frame"] == "cloud"
    notes = [ln for ln in err.splitlines() if "no 'map' or 'odom' frame" in ln]
    assert len(notes) == 1 and "'cloud'" in notes[0] and "--fixed-frame" in notes[0], err
    # named explicitly, nothing to say
    rc, _out, err = _run(["replay", str(sick), "--fixed-frame", "cloud", "--json"], capsys)
    assert rc == 0 and "no 'map'" not in err


def test_view_of_nothing_drawable_is_one_line_and_leaves_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    imu = _sick_bag(tmp_path / "imu", scans=False)
    rrd = tmp_path / "imu.rrd"
    rc, out, err = _run(["view", str(imu), "--rrd", str(rrd)], capsys)
    assert rc == 1 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "nothing to draw" in lines[0] and "/imu" in lines[0], err
    assert str(imu) in lines[0]
    assert list(tmp_path.iterdir()) == [imu]
