"""Regenerate the MCAP conformance inputs (the valid files of foxglove/mcap's conformance suite).

Upstream keeps the files as Git LFS pointers under ``tests/conformance/data/<Name>/`` and describes
how each is built in ``tests/conformance/scripts/generate-inputs.ts``: six small inputs (no records,
one schemaless message, one message, one attachment, one metadata, ten messages) written under
every sensible combination of ten features. This is an independent Python writer of that
description; each file it writes must be byte-identical to the sha256 its pointer names.

    python3 tools/mcap_conformance.py generate tests/data/conformance
    python3 tools/mcap_conformance.py verify tests/data/conformance
    python3 tools/mcap_conformance.py manifest UPSTREAM_DATA_DIR tests/data/conformance

``manifest`` reads the upstream tree (pointer files ``<name>.mcap`` and expected ``<name>.json``)
and writes ``manifest.json``: the pointer's sha256 and size per file, and a compact form of the
expected records (what the tests compare against). From a clone of foxglove/mcap:

    git -C mcap archive HEAD tests/conformance/data | tar -x -C /tmp/up
    python3 tools/mcap_conformance.py manifest /tmp/up/tests/conformance/data \
        tests/data/conformance --commit "$(git -C mcap rev-parse HEAD)"
"""

from __future__ import annotations

import argparse
import hashlib
import json
import struct
import sys
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT = 0x06, 0x07, 0x08, 0x09
OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX = 0x0A, 0x0B, 0x0C, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F

# Feature codes, in the order upstream combines them (the file name lists them sorted).
FEATURES = ("ch", "mx", "st", "rsh", "rch", "ax", "mdx", "chx", "sum", "pad")
# What "pad" appends to every record that may grow (not Message, Chunk, DataEnd, Footer).
PADDING = b"\x01\xff\xff"


# --- the six inputs -------------------------------------------------------------------------


@dataclass(frozen=True)
class Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class Message:
    channel_id: int
    sequence: int
    log_time: int
    publish_time: int
    data: bytes


@dataclass(frozen=True)
class Attachment:
    log_time: int
    create_time: int
    name: str
    media_type: str
    data: bytes


@dataclass(frozen=True)
class Metadata:
    name: str
    metadata: tuple[tuple[str, str], ...]


Record = Schema | Channel | Message | Attachment | Metadata

_EXAMPLE_SCHEMA = Schema(1, "Example", "c", bytes([4, 5, 6]))
_EXAMPLE_CHANNEL = Channel(1, 1, "example", "a", (("foo", "bar"),))
_TEN_TIMES = (0, 2, 1, 3, 3, 5, 4, 7, 8, 9)

INPUTS: dict[str, tuple[Record, ...]] = {
    "NoData": (),
    "OneSchemalessMessage": (
        Channel(1, 0, "example", "text", ()),
        Message(1, 10, 2, 1, bytes([1, 2, 3])),
    ),
    "OneMessage": (_EXAMPLE_SCHEMA, _EXAMPLE_CHANNEL, Message(1, 10, 2, 1, bytes([1, 2, 3]))),
    "OneAttachment": (Attachment(2, 1, "myFile", "application/octet-stream", bytes([1, 2, 3])),),
    "OneMetadata": (Metadata("myMetadata", (("foo", "bar"),)),),
    "TenMessages": (
        _EXAMPLE_SCHEMA,
        _EXAMPLE_CHANNEL,
        *(Message(1, seq, t, t, bytes([1, 2, 3])) for seq, t in enumerate(_TEN_TIMES)),
    ),
}


def _combinations(features: tuple[str, ...]) -> Iterator[frozenset[str]]:
    """Every subset, in upstream's recursive order (it only affects the listing order)."""
    if not features:
        yield frozenset()
        return
    for rest in _combinations(features[1:]):
        yield rest
        yield rest | {features[0]}


def _sensible(records: tuple[Record, ...], f: frozenset[str]) -> bool:
    """The generator's rules for which feature sets make sense for an input."""
    kinds = {type(r) for r in records}
    if "ax" in f and Attachment not in kinds:
        return False
    if "mdx" in f and Metadata not in kinds:
        return False
    if "rsh" in f and Schema not in kinds:
        return False
    if "rch" in f and Channel not in kinds:
        return False
    if not kinds & {Message, Channel, Schema} and f & {"ch", "chx", "mx"}:
        return False
    if "sum" in f and not f & {"chx", "rsh", "rch", "mdx", "ax", "st"}:
        return False
    return not (f & {"chx", "mx"} and "ch" not in f)


