"""The indexed read path of ``LogReader.iter_raw``: exactly mcap's ``SeekingReader``
``log_time_order=True`` sequence (ties in file order) for topic subsets, for zstd, lz4 and
uncompressed chunks, for chunks out of file order, for overlapping chunks; a corrupt chunk is
stepped over and named in the summary, ends the iteration after the same messages as mcap
(``on_damage="stop"``), or is a one-line LogError (``"raise"``)."""

from __future__ import annotations

import io
import random
from collections.abc import Iterable
from itertools import pairwise
from pathlib import Path

import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import SeekingReader
from mcap.records import Chunk, ChunkIndex, Message
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter

from youbot_logs.errors import LogError
from youbot_logs.log import LogReader, LogWriter
from youbot_logs.log.reader import RawMessage
from youbot_logs.log.sample import sample_messages, write_sample

DURATION = 8.0
SUBSETS: list[list[str] | None] = [
    None,
    ["/pose", "/scan", "/map/state", "/events"],
    ["/scan"],
    ["/map", "/events", "/ground_truth/map"],
    ["/tf_static"],
    ["/no/such/topic"],
    [],
]

Row = tuple[str, int, int, int, str, str, bytes]


def _mcap_rows(path: Path, topics: list[str] | None) -> list[Row]:
    """The named reference: mcap's SeekingReader in log-time order, CRCs validated."""
    with open(path, "rb") as f:
        return [
            (
                ch.topic,
                m.log_time,
                m.sequence,
                m.publish_time,
                schema.name if schema is not None else "",
                ch.message_encoding,
                bytes(m.data),
            )
            for schema, ch, m in SeekingReader(f, validate_crcs=True).iter_messages(
                topics=topics, log_time_order=True
            )
        ]


def _rows(raws: Iterable[RawMessage]) -> list[Row]:
    return [
        (
            r.topic,
            r.log_time_ns,
            r.sequence,
            r.publish_time_ns,
            r.schema_name,
            r.message_encoding,
            bytes(r.data),
        )
        for r in raws
    ]


def _chunk_indexes(path: Path) -> list[ChunkIndex]:
    with open(path, "rb") as f:
        summary = SeekingReader(f).get_summary()
    assert summary is not None
    return sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)


def _write(path: Path, compression: str, chunk_size: int, chunk_max_s: float = 1.0) -> None:
    with LogWriter(
        path, chunk_size=chunk_size, chunk_max_s=chunk_max_s, compression=compression
    ) as w:
        for topic, t, rec in sample_messages(DURATION, width=40):
            w.write(topic, t, rec)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("fast")
    out = {"sample": d / "sample.mcap"}
    write_sample(out["sample"], DURATION, chunk_max_s=0.5)
    for name, compression, size in [
        ("zstd-small", "zstd", 6000),  # chunks split inside a step: ties across chunk boundaries
        ("lz4", "lz4", 20000),
        ("none", "", 20000),
    ]:
        out[name] = d / f"{name}.mcap"
        _write(out[name], compression, size)
    return out


@pytest.mark.parametrize("name", ["sample", "zstd-small", "lz4", "none"])
def test_fast_path_is_exactly_mcaps_order(name: str, logs: dict[str, Path]) -> None:
    path = logs[name]
    r = LogReader(path)
    assert r.indexed and not r.damaged
    for topics in SUBSETS:
        want = _mcap_rows(path, topics)
        assert _rows(r.iter_raw(topics)) == want, topics
    assert len(_mcap_rows(path, None)) == r.summary.message_count


def test_files_exercise_ties_and_compressions(logs: dict[str, Path]) -> None:
    chunks = _chunk_indexes(logs["zstd-small"])
    assert len(chunks) > 20
    tied = [a for a, b in pairwise(chunks) if a.message_end_time == b.message_start_time]
    assert tied, "no chunk boundary inside a time step: ties across chunks are not exercised"
    assert {c.compression for c in _chunk_indexes(logs["lz4"])} == {"lz4"}
    assert {c.compression for c in _chunk_indexes(logs["none"])} == {""}
    assert {c.compression for c in _chunk_indexes(logs["sample"])} == {"zstd"}


def test_decoded_messages_through_the_fast_path(logs: dict[str, Path]) -> None:
    r = LogReader(logs["sample"])
    got = [(topic, t) for topic, t, _ in r.iter_messages(["/scan", "/map/state"])]
    want = [
        (topic, t) for topic, t, _ in sample_messages(DURATION) if topic in {"/scan", "/map/state"}
    ]
    assert got == want


