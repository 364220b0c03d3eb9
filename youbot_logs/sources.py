"""One way into every log: this tool's own recordings, foreign ``.mcap`` files and rosbag2
folders, behind one :class:`LogSource` (as rosbags' ``AnyReader`` is one reader for every bag
format).

:func:`open_source` opens any of them and says what it is (:attr:`LogSource.kind`: ``own``,
``mcap`` or ``rosbag2``). Every source yields the same typed, frozen records, whatever wrote the
file:

* :meth:`LogSource.scans` — every LaserScan of the scan topic (:class:`Scan`);
* :meth:`LogSource.poses` — the robot's planar pose in the fixed frame (:class:`Pose2D`): an own
  log's ``/pose``; a foreign bag's base frame through its TF tree at each scan, as the re-mapping
  places it (:mod:`youbot_logs.bag.remap`);
* :meth:`LogSource.maps` — every OccupancyGrid (:class:`MapFrame`);
* :meth:`LogSource.events` — the ``rcl_interfaces/Log`` records (:class:`Event`): an own log's
  ``/events``, a bag's ``/rosout``;
* :meth:`LogSource.messages` — any topic, decoded.

and one damage verdict (:attr:`LogSource.verdict`, a :class:`Verdict`): what the reader of
:mod:`youbot_logs.log.reader` found, over every split, including what reading found on the way.
Commands ask the source what it is and what it holds, not the path.

Pure library: no argparse, no terminal output, no rerun.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from youbot_logs.bag.info import BagInfo
    from youbot_logs.bag.source import Bag, BagMessage
    from youbot_logs.log.info import LogInfo

from youbot_logs.errors import BagError, LogError
from youbot_logs.log import messages as msg
from youbot_logs.log.damage import Verdict
from youbot_logs.log.reader import LogReader

SourceKind = Literal["own", "mcap", "rosbag2"]
SESSION_TOPICS = ("/pose", "/scan")
"""Every youbot-logs recording has messages on these; a file without them is foreign."""
EXPORT_TOPICS = ("/pose", "/scan", "/cmd_vel", "/events")
"""What an own log's export needs (a file without them exports as a foreign bag)."""
LASER_SCAN = "sensor_msgs/msg/LaserScan"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
LOG = "rcl_interfaces/msg/Log"
METADATA = "metadata.yaml"
"""A rosbag2 folder's description (:data:`youbot_logs.bag.source.METADATA`)."""


@dataclass(frozen=True)
class Topic:
    """One topic of a source, over all its files."""

    name: str
    type_name: str
    count: int
    first_ns: int | None
    last_ns: int | None


@dataclass(frozen=True, eq=False)
class Scan:
    """One LaserScan as the mapper reads it (ranges as stored, float32)."""

    topic: str
    log_time_ns: int
    stamp_ns: int
    frame: str
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: NDArray[np.float32] = field(repr=False)


@dataclass(frozen=True)
class Pose2D:
    """The robot's base in the fixed frame at one instant."""

    log_time_ns: int
    frame: str
    """The fixed frame."""
    x: float
    y: float
    yaw: float


@dataclass(frozen=True, eq=False)
class MapFrame:
    """One OccupancyGrid message."""

    topic: str
    log_time_ns: int
    grid: msg.OccupancyGrid = field(repr=False)


@dataclass(frozen=True)
class Event:
    """One ``rcl_interfaces/Log`` record: an own log's event (``kind`` = its name) or a ROS
    log line."""

    topic: str
    log_time_ns: int
    kind: str
    level: int
    text: str


