"""Named sets of configuration values (``youbot-logs record --preset NAME``).

A preset is applied over the defaults, before ``--config`` and ``--set``: its values end up in
the session's resolved configuration like any other (the log's ``config`` metadata and
``config.toml`` attachment hold them all, so a replay reproduces the session without knowing
the preset), and the recorder names the preset in the log's ``youbot_logs`` metadata.

* ``seed`` — the defaults: the TRS student project's stack, faithful (an empty preset).
* ``best`` — the best stack we have for the session's scanner: frontier targets scored by
  information gain against travel, with hysteresis and set-aside / retry; a 0.1 m map updated
  once per cell and scan that keeps thin walls (a hit outweighs many grazing rays); the
  clearance-weighted A* with smoothing; holonomic path tracking; the collision guard. On a
  scanner with range noise (``sensor.noise``, or a world profile other than ``ideal``) that map
  grows every wall by the noise and closes doors, so there ``best`` is ``robust``'s values, and
  in a world profile other than ``ideal`` it fuses odometry with the fix as well
  (``localization.kind = "ekf"``, learning the odometry's biases:
  ``localization.estimate_odometry_bias``) and maps at 15 cells/m (``mapping.cells_per_m``):
  there the pose error adds to the range error, and a finer grid places the wall faces better
  (accuracy >= 98 % on all 16 bench floors, against 11 at 10 cells/m). There it also smooths
  each scan along its rays before mapping it (``mapping.smooth_rays`` 10, the tolerance
  :data:`SMOOTH_TOLERANCE` of the profile): on a wall the smoothed hits scatter a few times
  less than the measured ones, so a hit may win over its scan's grazing rays again
  (``per_cell``, ``p_occ`` 0.7 against ``p_free`` 0.4) without growing the walls, and the
  wall faces that grazing rays freed stay occupied (:func:`preset_values`).
* ``robust`` — the best stack for a scanner with range noise: the same, but a 0.1 m map that
  counts every ray (a noisy range does not grow the walls) but the scanner's lost returns (runs
  of up to 3 no-return rays between returns free nothing behind the wall they missed) and maps
  each ray up to 1.75 m only (the range noise grows with the range, and far hits land a cell
  off), frontier goals nearer their frontiers to suit that range (0.9 m, and a target counts
  as still there after a visit only when a candidate lies within 0.5 m of it), an ``explored``
  claim verified over a less inflated map first, A* paths over a 0.2 m
  inflation where 0.35 m closes every way, and a guard whose memory of occupied cells needs
  repeated hits and forgets cells seen free. Without noise it maps worse (grazing rays free
  wall faces) and, in warehouses, chases frontiers on the eroded faces of shelves.
"""

from __future__ import annotations

from types import MappingProxyType

from youbot_logs.config import Config, Scalar
from youbot_logs.errors import ConfigError

PRESETS: MappingProxyType[str, MappingProxyType[str, Scalar]] = MappingProxyType(
    {
        "seed": MappingProxyType({}),
        "best": MappingProxyType(
            {
                "explore.strategy": "frontier",
                "explore.frontier_info_weight": 0.3,
                "explore.frontier_period_s": 1.0,
                "explore.frontier_visit_limit": 0,
                "mapping.cells_per_m": 10,
                "mapping.update": "per_cell",
                "mapping.p_free": 0.48,
                "mapping.p_occ": 0.95,
                "mapping.hit_offset_m": 0.001,
                "mapping.min_chord_m": 0.05,
                "planner.kind": "astar",
                "control.mode": "holonomic",
                "control.guard": True,
                "control.speed": 0.8,
                "control.lookahead": 0.35,
            }
        ),
        "robust": MappingProxyType(
            {
                "explore.strategy": "frontier",
                "explore.frontier_info_weight": 0.3,
                "explore.frontier_period_s": 1.0,
                "explore.frontier_visit_limit": 0,
                "explore.frontier_verify_radius_m": 0.2,
                "explore.frontier_reach_m": 0.9,
                "explore.frontier_aside_radius_m": 0.5,
                "mapping.cells_per_m": 10,
                "mapping.update": "per_ray",
                "mapping.p_free": 0.4,
                "mapping.p_occ": 0.62,
                "mapping.hit_offset_m": 0.001,
                "mapping.dropout_max_rays": 3,
                "mapping.max_laser_range_m": 1.75,
                "mapping.min_chord_m": 0.05,
                "planner.kind": "astar",
                "planner.narrow_radius_m": 0.2,
                "control.mode": "holonomic",
                "control.guard": True,
                "control.guard_memory_p": 0.9,
                "control.guard_forget_p": 0.2,
                "control.speed": 0.8,
                "control.lookahead": 0.35,
            }
        ),
    }
)
"""Preset name -> ``{"section.key": value}``."""


