"""Own logs survive a round trip through ROS tools (issue 10, item 6): a recording rewritten by
rosbags as a rosbag2 bag keeps its messages but loses the MCAP metadata and attachments; the
configuration and scene ride on the latched /youbot_logs/config and /youbot_logs/scene topics,
so the converted file still replays with zero differences."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import record

from youbot_logs.cli.main import main
from youbot_logs.log.reader import LogReader
from youbot_logs.log.topics import CONFIG_TOPIC, SCENE_TOPIC


def _rewrite_with_rosbags(src: Path, dst: Path) -> Path:
    """Every message of ``src`` written again by rosbags' rosbag2 writer (raw bytes, the file's
    own definitions); returns the split it wrote."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer

    with (
        AnyReader([src]) as reader,
        Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP) as writer,
    ):
        conns = {}
        for c in reader.connections:
            conns[c.id] = writer.add_connection(
                c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest or "RIHS01_" + "0" * 64
            )
        for c, t, data in reader.messages():
            writer.write(conns[c.id], t, data)
    (split,) = sorted(dst.glob("*.mcap"))
    return split


def test_a_converted_recording_replays_from_its_latched_topics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = record(tmp_path / "s.mcap", duration=4.0)
    with LogReader(log) as r:
        assert r.summary.topics[CONFIG_TOPIC].count == 1
        assert r.summary.topics[SCENE_TOPIC].count == 1
    split = _rewrite_with_rosbags(log, tmp_path / "converted")
    with LogReader(split) as r:
        assert "config.toml" not in r.attachments()
        assert r.summary.topics["/scan"].count == LogReader(log).summary.topics["/scan"].count
    capsys.readouterr()
    rc = main(["replay", str(split), "--json", "--fail-on-diff"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    s = json.loads(out.out)
    assert s["cells_changed_max"] == 0 and s["plans_changed"] == 0
    # the scene came back too: the replay compared against its ground truth
    assert s["coverage_logged"] is not None and s["coverage_logged"] == s["coverage_replayed"]
