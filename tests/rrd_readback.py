"""Reading an ``.rrd`` back for the tests (``rerun.chunk.RrdReader``): rows and instants per
entity, the blueprints, the latest value of a blueprint's components. Real files written by
the project, never a viewer."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
from numpy.typing import NDArray

from youbot_logs.replay.display.entities import TIMELINE


@dataclass(frozen=True)
class RrdSummary:
    """What an ``.rrd`` holds, per entity path (written without the leading ``/``).

    ``rows``: temporal rows; ``times``: distinct instants on the timeline asked for;
    ``static``: entities with static data; ``blueprints``: number of blueprint stores;
    ``application_ids``: of the recording stores.
    """

    rows: dict[str, int] = field(default_factory=dict)
    times: dict[str, int] = field(default_factory=dict)
    static: frozenset[str] = frozenset()
    blueprints: int = 0
    application_ids: tuple[str, ...] = ()


def rrd_summary(path: str | os.PathLike[str], timeline: str = TIMELINE) -> RrdSummary:
    """Read an ``.rrd`` back with ``rerun.chunk.RrdReader`` (the first recording store).

    The internal ``__properties`` entity is left out.
    """
    reader = rr.chunk.RrdReader(Path(path))
    rows: dict[str, int] = {}
    instants: dict[str, set[int]] = {}
    static: set[str] = set()
    for chunk in reader.stream():
        entity = chunk.entity_path.lstrip("/")
        if entity.startswith("__"):
            continue
        if chunk.is_static:
            static.add(entity)
            continue
        rows[entity] = rows.get(entity, 0) + chunk.num_rows
        seen = instants.setdefault(entity, set())
        if timeline in chunk.timeline_names:
            column = chunk.to_record_batch().column(timeline)
            seen.update(int(v) for v in column.cast("int64").to_pylist() if v is not None)
    return RrdSummary(
        rows=rows,
        times={k: len(v) for k, v in instants.items()},
        static=frozenset(static),
        blueprints=len(reader.blueprints()),
        application_ids=tuple(s.application_id for s in reader.recordings()),
    )


Row = tuple[int | None, dict[str, Any]]
"""One row: its time on the timeline (None for static data) and its non-null components."""


def rrd_rows(path: str | os.PathLike[str], timeline: str = TIMELINE) -> dict[str, list[Row]]:
    """Every row of the first recording store, per entity path (no leading ``/``), in the order
    a viewer resolves them (time, then row id; static rows first): ``(time, {component:
    value})`` with the non-null components only, so the result does not depend on how the rows
    were cut into chunks (one ``log`` call per row or ``send_columns`` of many)."""
    keyed: dict[str, list[tuple[int, bytes, dict[str, Any]]]] = {}
    for chunk in rr.chunk.RrdReader(Path(path)).stream():
        entity = chunk.entity_path.lstrip("/")
        if entity.startswith("__"):
            continue
        batch = chunk.to_record_batch()
        skip = {"rerun.controls.RowId", *chunk.timeline_names}
        names = [n for n in batch.schema.names if n not in skip]
        columns = {n: batch.column(n).to_pylist() for n in names}
        row_ids = batch.column("rerun.controls.RowId").to_pylist()
        if chunk.is_static or timeline not in chunk.timeline_names:
            times: list[Any] = [None] * chunk.num_rows
        else:
            times = batch.column(timeline).cast("int64").to_pylist()
        out = keyed.setdefault(entity, [])
        for k in range(chunk.num_rows):
            row = {n: columns[n][k] for n in names if columns[n][k] is not None}
            t = -(2**63) if times[k] is None else int(times[k])
            out.append((t, bytes(row_ids[k]), row))
    return {
        e: [(None if t == -(2**63) else t, row) for t, _, row in sorted(rows, key=lambda r: r[:2])]
        for e, rows in keyed.items()
    }


def rrd_images(
    path: str | os.PathLike[str], entity: str, timeline: str = TIMELINE
) -> list[tuple[int, NDArray[np.uint8]]]:
    """The ``SegmentationImage`` rows of ``entity``, sorted by time (then row id): ``(time ns,
    pixels (height, width))``, read through arrow (no Python list of pixels)."""
    rows: list[tuple[int, bytes, NDArray[np.uint8]]] = []
    for chunk in rr.chunk.RrdReader(Path(path)).stream():
        if chunk.entity_path.lstrip("/") != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if "SegmentationImage:buffer" not in batch.schema.names:
            continue
        times = batch.column(timeline).cast("int64").to_pylist()
        row_ids = batch.column("rerun.controls.RowId").to_pylist()
        formats = batch.column("SegmentationImage:format").to_pylist()
        buffers = batch.column("SegmentationImage:buffer")
        for k in range(chunk.num_rows):
            if not buffers[k].is_valid:
                continue
            blob = buffers[k].values[0].values  # the row's one image: a uint8 array
            fmt = formats[k][0]
            pixels = np.asarray(blob.to_numpy(zero_copy_only=False), dtype=np.uint8)
            rows.append((int(times[k]), bytes(row_ids[k]), pixels.reshape(fmt["height"], -1)))
    return [(t, px) for t, _, px in sorted(rows, key=lambda r: r[:2])]


def rrd_entity_counts(path: str | os.PathLike[str], timeline: str = TIMELINE) -> dict[str, int]:
    """Entity path (no leading ``/``) → number of distinct instants on ``timeline``.

    Entities holding only static data map to 0.
    """
    s = rrd_summary(path, timeline)
    counts = dict.fromkeys(s.static, 0)
    counts.update(s.times)
    return counts


def rrd_has_blueprint(path: str | os.PathLike[str]) -> bool:
    """Whether the ``.rrd`` carries a blueprint store (with at least one chunk)."""
    reader = rr.chunk.RrdReader(Path(path))
    return any(next(iter(reader.stream(store=b)), None) is not None for b in reader.blueprints())


def rrd_blueprint(path: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """The last blueprint store of an ``.rrd`` (the one a viewer ends up with), as blueprint
    entity path (no leading ``/``) → component name (e.g. ``VisualBounds2D:range``) → its
    latest value (static data wins, as in the viewer), in Python form (``to_pylist``)."""
    reader = rr.chunk.RrdReader(Path(path))
    stores = reader.blueprints()
    if not stores:
        return {}
    # Chunk ids are time-ordered (TUIDs): the last store sent has the greatest ones.
    last = max(stores, key=lambda b: max((c.id for c in reader.stream(store=b)), default=""))
    latest: dict[str, dict[str, tuple[int, Any]]] = {}
    for chunk in reader.stream(store=last):
        entity = chunk.entity_path.lstrip("/")
        batch = chunk.to_record_batch()
        times: list[Any] = []
        if not chunk.is_static:
            index = [n for n in batch.schema.names if n in chunk.timeline_names]
            times = batch.column(index[0]).cast("int64").to_pylist() if index else []
        for name in batch.schema.names:
            if name in chunk.timeline_names or name.startswith("rerun."):
                continue
            values = batch.column(name).to_pylist()
            for k, value in enumerate(values):
                if value is None:
                    continue
                key = 2**62 if chunk.is_static else int(times[k] if k < len(times) else 0)
                old = latest.setdefault(entity, {}).get(name)
                if old is None or key >= old[0]:
                    latest[entity][name] = (key, value)
    return {e: {c: v for c, (_, v) in comps.items()} for e, comps in latest.items()}