@dataclass(frozen=True, eq=False)
class LogSource:
    """A log of any origin (module docstring). Opened by :func:`open_source`.

    Its files are read by one :class:`~youbot_logs.log.reader.LogReader` each; a foreign source
    reads them as a :class:`~youbot_logs.bag.source.Bag` (decoding from the files' own
    schemas), and an own log becomes one only when a bag reading is asked for
    (:attr:`bag`), so an own log's command never loads the bag package (its re-mapping and
    kernels)."""

    path: Path
    """What the user named: the file, or the rosbag2 folder."""
    kind: SourceKind
    readers: tuple[LogReader, ...] = field(repr=False)
    """One per file, in recording order."""
    _bag: list[Bag] = field(default_factory=list, repr=False)

    @property
    def own(self) -> bool:
        """Written by this tool (the session topics are there)."""
        return self.kind == "own"

    @property
    def bag(self) -> Bag:
        """The files as a bag, read through :attr:`readers` (made once, when first asked)."""
        if not self._bag:
            from youbot_logs.bag.source import bag_of_readers

            self._bag.append(bag_of_readers(self.path, self.readers))
        return self._bag[0]

    @property
    def files(self) -> tuple[Path, ...]:
        return tuple(r.path for r in self.readers)

    @property
    def reader(self) -> LogReader:
        """The reader of the first (for an own log: the only) file."""
        return self.readers[0]

    @property
    def topics(self) -> Mapping[str, Topic]:
        """Topics over every file, sorted by name (counts as read so far)."""
        out: dict[str, Topic] = {}
        for r in self.readers:
            for name, t in r.summary.topics.items():
                old = out.get(name)
                if old is None:
                    out[name] = Topic(name, t.type_name, t.count, t.first_ns, t.last_ns)
                else:
                    out[name] = Topic(
                        name,
                        old.type_name,
                        old.count + t.count,
                        _opt(min, old.first_ns, t.first_ns),
                        _opt(max, old.last_ns, t.last_ns),
                    )
        return MappingProxyType(dict(sorted(out.items())))

    def has(self, topics: Iterable[str]) -> bool:
        """Whether every one of ``topics`` has messages."""
        have = self.topics
        return all(t in have and have[t].count for t in topics)

    def of_type(self, type_name: str) -> list[str]:
        """Topics with messages of ``type_name`` (``pkg/msg/Type``), sorted."""
        return sorted(t.name for t in self.topics.values() if t.type_name == type_name and t.count)

    def verify(self) -> LogSource:
        """Check every chunk of every file (CRC, records, summary, record framing)."""
        for r in self.readers:
            r.verify()
        return self

    @property
    def verdict(self) -> Verdict:
        """The damage verdict, as far as read so far (reading damaged chunks updates it)."""
        return Verdict.of([r.summary for r in self.readers])

    @property
    def damaged(self) -> bool:
        return self.verdict.damaged

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Messages of ``topics`` (all when None), decoded, in log-time order over the files;
        damaged chunks are stepped over and the :attr:`verdict` says so."""
        return self.bag.messages(topics)

    def scan_topic(self, requested: str | None = None) -> str:
        """``requested`` (checked), ``/scan`` of an own log, or the only LaserScan topic."""
        from youbot_logs.bag.remap import scan_topic_of

        if requested is None and self.own:
            return "/scan"
        return scan_topic_of(self.bag, requested)

    def scans(self, topic: str | None = None) -> Iterator[Scan]:
        """Every LaserScan of the scan topic (:meth:`scan_topic`), in log-time order."""
        name = self.scan_topic(topic)
        for m in self.messages([name]):
            v = m.value
            if not isinstance(v, msg.LaserScan):
                raise BagError(f"{self.path}: {name} message at {_s(m)} is not a LaserScan")
            yield Scan(
                name,
                m.log_time_ns,
                v.header.stamp.sec * 1_000_000_000 + v.header.stamp.nanosec,
                v.header.frame_id,
                float(v.angle_min),
                float(v.angle_increment),
                float(v.range_min),
                float(v.range_max),
                v.ranges,
            )

    def poses(self, **placement: Any) -> Iterator[Pose2D]:
        """The robot's base in the fixed frame: an own log's ``/pose``; for a foreign bag, the
        base frame at each scan through the TF tree (or a pose topic), placed as the re-mapping
        places it (``placement``: :class:`youbot_logs.bag.remap.RemapOptions` fields)."""
        if self.own and not placement:
            for m in self.messages(["/pose"]):
                v = m.value
                if isinstance(v, msg.PoseStamped):
                    x, y, yaw = v.pose.xy_yaw()
                    yield Pose2D(m.log_time_ns, v.header.frame_id, x, y, yaw)
            return
        from youbot_logs.bag.remap import (
            PlacedScan,
            RemapOptions,
            load_transforms,
            place,
            placed_scans,
        )

        opts = RemapOptions(**placement)
        tf = load_transforms(self.bag, pose_topic=opts.pose_topic, base_frame=opts.base_frame)
        pl = place(self.bag, tf, opts)
        for item in placed_scans(self.bag, tf, pl):
            if isinstance(item, PlacedScan):
                x, y, yaw = item.base
                yield Pose2D(item.log_time_ns, pl.fixed_frame, x, y, yaw)

    def maps(self, topics: Iterable[str] | None = None) -> Iterator[MapFrame]:
        """Every OccupancyGrid of ``topics`` (default: every OccupancyGrid topic)."""
        names = self.of_type(OCCUPANCY_GRID) if topics is None else list(topics)
        for m in self.messages(names):
            if isinstance(m.value, msg.OccupancyGrid):
                yield MapFrame(m.topic, m.log_time_ns, m.value)

    def events(self) -> Iterator[Event]:
        """Every ``rcl_interfaces/Log`` record (an own log's ``/events``, a bag's ``/rosout``)."""
        for m in self.messages(self.of_type(LOG)):
            v = m.value
            if isinstance(v, msg.Log):
                yield Event(m.topic, m.log_time_ns, v.name, int(v.level), v.msg)


def _s(m: BagMessage) -> str:
    return f"{m.log_time_ns / 1e9:.3f} s"


def _opt(fn: Any, a: int | None, b: int | None) -> int | None:
    if a is None:
        return b
    if b is None:
        return a
    return int(fn(a, b))


def open_source(
    path: str | os.PathLike[str] | LogReader,
    *,
    own_topics: Sequence[str] = SESSION_TOPICS,
    foreign: bool = False,
    verify: bool = False,
) -> LogSource:
    """Open a log of any origin.

    A folder or a ``metadata.yaml`` is a rosbag2 bag; an MCAP file is an own log when it has
    messages on every one of ``own_topics`` (and ``foreign`` is not set), else a foreign
    ``.mcap``. ``path`` may be a :class:`LogReader` already open on the file (it is read on, not
    reopened). ``verify``: then check every chunk (:meth:`LogSource.verify`), so the figures are
    what the files hold. One-line :class:`~youbot_logs.errors.LogError` /
    :class:`~youbot_logs.errors.BagError` when the path cannot be read (see
    :func:`youbot_logs.bag.source.open_bag`).
    """
    if isinstance(path, LogReader):
        reader: LogReader | None = path
        p = path.path
    else:
        p = Path(path)
        reader = None
    if reader is None and (p.is_dir() or p.name == METADATA):
        from youbot_logs.bag.source import open_bag

        bag = open_bag(p, verify=verify)
        return LogSource(bag.path, "rosbag2", bag.readers, [bag])
    if reader is None:
        if not p.exists():
            raise LogError(f"{p}: no such file or folder")
        reader = LogReader(p)  # empty / not MCAP: one line naming the file
    topics = reader.summary.topics
    own = not foreign and all(t in topics and topics[t].count for t in own_topics)
    if verify:
        reader.verify()
    return LogSource(p, "own" if own else "mcap", (reader,))


# -- what every command asks of a source ------------------------------------------------------


def require_messages(src: LogSource) -> None:
    """A one-line :class:`LogError` unless ``src`` holds what a command reads: an own log's
    session topics, any message of a bag."""
    if src.own:
        src.reader.require_topics(SESSION_TOPICS)
    elif src.bag.message_count == 0:
        raise LogError(f"{src.path}: holds no messages")


def info_of(src: LogSource) -> LogInfo | BagInfo:
    """What ``info`` shows, typed and frozen, for a source of any kind; ``to_json()`` is
    ``info --json`` (the same damage keys for every kind: those of the one :class:`Verdict`,
    ``damaged, damage, readable, losses, lost_records, file_bytes, verified``; ``kind``,
    ``path``, ``message_count``, ``topics``, ...). An own log is a
    :class:`~youbot_logs.log.info.LogInfo` (with its session), a bag a
    :class:`~youbot_logs.bag.info.BagInfo` (its files, scan topics and TF tree, and the files'
    schemas, channels, attachments and metadata). An own log without its session topics'
    messages is a :class:`LogError`."""
    if src.own:
        from youbot_logs.log.info import info

        require_messages(src)
        own = info(src.reader, quick=True)  # verified by the caller, or trusted (--quick)
        return replace(own, verdict=src.verdict)
    # a bag without messages is described too (its schemas, channels, records)
    from youbot_logs.bag.info import describe
    from youbot_logs.log.info import files_contents

    described = describe(src.bag)
    what = files_contents(src.readers, quick=True)  # verified by the caller, or --quick
    kind: Literal["mcap", "rosbag2"] = "rosbag2" if src.kind == "rosbag2" else "mcap"
    return replace(described, contents=what, verdict=src.verdict, kind=kind)


@dataclass(frozen=True)
class Export:
    """What :func:`export_tables` wrote and left out."""

    written: tuple[Path, ...]
    skipped: tuple[tuple[str, str], ...]
    """``(topic, why)`` of the topics no table was made for (a foreign bag's)."""


def export_targets(src: LogSource, out_dir: Path, fmt: str) -> list[Path]:
    """The files :func:`export_tables` writes (to check the output folder first)."""
    if src.own:
        from youbot_logs.log.tables import TABLES

        return [out_dir / f"{n}.{fmt}" for n in TABLES]
    from youbot_logs.bag.tables import plan, table_name

    keep, skipped = plan(src.bag)
    if not keep:
        have = ", ".join(f"{t} ({why})" for t, why in skipped) or "no topics"
        raise LogError(f"{src.path}: no topic of a type export has a table for; it has: {have}")
    return [out_dir / f"{table_name(t)}.{fmt}" for t in keep]


def export_tables(
    src: LogSource, out_dir: str | os.PathLike[str], fmt: str = "parquet", *, force: bool = False
) -> Export:
    """The tables of a source, through the one table writer
    (:func:`youbot_logs.log.tables.write_tables`): an own log's session tables (poses,
    commands, events, plans, scans, maps), else a table per topic of a known type."""
    out = Path(out_dir)
    export_targets(src, out, fmt)  # nothing to export: one line, before anything is written
    if src.own:
        from youbot_logs.log.tables import export

        src.reader.require_topics(EXPORT_TOPICS)
        return Export(tuple(export(src.reader, out, fmt, force=force)), ())
    from youbot_logs.bag.tables import export_bag

    written, skipped = export_bag(src.bag, out, fmt, force=force)
    return Export(tuple(written), tuple(skipped))


__all__ = [
    "EXPORT_TOPICS",
    "SESSION_TOPICS",
    "Event",
    "Export",
    "LogSource",
    "MapFrame",
    "Pose2D",
    "Scan",
    "SourceKind",
    "Topic",
    "Verdict",
    "export_tables",
    "export_targets",
    "info_of",
    "open_source",
    "require_messages",
]
