"""Open a bag this tool did not write: one ``.mcap`` file, or a rosbag2 folder of splits.

A rosbag2 folder holds ``metadata.yaml`` (key ``rosbag2_bagfile_information``: storage,
``relative_file_paths`` in recording order, topics) and one or more ``.mcap`` splits. Each split is
read with :class:`~youbot_logs.log.reader.LogReader` (bounded parsing, damaged files too), and the
splits' messages are merged in log-time order (ties: the earlier split first).

Message types come from the file's own schemas: the types the project's numpy codec knows
(LaserScan, TFMessage, PoseStamped, OccupancyGrid, Path, MarkerArray, ...) are decoded by it into
the project's records; any other ``ros2msg`` type (``nav_msgs/msg/Odometry``, ...) by a decoder
built from the schema text (:mod:`youbot_logs.bag.msgdef`) into a ``dict``. The wire format of
these types is the same in Humble and Jazzy.
"""

from __future__ import annotations

import heapq
import os
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from youbot_logs.bag import msgdef
from youbot_logs.errors import BagError, CdrError, LogError
from youbot_logs.log import cdr
from youbot_logs.log.damage import Verdict
from youbot_logs.log.reader import LogReader, LogSummary, RawMessage

METADATA = "metadata.yaml"
_KNOWN = frozenset(cdr.SUPPORTED_TYPES) - {
    "youbot_logs/msg/MapState",
    "youbot_logs/msg/SessionCheckpoint",
    # the recorder's localization types: a foreign bag's go through its own schema (a dict),
    # as the bag readers and views take them
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/PoseWithCovariance",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "geometry_msgs/msg/TwistWithCovariance",
}


@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag, over all its splits."""

    name: str
    type_name: str
    """``pkg/msg/Type``, as the file's schema names it."""
    count: int
    first_ns: int | None
    last_ns: int | None
    schema_encoding: str = "ros2msg"

    @property
    def rate_hz(self) -> float | None:
        """Mean rate ``(count - 1) / (last - first)``; None with fewer than 2 messages."""
        if self.count < 2 or self.first_ns is None or self.last_ns is None:
            return None
        span_ns = self.last_ns - self.first_ns
        # in integers, then one correctly rounded division: 9 messages in 9 ns is 1e9 Hz exactly
        return (self.count - 1) * 1_000_000_000 / span_ns if span_ns > 0 else None

    @property
    def decodable(self) -> bool:
        """Whether :meth:`Bag.messages` can decode this topic (cdr with a ``ros2msg`` schema)."""
        return self.type_name in _KNOWN or self.schema_encoding == "ros2msg"


@dataclass(frozen=True)
class BagMessage:
    """One decoded message: a project record for known types, else a ``dict``."""

    topic: str
    log_time_ns: int
    type_name: str
    value: Any


