"""One way into every log (:mod:`youbot_logs.sources`): an own recording, the same recording as
a foreign ``.mcap`` and a rosbag2 folder written by rosbags yield the same typed records, with
one damage verdict, and ``export`` writes every kind through one table writer."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest
from bag_world import bag, scan_stamps
from conftest import record

from youbot_logs.bag.info import BagInfo
from youbot_logs.bag.tables import table_name
from youbot_logs.errors import LogError, OutputError
from youbot_logs.log import _mcap as m
from youbot_logs.log import mutations as mu
from youbot_logs.log.info import LogInfo
from youbot_logs.log.reader import LogReader
from youbot_logs.log.tables import TABLES
from youbot_logs.sources import (
    Event,
    LogSource,
    Pose2D,
    Scan,
    Verdict,
    export_tables,
    info_of,
    open_source,
)


@pytest.fixture(scope="module")
def own(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return record(tmp_path_factory.mktemp("sources") / "own.mcap", duration=4.0, seed=2)


@pytest.fixture(scope="module")
def foreign(own: Path) -> Path:
    path = own.with_name("foreign.mcap")
    mu.foreign_looking(own, path)
    return path


def _flip_in_chunk(src: Path, dst: Path, which: int) -> None:
    data = bytearray(src.read_bytes())
    c = mu.file_map(src).chunks[which]
    head = m.parse_chunk_head(memoryview(data)[c.offset + 9 : c.end])
    data[c.offset + 9 + head.data_offset + head.data_length // 2] ^= 0x04
    dst.write_bytes(bytes(data))


def test_every_kind_opens_and_says_what_it_is(own: Path, foreign: Path) -> None:
    world = bag("sources_world", duration_s=3.0, splits=2)
    kinds = {p.name: open_source(p).kind for p in (own, foreign, world, world / "metadata.yaml")}
    assert kinds == {
        "own.mcap": "own",
        "foreign.mcap": "mcap",
        world.name: "rosbag2",
        "metadata.yaml": "rosbag2",
    }
    assert open_source(own, foreign=True).kind == "mcap"  # a foreign-bag option was given
    assert open_source(own, own_topics=("/pose", "/scan", "/nothing")).kind == "mcap"
    src = open_source(world)
    assert len(src.files) == 2 and src.has(["/scan", "/tf"])
    reader = LogReader(own)
    assert open_source(reader).reader is reader  # read on, not reopened
    with pytest.raises(LogError, match="no such file or folder"):
        open_source(own.with_name("missing.mcap"))


def test_an_own_log_and_its_foreign_copy_yield_the_same_scans(own: Path, foreign: Path) -> None:
    a, b = list(open_source(own).scans()), list(open_source(foreign).scans())
    assert len(a) == LogReader(own).summary.topics["/scan"].count > 10
    assert [s.log_time_ns for s in a] == [s.log_time_ns for s in b]
    for x, y in zip(a, b, strict=True):
        assert isinstance(x, Scan) and x.ranges.dtype == np.float32
        assert (x.frame, x.angle_min, x.angle_increment, x.range_max) == (
            y.frame,
            y.angle_min,
            y.angle_increment,
            y.range_max,
        )
        assert np.array_equal(x.ranges, y.ranges, equal_nan=True)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a[0].frame = "x"  # type: ignore[misc]


def test_poses_from_pose_or_through_tf_agree(own: Path, foreign: Path) -> None:
    logged = list(open_source(own).poses())
    assert len(logged) == LogReader(own).summary.topics["/pose"].count
    assert all(isinstance(p, Pose2D) and p.frame == logged[0].frame for p in logged)
    placed = list(open_source(foreign).poses())  # no /pose: the base through /tf at each scan
    assert len(placed) == LogReader(foreign).summary.topics["/scan"].count
    at = {p.log_time_ns: p for p in logged}
    same = [(p, at[p.log_time_ns]) for p in placed if p.log_time_ns in at]
    assert len(same) == len(placed)  # a scan at every other pose
    for p, q in same:
        assert p.frame == q.frame
        assert abs(p.x - q.x) < 1e-9 and abs(p.y - q.y) < 1e-9
        assert abs(np.angle(np.exp(1j * (p.yaw - q.yaw)))) < 1e-9


def test_maps_and_events(own: Path, foreign: Path) -> None:
    src = open_source(own)
    topics = LogReader(own).summary.topics
    maps = list(src.maps())
    assert {f.topic for f in maps} == set(src.of_type("nav_msgs/msg/OccupancyGrid"))
    assert sum(f.topic == "/map" for f in maps) == topics["/map"].count
    events = list(src.events())
    assert len(events) == topics["/events"].count and all(isinstance(e, Event) for e in events)
    assert events[-1].kind == "session_end"
    assert list(open_source(foreign).events()) == []  # the copy has no /events
    world = open_source(bag("sources_map", duration_s=4.0, map_every_s=2.0))
    assert [f.topic for f in world.maps()] == ["/map", "/map"]
    assert len(list(world.scans())) == len(scan_stamps(4.0))


def test_one_verdict_over_every_kind_and_split(own: Path, foreign: Path, tmp_path: Path) -> None:
    for path in (own, foreign):
        v = open_source(path, verify=True).verdict
        assert isinstance(v, Verdict) and not v.damaged and v.verified
        assert v.readable_bytes == v.file_bytes == path.stat().st_size
    bad = tmp_path / "bad.mcap"
    _flip_in_chunk(foreign, bad, 1)
    src = open_source(bad)
    assert not src.damaged  # nothing read yet: the summary checks out
    n = len(list(src.scans()))
    assert src.damaged and n < LogReader(foreign).summary.topics["/scan"].count
    assert LogReader(bad).verify().damaged
    assert open_source(bad, verify=True).verdict.losses
    # a rosbag2 folder with one damaged split: the verdict names it
    world = bag("sources_split", duration_s=3.0, splits=2)
    copy = tmp_path / "world"
    shutil.copytree(world, copy)
    split = sorted(copy.glob("*.mcap"))[1]
    split.write_bytes(split.read_bytes()[: split.stat().st_size * 2 // 3])  # cut
    v = open_source(copy, verify=True).verdict
    assert v.damaged and v.damage is not None and v.damage.startswith(f"{split.name}: ")
    assert v.file_bytes == sum(p.stat().st_size for p in copy.glob("*.mcap"))
    found = info_of(open_source(copy, verify=True))
    assert found.kind == "rosbag2" and found.verdict == v
    d = found.to_json()
    assert d["kind"] == "rosbag2" and d["damaged"] and d["damage"] == v.damage


def test_info_of_has_the_same_damage_keys_for_every_kind(own: Path, foreign: Path) -> None:
    keys = {"damaged", "damage", "readable", "losses", "lost_records", "file_bytes", "verified"}
    own_info = info_of(open_source(own, verify=True))
    bag_info = info_of(open_source(foreign, verify=True))
    assert isinstance(own_info, LogInfo) and isinstance(bag_info, BagInfo)
    a, b = own_info.to_json(), bag_info.to_json()
    assert keys <= set(a) and keys <= set(b)
    assert (a["kind"], b["kind"]) == ("own", "mcap") == (own_info.kind, bag_info.kind)
    assert a["session"] is not None and "scan_topics" in b


def test_export_of_every_kind_through_one_writer(own: Path, foreign: Path, tmp_path: Path) -> None:
    src: LogSource = open_source(own, own_topics=("/pose", "/scan", "/cmd_vel", "/events"))
    done = export_tables(src, tmp_path / "own")
    assert [p.name for p in done.written] == [f"{n}.parquet" for n in TABLES] and not done.skipped
    fsrc = open_source(foreign)
    done = export_tables(fsrc, tmp_path / "foreign", "csv")
    assert {p.name for p in done.written} >= {f"{table_name(t)}.csv" for t in ("/scan", "/tf")}
    assert all(p.is_file() for p in done.written)
    assert {t for t, _ in done.skipped} == {
        "/youbot_logs/config",
        "/youbot_logs/scene",
        "/youbot_logs/checkpoint",
        "/prm",
    }
    with pytest.raises(OutputError, match="exists"):
        export_tables(fsrc, tmp_path / "foreign", "csv")
    assert len(list((tmp_path / "foreign").iterdir())) == len(done.written)
