"""The official MCAP conformance inputs: every valid file reads clean (issue 32).

``tests/data/conformance`` holds the 416 valid files of foxglove/mcap's conformance suite, as
``tools/mcap_conformance.py`` regenerates them from the upstream generator's description, and
``manifest.json``: each file's sha256 and size from its upstream Git LFS pointer, and the
records upstream expects a reader to find (from the ``.json`` beside each pointer, compacted).

On every file: ``info --json`` finds the expected messages per topic, attachments, metadata,
schemas and channels, says nothing is damaged, and has first/last times and rates; ``recover``
writes a file in which mcap's own reader finds the same messages, attachments and metadata, and
says it found no damage; the two agree on the verdict.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import importlib.util
import io
import json
import struct
import sys
from collections import Counter
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
from mcap.reader import make_reader

from youbot_logs.cli import build_parser
from youbot_logs.cli.info import run_info
from youbot_logs.cli.recover import run_recover

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "conformance"
MANIFEST = json.loads((DATA / "manifest.json").read_text())
FILES: dict[str, dict[str, Any]] = MANIFEST["files"]
NAMES = sorted(FILES)


def _expected(name: str) -> dict[str, Any]:
    exp: dict[str, Any] = MANIFEST["expected"][FILES[name]["expected"]]
    return exp


def _generator() -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "mcap_conformance", ROOT / "tools" / "mcap_conformance.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def test_the_files_are_upstreams() -> None:
    """Every committed file is the one its upstream LFS pointer names (sha256 and size), and
    there is one for every pointer."""
    assert len(FILES) == 416
    assert sorted(p.stem for p in DATA.glob("*.mcap")) == NAMES
    for name in NAMES:
        data = (DATA / f"{name}.mcap").read_bytes()
        assert len(data) == FILES[name]["size"], name
        assert hashlib.sha256(data).hexdigest() == FILES[name]["sha256"], name


def test_the_generator_makes_them_byte_for_byte() -> None:
    gen = _generator()
    made = {name: gen.build(records, f) for name, records, f in gen.variants()}
    assert sorted(made) == NAMES
    for name, data in made.items():
        assert hashlib.sha256(data).hexdigest() == FILES[name]["sha256"], name


@cache
def _parser() -> argparse.ArgumentParser:
    return build_parser()  # built once: most of a command's time on these tiny files


@cache
def _run(name: str, tmp: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """``info --json`` and ``recover --json`` of one file (exit codes and stderr checked; any
    exception, a one-line error included, fails the test)."""
    src = str(DATA / f"{name}.mcap")
    out: list[dict[str, Any]] = []
    for argv, command in (
        (["info", "--json", src], run_info),
        (["recover", "--json", "--force", src, "-o", str(tmp / f"{name}.mcap")], run_recover),
    ):
        so, se = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
            rc = command(_parser().parse_args(argv))
        assert (rc, se.getvalue()) == (0, ""), (argv, se.getvalue())
        out.append(json.loads(so.getvalue()))
    return out[0], out[1]


@pytest.fixture(scope="module")
def outdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("conformance")


def _message_key(m: list[Any]) -> tuple[Any, ...]:
    topic, log_time, publish_time, sequence, data = m
    return (topic, log_time, publish_time, sequence, bytes(data))


@pytest.mark.parametrize("name", NAMES)
def test_info_reads_what_upstream_expects(name: str, outdir: Path) -> None:
    exp = _expected(name)
    d, _ = _run(name, outdir)
    assert d["damaged"] is False and d["damage"] is None
    messages = exp["messages"]
    assert d["message_count"] == len(messages)
    per_topic = Counter(m[0] for m in messages)
    assert {t["topic"]: t["count"] for t in d["topics"]} == dict(per_topic)
    times = [m[1] for m in messages]
    if messages:
        assert d["start_ns"] == min(times)
        assert d["duration_s"] == (max(times) - min(times)) / 1e9
    for t in d["topics"]:  # first/last times and rates, with or without message indexes
        ts = [m[1] for m in messages if m[0] == t["topic"]]
        assert t["first_s"] == (min(ts) - min(times)) / 1e9
        assert t["last_s"] == (max(ts) - min(times)) / 1e9
        rate = (len(ts) - 1) * 1e9 / (max(ts) - min(ts)) if max(ts) > min(ts) else None
        assert t["rate_hz"] == rate
    assert d["attachment_records"] == [
        {
            "name": a["name"],
            "media_type": a["media_type"],
            "log_time_ns": a["log_time"],
            "create_time_ns": a["create_time"],
            "bytes": len(a["data"]),
        }
        for a in exp["attachments"]
    ]
    assert d["metadata_records"] == [
        {"name": md["name"], "values": md["metadata"]} for md in exp["metadata"]
    ]
    assert d["schemas"] == [
        {"id": int(k), "name": v["name"], "encoding": v["encoding"]}
        for k, v in sorted(exp["schemas"].items())
    ]
    assert d["channels"] == [
        {"id": int(k), **v} for k, v in sorted(exp["channels"].items(), key=lambda kv: int(kv[0]))
    ]
    # an incomplete or missing summary is a note, never damage
    features = set(name.split("-")[1:])
    if not features & {"st", "rsh", "rch", "ax", "mdx", "chx"}:
        assert any("no summary section" in n for n in d["notes"])


@pytest.mark.parametrize("name", NAMES)
def test_recover_keeps_everything(name: str, outdir: Path) -> None:
    exp = _expected(name)
    _, r = _run(name, outdir)
    assert r["damaged"] is False and r["lost"] is False and r["losses"] == []
    assert r["messages_kept"] == len(exp["messages"])
    # mcap's own reader on the output: the same messages, attachments and metadata
    with open(outdir / f"{name}.mcap", "rb") as f:
        reader = make_reader(f)
        got = sorted(
            (ch.topic, m.log_time, m.publish_time, m.sequence, bytes(m.data))
            for _sc, ch, m in reader.iter_messages()
        )
        attachments = [
            (a.name, a.media_type, a.log_time, a.create_time, bytes(a.data))
            for a in reader.iter_attachments()
        ]
        metadata = [(md.name, dict(md.metadata)) for md in reader.iter_metadata()]
    assert got == sorted(_message_key(m) for m in exp["messages"])
    assert attachments == [
        (a["name"], a["media_type"], a["log_time"], a["create_time"], bytes(a["data"]))
        for a in exp["attachments"]
    ]
    assert metadata == [(md["name"], md["metadata"]) for md in exp["metadata"]]


@pytest.mark.parametrize("name", NAMES)
def test_info_and_recover_agree(name: str, outdir: Path) -> None:
    d, r = _run(name, outdir)
    assert (d["damaged"], d["damage"]) == (r["damaged"], r["damage"])
    assert d["notes"] == r["notes"]


def _records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, body length) of every top-level record."""
    out = []
    o = 8
    while o + 9 <= len(data) - 8:
        op, n = struct.unpack_from("<BQ", data, o)
        out.append((o, op, n))
        o += 9 + n
    return out


