"""pandas tables from a log: poses, commands, events, plans, scans, maps; Parquet / CSV export.

Time column ``t`` is the log time in seconds (sim time). Every function takes a
:class:`~youbot_logs.log.reader.LogReader` or a path, streams only the topics it needs, and
returns an empty frame with the same columns when the topics are absent.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from youbot_logs.errors import InputError, LogError
from youbot_logs.frames import polyline_length
from youbot_logs.log.messages import (
    LaserScan,
    Log,
    MapState,
    MarkerArray,
    OccupancyGrid,
    PoseStamped,
    TwistStamped,
    prm_node_count,
)
from youbot_logs.log.messages import Path as PathRecord
from youbot_logs.log.reader import LogReader
from youbot_logs.outputs import check_output_folder, staged, write_fault

Source = LogReader | str | os.PathLike[str]

POSE_COLUMNS = ("t", "x", "y", "yaw")
COMMAND_COLUMNS = ("t", "forward", "lateral", "yaw_rate")
EVENT_COLUMNS = ("t", "kind", "level", "details")
PLAN_COLUMNS = (
    "t",
    "start_x",
    "start_y",
    "goal_x",
    "goal_y",
    "ok",
    "length",
    "node_count",
    "attempts",
    "reason",
)
SCAN_COLUMNS = ("t", "n", "n_hits", "min_range", "mean_range")
MAP_COLUMNS = ("t", "width", "height", "n_free", "n_occupied", "n_unknown", "source")
PLAN_EVENTS = ("plan_ok", "plan_failed")


def _reader(src: Source) -> LogReader:
    return src if isinstance(src, LogReader) else LogReader(src)


def _sec(ns: int) -> float:
    """Seconds, correctly rounded (``300_000_000`` is ``0.3``, not ``0.30000000000000004``)."""
    return ns / 1e9


def poses(src: Source, topic: str = "/pose") -> pd.DataFrame:
    """``t, x, y, yaw`` of every ``/pose`` (the GPS reading the stack used)."""
    rows: list[tuple[float, float, float, float]] = []
    for _, t, rec in _reader(src).iter_messages([topic]):
        if isinstance(rec, PoseStamped):
            x, y, yaw = rec.pose.xy_yaw()
            rows.append((_sec(t), x, y, yaw))
    return pd.DataFrame(rows, columns=list(POSE_COLUMNS)).astype("float64")


def commands(src: Source, topic: str = "/cmd_vel") -> pd.DataFrame:
    """``t, forward, lateral, yaw_rate`` of every ``/cmd_vel``."""
    rows: list[tuple[float, float, float, float]] = []
    for _, t, rec in _reader(src).iter_messages([topic]):
        if isinstance(rec, TwistStamped):
            tw = rec.twist
            rows.append((_sec(t), tw.linear.x, tw.linear.y, tw.angular.z))
    return pd.DataFrame(rows, columns=list(COMMAND_COLUMNS)).astype("float64")


def _scalar(v: object) -> bool:
    return v is None or isinstance(v, bool | int | float | str)


def _tidy(values: list[Any]) -> list[Any]:
    """A column pyarrow can store: one kind of scalar (plus None), else JSON text."""
    kinds = {
        "num" if isinstance(v, int | float) and not isinstance(v, bool) else type(v).__name__
        for v in values
        if v is not None
    }
    if len(kinds) <= 1:
        return values
    return [None if v is None else json.dumps(v) for v in values]


def events(src: Source, topic: str = "/events") -> pd.DataFrame:
    """``t, kind, level, details`` (the JSON text) plus one column per scalar top-level detail
    key (``target``-like lists stay in ``details`` only; a key that clashes with a base column
    gets a trailing ``_``)."""
    base: list[tuple[float, str, int, str]] = []
    flat: list[dict[str, Any]] = []
    for _, t, rec in _reader(src).iter_messages([topic]):
        if not isinstance(rec, Log):
            continue
        base.append((_sec(t), rec.name, rec.level, rec.msg))
        flat.append(
            {
                (f"{k}_" if k in EVENT_COLUMNS else k): v
                for k, v in rec.details().items()
                if _scalar(v)
            }
        )
    df = pd.DataFrame(base, columns=list(EVENT_COLUMNS))
    df["t"] = df["t"].astype("float64")
    df["level"] = df["level"].astype("int64")
    keys = sorted({k for row in flat for k in row})
    for k in keys:
        df[k] = _tidy([row.get(k) for row in flat])
    return df


def _path_length(xy: np.ndarray[Any, Any]) -> float:
    if len(xy) < 2:
        return 0.0 if len(xy) == 1 else math.nan
    return polyline_length(xy)


def _num(v: object) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        return math.nan
    return float(v)


def _pair(v: object) -> tuple[float, float] | None:
    if isinstance(v, list | tuple) and len(v) >= 2:
        a, b = _num(v[0]), _num(v[1])
        if not (math.isnan(a) or math.isnan(b)):
            return (a, b)
    return None


def plans(src: Source) -> pd.DataFrame:
    """One row per ``/plan`` message: ``t, start_x, start_y, goal_x, goal_y, ok, length,
    node_count, attempts, reason``.

    The k-th plan at an instant is matched with the k-th ``plan_ok`` / ``plan_failed`` event and
    the k-th ``/prm`` record of that instant. Without an event, ``ok`` is "the path is not
    empty", start / goal are the path's ends (or the latest ``/pose`` / ``/goal`` for a failed
    plan) and ``length`` the polyline length.
    """
    reader = _reader(src)
    topics = ["/plan", "/events", "/prm", "/pose", "/goal"]
    plan_rows: list[tuple[int, PathRecord, tuple[float, float] | None, tuple[float, float] | None]]
    plan_rows = []
    evs: dict[int, list[dict[str, Any]]] = defaultdict(list)
    prms: dict[int, list[int | None]] = defaultdict(list)
    last_pose: tuple[float, float] | None = None
    last_goal: tuple[float, float] | None = None
    for topic, t, rec in reader.iter_messages(topics):
        if topic == "/pose" and isinstance(rec, PoseStamped):
            last_pose = (rec.pose.position.x, rec.pose.position.y)
        elif topic == "/goal" and isinstance(rec, PoseStamped):
            last_goal = (rec.pose.position.x, rec.pose.position.y)
        elif topic == "/plan" and isinstance(rec, PathRecord):
            plan_rows.append((t, rec, last_pose, last_goal))
        elif topic == "/events" and isinstance(rec, Log) and rec.name in PLAN_EVENTS:
            d = rec.details()
            d["__ok"] = rec.name == "plan_ok"
            evs[t].append(d)
        elif topic == "/prm" and isinstance(rec, MarkerArray):
            prms[t].append(prm_node_count(rec))
    rows: list[dict[str, Any]] = []
    seen: dict[int, int] = defaultdict(int)
    for t, path, pose_before, goal_before in plan_rows:
        k = seen[t]
        seen[t] += 1
        ev = evs[t][k] if k < len(evs[t]) else None
        xy = path.xy()
        ok = bool(ev["__ok"]) if ev is not None else len(xy) > 0
        start = _pair(ev.get("start")) if ev is not None else None
        goal = _pair(ev.get("goal")) if ev is not None else None
        if start is None:
            start = (float(xy[0, 0]), float(xy[0, 1])) if len(xy) else pose_before
        if goal is None:
            goal = (float(xy[-1, 0]), float(xy[-1, 1])) if len(xy) else goal_before
        length = _num(ev.get("length")) if ev is not None else math.nan
        if math.isnan(length) and ok:
            length = _path_length(xy)
        nodes: float = math.nan
        if k < len(prms[t]) and prms[t][k] is not None:
            nodes = float(prms[t][k])  # type: ignore[arg-type]
        elif ev is not None:
            nodes = _num(ev.get("nodes"))
        reason = ev.get("reason") if ev is not None else None
        rows.append(
            {
                "t": _sec(t),
                "start_x": start[0] if start else math.nan,
                "start_y": start[1] if start else math.nan,
                "goal_x": goal[0] if goal else math.nan,
                "goal_y": goal[1] if goal else math.nan,
                "ok": ok,
                "length": length,
                "node_count": nodes,
                "attempts": _num(ev.get("attempts")) if ev is not None else math.nan,
                "reason": reason if isinstance(reason, str) else None,
            }
        )
    df = pd.DataFrame(rows, columns=list(PLAN_COLUMNS))
    for c in ("t", "start_x", "start_y", "goal_x", "goal_y", "length"):
        df[c] = df[c].astype("float64")
    df["ok"] = df["ok"].astype("bool")
    for c in ("node_count", "attempts"):
        df[c] = pd.array([None if math.isnan(v) else int(v) for v in df[c]], dtype="Int64")
    df["reason"] = df["reason"].astype("object")
    return df


def scans(src: Source, topic: str = "/scan") -> pd.DataFrame:
    """``t, n, n_hits, min_range, mean_range``: a hit is a finite range within
    ``[range_min, range_max]``; min / mean over the hits (NaN without hits)."""
    rows: list[tuple[float, int, int, float, float]] = []
    for _, t, rec in _reader(src).iter_messages([topic]):
        if not isinstance(rec, LaserScan):
            continue
        r = rec.ranges
        hits = r[np.isfinite(r) & (r >= rec.range_min) & (r <= rec.range_max)]
        if len(hits):
            rows.append((_sec(t), len(r), len(hits), float(hits.min()), float(hits.mean())))
        else:
            rows.append((_sec(t), len(r), 0, math.nan, math.nan))
    df = pd.DataFrame(rows, columns=list(SCAN_COLUMNS))
    types = {"t": "float64", "n": "int64", "n_hits": "int64"}
    return df.astype({**types, "min_range": "float64", "mean_range": "float64"})


def maps(src: Source) -> pd.DataFrame:
    """``t, width, height, n_free, n_occupied, n_unknown, source`` per map instant.

    From ``/map/state`` when the log has it (exact: level < 0 free, > 0 occupied, 0 unknown),
    else from ``/map`` (0..49 free, 51..100 occupied, -1 and 50 unknown).
    """
    reader = _reader(src)
    info = reader.summary.topics.get("/map/state")
    use_state = info is not None and info.count > 0
    topic = "/map/state" if use_state else "/map"
    rows: list[tuple[float, int, int, int, int, int, str]] = []
    for _, t, rec in reader.iter_messages([topic]):
        if isinstance(rec, MapState):
            lv = rec.logodds
            free, occ = int((lv < 0).sum()), int((lv > 0).sum())
            rows.append((_sec(t), rec.width, rec.height, free, occ, lv.size - free - occ, topic))
        elif isinstance(rec, OccupancyGrid):
            d = rec.data
            free = int(((d >= 0) & (d < 50)).sum())
            occ = int((d > 50).sum())
            w, h = rec.info.width, rec.info.height
            rows.append((_sec(t), w, h, free, occ, d.size - free - occ, topic))
    df = pd.DataFrame(rows, columns=list(MAP_COLUMNS))
    ints = ("width", "height", "n_free", "n_occupied", "n_unknown")
    return df.astype({"t": "float64", **dict.fromkeys(ints, "int64"), "source": "object"})


TABLES: dict[str, Callable[[Source], pd.DataFrame]] = {
    "poses": poses,
    "commands": commands,
    "events": events,
    "plans": plans,
    "scans": scans,
    "maps": maps,
}
"""Every table :func:`export` writes, by name."""


def export(
    path: Source,
    out_dir: str | os.PathLike[str],
    fmt: str = "parquet",
    tables: Iterable[str] | None = None,
    *,
    force: bool = False,
) -> list[Path]:
    """Write the tables of a log to ``out_dir/<table>.<fmt>``; returns the written files
    (the rules of :func:`write_tables`)."""
    check_format(fmt)
    names = list(TABLES) if tables is None else list(tables)
    unknown = [n for n in names if n not in TABLES]
    if unknown:
        raise InputError(f"unknown table(s) {', '.join(unknown)}; known: {', '.join(TABLES)}")
    out = Path(out_dir)
    check_output_folder(out, [out / f"{name}.{fmt}" for name in names], force=force)
    reader = _reader(path)
    return write_tables({n: functools.partial(TABLES[n], reader) for n in names}, out, fmt, force)


def check_format(fmt: str) -> None:
    """An :class:`InputError` unless ``fmt`` is a table format (``parquet``, ``csv``)."""
    if fmt not in ("parquet", "csv"):
        raise InputError(f"export format {fmt!r} is not one of parquet, csv")


def write_tables(
    makers: Mapping[str, Callable[[], pd.DataFrame]],
    out_dir: str | os.PathLike[str],
    fmt: str = "parquet",
    force: bool = False,
) -> list[Path]:
    """The one table writer of every export: ``out_dir/<name>.<fmt>`` for each ``name`` of
    ``makers``, each table made (by calling its maker) when its turn comes; returns the files.

    The output rules of :mod:`youbot_logs.outputs`: ``out_dir`` is created if missing (its parent
    must exist), an existing table file is replaced only with ``force``, every table is written
    beside its name and renamed into place once all are written, and on any failure nothing new
    is left behind (not even ``out_dir``)."""
    check_format(fmt)
    out = Path(out_dir)
    targets = [out / f"{name}.{fmt}" for name in makers]
    check_output_folder(out, targets, force=force)
    created = not out.exists()
    try:
        out.mkdir(exist_ok=True)
    except OSError as exc:
        raise LogError(f"{out}: cannot create output folder ({exc.strerror or exc})") from None
    try:
        with staged(targets) as tmps:
            for make, tmp, target in zip(makers.values(), tmps, targets, strict=True):
                df = make()
                try:
                    if fmt == "parquet":
                        df.to_parquet(tmp, index=False)
                    else:
                        df.to_csv(tmp, index=False)
                except OSError as exc:
                    raise write_fault(target, exc) from None
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                out.rmdir()
        raise
    return targets


__all__ = [
    "COMMAND_COLUMNS",
    "EVENT_COLUMNS",
    "MAP_COLUMNS",
    "PLAN_COLUMNS",
    "POSE_COLUMNS",
    "SCAN_COLUMNS",
    "TABLES",
    "check_format",
    "commands",
    "events",
    "export",
    "maps",
    "plans",
    "poses",
    "scans",
    "write_tables",
]
