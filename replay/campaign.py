"""Campaigns: record or replay many sessions as one job, on Ray (or local worker processes).

* :class:`RecordCampaign`: the product of scenes, strategies, seeds and a configuration grid;
  each session is recorded into ``DIR/<name>.mcap`` exactly as ``youbot-logs record`` would
  alone, and ``DIR/sessions.parquet`` gets one row per session (its parameters and the figures
  of :mod:`youbot_logs.compare`).
* :class:`ReplayCampaign`: every log × every grid point, each run exactly as ``youbot-logs
  replay`` would alone; ``DIR/replays.parquet`` gets one row per run (the ``--json`` summary
  plus the grid values) and ``DIR/instants/log=<log>/config=<config>/part-0.parquet`` the
  per-instant map comparisons, a partitioned dataset (``pandas.read_parquet("DIR/instants")``).

Every run writes its own result files under ``DIR`` before it reports done (a finished log, a
``runs/*.json`` row), so a campaign that is interrupted, or that lost a worker, is resumed by
running the same command again: finished runs are skipped. The tables are rebuilt from the run
files in the campaign's own order, so they are identical to sequential runs, whatever the
order the workers finished in.

The runs go to Ray when it is installed (``pip install 'youbot-logs[ray]'``): a local runtime
started and stopped by the command, or an existing cluster (``address``); without Ray, or with
``backend="local"``, to a pool of local worker processes.
"""

from __future__ import annotations

import contextlib
import gc
import itertools
import json
import math
import os
import re
import tomllib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from youbot_logs.errors import ConfigError, InputError
from youbot_logs.replay.workers import (
    RAY_LOG,
    RETRIES,
    Outcome,
    TaskResult,
    probe_address,
    ray_available,
    run_tasks,
    submission_order,
)

SESSIONS_TABLE = "sessions.parquet"
REPLAYS_TABLE = "replays.parquet"
INSTANTS_DIR = "instants"
RUNS_DIR = "runs"
BRANCHES_DIR = "branches"
PARTIAL = "partial"
"""The mark of a file still being written (``.<name>.<pid>.partial...``); :func:`sweep_partials`
removes those a lost worker left behind."""

Grid = tuple[tuple[str, tuple[str, ...]], ...]
"""``((key, (value, ...)), ...)``: a configuration grid, in the order given."""


def parse_grid(items: Iterable[str]) -> Grid:
    """``["mapping.p_free=0.3,0.35", ...]`` → ``(("mapping.p_free", ("0.3", "0.35")), ...)``."""
    out: list[tuple[str, tuple[str, ...]]] = []
    for item in items:
        key, sep, values = item.partition("=")
        vals = tuple(v.strip() for v in values.split(",") if v.strip())
        if not sep or not key.strip() or not vals:
            raise InputError(
                f"--grid {item!r}: expected KEY=V1,V2,... (e.g. mapping.p_free=0.3,0.35)"
            )
        if any(k == key.strip() for k, _ in out):
            raise InputError(f"--grid: {key.strip()} is given twice")
        out.append((key.strip(), vals))
    return tuple(out)


def grid_points(grid: Grid) -> list[tuple[tuple[str, str], ...]]:
    """Every combination of the grid's values (the first key varies slowest); one empty point
    for an empty grid."""
    keys = [k for k, _ in grid]
    return [
        tuple(zip(keys, combo, strict=True)) for combo in itertools.product(*(v for _, v in grid))
    ]


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-") or "x"


def point_name(point: Sequence[tuple[str, str]]) -> str:
    """A grid point as a file-name part: ``p_free-0.3+nodes-80`` (``logged`` when empty)."""
    if not point:
        return "logged"
    return "+".join(f"{_slug(k.rsplit('.', 1)[-1])}-{_slug(v)}" for k, v in point)


def check_grid_keys(grid: Grid) -> None:
    """Every grid key and value is one the configuration accepts (checked before any work)."""
    from youbot_logs.config import Config

    for point in grid_points(grid):
        Config().with_overrides([f"{k}={v}" for k, v in point])