@pytest.mark.parametrize(
    "name", ["TenMessages-ch-mx-pad", "TenMessages-ch-chx-mx-pad-rch-rsh-st-sum"]
)
def test_a_longer_message_index_is_damage_not_padding(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Padding is ignored because a record follows it; a MessageIndex whose length field grew
    by one byte runs into the next record, and that is damage (with a summary or without)."""
    data = bytearray((DATA / f"{name}.mcap").read_bytes())
    at = next(o for o, op, _ in _records(bytes(data)) if op == 0x07)
    (n,) = struct.unpack_from("<Q", data, at + 1)
    struct.pack_into("<Q", data, at + 1, n + 1)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    d, r = _run_files(bad, tmp_path / "out.mcap")
    assert d["damaged"] and r["damaged"]
    assert r["messages_kept"] == 10 and not r["lost"]  # only an index: nothing is lost


def _run_files(src: Path, dst: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    out = []
    for argv, command in (
        (["info", "--json", str(src)], run_info),
        (["recover", "--json", "--force", str(src), "-o", str(dst)], run_recover),
    ):
        so = io.StringIO()
        with contextlib.redirect_stdout(so):
            command(_parser().parse_args(argv))
        out.append(json.loads(so.getvalue()))
    return out[0], out[1]


def test_json_has_no_float_noise(outdir: Path) -> None:
    """9 ns between the first and the last of 10 messages: 9e-09 s and 1e9 Hz, exactly."""
    d, _ = _run("TenMessages-ch-chx-rch-rsh-st-sum", outdir)  # no message index: chunks read
    assert d["duration_s"] == 9e-09
    assert [(t["rate_hz"], t["first_s"], t["last_s"]) for t in d["topics"]] == [(1e9, 0.0, 9e-09)]


def test_the_tables_say_what_is_there(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Without --json: attachments and metadata of a file without messages, notes, and
    '1 message' (not '1 messages')."""

    def text(argv: list[str]) -> str:
        capsys.readouterr()
        command = run_info if argv[0] == "info" else run_recover
        assert command(_parser().parse_args(argv)) == 0
        got = capsys.readouterr()
        assert got.err == ""
        return " ".join(got.out.split())  # the table folds lines at the terminal's width

    out = text(["info", str(DATA / "OneAttachment-ax-pad-st-sum.mcap")])
    assert "0 messages" in out and "attachment myFile (application/octet-stream, 3 B)" in out
    assert "DAMAGED" not in out
    out = text(["info", str(DATA / "OneMetadata.mcap")])
    assert "metadata myMetadata: foo=bar" in out
    assert "note: no summary section (optional)" in out
    out = text(["info", str(DATA / "OneMessage-ch-mx-pad-rch-st.mcap")])
    assert "1 message;" in out
    assert "note: the summary leaves out schemas and chunk indexes (optional)" in out
    src = str(DATA / "OneMessage-ch-chx-mx-pad-rch-rsh-st-sum.mcap")
    out = text(["recover", src, "-o", str(tmp_path / "out.mcap")])
    assert "kept 1 message from 1 chunk (" in out and "no damage found" in out
