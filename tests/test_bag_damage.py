"""One verdict on every path: a damaged file is said to be damaged whichever reader takes it.

Real recordings are made to look foreign (no ``/pose``, ``/events``, ``/map/state``, metadata or
attachments: :func:`youbot_logs.log.mutations.foreign_looking`), then damaged (cut, a chunk bit,
a record length): every command goes the foreign-bag way and must say what the own-log way says.
``info`` and ``recover`` give the same verdict on every kind of mutant, and ``info`` sees a
record framing that stops a stream reader (mcap's ``NonSeekingReader``)."""

from __future__ import annotations

import io
import json
import struct
from pathlib import Path

import pytest
from conftest import record

from youbot_logs.cli import mutants as cm
from youbot_logs.log import _mcap as m
from youbot_logs.log import mutations as mu
from youbot_logs.log.framing import check_framing
from youbot_logs.log.reader import LogReader

BAG_KINDS = ("bag_cut", "bag_chunk_bit", "bag_record_length")


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, mu.FileMap]:
    path = record(tmp_path_factory.mktemp("bagdamage") / "source.mcap", duration=5.0, seed=5)
    return path, mu.file_map(path)


_stream_reads_to_end = cm.stream_reads_to_end


def _compare(path: Path) -> cm.Outcome:
    """``compare`` as :func:`youbot_logs.cli.mutants.run` runs the other commands."""
    import contextlib
    import time

    from youbot_logs.cli import main

    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["compare", str(path), "--json"])
    return cm.Outcome("compare", rc, time.perf_counter() - t0, out.getvalue(), err.getvalue())


def test_the_foreign_looking_copy_takes_the_bag_path_and_reads_clean(
    source: tuple[Path, mu.FileMap], tmp_path: Path
) -> None:
    src, _ = source
    copy = tmp_path / "foreign.mcap"
    mu.foreign_looking(src, copy)
    reader = LogReader(copy)
    assert reader.indexed and not reader.verify().damaged
    assert not set(mu.FOREIGN_DROPS) & set(reader.summary.topics)
    assert not reader.metadata() and not reader.attachments()
    for command in cm.COMMANDS:
        o = cm.run(command, copy, tmp_path)
        assert o.rc == 0, (command, o.err)
        assert "damaged" not in o.err, (command, o.err)
    info = json.loads(cm.run("info", copy, tmp_path).out)
    assert "scan_topics" in info  # the foreign-bag info, not the own-log one
    assert info["damaged"] is False
    names = {p.name for p in (tmp_path / "tables").iterdir()}
    assert {"scan.parquet", "tf.parquet", "cmd_vel.parquet"} <= names  # named after the topics


def test_no_command_exits_0_silently_on_a_damaged_bag_path_file(
    source: tuple[Path, mu.FileMap], tmp_path: Path
) -> None:
    src, fm = source
    findings: list[str] = []
    said = {c: 0 for c in (*cm.COMMANDS, "compare")}
    for kind in BAG_KINDS:
        for seed in range(6):
            path = tmp_path / f"{kind}-{seed}.mcap"
            mu_ = mu.mutate(src, fm, kind, seed, path)
            assert mu_.messages is not None and mu_.messages < fm.messages
            for command in cm.COMMANDS:
                o = cm.run(command, path, tmp_path)
                findings.extend(
                    f"{kind} {seed} ({mu_.description}) {command}: {p}"
                    for p in cm.judge(mu_, fm, path, o, tmp_path)
                )
                if o.rc in (0, 3) and mu_.damaged_chunks:
                    said[command] += 1
            o = _compare(path)
            lines = o.err.strip().splitlines()
            if o.rc == 0 and mu_.damaged_chunks:
                if not any(ln.startswith(f"{path}: damaged (") for ln in lines):
                    findings.append(f"{kind} {seed} compare: exit 0 without a damage line")
                said["compare"] += 1
            elif o.rc not in (0, 1):
                findings.append(f"{kind} {seed} compare: exit code {o.rc}")
            path.unlink()
    assert not findings, "\n".join(findings[:20])
    # the rule was exercised: damaged files read (exit 0) by every command, damage said
    assert all(n >= 5 for n in said.values()), said


