"""Bad foreign input: each one is a one-line error naming the file and what is missing."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from bag_world import bag

from youbot_logs.bag import RemapOptions, open_bag, remap
from youbot_logs.config import Config
from youbot_logs.errors import BagError, LogError, TransformError, YoubotLogsError

CFG = Config().with_values({"mapping.cells_per_m": 10, "mapping.size_m": 20.0})


def _one_line(exc: pytest.ExceptionInfo[YoubotLogsError], path: Path, *words: str) -> None:
    text = str(exc.value)
    assert "\n" not in text
    assert str(path) in text
    for w in words:
        assert w in text, text


def test_no_laserscan() -> None:
    p = bag("noscan", scans=False, duration_s=2.0)
    with pytest.raises(BagError) as exc:
        remap(open_bag(p), [CFG])
    _one_line(exc, p, "no LaserScan topic", "/tf")


def test_named_scan_topic_missing() -> None:
    p = bag("short_jazzy", duration_s=6.0)
    with pytest.raises(BagError) as exc:
        remap(open_bag(p), [CFG], RemapOptions(scan_topic="/base_scan"))
    _one_line(exc, p, "no messages on /base_scan")


def test_no_tf_path_between_the_frames() -> None:
    p = bag("nopath", static_parent="base_link", duration_s=2.0)
    with pytest.raises(TransformError) as exc:
        remap(open_bag(p), [CFG])
    _one_line(exc, p, "no TF path", "'base_scan'", "'odom'")


def test_unknown_frame_name() -> None:
    p = bag("short_jazzy", duration_s=6.0)
    with pytest.raises(TransformError) as exc:
        remap(open_bag(p), [CFG], RemapOptions(fixed_frame="mapp"))
    _one_line(exc, p, "frame 'mapp' does not exist", "odom")
    with pytest.raises(TransformError) as exc:
        remap(open_bag(p), [CFG], RemapOptions(base_frame="base_lnk"))
    _one_line(exc, p, "frame 'base_lnk' does not exist")


def test_scan_with_zero_rays() -> None:
    p = bag("zero", zero_rays_at=4, duration_s=2.0)
    with pytest.raises(BagError) as exc:
        remap(open_bag(p), [CFG])
    _one_line(exc, p, "/scan", "LaserScan has no ranges")


def test_stamp_beyond_the_transform_timeout() -> None:
    p = bag("tf_stops", tf_until_s=1.0, duration_s=2.0)
    b = open_bag(p)
    with pytest.raises(TransformError) as exc:
        remap(b, [CFG], RemapOptions(transform_timeout_s=0.2))
    _one_line(exc, p, "no transform odom -> base_footprint", "transform timeout of 0.2 s")
    with pytest.raises(BagError) as exc2:
        remap(b, [CFG], RemapOptions(pose_topic="/scan"))
    _one_line(exc2, p, "/scan is sensor_msgs/msg/LaserScan")


def test_not_mcap(tmp_path: Path) -> None:
    p = tmp_path / "notes.mcap"
    p.write_text("hello, not a bag\n")
    with pytest.raises(LogError) as exc:
        open_bag(p)
    _one_line(exc, p, "not an MCAP file")


def test_folder_without_metadata(tmp_path: Path) -> None:
    src = bag("short_jazzy", duration_s=6.0)
    d = tmp_path / "loose"
    d.mkdir()
    shutil.copy(src / "short_jazzy_0.mcap", d / "a.mcap")
    with pytest.raises(BagError) as exc:
        open_bag(d)
    _one_line(exc, d, "without metadata.yaml", "a.mcap")


def test_metadata_lists_a_missing_split(tmp_path: Path) -> None:
    src = bag("world", splits=2)
    d = tmp_path / "cut"
    shutil.copytree(src, d)
    (d / "world_1.mcap").unlink()
    with pytest.raises(BagError) as exc:
        open_bag(d)
    _one_line(exc, d, "world_1.mcap")


def test_sqlite_storage_is_refused(tmp_path: Path) -> None:
    src = bag("short_jazzy", duration_s=6.0)
    d = tmp_path / "sql"
    shutil.copytree(src, d)
    meta = d / "metadata.yaml"
    meta.write_text(
        meta.read_text().replace("storage_identifier: mcap", "storage_identifier: sqlite3")
    )
    with pytest.raises(BagError) as exc:
        open_bag(d)
    _one_line(exc, d, "sqlite3", "not mcap")


def test_missing_path(tmp_path: Path) -> None:
    with pytest.raises(LogError) as exc:
        open_bag(tmp_path / "nope")
    _one_line(exc, tmp_path / "nope", "no such file")