def variants() -> Iterator[tuple[str, tuple[Record, ...], frozenset[str]]]:
    """(file name without .mcap, records, features) for every conformance input."""
    for base, records in INPUTS.items():
        for f in _combinations(FEATURES):
            if _sensible(records, f):
                yield "-".join([base, *sorted(f)]), records, f


# --- serialisation --------------------------------------------------------------------------


def _str(s: str) -> bytes:
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def _map(pairs: tuple[tuple[str, str], ...]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in pairs)
    return struct.pack("<I", len(body)) + body


class _Out:
    """A growing file; ``record`` frames one record and pads it when asked."""

    def __init__(self, pad: bool) -> None:
        self.buf = bytearray()
        self.pad = pad

    def __len__(self) -> int:
        return len(self.buf)

    def record(self, op: int, body: bytes, *, paddable: bool = True) -> int:
        if self.pad and paddable:
            body += PADDING
        self.buf += struct.pack("<BQ", op, len(body)) + body
        return 9 + len(body)

    def schema(self, s: Schema) -> int:
        body = struct.pack("<H", s.id) + _str(s.name) + _str(s.encoding)
        return self.record(OP_SCHEMA, body + struct.pack("<I", len(s.data)) + s.data)

    def channel(self, c: Channel) -> int:
        body = struct.pack("<HH", c.id, c.schema_id) + _str(c.topic) + _str(c.message_encoding)
        return self.record(OP_CHANNEL, body + _map(c.metadata))

    def message(self, m: Message) -> int:
        head = struct.pack("<HIQQ", m.channel_id, m.sequence, m.log_time, m.publish_time)
        return self.record(OP_MESSAGE, head + m.data, paddable=False)


@dataclass
class _Chunk:
    """The records of the one chunk, with a message index per channel (in first-seen order)."""

    with_index: bool
    out: _Out = field(default_factory=lambda: _Out(pad=False))  # records inside are not padded
    index: dict[int, list[tuple[int, int]]] = field(default_factory=dict)
    start: int = 0
    end: int = 0
    count: int = 0

    def add(self, r: Record) -> None:
        if isinstance(r, Schema):
            self.out.schema(r)
        elif isinstance(r, Channel):
            if self.with_index:
                self.index.setdefault(r.id, [])
            self.out.channel(r)
        elif isinstance(r, Message):
            self.start = r.log_time if self.count == 0 else min(self.start, r.log_time)
            self.end = r.log_time if self.count == 0 else max(self.end, r.log_time)
            if self.with_index:
                self.index.setdefault(r.channel_id, []).append((r.log_time, len(self.out)))
            self.count += 1
            self.out.message(r)


