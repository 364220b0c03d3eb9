"""Compare whole sessions: one row of figures per log, and the curves behind them.

A replay answers "what would this map have been with another parameter?" on fixed scans; this
answers "which session explored better?" across logs: seed vs frontier strategy, two
configurations in closed loop, today's build vs last week's.

Each log is streamed once (``/pose``, ``/map/state``, ``/events``; never the scans), so memory
stays flat whatever the number of logs. Map quality is scored exactly as a replay scores the
logged map (:mod:`youbot_logs.metrics` against the ground truth of the log's own scene, coverage
of the free cells reachable from the log's first pose), so ``coverage_end`` equals
``replay --json``'s ``coverage_logged`` for the same log. Logs of different scenes compare too:
coverage is always of each log's own reachable area.

Figures that a log cannot give (no ``/map/state``, no scene attachment and no ``truth``, a
session shorter than 300 s for ``coverage_300s``) are NaN and named in ``unavailable``.

A ROS 2 bag this tool did not write (a rosbag2 folder, or an ``.mcap`` without ``/pose``: a
LaserScan and TF) is re-mapped once with known poses (:func:`youbot_logs.bag.session.replay_bag`,
the configuration given; the defaults otherwise) and scored against ``truth``, a map_server
``PLAN.yaml``, at every second of the bag: coverage, accuracy, false-free rate and distance driven,
as for a recording. What a bag cannot give (strategy, seed, end reason, plans, replans, safety
stops, collisions; the map figures without ``truth``) is named in ``unavailable``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from youbot_logs import cells, metrics, pmath
from youbot_logs.config import Config
from youbot_logs.errors import InputError, LogError
from youbot_logs.frames import GridSpec
from youbot_logs.log import messages as msg
from youbot_logs.log.logged import logged_scene
from youbot_logs.log.reader import LogReader
from youbot_logs.sim.groundtruth import ground_truth, reachable_free
from youbot_logs.sim.scenes import Scene, load_scene

F64 = NDArray[np.float64]

COVERAGE_AT_S: tuple[int, ...] = (60, 120, 300, 600)
"""Sim times (s) at which coverage is reported (the last map state at or before each)."""
COVERAGE_TO: tuple[float, ...] = (0.5, 0.9, 0.95, 0.99)
"""Coverage levels whose first sim time is reported."""
COMPARE_TOPICS = ("/pose", "/map/state", "/events", "/ground_truth/pose")
FINISHED_REASONS = ("explored", "no_target")
"""``session_end`` reasons of a session that stopped by itself: its final map stands for later
times too (``coverage_600s`` of a session explored at 78 s is its final coverage)."""
CURVE_COLUMNS = ("log", "t", "coverage", "accuracy", "false_free", "distance")

_COUNTED_EVENTS = {
    "plan_ok": "plans_ok",
    "plan_failed": "plans_failed",
    "replan": "replans",
    "safety_stop": "safety_stops",
    "collision": "collisions",
}


def _at_name(t: int) -> str:
    return f"coverage_{t}s"


def _to_name(level: float) -> str:
    return f"t_coverage_{round(level * 100)}"


FIGURE_COLUMNS: tuple[str, ...] = (
    "log",
    "scene",
    "strategy",
    "seed",
    "changes",
    "duration_s",
    "end_reason",
    "distance_m",
    *(_at_name(t) for t in COVERAGE_AT_S),
    "coverage_end",
    *(_to_name(c) for c in COVERAGE_TO),
    "accuracy_end",
    "false_free_end",
    "ape_rmse_m",
    "plans_ok",
    "plans_failed",
    "replans",
    "safety_stops",
    "collisions",
    *(f"{k}_after" for k in ("coverage_gain", "distance_m")),
    "branch_at_s",
    "coverage_at_branch",
    *(f"{c}_after" for c in _COUNTED_EVENTS.values() if c != "safety_stops"),
    "unavailable",
)
"""The columns of :func:`compare`, in order. When one of the logs is a branch (``youbot-logs
branch``), ``branch_at_s`` is its branch point T for every row and the ``*_after`` figures are
counted from T on (coverage gained, distance driven, plans, replans, collisions); NaN without
a branch among the logs."""
AFTER_COUNTS: tuple[str, ...] = tuple(c for c in _COUNTED_EVENTS.values() if c != "safety_stops")


@dataclass(frozen=True)
class SessionCurves:
    """Per logged map instant: sim time, coverage, accuracy, false-free rate, distance so far."""

    t: F64
    coverage: F64
    accuracy: F64
    false_free: F64
    distance: F64


@dataclass(frozen=True)
class SessionFigures:
    """One log's figures (see :data:`FIGURE_COLUMNS`); NaN where a figure is not available."""

    path: str
    scene: str | None
    strategy: str | None
    seed: int | None
    config: dict[str, str]
    duration_s: float
    end_reason: str | None
    distance_m: float
    coverage_at: dict[int, float]
    time_to: dict[float, float]
    coverage_end: float
    accuracy_end: float
    false_free_end: float
    counts: dict[str, int | None]
    """Event counts; None where the log has no events (a foreign bag)."""
    unavailable: tuple[str, ...]
    curves: SessionCurves = field(repr=False)
    branch_at: float | None = None
    """The branch point of a log that ``youbot-logs branch`` wrote (None otherwise)."""
    event_times: dict[str, F64] = field(default_factory=dict, repr=False)
    """Sim times of the counted events, per count column."""
    pose_t: F64 = field(default_factory=lambda: np.zeros(0), repr=False)
    pose_distance: F64 = field(default_factory=lambda: np.zeros(0), repr=False)
    """Distance driven up to each ``/pose`` (at ``pose_t``)."""
    damage: str | None = None
    """What is wrong with the file when it is damaged (the figures are from what could be
    read), as the other commands say it; None for an intact file."""
    ape_rmse_m: float = math.nan
    """APE translation RMSE of ``/pose`` against ``/ground_truth/pose`` (NaN: no truth)."""

    def after(self, t: float) -> dict[str, Any]:
        """The ``*_after`` figures from sim time ``t`` on (and the coverage at ``t``)."""
        out: dict[str, Any] = {"branch_at_s": t}
        k = int(np.searchsorted(self.curves.t, t + 1e-9, side="right")) - 1
        cov_t = float(self.curves.coverage[k]) if k >= 0 and self.curves.t.size else math.nan
        out["coverage_at_branch"] = cov_t
        out["coverage_gain_after"] = self.coverage_end - cov_t
        j = int(np.searchsorted(self.pose_t, t + 1e-9, side="right")) - 1
        d_t = float(self.pose_distance[j]) if j >= 0 else 0.0
        out["distance_m_after"] = self.distance_m - d_t
        for col in AFTER_COUNTS:
            times = self.event_times.get(col)
            out[f"{col}_after"] = (
                None
                if self.counts.get(col) is None or times is None
                else int(np.count_nonzero(times >= t - 1e-12))
            )
        return out

    def row(self, name: str, changes: str) -> dict[str, Any]:
        """The table row, named ``name``, with ``changes`` (config keys against the first log)."""
        out: dict[str, Any] = {
            "log": name,
            "scene": self.scene,
            "strategy": self.strategy,
            "seed": self.seed,
            "changes": changes,
            "duration_s": self.duration_s,
            "end_reason": self.end_reason,
            "distance_m": self.distance_m,
        }
        out.update({_at_name(t): self.coverage_at[t] for t in COVERAGE_AT_S})
        out["coverage_end"] = self.coverage_end
        out.update({_to_name(c): self.time_to[c] for c in COVERAGE_TO})
        out["accuracy_end"] = self.accuracy_end
        out["false_free_end"] = self.false_free_end
        out["ape_rmse_m"] = self.ape_rmse_m
        out.update({col: self.counts[col] for col in _COUNTED_EVENTS.values()})
        out.update(dict.fromkeys(("branch_at_s", "coverage_at_branch"), math.nan))
        out["coverage_gain_after"] = out["distance_m_after"] = math.nan
        out.update({f"{col}_after": None for col in AFTER_COUNTS})
        out["unavailable"] = ", ".join(self.unavailable)
        return out


