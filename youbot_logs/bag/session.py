"""A replay of a foreign bag: A vs B re-mapping on the same scans, at instants of the bag.

A foreign bag has no logged map state and no plans, so what a replay compares is:

* **A vs B, always**: a baseline configuration (A, e.g. the defaults) against the changed one
  (B), both re-mapped in one pass over the same scans at the same poses — cells whose class
  changed, occupied IoU, max |Δp|, as for own logs;
* **against the bag's map topic** (``map_topic``, e.g. slam_toolbox's ``/map``): at each of its
  messages, A's and B's agreement with it (:mod:`youbot_logs.bag.compare`);
* **against a map_server ground truth** (``truth``): accuracy, false-free rate, coverage of A and
  B.

Instants are the map topic's messages when there is one, else every ``every_s`` seconds of bag
time, and always the end. Times are relative to the bag's first message. Plans: a bag has none
to re-run; the plan comparison is skipped.

An :class:`Observer` sees every placed scan and every instant (``replay/`` draws them in
Rerun); the library itself prints and draws nothing.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from youbot_logs import metrics
from youbot_logs.bag import compare
from youbot_logs.bag.mapfile import MapFile
from youbot_logs.bag.relocalize import ScanCorrector, check_kind
from youbot_logs.bag.remap import (
    EXTENTS,
    OCCUPANCY_GRID,
    PlacedScan,
    Placement,
    RayCounts,
    RemapOptions,
    load_transforms,
    map_spec,
    place,
    placed_scans,
    trajectory_extent,
)
from youbot_logs.bag.source import Bag, BagMessage
from youbot_logs.bag.tf import TfBuffer, frame_name
from youbot_logs.config import Config
from youbot_logs.errors import BagError, TransformError
from youbot_logs.log.messages import OccupancyGrid as RosGrid
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.mapping.batch import BatchScanError, ScanDone
from youbot_logs.mapping.levels import probability_table
from youbot_logs.mapping.pair import MapPair, pairable
from youbot_logs.stack import FeedItem, MapFeed, PairFeed

INSTANT_COLUMNS = (
    "t",
    "scans",
    "cells_changed",
    "occupied_iou",
    "max_abs_dp",
    "map_agreement_a",
    "map_agreement_b",
    "map_iou_a",
    "map_iou_b",
    "accuracy_a",
    "accuracy_b",
    "false_free_a",
    "false_free_b",
    "coverage_a",
    "coverage_b",
)


@dataclass(frozen=True)
class Instant:
    """The comparisons at one instant (None: not measured, e.g. no map topic / no truth)."""

    t: float
    """Seconds since the bag's first message."""
    log_time_ns: int
    scans: int
    cells_changed: int
    occupied_iou: float
    max_abs_dp: float | None
    """None when A and B have different grids (compared by resampling B on A's cells)."""
    map_agreement_a: float | None = None
    map_agreement_b: float | None = None
    map_iou_a: float | None = None
    map_iou_b: float | None = None
    accuracy_a: float | None = None
    accuracy_b: float | None = None
    false_free_a: float | None = None
    false_free_b: float | None = None
    coverage_a: float | None = None
    coverage_b: float | None = None

    def row(self) -> dict[str, float | int | None]:
        return {c: getattr(self, c) for c in INSTANT_COLUMNS}


class Observer(Protocol):
    """What a drawing sink receives while a foreign replay runs."""

    def scan(self, t: float, scan: PlacedScan) -> None: ...

    def instant(
        self,
        instant: Instant,
        a: OccupancyGrid,
        b: OccupancyGrid,
        other: MapFile | None,
    ) -> None: ...


@dataclass(frozen=True)
class ForeignReplay:
    """The outcome of :func:`replay_bag`."""

    bag: Bag
    placement: Placement
    base: Config
    cfg: Config
    changes: tuple[tuple[str, object, object], ...]
    """``(key, A value, B value)`` of every key that differs."""
    instants: tuple[Instant, ...]
    a: OccupancyGrid
    b: OccupancyGrid
    scans: int
    rays: RayCounts
    trajectory: NDArray[np.float64] = field(repr=False)
    """``(N, 4)``: time since the bag's start, base ``x, y, yaw`` in the fixed frame."""
    map_topic: str | None = None
    truth: MapFile | None = None
    trajectory_b: NDArray[np.float64] | None = field(default=None, repr=False)
    """B's ``(N, 4)`` trajectory when A and B place the scans differently (a side with
    ``localization.kind=scan_match``; :attr:`trajectory` is then A's), else None."""
    localization: tuple[dict[str, int | str], dict[str, int | str]] | None = None
    """A's and B's ``{"kind", "matches", "refused"}`` when a side matches scans, else None."""

    @property
    def final(self) -> Instant:
        return self.instants[-1]

    @property
    def differs(self) -> bool:
        """B's map differs from A's at some instant (what ``--fail-on-diff`` checks)."""
        return any(i.cells_changed or (i.max_abs_dp or 0.0) > 0.0 for i in self.instants)


