"""Log-odds levels: the int16 quantization of the occupancy grid (MATLAB ``occupancyMap`` style).

A cell stores an integer *level* ``L`` in ``int16``; its log-odds is ``L * LOGODDS_SCALE`` with
``LOGODDS_SCALE = logit(0.999) / 32767``, so the saturation limits of the seed (0.001, 0.999) are
the levels -32767 and +32767 and an untouched cell (level 0) is exactly p = 0.5. Integrating an
observation of probability ``p`` adds ``level(p) = round(logit(p) / LOGODDS_SCALE)`` levels, then
clamps to ``[level(p_min), level(p_max)]`` — after every single addition.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from youbot_logs import pmath
from youbot_logs.config import MappingConfig
from youbot_logs.errors import ConfigError


def logit(p: float) -> float:
    """``log(p / (1 - p))``."""
    return pmath.log(p / (1.0 - p))


LOGODDS_SCALE: float = logit(0.999) / 32767.0
"""Log-odds per int16 level."""

LEVEL_LIMIT: int = 32767
"""Largest magnitude a level may take (the levels of 0.001 and 0.999)."""


def logodds_level(p: float) -> int:
    """Levels integrated by an observation of probability ``p`` (``0 < p < 1``).

    ``round(logit(p) / LOGODDS_SCALE)`` with Python's ``round`` (ties to even, never reached in
    practice); ``logodds_level(0.5) == 0``.
    """
    if not 0.0 < p < 1.0:
        raise ConfigError(f"probability {p} must lie strictly between 0 and 1")
    return round(logit(p) / LOGODDS_SCALE)


class Levels(NamedTuple):
    """The integer updates and saturation limits derived from a :class:`MappingConfig`."""

    free: int
    """Added to every traversed cell (``p_free``)."""
    end: int
    """Added to every endpoint cell (``p_end``)."""
    occ: int
    """Added to the endpoint cell of a ray that hit something (``p_occ``)."""
    lo: int
    """Lower saturation level (``p_min``)."""
    hi: int
    """Upper saturation level (``p_max``)."""


def levels_for(cfg: MappingConfig) -> Levels:
    """The :class:`Levels` of ``cfg``; :class:`ConfigError` if they do not fit the int16 grid."""
    for name in ("p_free", "p_end", "p_occ", "p_min", "p_max"):
        p = getattr(cfg, name)
        if not (isinstance(p, float | int) and 0.0 < p < 1.0):
            raise ConfigError(f"mapping.{name} = {p!r} must lie strictly between 0 and 1")
    if not cfg.p_min < 0.5 < cfg.p_max:
        raise ConfigError("mapping.p_min and mapping.p_max must satisfy p_min < 0.5 < p_max")
    lv = Levels(
        free=logodds_level(cfg.p_free),
        end=logodds_level(cfg.p_end),
        occ=logodds_level(cfg.p_occ),
        lo=logodds_level(cfg.p_min),
        hi=logodds_level(cfg.p_max),
    )
    if lv.lo < -LEVEL_LIMIT or lv.hi > LEVEL_LIMIT:
        raise ConfigError(
            f"mapping.p_min = {cfg.p_min} / mapping.p_max = {cfg.p_max} fall outside the int16 "
            "log-odds range [0.001, 0.999]"
        )
    return lv


def level_to_probability(level: float) -> float:
    """Probability of a cell at ``level`` (0 -> exactly 0.5)."""
    return 1.0 / (1.0 + pmath.exp(-level * LOGODDS_SCALE))


@functools.cache
def probability_table() -> NDArray[np.float64]:
    """:func:`level_to_probability` of every int16 level, indexed by ``level + 32768`` (read-only).

    One portable ``exp`` per level, computed once per process; the map's probability view is a
    lookup in it.
    """
    levels = np.arange(-32768, 32768, dtype=np.float64)
    table = 1.0 / (1.0 + pmath.exp_array(-levels * LOGODDS_SCALE))
    table.setflags(write=False)
    return table


@functools.cache
def ros_table() -> NDArray[np.int8]:
    """The ``nav_msgs/OccupancyGrid`` value of every int16 level, indexed by ``level + 32768``
    (read-only): ``rint(p * 100)``, at most 49 for a free level, at least 51 for an occupied
    one, -1 for level 0 (:meth:`OccupancyGrid.to_ros` is a lookup in it)."""
    lvl = np.arange(-32768, 32768, dtype=np.int32)
    v = np.rint(probability_table() * 100.0).astype(np.int16)
    v = np.where(lvl < 0, np.minimum(v, 49), v)
    v = np.where(lvl > 0, np.maximum(v, 51), v)
    v = np.where(lvl == 0, -1, v)
    table: NDArray[np.int8] = v.astype(np.int8)
    table.setflags(write=False)
    return table


__all__ = [
    "LEVEL_LIMIT",
    "LOGODDS_SCALE",
    "Levels",
    "level_to_probability",
    "levels_for",
    "logit",
    "logodds_level",
    "probability_table",
    "ros_table",
]