def build(records: tuple[Record, ...], f: frozenset[str]) -> bytes:
    """One conformance file, as upstream's description builds it."""
    out = _Out(pad="pad" in f)
    out.buf += MAGIC
    out.record(OP_HEADER, _str("") + _str(""))  # profile, library
    chunk = _Chunk(with_index="mx" in f) if "ch" in f else None

    n_msg = n_ch = n_sc = n_att = n_md = 0
    t0: int | None = None
    t1: int | None = None
    per_channel: dict[int, int] = {}
    att_index: list[bytes] = []
    md_index: list[bytes] = []
    chunk_index: list[bytes] = []

    for r in records:
        if isinstance(r, Schema):
            n_sc += 1
            if chunk:
                chunk.add(r)
            else:
                out.schema(r)
        elif isinstance(r, Channel):
            n_ch += 1
            if chunk:
                chunk.add(r)
            else:
                out.channel(r)
        elif isinstance(r, Message):
            n_msg += 1
            per_channel[r.channel_id] = per_channel.get(r.channel_id, 0) + 1
            if chunk:
                chunk.add(r)
            else:
                out.message(r)
            t0 = r.log_time if t0 is None else min(t0, r.log_time)
            t1 = r.log_time if t1 is None else max(t1, r.log_time)
        elif isinstance(r, Attachment):
            n_att += 1
            offset = len(out)
            body = struct.pack("<QQ", r.log_time, r.create_time) + _str(r.name)
            body += _str(r.media_type) + struct.pack("<Q", len(r.data)) + r.data
            length = out.record(OP_ATTACHMENT, body + struct.pack("<I", zlib.crc32(body)))
            if "ax" in f:
                idx = struct.pack("<QQQQQ", offset, length, r.log_time, r.create_time, len(r.data))
                att_index.append(idx + _str(r.name) + _str(r.media_type))
        else:
            n_md += 1
            offset = len(out)
            length = out.record(OP_METADATA, _str(r.name) + _map(r.metadata))
            if "mdx" in f:
                md_index.append(struct.pack("<QQ", offset, length) + _str(r.name))

    if chunk:
        data = bytes(chunk.out.buf)
        chunk_start = len(out)
        head = struct.pack("<QQQI", chunk.start, chunk.end, len(data), zlib.crc32(data))
        chunk_length = out.record(
            OP_CHUNK, head + _str("") + struct.pack("<Q", len(data)) + data, paddable=False
        )
        mi_offsets = b""
        mi_length = 0
        for channel_id, entries in chunk.index.items():
            mi_offsets += struct.pack("<HQ", channel_id, len(out))
            pairs = b"".join(struct.pack("<QQ", t, o) for t, o in entries)
            mi_length += out.record(
                OP_MESSAGE_INDEX, struct.pack("<HI", channel_id, len(pairs)) + pairs
            )
        if "chx" in f:
            body = struct.pack("<QQQQ", chunk.start, chunk.end, chunk_start, chunk_length)
            body += struct.pack("<I", len(mi_offsets)) + mi_offsets
            body += (
                struct.pack("<Q", mi_length) + _str("") + struct.pack("<QQ", len(data), len(data))
            )
            chunk_index.append(body)

    out.record(OP_DATA_END, struct.pack("<I", zlib.crc32(out.buf)), paddable=False)

    summary_start = len(out)
    groups: list[tuple[int, int, int]] = []  # (opcode, start, length)

    def group(op: int, bodies: list[bytes]) -> None:
        start = len(out)
        for body in bodies:
            out.record(op, body)
        groups.append((op, start, len(out) - start))

    schemas = [r for r in records if isinstance(r, Schema)]
    channels = [r for r in records if isinstance(r, Channel)]
    start = len(out)
    if "rsh" in f:
        for s in schemas:
            out.schema(s)
    groups.append((OP_SCHEMA, start, len(out) - start))
    start = len(out)
    if "rch" in f:
        for c in channels:
            out.channel(c)
    groups.append((OP_CHANNEL, start, len(out) - start))
    stats: list[bytes] = []
    if "st" in f:
        counts = b"".join(struct.pack("<HQ", k, v) for k, v in per_channel.items())
        body = struct.pack(
            "<QHIIIIQQ", n_msg, n_sc, n_ch, n_att, n_md, 1 if chunk else 0, t0 or 0, t1 or 0
        )
        stats.append(body + struct.pack("<I", len(counts)) + counts)
    group(OP_STATISTICS, stats)
    group(OP_METADATA_INDEX, md_index)
    group(OP_ATTACHMENT_INDEX, att_index)
    group(OP_CHUNK_INDEX, chunk_index)
    has_summary = len(out) != summary_start

    offsets_start = 0
    if "sum" in f:
        offsets_start = len(out)
        for op, start, length in groups:
            if length:
                out.record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, start, length))

    head = struct.pack("<BQQQ", OP_FOOTER, 20, summary_start if has_summary else 0, offsets_start)
    crc = zlib.crc32(head, zlib.crc32(out.buf[summary_start:]))
    out.buf += head + struct.pack("<I", crc)
    out.buf += MAGIC
    return bytes(out.buf)


# --- the expected records, compact ----------------------------------------------------------


def _fields(rec: dict[str, object]) -> dict[str, object]:
    return {str(k): v for k, v in rec["fields"]}  # type: ignore[union-attr, misc]


