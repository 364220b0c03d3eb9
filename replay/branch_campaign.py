"""Branch campaigns: every log × every branch point × every grid point, as one job.

``--at`` names the branch points of each log (:func:`youbot_logs.recorder.branch.branch_points`):
seconds and ``event:KIND:N`` one instant, ``event:KIND`` every event of that kind in the log
(each its own branch point); several ``--at`` add up. Each run is exactly what ``youbot-logs
branch LOG --at T --set ... -o OUT`` would write alone (``T``: ``event:KIND:N`` for the N-th
event, or the seconds given), into
``DIR/branches/<log>/t<T>_<point>.mcap``, and its row (the grid point's changes and the
:mod:`~youbot_logs.compare` figures, counted after T as well as over the whole session) into
``DIR/runs/<log>/t<T>_<point>.json`` before it reports done. ``DIR/branches.parquet`` is rebuilt
from the row files in the campaign's order, so an interrupted campaign is finished by running
the same command again: only the missing runs run.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from youbot_logs.errors import InputError
from youbot_logs.replay.campaign import (
    BRANCHES_DIR,
    RUNS_DIR,
    Grid,
    TaskResult,
    _write_beside,
    check_log_names,
    grid_points,
    point_name,
)

if TYPE_CHECKING:
    from youbot_logs.recorder.branch import BranchPoint

BRANCHES_TABLE = "branches.parquet"

ID_COLUMNS = ("log", "branch_at_s", "at_step", "event", "config")
"""The first columns of a branch row (then the grid keys, ``changes``, the figures, ``path``
and ``parent``)."""


@dataclass(frozen=True)
class BranchRun:
    """One run of a branch campaign: a log, a branch point and a configuration change."""

    log: str
    step: int
    """The branch point's control step."""
    at: float
    """Its sim time, s."""
    event: str
    """``KIND:N`` when it is the N-th event of that kind; empty for a time."""
    overrides: tuple[str, ...]
    """``KEY=VALUE``: the campaign's ``--set`` and then the grid point's."""
    point: tuple[tuple[str, str], ...] = ()
    duration: float | None = None
    spec: str = ""
    """The ``--at`` that names this instant alone, as ``branch`` takes it (``event:KIND:N``,
    or seconds)."""
    cost: float = 1.0
    """Sim seconds the run simulates after T (its share of the work)."""

    @property
    def log_name(self) -> str:
        return Path(self.log).stem

    @property
    def config_name(self) -> str:
        pairs = [tuple(o.split("=", 1)) for o in self.overrides]
        return point_name([(k, v) for k, v in pairs])

    @property
    def stem(self) -> str:
        """``t<T>_<point>``: the run's file name in its log's folder."""
        return f"t{self.at:.9g}_{self.config_name}"

    @property
    def name(self) -> str:
        return f"{self.log_name}/{self.stem}"


@dataclass(frozen=True)
class BranchCampaign:
    """Every log × its branch points × every grid point (the log varies slowest, then T)."""

    logs: tuple[str, ...]
    at: tuple[str, ...]
    grid: Grid = ()
    overrides: tuple[str, ...] = ()
    duration: float | None = None

    def __post_init__(self) -> None:
        if not self.logs:
            raise InputError("a branch campaign needs at least one log")
        if not self.at:
            raise InputError("a branch campaign needs --at (seconds, event:KIND or event:KIND:N)")
        check_log_names(self.logs)
        d = self.duration
        if d is not None and not (math.isfinite(d) and d > 0):
            raise InputError(f"--duration {d}: must be a positive number of seconds")

    def points_overrides(self) -> list[tuple[tuple[tuple[str, str], ...], tuple[str, ...]]]:
        """Every grid point with its overrides (``--set`` first)."""
        return [(p, (*self.overrides, *(f"{k}={v}" for k, v in p))) for p in grid_points(self.grid)]

    def instants(self) -> dict[str, tuple[BranchPoint, ...]]:
        """Each log's branch points (:class:`~youbot_logs.recorder.branch.BranchPoint`, in time
        order; one per step, the first ``--at`` naming it labels it). A log that cannot be
        branched is a :class:`~youbot_logs.errors.LogError`; one where no ``--at`` names an
        instant has none. A key that cannot change at a branch point is a
        :class:`~youbot_logs.errors.ConfigError`."""
        from youbot_logs.recorder.branch import branch_changes, branch_points

        out: dict[str, tuple[BranchPoint, ...]] = {}
        for log in self.logs:
            for _point, ovr in self.points_overrides():
                branch_changes(log, ovr)
            found: dict[int, BranchPoint] = {}
            for spec in self.at:
                for bp in branch_points(log, spec):
                    found.setdefault(bp.step, bp)
            out[log] = tuple(found[k] for k in sorted(found))
        return out

    def runs(self, instants: dict[str, tuple[BranchPoint, ...]]) -> list[BranchRun]:
        """Every run, in the campaign's order."""
        out = []
        for log in self.logs:
            for bp in instants.get(log, ()):
                left = self.duration if self.duration is not None else max(bp.end - bp.at, 0.0)
                for point, ovr in self.points_overrides():
                    out.append(
                        BranchRun(
                            log,
                            bp.step,
                            bp.at,
                            bp.event,
                            ovr,
                            point,
                            self.duration,
                            bp.spec or repr(bp.at),
                            left,
                        )
                    )
        return out