def _hand_written(
    path: Path,
    *,
    overlap: bool,
    compression: CompressionType,
    index_types: IndexType = IndexType.ALL,
) -> None:
    """Chunks of 40 messages on 4 channels (one without schema); with ``overlap`` the log times
    are shuffled on a coarse grid (chunks overlap, many ties within and across chunks), without
    it the second half of the time range is written first (chunks out of file order)."""
    rng = random.Random(7)
    with open(path, "wb") as f:
        w = McapWriter(f, chunk_size=1 << 40, compression=compression, index_types=index_types)
        w.start(profile="", library="test")
        sid = w.register_schema("test/Thing", "jsonschema", b"{}")
        chans = [
            w.register_channel("/a", "json", sid),
            w.register_channel("/b", "json", sid),
            w.register_channel("/c", "json", 0),
            w.register_channel("/d", "json", sid),
        ]
        n = 800
        if overlap:
            times = [rng.randrange(0, 60) * 1000 for _ in range(n)]
        else:
            times = [*range(n // 2, n), *range(n // 2)]
            times = [t * 1000 for t in times]
        for i, t in enumerate(times):
            cid = chans[rng.randrange(len(chans)) if i % 5 else 0]
            w.add_message(cid, t, f'{{"i": {i}}}'.encode(), publish_time=t + i, sequence=i)
            if i % 40 == 39:
                w.flush()  # type: ignore[no-untyped-call]
        w.finish()  # type: ignore[no-untyped-call]


@pytest.mark.parametrize(
    "compression", [CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE]
)
def test_overlapping_chunks_merge_in_mcaps_order(
    compression: CompressionType, tmp_path: Path
) -> None:
    path = tmp_path / "overlap.mcap"
    _hand_written(path, overlap=True, compression=compression)
    r = LogReader(path)
    assert r.indexed
    chunks = _chunk_indexes(path)
    assert len(chunks) == 20
    # the file really has chunks whose time ranges overlap (read with mcap's own reader)
    by_start = sorted(chunks, key=lambda c: (c.message_start_time, c.chunk_start_offset))
    assert any(b.message_start_time < a.message_end_time for a, b in pairwise(by_start))
    for topics in [None, ["/a"], ["/b", "/c"], ["/d", "/a", "/c"]]:
        want = _mcap_rows(path, topics)
        assert len(want) > 0
        assert _rows(r.iter_raw(topics)) == want


@pytest.mark.parametrize("compression", [CompressionType.ZSTD, CompressionType.NONE])
def test_chunks_out_of_file_order_take_the_fast_path(
    compression: CompressionType, tmp_path: Path
) -> None:
    path = tmp_path / "reversed.mcap"
    _hand_written(path, overlap=False, compression=compression)
    chunks = _chunk_indexes(path)
    assert chunks[0].message_start_time > chunks[-1].message_end_time
    r = LogReader(path)
    assert r.indexed
    for topics in [None, ["/a"], ["/c", "/d"]]:
        assert _rows(r.iter_raw(topics)) == _mcap_rows(path, topics)


def test_chunks_without_message_indexes(tmp_path: Path) -> None:
    """Without message indexes, which channels a chunk holds is unknown: every chunk is read."""
    path = tmp_path / "noindex.mcap"
    _hand_written(
        path,
        overlap=False,
        compression=CompressionType.ZSTD,
        index_types=IndexType.CHUNK | IndexType.ATTACHMENT | IndexType.METADATA,
    )
    assert all(not c.message_index_offsets for c in _chunk_indexes(path))
    r = LogReader(path)
    assert r.indexed
    for topics in [None, ["/b"], ["/a", "/d"]]:
        assert _rows(r.iter_raw(topics)) == _mcap_rows(path, topics)


def _corrupt(src: Path, dst: Path, chunk: int) -> None:
    """Flip one byte in the middle of chunk ``chunk``'s compressed data."""
    data = bytearray(src.read_bytes())
    ci = _chunk_indexes(src)[chunk]
    # Chunk record: opcode, length, start, end, size, crc, compression (u32 + str),
    # data (u64 + bytes)
    p = ci.chunk_start_offset + 9 + 8 + 8 + 8 + 4
    name_len = int.from_bytes(data[p : p + 4], "little")
    p += 4 + name_len
    data_len = int.from_bytes(data[p : p + 8], "little")
    p += 8
    data[p + data_len // 2] ^= 0x5A
    dst.write_bytes(bytes(data))


@pytest.mark.parametrize("name", ["sample", "lz4", "none"])
def test_corrupt_chunk_is_skipped_stopped_at_or_raised(
    name: str, logs: dict[str, Path], tmp_path: Path
) -> None:
    path = tmp_path / "corrupt.mcap"
    _corrupt(logs[name], path, 3)
    r = LogReader(path)
    assert r.indexed  # the summary is intact: the damage shows only when the chunk is read
    assert not r.damaged
    with pytest.raises(LogError) as info:
        list(r.iter_raw(["/pose", "/scan"], on_damage="raise"))
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg and "damaged chunk" in msg
    # mcap stops at the same place as on_damage="stop": every message before the damaged chunk.
    before = [
        (b.topic, b.log_time_ns, b.sequence)
        for b in r.iter_raw(["/pose", "/scan"], on_damage="stop")
    ]
    with open(path, "rb") as f:
        it = SeekingReader(f, validate_crcs=True).iter_messages(
            topics=["/pose", "/scan"], log_time_order=True
        )
        ref = []
        with pytest.raises(Exception):  # noqa: B017 - whatever mcap raises (CRC, zstd, lz4)
            for _, ch, m in it:
                ref.append((ch.topic, m.log_time, m.sequence))
    assert before == ref
    assert len(ref) > 0
    # skipping: every other chunk, and the summary names the damaged one and what it held
    ci = _chunk_indexes(logs[name])[3]
    everything = _rows(LogReader(logs[name]).iter_raw())
    kept = _rows(r.iter_raw())
    with open(logs[name], "rb") as f:
        f.seek(ci.chunk_start_offset + 9)
        body = ReadDataStream(io.BytesIO(f.read(ci.chunk_length - 9)))
        held = [
            (rec.log_time, rec.sequence)
            for rec in breakup_chunk(Chunk.read(body))
            if isinstance(rec, Message)
        ]
    assert len(kept) == len(everything) - len(held) > 0
    rest = iter(everything)
    assert all(any(row == other for other in rest) for row in kept)  # in order, a subsequence
    assert r.damaged
    (loss,) = r.summary.losses
    assert loss.offset == ci.chunk_start_offset and loss.messages == len(everything) - len(kept)
    assert (loss.start_ns, loss.end_ns) == (ci.message_start_time, ci.message_end_time)
    # info's full check finds it without reading any message
    fresh = LogReader(path)
    assert not fresh.damaged and fresh.verify().damaged
    assert fresh.summary.message_count == len(kept)


def test_chunk_with_a_corrupt_opcode_is_read_as_the_chunk_it_is(
    logs: dict[str, Path], tmp_path: Path
) -> None:
    """A chunk index that points at something else than a chunk record: the index is not
    trusted, and the survey reads the record (CRC checked) as the chunk it is."""
    data = bytearray(logs["none"].read_bytes())
    ci = _chunk_indexes(logs["none"])[2]
    data[ci.chunk_start_offset] = 0x7F  # not the Chunk opcode
    path = tmp_path / "badop.mcap"
    path.write_bytes(bytes(data))
    r = LogReader(path)
    assert not r.indexed and r.damaged
    damage = r.summary.damage or ""
    assert "no chunk record of" in damage and "opcode (0x7f) is corrupt" in damage
    assert not r.summary.lost
    assert _rows(r.iter_raw()) == _rows(LogReader(logs["none"]).iter_raw())


def test_chunk_crc_is_zlibs_crc32() -> None:
    """The chunk check's CRC-32 (ISA-L's where installed) is zlib's, for any data, view, and
    start value (the summary's CRC chains two calls)."""
    import zlib

    from youbot_logs.log import _mcap

    rng = random.Random(7)
    sizes = [0, 1, 7, 8, 15, 16, 63, 64, 65, 4095, 4096, 160_001, 1_000_003]
    for n in sizes:
        data = rng.randbytes(n)
        start = rng.getrandbits(32)
        assert _mcap.crc32(data) == zlib.crc32(data)
        assert _mcap.crc32(data, start) == zlib.crc32(data, start)
        view = memoryview(data)[n // 3 :]
        assert _mcap.crc32(view) == zlib.crc32(view)