def _b_on_a(a: OccupancyGrid, b: OccupancyGrid) -> tuple[NDArray[np.int8], float | None]:
    if a.spec == b.spec:
        return b.classes(), metrics.max_abs_dp(a.probabilities(), b.probabilities())
    other = MapFile(Path("B"), b.classes(), b.spec.resolution, (b.spec.corner[0], b.spec.corner[1]))
    return compare.pooled(other, a.spec), None


TILE = 64
"""Side (cells) of the tiles :class:`PairTiles` keeps its counts in."""


class PairTiles:
    """A vs B figures of two grids of one geometry, kept per tile of ``TILE`` x ``TILE`` cells
    and refreshed only over the box the scans touched since the last refresh: cells whose class
    differs, occupied intersection and union, max |Δp|. Equal to the whole-grid figures of
    :mod:`youbot_logs.metrics` (tested)."""

    def __init__(self, a: OccupancyGrid, b: OccupancyGrid) -> None:
        if a.spec != b.spec:
            raise BagError("PairTiles needs two grids of one geometry")
        self.a, self.b = a, b
        h, w = a.spec.shape
        self._shape = (h, w)
        n = (-(-h // TILE), -(-w // TILE))
        self.changed = np.zeros(n, dtype=np.int64)
        self.inter = np.zeros(n, dtype=np.int64)
        self.union = np.zeros(n, dtype=np.int64)
        self.maxdp = np.zeros(n, dtype=np.float64)
        # fresh grids agree everywhere (all zeros): nothing to count until a scan lands
        fresh = not (a.logodds.any() or b.logodds.any())
        self._box: tuple[int, int, int, int] | None = None if fresh else (0, h, 0, w)

    def touch(self, box: tuple[int, int, int, int]) -> None:
        """Cells in ``box`` = ``(y0, y1, x0, x1)`` may have changed."""
        y0, y1, x0, x1 = box
        if y1 <= y0 or x1 <= x0:
            return
        if self._box is None:
            self._box = box
        else:
            b = self._box
            self._box = (min(b[0], y0), max(b[1], y1), min(b[2], x0), max(b[3], x1))

    def refresh(self) -> tuple[int, float, float]:
        """``(cells_changed, occupied_iou, max_abs_dp)`` of the whole grids."""
        if self._box is not None:
            y0, y1, x0, x1 = self._box
            ty0, ty1 = y0 // TILE, -(-y1 // TILE)
            tx0, tx1 = x0 // TILE, -(-x1 // TILE)
            h, w = self._shape
            ys, ye = ty0 * TILE, min(ty1 * TILE, h)
            xs, xe = tx0 * TILE, min(tx1 * TILE, w)
            ny, nx = ty1 - ty0, tx1 - tx0
            la = np.zeros((ny * TILE, nx * TILE), dtype=np.int16)
            lb = np.zeros_like(la)
            la[: ye - ys, : xe - xs] = self.a.logodds[ys:ye, xs:xe]
            lb[: ye - ys, : xe - xs] = self.b.logodds[ys:ye, xs:xe]
            oa, ob = la > 0, lb > 0
            diff = (np.sign(la) != np.sign(lb)).reshape(ny, TILE, nx, TILE)
            table = probability_table()
            dp = np.abs(table[la.astype(np.int32) + 32768] - table[lb.astype(np.int32) + 32768])
            sel = (slice(ty0, ty1), slice(tx0, tx1))
            self.changed[sel] = diff.sum(axis=(1, 3))
            self.inter[sel] = (oa & ob).reshape(ny, TILE, nx, TILE).sum(axis=(1, 3))
            self.union[sel] = (oa | ob).reshape(ny, TILE, nx, TILE).sum(axis=(1, 3))
            self.maxdp[sel] = dp.reshape(ny, TILE, nx, TILE).max(axis=(1, 3))
            self._box = None
        union = int(self.union.sum())
        iou = int(self.inter.sum()) / union if union else 1.0
        return int(self.changed.sum()), iou, float(self.maxdp.max())


def measure(
    t: float,
    log_time_ns: int,
    scans: int,
    a: OccupancyGrid,
    b: OccupancyGrid,
    other: MapFile | None,
    truth: MapFile | None,
    start_xy: tuple[float, float],
    tiles: PairTiles | None = None,
) -> Instant:
    """The comparisons of one instant (A vs B from ``tiles`` when given)."""
    dp: float | None
    if tiles is not None:
        changed, iou, dp = tiles.refresh()
    else:
        ca = a.classes()
        cb, dp = _b_on_a(a, b)
        changed, iou = metrics.cells_changed(ca, cb), metrics.occupied_iou(ca, cb)
    fields: dict[str, float | None] = {}
    if other is not None:
        for name, g in (("a", a), ("b", b)):
            ag = compare.agreement(g.classes(), compare.resample(other, g.spec))
            fields[f"map_agreement_{name}"] = ag.agreement
            fields[f"map_iou_{name}"] = ag.occupied_iou
    if truth is not None:
        for name, g in (("a", a), ("b", b)):
            f = compare.truth_figures(g.classes(), g.spec, truth, start_xy)
            fields[f"accuracy_{name}"] = f.accuracy
            fields[f"false_free_{name}"] = f.false_free
            fields[f"coverage_{name}"] = f.coverage
    return Instant(t, log_time_ns, scans, changed, iou, dp, **fields)  # type: ignore[arg-type]


def _sized(
    bag: Bag, tf: TfBuffer, pl: Placement, a: Config, b: Config
) -> tuple[Config, Config, tuple[tuple[float, float], tuple[float, float]]]:
    """A and B with ``mapping.size_m`` sized to the trajectory, and the two map centres."""
    poses = array("d")
    rmax = 0.0
    for s in placed_scans(bag, tf, pl):
        if isinstance(s, PlacedScan):
            poses.extend(s.base)
            rmax = max(rmax, s.max_range)
    if not poses:
        raise BagError(f"{bag.path}: no scan on {pl.scan_topic} to re-map")
    base = np.frombuffer(poses, dtype=np.float64).reshape(-1, 3)
    out = []
    for c in (a, b):
        centre, size = trajectory_extent(base, rmax, c.mapping.cells_per_m)
        out.append((c.with_values({"mapping.size_m": size}, source="trajectory"), centre))
    return out[0][0], out[1][0], (out[0][1], out[1][1])


def _map_pose(
    bag: Bag, tf: TfBuffer, pl: Placement, item: BagMessage
) -> tuple[float, float, float] | None:
    """The pose of a map message's frame in the fixed frame (None: it is the fixed frame), from
    TF at the map's header stamp (its log time without one)."""
    grid = item.value
    assert isinstance(grid, RosGrid)
    frame = frame_name(grid.header.frame_id) or pl.fixed_frame
    if frame == pl.fixed_frame:
        return None
    stamp = grid.header.stamp.to_ns() or item.log_time_ns
    try:
        t = tf.lookup(pl.fixed_frame, frame, stamp, pl.timeout_ns)
    except TransformError as exc:
        raise TransformError(
            f"{bag.path}: {item.topic} is in frame {frame!r}, which TF does not place in the "
            f"fixed frame {pl.fixed_frame!r} at {_rel(bag, item.log_time_ns)} ({exc}); "
            f"give --fixed-frame {frame} or a bag whose TF links the two"
        ) from None
    return (t.translation[0], t.translation[1], t.yaw)


def _rel(bag: Bag, t_ns: int) -> str:
    return f"{(t_ns - (bag.start_ns or 0)) / 1e9:.3f} s"


def replay_bag(
    bag: Bag,
    base: Config,
    cfg: Config,
    opts: RemapOptions | None = None,
    *,
    map_topic: str | None = None,
    truth: MapFile | None = None,
    every_s: float = 1.0,
    observer: Observer | None = None,
) -> ForeignReplay:
    """Re-map ``bag`` with ``base`` (A) and ``cfg`` (B) in one pass; compare at the instants
    (module docstring)."""
    opts = opts or RemapOptions()
    if opts.extent not in EXTENTS:
        raise BagError(f"{bag.path}: map extent {opts.extent!r} is not one of {', '.join(EXTENTS)}")
    if not (math.isfinite(every_s) and every_s > 0):
        raise BagError(f"{bag.path}: the instant period must be > 0 s, got {every_s}")
    if map_topic is not None:
        bag.require(map_topic, OCCUPANCY_GRID)
    check_kind(base, "A")
    check_kind(cfg, "B")
    tf = load_transforms(bag, pose_topic=opts.pose_topic, base_frame=opts.base_frame)
    pl = place(bag, tf, opts)
    centres: tuple[tuple[float, float], tuple[float, float]] | None = None
    if opts.extent == "trajectory":  # one more pass: the poses first, then the maps
        base, cfg, centres = _sized(bag, tf, pl, base, cfg)
    t0 = bag.start_ns or 0
    a: OccupancyGrid | None = None
    b: OccupancyGrid | None = None
    tiles: PairTiles | None = None
    instants: list[Instant] = []
    traj = array("d")  # (t, x, y, yaw) per scan, 8 bytes a value
    traj_b = array("d")
    # scan_match: a side's poses corrected by its own localizer (relocalize.py); None: as TF
    correct = tuple(c.localization.kind == "scan_match" for c in (base, cfg))
    fixers: list[ScanCorrector | None] = [None, None]
    shared = False
    rays = RayCounts()
    scans = 0
    start_xy = (0.0, 0.0)
    next_t = every_s
    last_ns = t0
    extra = [map_topic] if map_topic else []
    # A's and B's maps are made in batches on threads of their own (the kernel releases the
    # GIL): both in one walk split in two row bands when they differ only in their levels, else
    # a thread each, while this thread decodes and places the scans; at an instant both are
    # brought up to date first
    feeds: list[MapFeed | PairFeed] = []
    maps: MapPair | None = None

    def sync(items: list[FeedItem]) -> None:
        for it in items:
            if isinstance(it, BatchScanError):
                raise it
            if tiles is not None and isinstance(it, ScanDone):
                tiles.touch(it.box)

    def drained() -> None:
        for f in feeds:
            sync(f.drain())

    try:
        for item in placed_scans(bag, tf, pl, extra):
            if isinstance(item, PlacedScan):
                t = (item.log_time_ns - t0) / 1e9
                if a is None or b is None:
                    start_xy = (item.base[0], item.base[1])
                    ca, cb = centres if centres is not None else (start_xy, start_xy)
                    a = OccupancyGrid(base.mapping, map_spec(base, ca))
                    b = OccupancyGrid(cfg.mapping, map_spec(cfg, cb))
                    tiles = PairTiles(a, b) if a.spec == b.spec else None
                    fixers = [
                        ScanCorrector(c, g.spec) if on else None
                        for c, g, on in zip((base, cfg), (a, b), correct, strict=True)
                    ]
                    # both sides matching alike (compare, or B changing only the mapping): one
                    # localizer, the same poses
                    shared = (
                        all(correct) and base.localization == cfg.localization and a.spec == b.spec
                    )
                    if shared:
                        fixers[1] = fixers[0]
                    if (shared or not any(correct)) and pairable(a, b):  # one walk for both
                        maps = MapPair(a, b)
                        feeds = [PairFeed(maps)]
                    else:
                        feeds = [MapFeed(a), MapFeed(b)]
                if map_topic is None and t >= next_t and scans:
                    drained()
                    instants.append(
                        measure(t, item.log_time_ns, scans, a, b, None, truth, start_xy, tiles)
                    )
                    if observer is not None:
                        observer.instant(instants[-1], a, b, None)
                    next_t = (math.floor(t / every_s) + 1) * every_s
                if shared:
                    assert fixers[0] is not None
                    item = fixers[0].place(item)
                    for f in feeds:
                        sync(f.add(item.laser, item.ranges, item.angles, item.max_range, None))
                    traj_b.extend((t, *item.base))
                elif any(correct):  # each side at its own poses (a feed each)
                    fa, fb = fixers
                    sa = fa.place(item) if fa is not None else item
                    sb = fb.place(item) if fb is not None else item
                    for f, sc in zip(feeds, (sa, sb), strict=True):
                        sync(f.add(sc.laser, sc.ranges, sc.angles, sc.max_range, None))
                    traj_b.extend((t, *sb.base))
                    item = sa
                else:
                    for f in feeds:
                        sync(f.add(item.laser, item.ranges, item.angles, item.max_range, None))
                scans += 1
                rays = rays + item.rays
                traj.extend((t, *item.base))
                last_ns = item.log_time_ns
                if observer is not None:
                    observer.scan(t, item)
            elif a is not None and b is not None and isinstance(item.value, RosGrid):
                other = compare.ros_classes(item.value, pose=_map_pose(bag, tf, pl, item))
                t = (item.log_time_ns - t0) / 1e9
                drained()
                instants.append(
                    measure(t, item.log_time_ns, scans, a, b, other, truth, start_xy, tiles)
                )
                if observer is not None:
                    observer.instant(instants[-1], a, b, other)
                last_ns = max(last_ns, item.log_time_ns)
        drained()
    finally:
        for f in feeds:
            f.close()
        if maps is not None:
            maps.release()

    if a is None or b is None:
        raise BagError(f"{bag.path}: no scan on {pl.scan_topic} to re-map")
    if not instants or instants[-1].scans != scans:
        t = (last_ns - t0) / 1e9
        instants.append(measure(t, last_ns, scans, a, b, None, truth, start_xy, tiles))
        if observer is not None:
            observer.instant(instants[-1], a, b, None)
    loc: tuple[dict[str, int | str], dict[str, int | str]] | None = None
    if any(correct):
        sides: list[dict[str, int | str]] = [
            {
                "kind": c.localization.kind,
                "matches": 0 if fx is None else fx.matches,
                "refused": 0 if fx is None else fx.refused,
            }
            for c, fx in zip((base, cfg), fixers, strict=True)
        ]
        loc = (sides[0], sides[1])
    return ForeignReplay(
        bag,
        pl,
        base,
        cfg,
        tuple(base.diff(cfg)),
        tuple(instants),
        a,
        b,
        scans,
        rays,
        np.frombuffer(traj, dtype=np.float64).reshape(-1, 4).copy(),
        map_topic,
        truth,
        np.frombuffer(traj_b, dtype=np.float64).reshape(-1, 4).copy() if any(correct) else None,
        loc,
    )


def summary(r: ForeignReplay) -> dict[str, object]:
    """The figures a terminal summary / ``--json`` shows (plain values)."""
    f = r.final
    out: dict[str, object] = {
        "bag": str(r.bag.path),
        "files": len(r.bag.files),
        "scan_topic": r.placement.scan_topic,
        "fixed_frame": r.placement.fixed_frame,
        "base_frame": r.placement.base_frame,
        "laser_frame": r.placement.laser_frame,
        "pose_source": r.placement.pose_topic or "tf",
        "scans": r.scans,
        "rays_used": r.rays.used,
        "rays_no_return": r.rays.no_return,
        "rays_skipped_nan": r.rays.nan,
        "rays_skipped_too_close": r.rays.too_close,
        "rays_skipped_below_min": r.rays.below_min,
        "duration_s": r.bag.duration_s,
        "changes": [f"{k}: {va} -> {vb}" for k, va, vb in r.changes],
        "instants": len(r.instants),
        "plans": "skipped (a foreign bag has no plans)",
        "map_topic": r.map_topic,
        "truth": str(r.truth.path) if r.truth is not None else None,
        "damaged": r.bag.damaged,
        "damage": r.bag.damage,
    }
    out.update({k: v for k, v in f.row().items() if k != "t"})
    if r.localization is not None:
        for name, side in zip(("a", "b"), r.localization, strict=True):
            out[f"localization_{name}"] = side["kind"]
            out[f"scan_matches_{name}"] = side["matches"]
            out[f"scan_refused_{name}"] = side["refused"]
    # the bag's map is compared at its own instants: the last one that had a map, not the end
    with_map = [i for i in r.instants if i.map_agreement_a is not None]
    if with_map:
        last = with_map[-1].row()
        out.update({k: last[k] for k in last if k.startswith("map_")})
        out["map_compared_at_s"] = with_map[-1].t
    return out


__all__ = [
    "INSTANT_COLUMNS",
    "ForeignReplay",
    "Instant",
    "Observer",
    "measure",
    "replay_bag",
    "summary",
]