NOISY_RANGES: MappingProxyType[str, str] = MappingProxyType({"best": "robust"})
"""Preset name -> the preset whose values it takes on a scanner with range noise."""

NOISY_WORLD: MappingProxyType[str, MappingProxyType[str, Scalar]] = MappingProxyType(
    {
        "best": MappingProxyType(
            {
                "localization.kind": "ekf",
                "localization.estimate_odometry_bias": True,
                "localization.structure_heading": True,
                "mapping.cells_per_m": 15,
                "mapping.smooth_rays": 10,
                "mapping.update": "per_cell",
                "mapping.p_free": 0.4,
                "mapping.p_occ": 0.7,
            }
        )
    }
)
"""Preset name -> the values it adds in a world profile other than ``ideal``."""

SMOOTH_TOLERANCE: MappingProxyType[str, float] = MappingProxyType(
    {"realistic": 0.06, "realistic_x2": 0.12}
)
"""World profile -> ``mapping.smooth_tol_m`` of a preset that smooths the scans there: twice
the scanner's range noise below 1 m (the URG-04LX's 30 mm, doubled in ``realistic_x2``)."""


def noisy_ranges(cfg: Config) -> bool:
    """The session's scanner has range noise: ``sensor.noise``, or a world profile other than
    ``ideal`` (every other profile is the URG-04LX's datasheet noise or a multiple of it)."""
    return bool(cfg.sensor.noise) or cfg.world.profile != "ideal"


def preset_values(name: str, session: Config | None = None) -> dict[str, Scalar]:
    """The values of preset ``name`` for a session whose configuration without the preset is
    ``session`` (its scanner and world decide, :data:`NOISY_RANGES` and :data:`NOISY_WORLD`);
    the plain values when ``session`` is None. An unknown name is a ConfigError."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r} (expected one of {', '.join(PRESETS)})")
    values = dict(PRESETS[name])
    if session is not None and name in NOISY_RANGES and noisy_ranges(session):
        values = dict(PRESETS[NOISY_RANGES[name]])
        if session.world.profile != "ideal":
            values.update(NOISY_WORLD.get(name, {}))
            tol = SMOOTH_TOLERANCE.get(session.world.profile)
            if tol is not None and int(values.get("mapping.smooth_rays", 0)) > 0:
                values["mapping.smooth_tol_m"] = tol
    return values


def apply_preset(cfg: Config, name: str, session: Config | None = None) -> Config:
    """``cfg`` with the values of preset ``name`` (for ``session``, :func:`preset_values`); an
    unknown name is a ConfigError."""
    return cfg.with_values(preset_values(name, session), source=f"--preset {name}")


def preset_config(name: str, session: Config | None = None) -> Config:
    """The defaults with preset ``name`` applied (for ``session``, :func:`preset_values`)."""
    return apply_preset(Config(), name, session)


__all__ = [
    "NOISY_RANGES",
    "NOISY_WORLD",
    "PRESETS",
    "SMOOTH_TOLERANCE",
    "apply_preset",
    "noisy_ranges",
    "preset_config",
    "preset_values",
]
