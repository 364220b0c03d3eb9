"""What one replay reports: :class:`ReplaySummary` (frozen; ``as_dict()`` is the ``replay --json``
object), and :class:`ReplayFailure` for a log that could not be replayed (in a batch)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class ReplaySummary:
    """The replay's headline numbers: logged vs replayed, and both against the ground truth.

    Floats are NaN where there was nothing to measure (no map compared, no ground truth); the
    JSON form turns them into ``null``. :attr:`log` and the damage fields are filled in by
    :func:`~youbot_logs.replay.run.replay_file` (the engine alone knows no file).
    """

    scans: int
    sim_time_s: float
    maps_compared: int
    cells_changed_max: int
    cells_changed_final: int
    occupied_iou_final: float
    max_abs_dp_max: float
    plans_compared: int
    plans_changed: int
    plan_success_flips: int
    plans_ok_logged: int
    plans_ok_replayed: int
    coverage_logged: float
    coverage_replayed: float
    accuracy_logged: float
    accuracy_replayed: float
    false_free_logged: float
    false_free_replayed: float
    unresolved: int
    """Logged map states or plans whose scans never arrived (a truncated log)."""
    changes: tuple[tuple[str, Any, Any], ...] = ()
    """``(key, logged value, replayed value)`` for every configuration key that changed."""
    log: str = ""
    scans_in_log: int = 0
    damaged: bool = False
    damage: str | None = None
    changes_without_effect: tuple[str, ...] = ()
    """Changed keys that a replay does not re-run (they cannot change what it computes)."""
    localization: str = "logged"
    """The ``localization.kind`` re-run on the log's /odom and /gps ('logged': the logged
    poses, a log without them)."""
    false_free_solid_logged: float = math.nan
    """The final false-free rate against the truth's cells that obstacles fill by a tenth or
    more (:func:`~youbot_logs.sim.groundtruth.solid_truth`: not the cells a wall face only
    clips); NaN without a ground truth."""
    false_free_solid_replayed: float = math.nan
    poses_compared: int = 0
    poses_changed: int = 0
    """Control steps whose replayed pose is not the logged /pose."""
    trajectory: str = ""
    """What the trajectory errors are measured against, or why they are unavailable."""
    ape_rmse_m_logged: float = math.nan
    """APE translation RMSE of the logged /pose against /ground_truth/pose, m (evo's APE,
    no alignment)."""
    ape_rmse_m_replayed: float = math.nan
    ape_max_m_logged: float = math.nan
    ape_max_m_replayed: float = math.nan
    ape_yaw_rmse_rad_logged: float = math.nan
    ape_yaw_rmse_rad_replayed: float = math.nan
    rpe_rmse_m_logged: float = math.nan
    """RPE translation RMSE over 1 m segments of the truth's path, m."""
    rpe_rmse_m_replayed: float = math.nan
    rpe_yaw_rmse_rad_logged: float = math.nan
    rpe_yaw_rmse_rad_replayed: float = math.nan

    @property
    def differs(self) -> bool:
        """Whether any compared map or plan differs from the log."""
        return self.cells_changed_max > 0 or self.plans_changed > 0 or self.poses_changed > 0

    def replace(self, **changes: Any) -> ReplaySummary:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """The ``replay --json`` object (``changes`` as ``{key: [logged, replayed]}``)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["changes"] = {k: [a, b] for k, a, b in self.changes}
        d["changes_without_effect"] = list(self.changes_without_effect)
        return d


@dataclass(frozen=True)
class ReplayFailure:
    """A log of a batch that could not be replayed: its path and the one-line error."""

    log: str
    error: str

    def as_dict(self) -> dict[str, Any]:
        return {"log": self.log, "error": self.error}


__all__ = ["ReplayFailure", "ReplaySummary"]