def _truth_scene(reader: LogReader, path: Path, truth: str | None) -> Scene | None:
    if truth is not None:
        return load_scene(truth)
    data = logged_scene(reader)
    return None if data is None else Scene.from_json(data, source=f"{path}:scene.json")


def _classes(state: msg.MapState) -> NDArray[np.int8]:
    grid = state.grid
    out = np.full(grid.shape, cells.UNKNOWN, dtype=np.int8)
    out[grid < 0] = cells.FREE
    out[grid > 0] = cells.OCCUPIED
    return out


def session_figures(
    path: str | os.PathLike[str], truth: str | None = None, config: Config | None = None
) -> SessionFigures:
    """Stream one log and compute its figures and curves.

    ``truth``: a scene spec (``house``, ``PLAN.yaml``, ``random:N``, ...) to score the maps
    against instead of the log's own ``scene.json`` attachment; for a foreign bag, a map_server
    ``PLAN.yaml``. ``config``: the mapping of a foreign bag (own logs keep their logged maps).
    """
    p = Path(path)
    if is_foreign(p):
        return bag_figures(p, truth, config or Config())
    with LogReader(p) as reader:
        meta = reader.metadata()
        info = meta.get("youbot_logs", {})
        logged = dict(meta.get("config", {}))
        scene = _truth_scene(reader, p, truth)
        present = {t for t, i in reader.summary.topics.items() if i.count}
        unavailable: list[str] = []
        if "/map/state" not in present:
            unavailable.append("map figures (no /map/state)")
        elif scene is None:
            unavailable.append("map figures (no scene attachment; give --truth)")
        gt: dict[GridSpec, tuple[NDArray[np.bool_], NDArray[np.bool_]]] = {}
        start: tuple[float, float] | None = None
        last_xy: tuple[float, float] | None = None
        distance = 0.0
        rows: list[tuple[float, float, float, float, float]] = []
        counts = dict.fromkeys(_COUNTED_EVENTS.values(), 0)
        event_times: dict[str, list[float]] = {c: [] for c in _COUNTED_EVENTS.values()}
        pose_t: list[float] = []
        pose_d: list[float] = []
        end_reason: str | None = None
        end_t = 0.0
        branch = meta.get("branch", {})
        branch_at = float(branch["at"]) if "at" in branch else None
        truth_at: dict[int, tuple[float, float]] = {}
        est_at: dict[int, tuple[float, float]] = {}
        for topic, t_ns, rec in reader.iter_messages(COMPARE_TOPICS):
            t = t_ns / 1e9
            if topic == "/ground_truth/pose" and isinstance(rec, msg.PoseStamped):
                truth_at[t_ns] = (rec.pose.position.x, rec.pose.position.y)
                continue
            end_t = max(end_t, t)
            if topic == "/pose" and isinstance(rec, msg.PoseStamped):
                x, y = rec.pose.position.x, rec.pose.position.y
                est_at[t_ns] = (x, y)
                if start is None:
                    start = (x, y)
                if last_xy is not None:
                    distance += pmath.hypot(x - last_xy[0], y - last_xy[1])
                last_xy = (x, y)
                pose_t.append(t)
                pose_d.append(distance)
            elif topic == "/events" and isinstance(rec, msg.Log):
                column = _COUNTED_EVENTS.get(rec.name)
                if column is not None:
                    counts[column] += 1
                    event_times[column].append(t)
                elif rec.name == "session_end":
                    end_reason = str(rec.details().get("reason", "")) or None
            elif topic == "/map/state" and isinstance(rec, msg.MapState):
                if scene is None or start is None:
                    continue
                spec = GridSpec((rec.origin_x, rec.origin_y), rec.size_m, rec.cells_per_m)
                if spec not in gt:
                    occ = ground_truth(scene, spec)
                    cell = spec.gps_to_cell(np.array(start))
                    ix, iy = int(cell[0]), int(cell[1])
                    inside = 0 <= ix < spec.cells and 0 <= iy < spec.cells
                    reach = reachable_free(occ, (ix, iy)) if inside else np.zeros_like(occ)
                    gt[spec] = (occ, reach)
                occ, reach = gt[spec]
                cls = _classes(rec)
                rows.append(
                    (
                        t,
                        metrics.coverage(cls, reach),
                        metrics.accuracy(cls, occ),
                        metrics.false_free_rate(cls, occ),
                        distance,
                    )
                )
    arr = np.asarray(rows, dtype=np.float64).reshape(-1, 5)
    curves = SessionCurves(*(arr[:, k].copy() for k in range(5)))
    seed_text = info.get("seed")
    figures = _figures(
        str(p),
        info.get("scene"),
        info.get("strategy"),
        int(seed_text) if seed_text is not None and seed_text.isdigit() else None,
        logged,
        end_t,
        end_reason,
        distance,
        curves,
        dict(counts),
        unavailable,
        reader.problem if reader.damaged else None,
    )
    both = sorted(set(truth_at) & set(est_at))
    ape = math.nan
    if both:
        e = np.asarray([est_at[t] for t in both]) - np.asarray([truth_at[t] for t in both])
        err = pmath.hypot_array(e[:, 0], e[:, 1])
        ape = float(np.sqrt(np.mean(err * err)))
    return dataclasses.replace(
        figures,
        ape_rmse_m=ape,
        branch_at=branch_at,
        event_times={c: np.asarray(v, dtype=np.float64) for c, v in event_times.items()},
        pose_t=np.asarray(pose_t, dtype=np.float64),
        pose_distance=np.asarray(pose_d, dtype=np.float64),
    )