@dataclass(frozen=True)
class SessionSpec:
    """One session of a record campaign."""

    scene: str
    strategy: str
    seed: int
    duration: float
    point: tuple[tuple[str, str], ...] = ()

    @property
    def name(self) -> str:
        """``<scene>_<strategy>_s<seed>[_<point>]`` (file-name safe)."""
        base = f"{_slug(self.scene.replace(':', '-'))}_{self.strategy}_s{self.seed}"
        return base if not self.point else f"{base}_{point_name(self.point)}"

    def argv(self, out: Path) -> list[str]:
        """The ``youbot-logs`` arguments that record this session into ``out``."""
        args = ["record", "-o", str(out), "--scene", self.scene, "--strategy", self.strategy]
        args += ["--seed", str(self.seed), "--duration", repr(self.duration), "--quiet", "--json"]
        for k, v in self.point:
            args += ["--set", f"{k}={v}"]
        return args


@dataclass(frozen=True)
class RecordCampaign:
    """The product scenes × strategies × seeds × grid points, in that order."""

    scenes: tuple[str, ...]
    strategies: tuple[str, ...] = ("seed",)
    seeds: tuple[int, ...] = (0,)
    duration: float = 300.0
    grid: Grid = ()

    def __post_init__(self) -> None:
        if not self.scenes or not self.strategies or not self.seeds:
            raise InputError("a record campaign needs at least one scene, strategy and seed")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise InputError(
                f"campaign duration must be a positive number of seconds, got {self.duration}"
            )
        if any(s < 0 for s in self.seeds):
            raise InputError("campaign seeds must be non-negative")

    def sessions(self) -> list[SessionSpec]:
        """Every session, in the campaign's order."""
        return [
            SessionSpec(scene, strategy, seed, self.duration, point)
            for scene, strategy, seed, point in itertools.product(
                self.scenes, self.strategies, self.seeds, grid_points(self.grid)
            )
        ]


