"""The frontier analysis's parameters: one frozen record, built from the configuration.

The defaults are the configuration's (:class:`~youbot_logs.config.ExploreConfig`'s
``frontier_*`` keys, the robot's radius, the sensor's range): ``FrontierParams()`` equals
``FrontierParams.from_config(Config())``, so the numbers live in one place, ``config.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from youbot_logs.config import Config, ExploreConfig, RobotConfig, SensorConfig
from youbot_logs.errors import ConfigError

_E = ExploreConfig()


def _gain_rays(e: ExploreConfig) -> int:
    """Rays of the information-gain count: none when its weight is 0 (nothing to weigh)."""
    return e.frontier_gain_rays if e.frontier_info_weight > 0 else 0


@dataclass(frozen=True)
class FrontierParams:
    """What :func:`~youbot_logs.explore.analyze_frontiers` is tuned by (its module docstring
    says what each does); invalid values raise :class:`~youbot_logs.errors.ConfigError`."""

    min_frontier_m: float = _E.frontier_min_m
    """``explore.frontier_min_m``: clusters shorter than this are dropped."""
    min_unknown_m2: float = _E.frontier_min_unknown_m2
    """``explore.frontier_min_unknown_m2``: smaller unknown regions make no frontier."""
    split_m: float = _E.frontier_split_m
    """``explore.frontier_split_m``: clusters wider than this are cut into tiles; 0 never."""
    reach_m: float = _E.frontier_reach_m
    """``explore.frontier_reach_m``: a goal lies this close to, and in sight of, its frontier."""
    snap_m: float = RobotConfig().radius
    """``robot.radius``: how far from the robot the travel distances may start."""
    min_travel_m: float = _E.frontier_min_travel_m
    """``explore.frontier_min_travel_m``: goals lie at least this far when any does."""
    gain_weight: float = _E.frontier_gain_weight
    """``explore.frontier_gain_weight``: metres of travel one metre of frontier is worth."""
    corner_radius_m: float = _E.frontier_corner_radius_m
    """``explore.frontier_corner_radius_m``: how far the corner measure looks."""
    corner_bonus_m: float = _E.frontier_corner_bonus_m
    """``explore.frontier_corner_bonus_m``: the bonus of a perfect corner."""
    visited_radius_m: float = _E.frontier_visited_radius_m
    """``explore.frontier_visited_radius_m``: radius of the penalty around a visited point."""
    visited_penalty_m: float = _E.frontier_visited_penalty_m
    """``explore.frontier_visited_penalty_m``: the penalty right on a visited point."""
    visit_limit: int = _E.frontier_visit_limit
    """``explore.frontier_visit_limit``: goals with this many visits nearby are dropped."""
    info_weight: float = _E.frontier_info_weight
    """``explore.frontier_info_weight``: metres of travel one m^2 of information is worth."""
    gain_rays: int = _gain_rays(_E)
    """``explore.frontier_gain_rays`` when ``info_weight`` > 0, else 0 (no count)."""
    gain_range_m: float = SensorConfig().range_m
    """How far the information-gain rays reach: ``sensor.range_m``, or
    ``mapping.max_laser_range_m`` where that is shorter (a scan maps no farther)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f"frontier parameter {f.name} = {value!r} must be a number")
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"frontier parameter {f.name} = {value} must be finite and >= 0")
        for name in ("reach_m", "corner_radius_m", "visited_radius_m", "min_frontier_m"):
            if not getattr(self, name) > 0.0:
                raise ConfigError(
                    f"frontier parameter {name} = {getattr(self, name)} must be positive"
                )
        for name in ("visit_limit", "gain_rays"):
            if int(getattr(self, name)) != getattr(self, name):
                raise ConfigError(f"{name} = {getattr(self, name)} must be an integer")

    @classmethod
    def from_config(cls, cfg: Config) -> FrontierParams:
        """The parameters a session with configuration ``cfg`` analyses its map with."""
        e = cfg.explore
        return cls(
            min_frontier_m=e.frontier_min_m,
            min_unknown_m2=e.frontier_min_unknown_m2,
            split_m=e.frontier_split_m,
            reach_m=e.frontier_reach_m,
            snap_m=cfg.robot.radius,
            min_travel_m=e.frontier_min_travel_m,
            gain_weight=e.frontier_gain_weight,
            corner_radius_m=e.frontier_corner_radius_m,
            corner_bonus_m=e.frontier_corner_bonus_m,
            visited_radius_m=e.frontier_visited_radius_m,
            visited_penalty_m=e.frontier_visited_penalty_m,
            visit_limit=e.frontier_visit_limit,
            info_weight=e.frontier_info_weight,
            gain_rays=_gain_rays(e),
            gain_range_m=cfg.mapping.mapped_range(cfg.sensor.range_m),
        )


__all__ = ["FrontierParams"]