def _figures(
    path: str,
    scene: str | None,
    strategy: str | None,
    seed: int | None,
    config: dict[str, str],
    end_t: float,
    end_reason: str | None,
    distance: float,
    curves: SessionCurves,
    counts: dict[str, int | None],
    unavailable: list[str],
    damage: str | None = None,
) -> SessionFigures:
    """The figures that follow from a session's curves (coverage at and time to)."""
    cov = curves.coverage
    # A session that ended by itself (everything explored, or no target left) keeps its final
    # map: its coverage at a later time is the final one. One cut short (duration, Ctrl-C,
    # --until-coverage) says nothing about later times.
    finished = end_reason in FINISHED_REASONS
    coverage_at: dict[int, float] = {}
    for at in COVERAGE_AT_S:
        k = int(np.searchsorted(curves.t, at + 1e-9, side="right")) - 1
        known = cov.size > 0 and k >= 0 and (end_t >= at or finished)
        coverage_at[at] = float(cov[k]) if known else math.nan
    time_to: dict[float, float] = {}
    for level in COVERAGE_TO:
        hit = np.nonzero(cov >= level)[0]
        time_to[level] = float(curves.t[hit[0]]) if hit.size else math.nan
    later = [] if finished else [str(at) for at in COVERAGE_AT_S if end_t < at]
    if cov.size and later:
        unavailable.append(f"coverage at {', '.join(later)} s (a {end_t:.0f} s session)")
    return SessionFigures(
        path=path,
        scene=scene,
        strategy=strategy,
        seed=seed,
        config=config,
        duration_s=end_t,
        end_reason=end_reason,
        distance_m=distance,
        coverage_at=coverage_at,
        time_to=time_to,
        coverage_end=float(cov[-1]) if cov.size else math.nan,
        accuracy_end=float(curves.accuracy[-1]) if cov.size else math.nan,
        false_free_end=float(curves.false_free[-1]) if cov.size else math.nan,
        counts=counts,
        unavailable=tuple(unavailable),
        curves=curves,
        damage=damage,
    )


