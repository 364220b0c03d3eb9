"""Damaged logs: truncation at many points, a corrupt chunk, a SIGKILLed writer; recover; the
one-line LogErrors."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from mcap.writer import IndexType
from mcap.writer import Writer as McapWriter
from mcap_ros2.decoder import DecoderFactory
from rich.console import Console

from youbot_logs.cli.recover import render_report
from youbot_logs.errors import LogError
from youbot_logs.log import LogReader, cdr, recover, schemas
from youbot_logs.log.messages import PoseStamped
from youbot_logs.log.sample import sample_messages, write_sample

DURATION = 6.0


@pytest.fixture(scope="module")
def intact(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("log") / "intact.mcap"
    write_sample(path, DURATION, chunk_max_s=0.5)
    return path


def _chunk_ends_and_counts(path: Path) -> list[tuple[int, int]]:
    """(end offset, messages) of every chunk of an intact file, in file order."""
    out = []
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
        assert summary is not None
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            f.seek(ci.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(io.BytesIO(f.read(ci.chunk_length - 9))))
            n = sum(isinstance(r, Message) for r in breakup_chunk(chunk))
            out.append((ci.chunk_start_offset + ci.chunk_length, n))
    return out


def _assert_valid_indexed(path: Path, messages: int) -> None:
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == messages
        assert sum(1 for _ in reader.iter_decoded_messages()) == messages


def test_truncated_file_reports_damage_and_yields_complete_chunks(
    intact: Path, tmp_path: Path
) -> None:
    data = intact.read_bytes()
    expected_all = list(sample_messages(DURATION))
    chunks = _chunk_ends_and_counts(intact)
    size = len(data)
    cuts = [9, 100, *(int(size * f) for f in (0.1, 0.3, 0.5, 0.7, 0.95)), size - 1, size - 40]
    cuts.append(chunks[2][0])  # exactly at the end of a chunk record
    for cut in cuts:
        path = tmp_path / f"cut{cut}.mcap"
        path.write_bytes(data[:cut])
        r = LogReader(path)
        assert r.damaged and not r.indexed
        s = r.summary
        assert s.damage
        n_expected = sum(n for end, n in chunks if end <= cut)
        got = list(r.iter_messages())
        assert len(got) == n_expected == s.message_count, cut
        assert got == expected_all[:n_expected], cut
        assert s.chunk_count == sum(1 for end, _ in chunks if end <= cut)
        assert s.readable_bytes <= cut and s.lost_bytes == cut - s.readable_bytes
        if cut > 2000:
            assert r.metadata()["youbot_logs"]["scene"] == "sample"
            assert "config.toml" in r.attachments()
        # recover: a valid, indexed file with exactly the readable messages
        out = tmp_path / f"rec{cut}.mcap"
        rep = recover(path, out)
        assert rep.damaged and rep.messages_kept == n_expected
        assert rep.lost_bytes == cut - rep.readable_bytes
        _assert_valid_indexed(out, n_expected)
        rr = LogReader(out)
        assert rr.indexed and not rr.damaged
        assert list(rr.iter_messages()) == got
        assert sum(rep.messages.values()) == n_expected


def test_cut_inside_the_summary_keeps_everything(intact: Path, tmp_path: Path) -> None:
    data = intact.read_bytes()
    total = sum(n for _, n in _chunk_ends_and_counts(intact))
    path = tmp_path / "summary-cut.mcap"
    path.write_bytes(data[:-300])
    r = LogReader(path)
    assert r.damaged
    assert r.summary.message_count == total
    assert "summary is lost" in (r.summary.damage or "")
    rep = recover(path, tmp_path / "out.mcap")
    assert rep.messages_kept == total
    assert set(rep.metadata_kept) == {"youbot_logs", "config"}
    assert set(rep.attachments_kept) == {"config.toml", "scene.json"}
    assert LogReader(tmp_path / "out.mcap").metadata() == LogReader(intact).metadata()


def test_corrupt_chunk_is_skipped_and_its_loss_named(intact: Path, tmp_path: Path) -> None:
    data = bytearray(intact.read_bytes())
    chunks = _chunk_ends_and_counts(intact)
    end3, n3 = chunks[3]
    data[end3 - 50] ^= 0xFF  # inside the compressed data of chunk 3
    path = tmp_path / "corrupt.mcap"
    path.write_bytes(bytes(data[: chunks[6][0]]))  # and no summary
    r = LogReader(path)
    assert r.damaged
    assert r.summary.chunk_count == 6  # every chunk but the corrupt one
    assert r.summary.message_count == sum(n for _, n in chunks[:7]) - n3
    assert "corrupt" in (r.summary.damage or "")
    # the message indexes after the corrupt chunk name what it held
    (loss, unfinished) = r.summary.losses
    assert sum(t.messages or 0 for t in loss.topics) == n3 == loss.messages
    assert {t.topic for t in loss.topics} >= {"/pose", "/scan"}
    assert unfinished.end_ns is None and "without a DataEnd" in unfinished.reason
    # messages: every intact chunk, in order; "stop" ends at the damage; "raise" raises
    every = list(sample_messages(DURATION))
    got = [(t, topic) for topic, t, _ in r.iter_messages()]
    assert len(got) == r.summary.message_count
    assert set(got) <= {(t, topic) for topic, t, _ in every}
    before = sum(n for _, n in chunks[:3])
    assert len(list(r.iter_messages(on_damage="stop"))) == before
    with pytest.raises(LogError, match="recover"):
        list(r.iter_messages(on_damage="raise"))


_CHILD = r"""
import os, sys, time
from youbot_logs.log import LogWriter
from youbot_logs.log.sample import sample_messages
fd = os.open(sys.argv[2], os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
w = LogWriter(sys.argv[1], chunk_max_s=1.0)
w.add_metadata("youbot_logs", {"scene": "killed", "seed": "1"})
last = -1
for topic, t, rec in sample_messages(600.0):
    w.write(topic, t, rec)
    if t != last:
        os.pwrite(fd, b"%020d" % t, 0)
        last = t
        time.sleep(0.001)
"""


def test_sigkilled_writer_is_recovered(tmp_path: Path) -> None:
    path, progress = tmp_path / "killed.mcap", tmp_path / "progress"
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(path), str(progress)])
    try:
        deadline = time.monotonic() + 20.0
        reached = 0
        while time.monotonic() < deadline:
            time.sleep(0.02)
            text = progress.read_bytes() if progress.exists() else b""
            reached = int(text) if text.strip() else 0
            if reached >= 4_000_000_000:
                break
        assert reached >= 4_000_000_000, "the child did not make progress"
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=10)
    assert child.returncode == -signal.SIGKILL
    r = LogReader(path)
    assert r.damaged
    out = tmp_path / "recovered.mcap"
    rep = recover(path, out)
    assert rep.messages_kept > 0 and rep.chunks_kept >= 3
    assert rep.metadata_kept == ("youbot_logs",)
    # the loss is bounded by the chunk time bound (1 s) plus one step
    assert rep.last_log_time_ns is not None
    assert rep.last_log_time_ns >= reached - 1_050_000_000
    _assert_valid_indexed(out, rep.messages_kept)
    rr = LogReader(out)
    assert rr.metadata()["youbot_logs"]["scene"] == "killed"
    assert rr.summary.topics["/scan"].count == rep.messages["/scan"]


def test_one_line_errors(tmp_path: Path, intact: Path) -> None:
    with pytest.raises(LogError, match="no such file"):
        LogReader(tmp_path / "nope.mcap")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(LogError, match="empty"):
        LogReader(empty)
    text = tmp_path / "notes.mcap"
    text.write_text("hello, this is not a log\n")
    with pytest.raises(LogError, match="not an MCAP file"):
        LogReader(text)
    short = tmp_path / "short.mcap"
    short.write_bytes(b"\x89MCA")
    with pytest.raises(LogError, match="magic"):
        LogReader(short)
    with pytest.raises(LogError, match="directory"):
        LogReader(tmp_path)
    r = LogReader(intact)
    with pytest.raises(LogError) as exc:
        r.require_topics(["/scan", "/odom", "/imu"])
    msg = str(exc.value)
    assert str(intact) in msg and "/odom" in msg and "/imu" in msg and "\n" not in msg
    with pytest.raises(LogError, match="onto itself"):
        recover(intact, intact)
    with pytest.raises(LogError, match="no such file"):
        recover(tmp_path / "nope.mcap", tmp_path / "out.mcap")
    assert not (tmp_path / "out.mcap").exists()


def test_recover_intact_file_is_lossless(intact: Path, tmp_path: Path) -> None:
    out = tmp_path / "copy.mcap"
    rep = recover(intact, out)
    assert not rep.damaged and rep.lost_bytes == 0 and rep.damage is None
    a, b = LogReader(intact), LogReader(out)
    assert list(a.iter_messages()) == list(b.iter_messages())
    assert a.attachments() == b.attachments()
    assert "kept" in rep.describe()
    d = rep.as_dict()
    json.dumps(d)
    assert d["messages_kept"] == rep.messages_kept and d["lost_bytes"] == 0
    console = Console(record=True, width=140)
    render_report(rep, console)
    assert "/scan" in console.export_text()
    with LogReader(out) as reader:
        assert reader.summary.message_count == rep.messages_kept


def test_unindexed_unchunked_file_is_read_by_scan_and_not_damaged(tmp_path: Path) -> None:
    path = tmp_path / "plain.mcap"
    with open(path, "wb") as f:
        w = McapWriter(
            f,
            use_chunking=False,
            index_types=IndexType.NONE,
            repeat_channels=False,
            repeat_schemas=False,
            use_statistics=False,
            use_summary_offsets=False,
        )
        w.start(profile="ros2")
        sid = w.register_schema(
            PoseStamped.TYPE, "ros2msg", schemas.SCHEMAS[PoseStamped.TYPE].encode()
        )
        cid = w.register_channel("/pose", "cdr", sid)
        recs = [PoseStamped.planar(k, "world", k, 0.0, 0.0) for k in range(5)]
        for k, rec in enumerate(recs):
            w.add_message(cid, k, cdr.encode(rec), k)
        w.finish()  # type: ignore[no-untyped-call]
    r = LogReader(path)
    assert not r.indexed and not r.damaged
    assert r.summary.topics["/pose"].count == 5
    assert [rec for _, _, rec in r.iter_messages()] == recs
    rep = recover(path, tmp_path / "indexed.mcap")
    assert not rep.damaged and rep.messages_kept == 5
    assert LogReader(tmp_path / "indexed.mcap").indexed