def branch_task(index: int, run: BranchRun, out_dir: str) -> TaskResult:
    """Branch ``run.log`` at ``run.at`` with ``run.overrides`` into
    ``DIR/branches/<log>/<stem>.mcap`` (kept when it is already there), then write its row to
    ``DIR/runs/<log>/<stem>.json`` (skipped when that is there)."""
    row_file = Path(out_dir) / RUNS_DIR / run.log_name / f"{run.stem}.json"
    if row_file.exists():
        return TaskResult(index, run.name, json.loads(row_file.read_text()), skipped=True)
    from youbot_logs.compare import session_figures
    from youbot_logs.errors import YoubotLogsError
    from youbot_logs.outputs import write_fault
    from youbot_logs.recorder.branch import branch_changes, branch_log

    out = Path(out_dir) / BRANCHES_DIR / run.log_name / f"{run.stem}.mcap"
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        changes = branch_changes(run.log, run.overrides)
        if not out.exists():  # branch_log writes beside it and moves it into place when done
            branch_log(
                run.log,
                run.spec or repr(run.at),
                out,
                overrides=run.overrides,
                duration=run.duration,
            )
        figures = session_figures(out)
        row = branch_row(run, figures, "; ".join(f"{k}={b}" for k, _a, b in changes))
        row["path"] = str(out)
        row["parent"] = run.log
        text = json.dumps(row, allow_nan=True)
        row_file.parent.mkdir(parents=True, exist_ok=True)
        _write_beside(
            row_file,
            lambda tmp: tmp.write_text(text),
            row_file.with_name(f".{row_file.name}.{os.getpid()}.partial"),
        )
    except OSError as exc:  # mkdir on a full or read-only disk
        return TaskResult(index, run.name, None, str(write_fault(row_file, exc)))
    except YoubotLogsError as exc:
        return TaskResult(index, run.name, None, str(exc))
    from youbot_logs.replay.campaign import _Worker

    _Worker.settle()
    return TaskResult(index, run.name, row)


def branch_row(run: BranchRun, figures: Any, changes: str) -> dict[str, Any]:
    """A run's row: who it is (:data:`ID_COLUMNS`, the grid values, ``changes``), then the
    figures after T, then the whole session's (:meth:`SessionFigures.row`)."""
    whole = figures.row(run.log_name, changes)
    after = figures.after(run.at)
    row: dict[str, Any] = {
        "log": run.log_name,
        "branch_at_s": run.at,
        "at_step": run.step,
        "event": run.event,
        "config": run.config_name,
        **dict(run.point),
        "changes": changes,
    }
    row.update({k: v for k, v in after.items() if k not in row})
    row.update({k: v for k, v in whole.items() if k not in row and k not in after})
    return row


def branches_table(results: Sequence[TaskResult | None]) -> Any:
    """``branches.parquet``: the finished runs' rows in campaign order."""
    import pandas as pd

    rows = [r.row for r in results if r is not None and r.row is not None]
    return pd.DataFrame(rows)


__all__ = [
    "BRANCHES_TABLE",
    "ID_COLUMNS",
    "BranchCampaign",
    "BranchRun",
    "branch_row",
    "branch_task",
    "branches_table",
]