def load_spec(path: str | os.PathLike[str]) -> RecordCampaign:
    """A record campaign from TOML::

    scenes = ["house", "random:1"]
    strategies = ["seed", "frontier"]
    seeds = [0, 1]
    duration = 300
    [grid]
    "mapping.p_free" = [0.3, 0.35]
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML ({exc})") from None
    known = {"scenes", "strategies", "seeds", "duration", "grid"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(
            f"{p}: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}"
        )

    def strings(key: str, default: Sequence[str]) -> tuple[str, ...]:
        v = data.get(key, list(default))
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise ConfigError(f"{p}: {key} must be a list of strings")
        return tuple(v)

    seeds = data.get("seeds", [0])
    if not isinstance(seeds, list) or not all(
        isinstance(s, int) and not isinstance(s, bool) for s in seeds
    ):
        raise ConfigError(f"{p}: seeds must be a list of whole numbers")
    duration = data.get("duration", 300.0)
    if isinstance(duration, bool) or not isinstance(duration, int | float):
        raise ConfigError(f"{p}: duration must be a number of seconds")
    grid_table = data.get("grid", {})
    if not isinstance(grid_table, dict):
        raise ConfigError(f"{p}: [grid] must be a table of key = [values]")
    grid: list[tuple[str, tuple[str, ...]]] = []
    for key, values in grid_table.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{p}: grid {key} must be a non-empty list of values")
        grid.append((str(key), tuple(_toml_value(v) for v in values)))
    return RecordCampaign(
        scenes=strings("scenes", ["house"]),
        strategies=strings("strategies", ["seed"]),
        seeds=tuple(seeds),
        duration=float(duration),
        grid=tuple(grid),
    )


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def check_log_names(logs: Sequence[str]) -> None:
    """A campaign's logs have distinct file names (a log's name keys its results in DIR)."""
    stems = [Path(p).stem for p in logs]
    dup = sorted({s for s in stems if stems.count(s) > 1})
    if dup:
        raise InputError(
            f"logs with the same name {', '.join(dup)}: rename them (the name keys the results)"
        )


@dataclass(frozen=True)
class ReplayRun:
    """One run of a replay campaign: a log and a grid point."""

    log: str
    point: tuple[tuple[str, str], ...]

    @property
    def log_name(self) -> str:
        return Path(self.log).stem

    @property
    def config_name(self) -> str:
        return point_name(self.point)

    @property
    def overrides(self) -> list[str]:
        return [f"{k}={v}" for k, v in self.point]


@dataclass(frozen=True)
class ReplayCampaign:
    """Every log × every grid point (the log varies slowest)."""

    logs: tuple[str, ...]
    grid: Grid = ()

    def __post_init__(self) -> None:
        if not self.logs:
            raise InputError("a replay campaign needs at least one log")
        check_log_names(self.logs)

    def runs(self) -> list[ReplayRun]:
        return [ReplayRun(log, point) for log in self.logs for point in grid_points(self.grid)]


# -- the tasks (run in a worker: Ray or a local process) ---------------------------------------


class _Worker:
    """What a worker process does once, after its first run."""

    settled = False

    @classmethod
    def settle(cls) -> None:
        """At the end of the first run (every import done, the kernels loaded): what is alive
        then, out of the cyclic garbage collector's sight (``gc.freeze``, as the console
        script does after its imports). Modules, numba's state and the kernels live as long as
        the process; unfrozen, every full collection of a later run's garbage walks them again
        (0.1 s each after a replay)."""
        if not cls.settled:
            cls.settled = True
            gc.collect()
            gc.freeze()


def record_task(index: int, spec: SessionSpec, out_dir: str) -> TaskResult:
    """Record ``spec`` into ``out_dir/<name>.mcap`` (skipped when it is already there), then
    compute its :mod:`~youbot_logs.compare` figures."""
    from youbot_logs.compare import session_figures
    from youbot_logs.errors import YoubotLogsError
    from youbot_logs.recorder import record_session, resolve_config

    out = Path(out_dir) / f"{spec.name}.mcap"
    skipped = out.exists()
    if not skipped:
        # Recorded beside its final name and moved into place when complete: a campaign killed
        # mid-session leaves no log that a resume would take for finished.
        tmp = out.with_name(f".{spec.name}.{os.getpid()}.{PARTIAL}.mcap")
        try:
            cfg = resolve_config(
                strategy=spec.strategy, overrides=[f"{k}={v}" for k, v in spec.point]
            )
            record_session(tmp, cfg, scene=spec.scene, seed=spec.seed, duration=spec.duration)
        except YoubotLogsError as exc:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            return TaskResult(index, spec.name, None, str(exc).replace(str(tmp), str(out)))
        os.replace(tmp, out)
    figures = session_figures(out)
    changes = "; ".join(f"{k}={v}" for k, v in spec.point)
    row: dict[str, Any] = figures.row(spec.name, changes)
    row.update({k: v for k, v in spec.point})
    row["path"] = str(out)
    _Worker.settle()
    return TaskResult(index, spec.name, row, skipped=skipped)


def replay_task(index: int, run: ReplayRun, out_dir: str, background: bool = False) -> TaskResult:
    """Replay ``run.log`` with ``run.point``'s overrides as ``replay --json`` would; write the
    summary row to ``runs/<log>/<config>.json`` and the per-instant table to the dataset.
    A campaign's parallelism is its workers, one core each: the task maps on its own thread
    unless ``background`` (a second thread, as a single ``replay`` does)."""
    name = f"{run.log_name}/{run.config_name}"
    row_file = Path(out_dir) / RUNS_DIR / run.log_name / f"{run.config_name}.json"
    if row_file.exists():
        return TaskResult(index, name, json.loads(row_file.read_text()), skipped=True)
    from youbot_logs.errors import YoubotLogsError
    from youbot_logs.replay.run import replay_file

    try:
        result = replay_file(run.log, run.overrides, background=background)
    except YoubotLogsError as exc:
        return TaskResult(index, name, None, str(exc))
    from youbot_logs.outputs import write_fault

    part = Path(out_dir) / INSTANTS_DIR / f"log={run.log_name}" / f"config={run.config_name}"
    maps = result.maps.copy()
    for k, v in run.point:
        maps[k] = v
    try:
        part.mkdir(parents=True, exist_ok=True)
        _write_beside(
            part / "part-0.parquet",
            lambda tmp: maps.to_parquet(tmp, index=False),
            part / f".part-0.parquet.{os.getpid()}.{PARTIAL}",
        )
        row = _row_of(run, result)
        row_file.parent.mkdir(parents=True, exist_ok=True)
        # In the row's own order (not sorted): a resumed campaign reads it back as this run
        # made it, so its table has the columns of a campaign that ran in one go.
        text = json.dumps(row, allow_nan=True)
        _write_beside(
            row_file,
            lambda tmp: tmp.write_text(text),
            row_file.with_name(f".{row_file.name}.{os.getpid()}.{PARTIAL}"),
        )
    except OSError as exc:  # mkdir on a full or read-only disk
        return TaskResult(index, name, None, str(write_fault(row_file, exc)))
    except YoubotLogsError as exc:  # a write fault: the run is not done, a resume redoes it
        return TaskResult(index, name, None, str(exc))
    _Worker.settle()
    return TaskResult(index, name, row)


def _row_of(run: ReplayRun, result: Any) -> dict[str, Any]:
    """The summary row of a replay run (``runs/<log>/<config>.json``)."""
    summary = result.summary.as_dict()
    summary.setdefault("log", run.log)
    row: dict[str, Any] = {"log": run.log_name, "config": run.config_name, **dict(run.point)}
    row["path"] = str(summary.get("log", run.log))
    row.update({k: v for k, v in summary.items() if k not in row and _flat(v)})
    row["changes"] = json.dumps(summary.get("changes", {}), sort_keys=True)
    return row


def _flat(v: object) -> bool:
    return v is None or isinstance(v, bool | int | float | str)


# -- running many tasks -------------------------------------------------------------------------


def sweep_partials(out_dir: Path) -> int:
    """Remove the files a run lost mid-write left in ``out_dir`` (a worker killed while it wrote
    ``.<name>.<pid>.partial...``): how many. Call it only when no run of the campaign is
    still running."""
    patterns = (
        f".*.{PARTIAL}.mcap",
        f"{RUNS_DIR}/*/.*.{PARTIAL}",
        f"{INSTANTS_DIR}/*/*/.*.{PARTIAL}",
        f"{BRANCHES_DIR}/*/*.mcap.{PARTIAL}",
    )
    n = 0
    for pattern in patterns:
        for p in out_dir.glob(pattern):
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                n += 1
    return n


# -- the tables -------------------------------------------------------------------------------


def sessions_table(results: Sequence[TaskResult | None]) -> Any:
    """``sessions.parquet``: the finished sessions' rows in campaign order."""
    import pandas as pd

    rows = [r.row for r in results if r is not None and r.row is not None]
    return pd.DataFrame(rows)


