"""LogWriter / LogReader on real MCAP files: round trips, chunk policy, determinism, outside
readers (mcap_ros2's decoder, Foxglove's libraries)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import foxglove_check_tool
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from youbot_logs.config import LogConfig
from youbot_logs.errors import ConfigError, LogError
from youbot_logs.log import TOPICS, LogReader, LogWriter, cdr, schemas
from youbot_logs.log.messages import (
    Header,
    LaserScan,
    Log,
    Marker,
    PoseStamped,
    TwistStamped,
    to_dict,
)
from youbot_logs.log.sample import sample_messages, write_sample

FOXGLOVE_CHECK = foxglove_check_tool()


def _scan(t: int, n: int = 684) -> LaserScan:
    return LaserScan(
        Header.at(t, "laser"), -2.0, 2.0, 4.0 / (n - 1), 0.0, 0.05, 0.05, 5.0,
        np.linspace(0.1, 5.0, n, dtype=np.float32),
    )  # fmt: skip


def test_round_trip_every_topic(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    counts = write_sample(path)
    assert set(counts) == set(TOPICS)
    r = LogReader(path)
    s = r.summary
    assert not s.damaged and s.indexed
    assert {t: i.count for t, i in s.topics.items()} == counts
    for topic, info in s.topics.items():
        assert info.type_name == TOPICS[topic].type_name
        assert info.message_encoding == "cdr"
    assert s.start_ns == 0 and s.end_ns == 10_000_000_000
    assert s.topics["/scan"].rate_hz == pytest.approx(20.0)
    assert s.topics["/tf_static"].rate_hz is None
    assert list(r.iter_messages()) == list(sample_messages())
    only = list(r.iter_messages(["/plan", "/goal"]))
    assert {t for t, _, _ in only} == {"/plan", "/goal"}
    assert [m[1] for m in only] == sorted(m[1] for m in only)
    meta = r.metadata()
    assert meta["youbot_logs"]["scene"] == "sample"
    assert set(r.attachments()) == {"config.toml", "scene.json"}
    r.require_topics(["/scan", "/map/state"])


def test_file_is_standard_ros2_mcap(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    write_sample(path, 3.0)
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            assert "offered_qos_profiles" in ch.metadata
            schema = summary.schemas[ch.schema_id]
            assert schema.encoding == "ros2msg"
            assert schema.data.decode() == schemas.SCHEMAS[schema.name]
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        n = 0
        for _, channel, message, decoded in reader.iter_decoded_messages():
            assert message.publish_time == message.log_time
            if channel.topic == "/pose":
                assert decoded.header.frame_id == "world"
            n += 1
        assert n == summary.statistics.message_count


def test_chunks_span_at_most_chunk_max_s(tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    with LogWriter(path, chunk_size=10**9, chunk_max_s=1.0) as w:
        for k in range(201):  # 0 .. 10 s at 20 Hz
            t = k * 50_000_000
            w.write("/pose", t, PoseStamped.planar(t, "world", 0.1 * k, 0.0, 0.0))
            w.write("/cmd_vel", t, TwistStamped.planar(t, "base_link", 0.5, 0.0, 0.0))
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunks = summary.chunk_indexes
    assert len(chunks) >= 10
    assert w.chunks_written == len(chunks)
    for ci in chunks:
        assert ci.message_end_time - ci.message_start_time <= 1_000_000_000
    starts = [ci.message_start_time for ci in chunks]
    assert starts == sorted(starts)


def test_chunks_close_past_chunk_size(tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    size = 20_000
    with LogWriter(path, chunk_size=size, chunk_max_s=1e6) as w:
        for k in range(60):
            w.write("/scan", k, _scan(k))
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    record = len(cdr.encode(_scan(0))) + 31
    sizes = [ci.uncompressed_size for ci in summary.chunk_indexes]
    assert len(sizes) > 5
    for s in sizes[:-1]:
        assert size < s <= size + record + 20_000  # schema + channel ride in the first one
    for s in sizes[1:-1]:
        assert size < s <= size + record


def test_closed_chunks_are_on_disk_before_close(tmp_path: Path) -> None:
    path = tmp_path / "open.mcap"
    w = LogWriter(path, chunk_max_s=0.5)
    for k in range(40):
        t = k * 50_000_000
        w.write("/pose", t, PoseStamped.planar(t, "world", 0.0, 0.0, 0.0))
    before = path.stat().st_size
    assert w.chunks_written >= 3
    r = LogReader(path)  # the writer is still open: being written, not damaged (issue 30)
    assert r.summary.being_written and not r.damaged
    assert r.summary.message_count == sum(1 for _ in r.iter_messages())
    assert r.summary.message_count >= 30
    w.close()
    assert path.stat().st_size > before
    assert LogReader(path).summary.message_count == 40


def test_deterministic_bytes(tmp_path: Path) -> None:
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    write_sample(a, 4.0, seed=3)
    write_sample(b, 4.0, seed=3)
    assert a.read_bytes() == b.read_bytes()


def test_writer_errors(tmp_path: Path) -> None:
    with LogWriter(tmp_path / "e.mcap") as w:
        with pytest.raises(LogError, match="did you mean /scan"):
            w.write("/scna", 0, _scan(0))
        with pytest.raises(LogError, match="LaserScan"):
            w.write("/scan", 0, PoseStamped())
        with pytest.raises(LogError, match="str"):
            w.add_metadata("bad", {"seed": 3})  # type: ignore[dict-item]
        with pytest.raises(LogError, match="log time"):
            w.write("/scan", -1, _scan(0))
        w.write("/scan", np.int64(5), _scan(5))  # type: ignore[arg-type]
        with pytest.raises(LogError, match="carries"):
            w.write_encoded(
                "/scan", "std_msgs/msg/String", "ros2msg", b"string data", "cdr", b"", 6
            )
    w.close()  # idempotent
    with pytest.raises(LogError, match="closed"):
        w.write("/scan", 0, _scan(0))
    with pytest.raises(LogError, match="cannot create"):
        LogWriter(tmp_path / "missing" / "x.mcap")
    with pytest.raises(ConfigError):
        LogWriter(tmp_path / "x.mcap", chunk_max_s=0.0)
    w2 = LogWriter.from_config(tmp_path / "cfg.mcap", LogConfig(chunk_max_s=0.25))
    assert w2.chunk_max_ns == 250_000_000
    w2.close()


def test_exception_inside_with_still_finishes_the_file(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    with pytest.raises(RuntimeError), LogWriter(path) as w:
        w.write("/scan", 0, _scan(0))
        raise RuntimeError("boom")
    r = LogReader(path)
    assert r.indexed and r.summary.message_count == 1


# --- outside readers: Foxglove's own libraries -----------------------------------------------

_FOXGLOVE_DECODE = r"""
const path = require('path');
const nm = path.join(process.argv[2], 'node_modules');
const { parse } = require(path.join(nm, '@foxglove/rosmsg'));
const { MessageReader, MessageWriter } = require(path.join(nm, '@foxglove/rosmsg2-serialization'));
const plain = (v) => {
  if (typeof v === 'bigint') return Number(v);
  if (ArrayBuffer.isView(v)) return Array.from(v, plain);
  if (Array.isArray(v)) return v.map(plain);
  if (v && typeof v === 'object') {
    const o = {};
    for (const k of Object.keys(v)) o[k] = plain(v[k]);
    return o;
  }
  if (typeof v === 'number' && !Number.isFinite(v)) return String(v);
  return v;
};
const out = [];
for (const item of JSON.parse(require('fs').readFileSync(0, 'utf8'))) {
  const defs = parse(item.schema, { ros2: true });
  const msg = new MessageReader(defs).readMessage(Buffer.from(item.hex, 'hex'));
  const again = Buffer.from(new MessageWriter(defs).writeMessage(msg)).toString('hex');
  out.push({ decoded: plain(msg), again });
}
console.log(JSON.stringify(out));
"""


def _foxglove_check(path: Path) -> dict[str, Any]:
    if shutil.which("node") is None or not FOXGLOVE_CHECK.exists():
        pytest.skip("node or the foxglove-check tool is not available")
    proc = subprocess.run(
        [str(FOXGLOVE_CHECK), str(path)], capture_output=True, text=True, timeout=300
    )
    if proc.returncode == 2:
        pytest.skip("foxglove-check could not install its npm libraries")
    report: dict[str, Any] = json.loads(proc.stdout)
    assert proc.returncode == 0, report["errors"]
    return report


def test_foxglove_reads_every_topic(tmp_path: Path) -> None:
    path = tmp_path / "all.mcap"
    counts = write_sample(path, 4.0)
    report = _foxglove_check(path)
    assert report["ok"] and report["errors"] == []
    assert report["profile"] == "ros2"
    for topic, n in counts.items():
        t = report["topics"][topic]
        assert (t["count"], t["decoded"]) == (n, n)
        assert t["schema"] == TOPICS[topic].type_name


def _js_value(v: Any) -> Any:
    if isinstance(v, float) and not np.isfinite(v):
        return "Infinity" if v > 0 else ("-Infinity" if v < 0 else "NaN")
    if isinstance(v, dict):
        return {k: _js_value(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_js_value(x) for x in v]
    return v


def test_foxglove_decodes_the_same_values_and_reencodes_the_same_bytes(tmp_path: Path) -> None:
    _foxglove_check_path = tmp_path / "warm.mcap"
    write_sample(_foxglove_check_path, 0.5)
    _foxglove_check(_foxglove_check_path)  # installs the libraries on first use
    cache = Path(
        os.environ.get("FOXGLOVE_CHECK_CACHE")
        or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "foxglove-check"
    )
    if not (cache / "node_modules" / "@foxglove" / "rosmsg2-serialization").exists():
        pytest.skip("foxglove-check cache not found")
    records: dict[str, Any] = {}
    for topic, _, rec in sample_messages(3.5):
        records.setdefault(topic, rec)
    records["edge marker"] = Marker(
        ns="x", text="odd", colors=[[1, 0, 0, 1]], uv_coordinates=[[0.5, 0.5]]
    )
    records["log"] = Log.event(7, "plan_failed", {"reason": "no path ✓"})
    items = [
        {"schema": schemas.SCHEMAS[r.TYPE], "hex": cdr.encode(r).hex()} for r in records.values()
    ]
    script = tmp_path / "fx.cjs"
    script.write_text(_FOXGLOVE_DECODE)
    proc = subprocess.run(
        ["node", str(script), str(cache)], input=json.dumps(items), capture_output=True,
        text=True, timeout=120, check=True,
    )  # fmt: skip
    for (name, rec), item, out in zip(records.items(), items, json.loads(proc.stdout), strict=True):
        assert out["again"] == item["hex"], name
        expected = json.loads(json.dumps(_js_value(to_dict(rec))))
        assert out["decoded"] == expected, name
