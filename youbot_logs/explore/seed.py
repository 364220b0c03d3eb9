"""The seed's target choice: a random known-free cell 3-4 m ahead, widening the cone when none."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from youbot_logs import pmath
from youbot_logs.cells import FREE
from youbot_logs.config import ExploreConfig
from youbot_logs.errors import ConfigError, InputError
from youbot_logs.frames import GridSpec


@dataclass(frozen=True)
class TargetChoice:
    """Outcome of one target choice."""

    found: bool
    target: tuple[float, float] | None
    """GPS centre of the chosen cell; None when nothing was found."""
    half_angle_deg: float
    """The half angle of the cone the target was drawn from (180 when nothing was found)."""
    candidates: int
    """Distinct known-free candidate cells the target was drawn from (0 when none)."""


def choose_target(
    classes: ArrayLike,
    spec: GridSpec,
    pose: ArrayLike,
    cfg: ExploreConfig,
    rng: np.random.Generator,
) -> TargetChoice:
    """The seed's choice of the next exploration target.

    1. A mesh of points around the robot at cell spacing (offsets ``k * resolution`` from the
       robot position, ``|k| <= ceil(d_max / resolution)``).
    2. Keep ``d_min < d < d_max`` and ``|wrap(atan2(dy, dx) - yaw)| <= half_angle``.
    3. Convert to cells, drop those off the map, deduplicate (sorted by ``(ix, iy)``), keep the
       cells whose class is ``FREE`` (``classes`` int8: FREE 0, OCCUPIED 1, UNKNOWN -1).
    4. Draw one uniformly (``rng.integers``, one draw per successful call, none otherwise) and
       return its cell centre in GPS.

    None found: the half angle grows by ``widen_deg`` and step 2 is retried, up to 180 deg (the
    full circle); still none: ``found`` False. Deterministic given ``rng``'s state.
    """
    cls = np.asarray(classes)
    if cls.shape != spec.shape:
        raise InputError(f"classes has shape {cls.shape}, the grid is {spec.shape}")
    if not np.issubdtype(cls.dtype, np.integer):
        raise InputError(f"classes must be an integer class array, got dtype {cls.dtype}")
    p = np.asarray(pose, dtype=np.float64).reshape(-1)
    if p.size != 3 or not np.all(np.isfinite(p)):
        raise InputError(f"pose must be a finite (x, y, yaw), got {pose!r}")
    if not cfg.widen_deg > 0.0:
        raise ConfigError(f"explore.widen_deg = {cfg.widen_deg} must be positive")
    x, y, yaw = (float(v) for v in p)

    n = math.ceil(cfg.d_max / spec.resolution)
    k = np.arange(-n, n + 1, dtype=np.float64) * spec.resolution
    ox, oy = (a.ravel() for a in np.meshgrid(k, k))
    d = pmath.hypot_array(ox, oy)
    ring = (d > cfg.d_min) & (d < cfg.d_max)
    ox, oy = ox[ring], oy[ring]
    bearing = np.abs((pmath.atan2_array(oy, ox) - yaw + math.pi) % (2.0 * math.pi) - math.pi)
    cells = spec.gps_to_cell(np.stack([x + ox, y + oy], axis=1))
    inside = spec.contains(cells)
    cells, bearing = cells[inside], bearing[inside]

    half = min(float(cfg.half_angle_deg), 180.0)
    while True:
        sel = cells[bearing <= math.radians(half)] if half < 180.0 else cells
        cand = np.unique(sel, axis=0) if sel.shape[0] else sel
        if cand.shape[0]:
            cand = cand[cls[cand[:, 1], cand[:, 0]] == FREE]
        if cand.shape[0]:
            pick = cand[int(rng.integers(0, cand.shape[0]))]
            cx, cy = (float(v) for v in spec.cell_to_gps(pick))
            return TargetChoice(True, (cx, cy), half, int(cand.shape[0]))
        if half >= 180.0:
            return TargetChoice(False, None, 180.0, 0)
        half = min(half + cfg.widen_deg, 180.0)


__all__ = ["FREE", "TargetChoice", "choose_target"]