def replays_table(results: Sequence[TaskResult | None]) -> Any:
    """``replays.parquet``: the finished runs' rows in campaign order."""
    import pandas as pd

    rows = [r.row for r in results if r is not None and r.row is not None]
    return pd.DataFrame(rows)


def write_table(df: Any, path: Path) -> None:
    """Write a table beside its name, then move it into place (a write fault: one line naming
    ``path``, and nothing left of it)."""
    _write_beside(path, lambda tmp: df.to_parquet(tmp, index=False))


def _write_beside(path: Path, write: Callable[[Path], object], partial: Path | None = None) -> None:
    """``write(partial)``, then move it to ``path``; on an OS error (disk full, ...) the partial
    file is removed and the error is an :class:`~youbot_logs.errors.OutputError` naming
    ``path``."""
    from youbot_logs.outputs import write_fault

    tmp = partial if partial is not None else path.with_name(path.name + ".partial")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise write_fault(path, exc) from None


__all__ = [
    "BRANCHES_DIR",
    "INSTANTS_DIR",
    "RAY_LOG",
    "REPLAYS_TABLE",
    "RETRIES",
    "RUNS_DIR",
    "SESSIONS_TABLE",
    "Grid",
    "Outcome",
    "RecordCampaign",
    "ReplayCampaign",
    "ReplayRun",
    "SessionSpec",
    "TaskResult",
    "check_grid_keys",
    "check_log_names",
    "grid_points",
    "load_spec",
    "parse_grid",
    "point_name",
    "probe_address",
    "ray_available",
    "record_task",
    "replay_task",
    "replays_table",
    "run_tasks",
    "sessions_table",
    "submission_order",
    "sweep_partials",
    "write_table",
]