def is_foreign(path: Path) -> bool:
    """Whether ``path`` is a bag this tool did not write: a rosbag2 folder or its
    ``metadata.yaml``, or an MCAP file without ``/pose`` messages (every youbot-logs recording
    has them), as the source of every command says (:func:`youbot_logs.sources.open_source`)."""
    from youbot_logs.sources import open_source

    if not (path.is_dir() or path.is_file()):
        return False
    try:
        return not open_source(path, own_topics=("/pose",)).own
    except LogError:
        return False  # not readable as MCAP: the own-log path says what is wrong


def bag_figures(path: Path, truth: str | None, config: Config) -> SessionFigures:
    """A foreign bag's figures: re-mapped once with ``config`` at its known poses (TF), scored
    against the map_server ground truth ``truth`` at every second of the bag."""
    from youbot_logs.bag import open_bag
    from youbot_logs.bag.mapfile import load_map
    from youbot_logs.bag.session import replay_bag

    bag = open_bag(path)
    unavailable = [
        "strategy, seed, end reason (a foreign bag)",
        "plans, replans, safety stops, collisions (a foreign bag has no events)",
    ]
    plan = None
    if truth is None:
        unavailable.append("map figures (a foreign bag: give --truth PLAN.yaml)")
    elif Path(truth).suffix.lower() in (".yaml", ".yml"):
        plan = load_map(truth)
    else:
        raise InputError(
            f"--truth {truth}: a foreign bag ({path}) is scored against a map_server PLAN.yaml"
        )
    r = replay_bag(bag, config, config, truth=plan, every_s=1.0)
    traj = r.trajectory
    steps = np.zeros(len(traj))
    for k in range(1, len(traj)):
        steps[k] = pmath.hypot(traj[k, 1] - traj[k - 1, 1], traj[k, 2] - traj[k - 1, 2])
    travelled = np.cumsum(steps)
    rows = []
    if plan is not None:
        for inst in r.instants:
            k = int(np.searchsorted(traj[:, 0], inst.t + 1e-9, side="right")) - 1
            rows.append(
                (
                    inst.t,
                    math.nan if inst.coverage_a is None else inst.coverage_a,
                    math.nan if inst.accuracy_a is None else inst.accuracy_a,
                    math.nan if inst.false_free_a is None else inst.false_free_a,
                    float(travelled[k]) if k >= 0 else 0.0,
                )
            )
    arr = np.asarray(rows, dtype=np.float64).reshape(-1, 5)
    curves = SessionCurves(*(arr[:, k].copy() for k in range(5)))
    return _figures(
        str(path),
        None,
        None,
        None,
        {k: str(v) for k, v in config.flat().items()},
        bag.duration_s,
        None,
        float(travelled[-1]) if len(travelled) else 0.0,
        curves,
        dict.fromkeys(_COUNTED_EVENTS.values()),
        unavailable,
        bag.damage,
    )