def compact_expected(doc: dict[str, object]) -> dict[str, object]:
    """What a reader must find in a file, from upstream's expected record stream: the messages
    (topic, log/publish time, sequence, data), the attachments, the metadata, the schemas and
    channels of the data section (summary repeats are the same records)."""
    records = doc["records"]
    assert isinstance(records, list)
    channels: dict[str, dict[str, object]] = {}
    schemas: dict[str, dict[str, object]] = {}
    messages: list[list[object]] = []
    attachments: list[dict[str, object]] = []
    metadata: list[dict[str, object]] = []
    for rec in records:
        kind, fl = rec["type"], _fields(rec)
        if kind == "DataEnd":
            break
        if kind == "Schema":
            schemas[str(fl["id"])] = {"name": fl["name"], "encoding": fl["encoding"]}
        elif kind == "Channel":
            channels[str(fl["id"])] = {
                "topic": fl["topic"],
                "schema_id": int(str(fl["schema_id"])),
                "message_encoding": fl["message_encoding"],
                "metadata": fl["metadata"],
            }
        elif kind == "Message":
            topic = channels[str(fl["channel_id"])]["topic"]
            data = [int(x) for x in fl["data"]]  # type: ignore[attr-defined]
            messages.append(
                [
                    topic,
                    int(str(fl["log_time"])),
                    int(str(fl["publish_time"])),
                    int(str(fl["sequence"])),
                    data,
                ]
            )
        elif kind == "Attachment":
            attachments.append(
                {
                    "name": fl["name"],
                    "media_type": fl["media_type"],
                    "log_time": int(str(fl["log_time"])),
                    "create_time": int(str(fl["create_time"])),
                    "data": [int(x) for x in fl["data"]],  # type: ignore[attr-defined]
                }
            )
        elif kind == "Metadata":
            metadata.append({"name": fl["name"], "metadata": fl["metadata"]})
    return {
        "schemas": schemas,
        "channels": channels,
        "messages": messages,
        "attachments": attachments,
        "metadata": metadata,
    }


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def make_manifest(upstream: Path, dest: Path, commit: str | None = None) -> None:
    files: dict[str, dict[str, object]] = {}
    contents: dict[str, dict[str, object]] = {}
    for pointer in sorted(upstream.rglob("*.mcap")):
        name = pointer.stem
        fields = dict(line.split(" ", 1) for line in pointer.read_text().strip().splitlines())
        expected = compact_expected(json.loads(pointer.with_suffix(".json").read_text()))
        base = name.split("-", 1)[0]
        key = base
        if contents.setdefault(key, expected) != expected:  # keep variants apart if they differ
            key = name
            contents[key] = expected
        files[name] = {
            "sha256": fields["oid"].removeprefix("sha256:"),
            "size": int(fields["size"]),
            "expected": key,
        }
    doc = {
        "source": "foxglove/mcap tests/conformance/data (Git LFS pointers and expected .json)"
        + (f" at {commit}" if commit else ""),
        "files": files,
        "expected": contents,
    }
    # one line per file and per expectation: small, and a diff names what changed
    lines = [json.dumps(k) + ": " + json.dumps(v, sort_keys=True) for k, v in files.items()]
    exp = [json.dumps(k) + ": " + json.dumps(v, sort_keys=True) for k, v in contents.items()]
    source = json.dumps(doc["source"])
    files_text, exp_text = ",\n".join(lines), ",\n".join(exp)
    text = f'{{\n"source": {source},\n"files": {{\n{files_text}\n}},\n'
    text += f'"expected": {{\n{exp_text}\n}}\n}}\n'
    (dest / "manifest.json").write_text(text)
    print(f"{len(files)} files, {len(contents)} distinct expectations -> {dest / 'manifest.json'}")


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("generate", help="write every conformance file into DIR")
    g.add_argument("dir", type=Path)
    v = sub.add_parser("verify", help="regenerate in memory; compare with DIR/manifest.json")
    v.add_argument("dir", type=Path)
    m = sub.add_parser("manifest", help="write DIR/manifest.json from an upstream data tree")
    m.add_argument("upstream", type=Path)
    m.add_argument("dir", type=Path)
    m.add_argument("--commit", help="the upstream commit read (recorded in the manifest)")
    a = p.parse_args(argv)
    if a.cmd == "generate":
        a.dir.mkdir(parents=True, exist_ok=True)
        n = 0
        for name, records, f in variants():
            (a.dir / f"{name}.mcap").write_bytes(build(records, f))
            n += 1
        print(f"wrote {n} files into {a.dir}")
        return 0
    if a.cmd == "manifest":
        make_manifest(a.upstream, a.dir, a.commit)
        return 0
    files = json.loads((a.dir / "manifest.json").read_text())["files"]
    bad = 0
    made = set()
    for name, records, f in variants():
        made.add(name)
        data = build(records, f)
        want = files.get(name)
        if want is None or (_sha256(data), len(data)) != (want["sha256"], want["size"]):
            print(f"differs: {name}")
            bad += 1
    for name in sorted(set(files) - made):
        print(f"missing: {name}")
        bad += 1
    print(f"{len(made)} generated, {bad} differ or missing, {len(files)} in the manifest")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