@dataclass(frozen=True)
class Bag:
    """A bag: its splits in order and its topics. Opened by :func:`open_bag`."""

    path: Path
    """What the user named: the ``.mcap`` file or the rosbag2 folder."""
    files: tuple[Path, ...]
    topics: Mapping[str, BagTopic]
    start_ns: int | None
    end_ns: int | None
    distro: str | None = None
    """``ros_distro`` of ``metadata.yaml`` when it says (None for a bare file)."""
    readers: tuple[LogReader, ...] = field(default=(), compare=False, repr=False)
    """One reader per split (in :attr:`files` order): every read goes through them, so what
    they find damaged on the way is what :attr:`damage` says."""

    def _readers(self) -> tuple[LogReader, ...]:
        if len(self.readers) != len(self.files):  # a Bag built by hand: readers of its files
            object.__setattr__(self, "readers", tuple(LogReader(f) for f in self.files))
        return self.readers

    def verify(self) -> Bag:
        """Check every chunk of every split (CRC, records, the summary, the record framing: as
        ``info`` does for an own log, see :meth:`LogReader.verify`); returns the bag."""
        for r in self._readers():
            r.verify()
        return self

    @property
    def summaries(self) -> tuple[LogSummary, ...]:
        """Each split's summary, as far as read so far (damage found while reading included)."""
        return tuple(r.summary for r in self._readers())

    @property
    def verdict(self) -> Verdict:
        """The one damage verdict over every split, as far as read so far."""
        return Verdict.of(self.summaries)

    @property
    def damaged(self) -> bool:
        """A split is cut or corrupt somewhere (what was read so far says so)."""
        return self.verdict.damaged

    @property
    def damage(self) -> str | None:
        """What is wrong, as the own-log reader says it (a split named when there are
        several); None for an intact bag."""
        return self.verdict.damage

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9  # correctly rounded: 9 ns is 9e-09

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def of_type(self, *type_names: str) -> list[str]:
        """Topics (sorted) whose type is one of ``type_names`` (``pkg/msg/Type``), with messages."""
        want = {_full(t) for t in type_names}
        return sorted(
            t.name for t in self.topics.values() if _full(t.type_name) in want and t.count > 0
        )

    def require(self, topic: str, *type_names: str) -> BagTopic:
        """The topic ``topic``; a one-line :class:`BagError` when it is missing, has no
        messages or has another type."""
        info = self.topics.get(topic)
        if info is None or info.count == 0:
            have = ", ".join(f"{t.name} ({t.type_name})" for t in self.topics.values() if t.count)
            raise BagError(f"{self.path}: no messages on {topic}; it has: {have or 'no messages'}")
        if type_names and _full(info.type_name) not in {_full(t) for t in type_names}:
            raise BagError(
                f"{self.path}: {topic} is {info.type_name}, not {' or '.join(type_names)}"
            )
        return info

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Messages of ``topics`` (all when None) in log-time order over the splits, decoded.

        Streams chunk by chunk; a damaged chunk is stepped over (as ``LogReader`` does) and
        :attr:`damage` says so from then on.
        """
        wanted = None if topics is None else sorted(set(topics))
        cache: dict[tuple[int, str], Callable[[bytes], Any]] = {}
        streams = [
            _decoded(i, f, r, wanted, cache)
            for i, (f, r) in enumerate(zip(self.files, self._readers(), strict=True))
        ]
        for _t, _i, _seq, msg in heapq.merge(*streams):
            yield msg


def _full(type_name: str) -> str:
    parts = type_name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else type_name


def _decoded(
    index: int,
    path: Path,
    reader: LogReader,
    topics: list[str] | None,
    cache: dict[tuple[int, str], Callable[[bytes], Any]],
) -> Iterator[tuple[int, int, int, BagMessage]]:
    definitions = reader.channel_definitions()
    for seq, raw in enumerate(reader.iter_raw(topics)):
        fn = cache.get((index, raw.topic))
        if fn is None:
            fn = _decoder(path, raw, definitions)
            cache[(index, raw.topic)] = fn
        try:
            value = fn(raw.data)
        except CdrError as exc:
            raise BagError(
                f"{path}: {raw.topic} message at {raw.log_time_ns / 1e9:.3f} s: {exc}"
            ) from None
        yield (
            raw.log_time_ns,
            index,
            seq,
            BagMessage(raw.topic, raw.log_time_ns, raw.schema_name, value),
        )


def _decoder(path: Path, raw: RawMessage, definitions: Mapping[str, Any]) -> Callable[[bytes], Any]:
    if raw.message_encoding != "cdr":
        raise BagError(f"{path}: {raw.topic} is {raw.message_encoding!r}-encoded, not cdr")
    name = _full(raw.schema_name)
    if name in _KNOWN:

        def known(data: bytes, name: str = name) -> Any:
            return cdr.decode(name, data)

        return known
    _channel, schema = definitions.get(raw.topic, (None, None))
    if schema is None or schema.encoding != "ros2msg":
        enc = "no schema" if schema is None else f"a {schema.encoding!r} schema"
        raise BagError(f"{path}: {raw.topic} ({raw.schema_name}) has {enc}, not ros2msg")
    return msgdef.Decoder(name, bytes(schema.data).decode("utf-8", errors="replace"))


def open_bag(path: str | os.PathLike[str], *, verify: bool = False) -> Bag:
    """Open an ``.mcap`` file or a rosbag2 folder (``metadata.yaml`` + ``.mcap`` splits).

    ``verify``: check every chunk of every split first (:meth:`Bag.verify`), so the topics and
    counts are what the files really hold, as ``info`` does for an own log.

    One-line :class:`BagError` / :class:`LogError` naming the path when it does not exist, is
    not MCAP, is a folder without ``metadata.yaml``, lists a split that is missing, or stores
    its messages in another format (sqlite3, whole-file compression).
    """
    p = Path(path)
    if p.name == METADATA and p.is_file():
        p = p.parent
    distro: str | None = None
    if p.is_dir():
        files, distro = _splits(p)
    elif p.exists():
        files = (p,)
    else:
        raise LogError(f"{p}: no such file or folder")
    readers = [LogReader(f) for f in files]
    if verify:
        for r in readers:
            r.verify()
    return bag_of_readers(p, tuple(readers), distro)


def bag_of_readers(path: Path, readers: tuple[LogReader, ...], distro: str | None = None) -> Bag:
    """The bag of splits already open (``readers``, in recording order); ``path``: what the
    user named."""
    merged: dict[str, BagTopic] = {}
    start: int | None = None
    end: int | None = None
    for reader in readers:
        s = reader.summary
        defs = reader.channel_definitions()
        for name, info in s.topics.items():
            schema = defs.get(name, (None, None))[1]
            enc = schema.encoding if schema is not None else ""
            old = merged.get(name)
            if old is None:
                merged[name] = BagTopic(
                    name, info.type_name, info.count, info.first_ns, info.last_ns, enc
                )
            else:
                if _full(old.type_name) != _full(info.type_name):
                    raise BagError(
                        f"{path}: {name} is {old.type_name} in one split, {info.type_name} in "
                        f"{reader.path.name}"
                    )
                merged[name] = BagTopic(
                    name,
                    old.type_name,
                    old.count + info.count,
                    _opt(min, old.first_ns, info.first_ns),
                    _opt(max, old.last_ns, info.last_ns),
                    old.schema_encoding,
                )
        start = _opt(min, start, s.start_ns)
        end = _opt(max, end, s.end_ns)
    topics = MappingProxyType(dict(sorted(merged.items())))
    files = tuple(r.path for r in readers)
    return Bag(path, files, topics, start, end, distro, readers)


def _opt(fn: Callable[[int, int], int], a: int | None, b: int | None) -> int | None:
    if a is None:
        return b
    if b is None:
        return a
    return fn(a, b)


def _splits(folder: Path) -> tuple[tuple[Path, ...], str | None]:
    meta_path = folder / METADATA
    if not meta_path.is_file():
        mcaps = sorted(x.name for x in folder.glob("*.mcap"))
        hint = f" (it holds {', '.join(mcaps)}: name one of them)" if mcaps else ""
        raise BagError(f"{folder}: a folder without {METADATA}, not a rosbag2 bag{hint}")
    import yaml

    try:
        meta = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise BagError(f"{meta_path}: cannot read ({str(exc).splitlines()[0]})") from None
    info = meta.get("rosbag2_bagfile_information") if isinstance(meta, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{meta_path}: no rosbag2_bagfile_information mapping")
    storage = str(info.get("storage_identifier", "")).lower()
    if storage != "mcap":
        raise BagError(
            f"{meta_path}: storage {storage or 'unknown'!r} is not mcap (convert the bag with "
            "`ros2 bag convert` or `rosbags-convert` first)"
        )
    if str(info.get("compression_mode", "") or "").upper() == "FILE":
        raise BagError(f"{meta_path}: whole-file compression is not supported (decompress first)")
    rel = info.get("relative_file_paths")
    if not isinstance(rel, list) or not rel or not all(isinstance(x, str) for x in rel):
        raise BagError(f"{meta_path}: relative_file_paths lists no file")
    files = tuple(folder / x for x in rel)
    for f in files:
        if not f.is_file():
            raise BagError(f"{meta_path}: lists {f.name}, which is not in {folder}")
    distro = info.get("ros_distro")
    return files, distro if isinstance(distro, str) else None


__all__ = ["METADATA", "Bag", "BagMessage", "BagTopic", "bag_of_readers", "open_bag"]