def short_names(paths: Sequence[str | os.PathLike[str]]) -> list[str]:
    """Log names for tables and legends: file stems, less the words every stem shares at the
    start and at the end (``runs/house_seed_0.mcap``, ``runs/house_frontier_0.mcap`` →
    ``seed``, ``frontier``; words are split at ``_ - .`` and spaces); the full stems where that
    would leave nothing or a duplicate."""
    stems = [Path(p).stem for p in paths]
    if len(stems) < 2:
        return stems
    pre = _common_start(stems)
    pre = pre[: max((pre.rfind(c) for c in _SEPARATORS), default=-1) + 1]
    suf = _common_start([s[::-1] for s in stems])[::-1]
    cuts = [suf.find(c) for c in _SEPARATORS if c in suf]
    suf = suf[min(cuts) :] if cuts else ""
    cut = [s[len(pre) : len(s) - len(suf)].strip("".join(_SEPARATORS)) for s in stems]
    if any(not c for c in cut) or len(set(cut)) < len(cut):
        return stems if len(set(stems)) == len(stems) else [str(p) for p in paths]
    return cut


_SEPARATORS = ("_", "-", ".", " ")


def _common_start(texts: Sequence[str]) -> str:
    """The longest string every one of ``texts`` starts with (character by character)."""
    lo, hi = min(texts), max(texts)
    k = 0
    while k < len(lo) and lo[k] == hi[k]:
        k += 1
    return lo[:k]


def config_changes(base: dict[str, str], other: dict[str, str]) -> str:
    """``key=value`` of every configuration key whose value differs from ``base`` (``;``)."""
    keys = sorted(set(base) | set(other))
    return "; ".join(f"{k}={other.get(k, '')}" for k in keys if base.get(k) != other.get(k))


def _figures_job(args: tuple[str, str | None, Config | None]) -> SessionFigures:
    return session_figures(*args)