def test_export_of_a_damaged_bag_path_file_says_so_before_and_holds_what_is_readable(
    source: tuple[Path, mu.FileMap], tmp_path: Path
) -> None:
    src, _ = source
    copy = tmp_path / "foreign.mcap"
    mu.foreign_looking(src, copy)
    cfm = mu.file_map(copy)
    data = bytearray(copy.read_bytes())
    chunk = cfm.chunks[len(cfm.chunks) // 2]
    head = m.parse_chunk_head(memoryview(data)[chunk.offset + 9 : chunk.end])
    data[chunk.offset + 9 + head.data_offset + head.data_length // 2] ^= 0x10
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    o = cm.run("export", bad, tmp_path)
    assert o.rc == 0
    lines = o.err.strip().splitlines()
    assert lines and lines[0].startswith(f"{bad}: damaged (")
    assert "CRC" in o.err or "zstd" in o.err or "decompress" in o.err
    import pandas as pd

    scans = pd.read_parquet(tmp_path / "tables" / "scan.parquet")
    whole = LogReader(copy).summary.topics["/scan"].count
    assert 0 < len(scans) < whole


_verdict = cm.verdict


def test_info_and_recover_agree_and_see_what_stops_a_stream_reader(
    source: tuple[Path, mu.FileMap], tmp_path: Path
) -> None:
    src, fm = source
    disagree: list[str] = []
    verdicts: dict[str, int] = {}
    for kind in mu.KINDS:
        for seed in range(4):
            path = tmp_path / f"{kind}-{seed}.mcap"
            mutation = mu.mutate(src, fm, kind, seed, path)
            info = _verdict(cm.run("info", path, tmp_path))
            rec = _verdict(cm.run("recover", path, tmp_path))
            verdicts[info] = verdicts.get(info, 0) + 1
            if info == "intact" and not _stream_reads_to_end(path):
                disagree.append(f"{kind} {seed}: mcap's stream reader stops, info says intact")
            if not cm.agree(info, rec):
                disagree.append(
                    f"{kind} {seed} ({mutation.description}): info {info}, recover {rec}"
                )
            path.unlink()
    assert not disagree, "\n".join(disagree)
    assert verdicts.get("damaged", 0) > 40 and verdicts.get("intact", 0) > 4, verdicts


def test_info_sees_a_framing_that_stops_a_stream_reader(
    source: tuple[Path, mu.FileMap], tmp_path: Path
) -> None:
    src, fm = source
    assert _stream_reads_to_end(src) and check_framing(src) is None
    for seed in range(3):
        path = tmp_path / f"index_length-{seed}.mcap"
        mutation = mu.mutate(src, fm, "index_length", seed, path)
        assert not mutation.damaged_chunks and mutation.stream_broken
        assert not _stream_reads_to_end(path)  # mcap's own stream reader stops
        assert check_framing(path) is not None
        info = json.loads(cm.run("info", path, tmp_path).out)
        assert info["damaged"] and "record framing breaks" in info["damage"]
        assert info["message_count"] == fm.messages  # nothing lost to the indexed reader
        o = cm.run("recover", path, tmp_path)
        rep = json.loads(o.out)
        assert o.rc == 0 and rep["damaged"] and rep["messages_kept"] == fm.messages
        assert _stream_reads_to_end(tmp_path / "recovered.mcap")


def _record(opcode: int, body: bytes) -> bytes:
    return m.HEAD.pack(opcode, len(body)) + body


def _string(s: str) -> bytes:
    return struct.pack("<I", len(s)) + s.encode()


def _file(*records: bytes) -> bytes:
    footer = _record(0x02, struct.pack("<QQI", 0, 0, 0))
    return m.MAGIC + b"".join(records) + footer + m.MAGIC


def test_extra_bytes_at_the_end_of_a_record_are_not_a_framing_fault(tmp_path: Path) -> None:
    header = _record(0x01, _string("") + _string("test") + b"\x00\x01\x02")  # 3 bytes of padding
    data_end = _record(0x0F, struct.pack("<I", 0) + b"\xff" * 5)
    unknown = _record(0x85, b"user record")  # opcodes >= 0x80 are skipped by readers
    path = tmp_path / "padded.mcap"
    path.write_bytes(_file(header, unknown, data_end))
    assert _stream_reads_to_end(path)
    assert check_framing(path) is None


def test_framing_faults_name_where_a_stream_reader_stops(tmp_path: Path) -> None:
    header = _record(0x01, _string("") + _string("test"))
    data_end = _record(0x0F, struct.pack("<I", 0))
    good = _file(header, data_end)
    path = tmp_path / "f.mcap"
    # the Header's length one too long: the walk lands inside the DataEnd record
    longer = bytearray(good)
    longer[9:17] = (len(header) - 9 + 1).to_bytes(8, "little")
    path.write_bytes(bytes(longer))
    fault = check_framing(path)
    assert fault is not None and fault.after is not None and fault.offset > 8
    assert "stream reader" in fault.describe() and not _stream_reads_to_end(path)
    # no Footer at all: the records end at the trailing magic
    path.write_bytes(m.MAGIC + header + data_end + m.MAGIC)
    fault = check_framing(path)
    assert fault is not None and "without a Footer" in fault.problem
    # a Footer that is not the last record
    footer = _record(0x02, struct.pack("<QQI", 0, 0, 0))
    path.write_bytes(m.MAGIC + header + footer + data_end + footer + m.MAGIC)
    fault = check_framing(path)
    assert fault is not None and "before the end" in fault.problem


def test_a_record_whose_fields_overrun_it_stops_a_stream_reader(tmp_path: Path) -> None:
    """A Schema record in the data section whose encoding length was zeroed reads its data
    length from the encoding's bytes: the record framing is whole, but mcap's stream reader
    stops at that record, and so does the walk; the same records whole pass."""
    header = _record(0x01, _string("") + _string("test"))
    data_end = _record(0x0F, struct.pack("<I", 0))
    text = b"int32 data\n"
    schema = struct.pack("<H", 1) + _string("std_msgs/msg/Int32") + _string("ros2msg")
    schema += struct.pack("<I", len(text)) + text
    meta = _string("k") + _string("v")
    channel = struct.pack("<HH", 1, 1) + _string("/x") + _string("cdr")
    channel += struct.pack("<I", len(meta)) + meta
    path = tmp_path / "schema.mcap"
    path.write_bytes(_file(header, _record(0x03, schema), _record(0x04, channel), data_end))
    assert _stream_reads_to_end(path) and check_framing(path) is None
    at = 2 + 4 + len("std_msgs/msg/Int32")  # the encoding's length field
    broken = schema[:at] + bytes(4) + schema[at + 4 :]
    path.write_bytes(_file(header, _record(0x03, broken), _record(0x04, channel), data_end))
    assert not _stream_reads_to_end(path)
    fault = check_framing(path)
    assert fault is not None and "SCHEMA record's field 4" in fault.problem
    assert "stream reader" in fault.describe()
    # a channel map whose last key has no value
    odd = struct.pack("<HH", 1, 1) + _string("/x") + _string("cdr")
    odd += struct.pack("<I", len(_string("k"))) + _string("k")
    path.write_bytes(_file(header, _record(0x03, schema), _record(0x04, odd), data_end))
    assert not _stream_reads_to_end(path)
    fault = check_framing(path)
    assert fault is not None and "a key without a value" in fault.problem