def figures_of(
    paths: Iterable[str | os.PathLike[str]],
    *,
    truth: str | None = None,
    jobs: int = 1,
    config: Config | None = None,
) -> list[SessionFigures]:
    """:func:`session_figures` of every log, in order (``jobs`` worker processes); ``config``
    maps the foreign bags among them."""
    items = [(str(p), truth, config) for p in paths]
    if not items:
        raise InputError("compare needs at least one log")
    if jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {jobs}")
    if jobs == 1 or len(items) == 1:
        return [_figures_job(a) for a in items]
    with ProcessPoolExecutor(max_workers=min(jobs, len(items))) as pool:
        return list(pool.map(_figures_job, items))


def table(figures: Sequence[SessionFigures]) -> Any:
    """The comparison table (pandas DataFrame, :data:`FIGURE_COLUMNS`) of computed figures."""
    import pandas as pd

    names = short_names([f.path for f in figures])
    base = figures[0].config
    rows = [f.row(n, config_changes(base, f.config)) for n, f in zip(names, figures, strict=True)]
    at = branch_point(figures)
    if at is not None:
        for row, f in zip(rows, figures, strict=True):
            row.update(f.after(at))
    df = pd.DataFrame(rows, columns=list(FIGURE_COLUMNS))
    return df.astype({"seed": "Int64"})


def branch_point(figures: Sequence[SessionFigures]) -> float | None:
    """The branch point of the first branch among ``figures`` (None when there is none)."""
    return next((f.branch_at for f in figures if f.branch_at is not None), None)


def curves_table(figures: Sequence[SessionFigures]) -> Any:
    """The curves of every log as one long DataFrame (:data:`CURVE_COLUMNS`)."""
    import pandas as pd

    names = short_names([f.path for f in figures])
    parts = [
        pd.DataFrame(
            {
                "log": name,
                "t": f.curves.t,
                "coverage": f.curves.coverage,
                "accuracy": f.curves.accuracy,
                "false_free": f.curves.false_free,
                "distance": f.curves.distance,
            }
        )
        for name, f in zip(names, figures, strict=True)
    ]
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=CURVE_COLUMNS)


def compare(
    paths: Iterable[str | os.PathLike[str]],
    *,
    truth: str | None = None,
    jobs: int = 1,
    config: Config | None = None,
) -> Any:
    """One row per log (:data:`FIGURE_COLUMNS`), as a pandas DataFrame (``config``: the
    mapping of the foreign bags among ``paths``)."""
    return table(figures_of(paths, truth=truth, jobs=jobs, config=config))


def curves(
    paths: Iterable[str | os.PathLike[str]],
    *,
    truth: str | None = None,
    jobs: int = 1,
    config: Config | None = None,
) -> Any:
    """Coverage, accuracy, false-free rate and distance per logged map instant of every log,
    as one long DataFrame (``log, t, coverage, accuracy, false_free, distance``)."""
    return curves_table(figures_of(paths, truth=truth, jobs=jobs, config=config))


def json_rows(df: Any) -> list[dict[str, Any]]:
    """The table as JSON-ready dicts (NaN → null)."""
    out: list[dict[str, Any]] = []
    for rec in df.astype(object).to_dict(orient="records"):
        row: dict[str, Any] = {}
        for k, v in rec.items():
            if hasattr(v, "item"):
                v = v.item()  # numpy scalar -> Python
            if v is None or v is pd_na() or (isinstance(v, float) and math.isnan(v)):
                v = None
            row[str(k)] = v
        out.append(row)
    return out


def pd_na() -> Any:
    """pandas' missing-value marker (an ``Int64`` column's empty cell)."""
    import pandas as pd

    return pd.NA


__all__ = [
    "AFTER_COUNTS",
    "COVERAGE_AT_S",
    "COVERAGE_TO",
    "CURVE_COLUMNS",
    "FIGURE_COLUMNS",
    "FINISHED_REASONS",
    "SessionCurves",
    "SessionFigures",
    "bag_figures",
    "branch_point",
    "compare",
    "config_changes",
    "curves",
    "curves_table",
    "figures_of",
    "is_foreign",
    "json_rows",
    "session_figures",
    "short_names",
    "table",
]
