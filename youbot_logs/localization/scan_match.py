"""Correlative scan matching: correct a predicted pose against the current map.

The map's occupied cells are blurred into a look-up table (:func:`lookup_table`): each cell holds
``exp(-d² / 2σ²)`` for the distance ``d`` to the nearest occupied cell within ``3σ`` (a grey
dilation of the occupied cells by a Gaussian, as in Olson's real-time correlative matcher and
Cartographer's). :func:`match` places a scan's hit points at every candidate pose of a window
around the prediction — translations ``k · step_m`` and rotations ``k · step_rad`` — scores each
by the mean table value under the points (bilinear), keeps the best, and repeats around it with
the steps halved (coarse to fine) ``levels`` times. An exhaustive search cannot fall into a local
optimum inside its window, which Gauss–Newton on a smoothed map (Hector SLAM) can when the
prediction is off by more than the blur; its cost is bounded and known in advance.

The prediction wins ties, so a scan that matches nothing better (a corridor along its axis, a
map still empty) leaves the pose where odometry put it. A match whose score is below
``min_score`` is refused (:attr:`Match.accepted` false): too little of the scan lies on walls the
map knows for the correction to be trusted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import _numba_init, pmath
from youbot_logs.cells import OCCUPIED
from youbot_logs.errors import InputError
from youbot_logs.frames import GridSpec, wrap_angle
from youbot_logs.localization import _kernels

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class LookupTable:
    """The blurred map a scan is scored on (indexed ``[iy, ix]`` like the map)."""

    values: F64
    spec: GridSpec
    sigma_m: float

    def to_grid(self, x: float, y: float) -> tuple[float, float]:
        """World ``(x, y)`` in continuous table units (cell ``i`` covers ``[i, i + 1)``)."""
        cx, cy = self.spec.corner
        n = self.spec.cells_per_m
        return ((x - cx) * n, (y - cy) * n)

    def score(self, points: ArrayLike, pose: tuple[float, float, float]) -> float:
        """Mean table value under base-frame ``points`` placed at ``pose`` (no search)."""
        p = _points(points)
        gx, gy = self.to_grid(pose[0], pose[1])
        out = _kernels.search(
            self.values,
            p[:, 0].copy(),
            p[:, 1].copy(),
            gx,
            gy,
            pose[2],
            float(self.spec.cells_per_m),
            0,
            0.0,
            0,
            0.0,
        )
        return float(out[3])


@dataclass(frozen=True)
class MatchWindow:
    """The search window and its resolution (metres, radians)."""

    xy_m: float = 0.2
    """Half-width of the translation window."""
    yaw_rad: float = 0.1
    """Half-width of the rotation window."""
    step_m: float = 0.05
    """Translation step of the coarsest level."""
    step_rad: float = 0.02
    """Rotation step of the coarsest level."""
    levels: int = 3
    """Refinements after the coarse search, each with the steps halved over a window of one step
    of the level before."""
    min_score: float = 0.3
    """Mean table value a match needs to be accepted."""
    refine_steps: int = 2
    """Steps each side of the best pose that a refinement level tries (with its halved step)."""

    def __post_init__(self) -> None:
        for name in ("xy_m", "yaw_rad", "step_m", "step_rad"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise InputError(f"scan matching: {name} must be a finite number >= 0, got {v}")
        if (self.step_m == 0.0 and self.xy_m > 0.0) or (
            self.step_rad == 0.0 and self.yaw_rad > 0.0
        ):
            raise InputError("scan matching: a window needs a positive step")
        if self.levels < 0:
            raise InputError(f"scan matching: levels must be >= 0, got {self.levels}")
        if self.refine_steps < 1:
            raise InputError(f"scan matching: refine_steps must be >= 1, got {self.refine_steps}")


@dataclass(frozen=True)
class Match:
    """The corrected pose (or the prediction, when not accepted) and how well the scan fits."""

    x: float
    y: float
    yaw: float
    score: float
    """Mean table value at the best pose (0: on nothing the map knows, 1: on walls)."""
    prior_score: float
    """The same at the prediction."""
    accepted: bool
    points: int

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.yaw)


def _points(points: ArrayLike) -> F64:
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise InputError(f"scan matching: expected (N, 2) points, got shape {p.shape}")
    return p


def lookup_table(classes: NDArray[np.int8], spec: GridSpec, sigma_m: float = 0.05) -> LookupTable:
    """The look-up table of a map's classes (occupied cells blurred by ``sigma_m``)."""
    if not (math.isfinite(sigma_m) and sigma_m > 0.0):
        raise InputError(f"scan matching: sigma must be positive, got {sigma_m}")
    if classes.shape != spec.shape:
        raise InputError(f"scan matching: map of shape {classes.shape}, spec {spec.shape}")
    radius = max(1, math.ceil(3.0 * sigma_m * spec.cells_per_m))
    k = np.arange(-radius, radius + 1, dtype=np.float64) / spec.cells_per_m
    d2 = k[None, :] * k[None, :] + k[:, None] * k[:, None]
    kernel = pmath.exp_array(-d2 / (2.0 * sigma_m * sigma_m))
    _numba_init.start_target()
    values = _kernels.stamp(np.ascontiguousarray(classes == OCCUPIED), kernel, radius)
    return LookupTable(values=values, spec=spec, sigma_m=float(sigma_m))


def match(
    table: LookupTable,
    points: ArrayLike,
    prior: tuple[float, float, float],
    window: MatchWindow = MatchWindow(),
) -> Match:
    """The pose in ``window`` around ``prior`` where the base-frame hit ``points`` fit the map
    best (module docstring)."""
    p = _points(points)
    px, py = p[:, 0].copy(), p[:, 1].copy()
    n = float(table.spec.cells_per_m)
    x, y, yaw = (float(v) for v in prior)
    xy_m, yaw_rad = window.xy_m, window.yaw_rad
    step_m, step_rad = window.step_m, window.step_rad
    gx, gy = table.to_grid(x, y)
    prior_score = _kernels.search(table.values, px, py, gx, gy, yaw, n, 0, 0.0, 0, 0.0)[3]
    # the coarse level: whole-cell translations, each point in the cell it falls in
    step_cells = max(1, round(step_m * n))
    step_m = step_cells / n
    steps_xy = round(xy_m / step_m)
    steps_yaw = round(yaw_rad / step_rad) if step_rad > 0.0 else 0
    kx, ky, ka, score = _kernels.coarse(
        table.values, px, py, gx, gy, yaw, n, steps_xy, step_cells, steps_yaw, step_rad
    )
    x, y, yaw = x + kx * step_m, y + ky * step_m, wrap_angle(yaw + ka * step_rad)
    # the refinements: bilinear, the steps halved over one step of the level before
    for _ in range(window.levels):
        step_m, step_rad = step_m / 2.0, step_rad / 2.0
        gx, gy = table.to_grid(x, y)
        r = window.refine_steps
        dx, dy, dyaw, score = _kernels.search(
            table.values, px, py, gx, gy, yaw, n, r, step_m, r if step_rad > 0.0 else 0, step_rad
        )
        x, y, yaw = x + dx, y + dy, wrap_angle(yaw + dyaw)
    accepted = len(p) > 0 and score >= window.min_score
    if not accepted:
        x, y, yaw = (float(v) for v in prior)
        score = prior_score
    return Match(
        x=x,
        y=y,
        yaw=yaw,
        score=float(score),
        prior_score=float(prior_score),
        accepted=bool(accepted),
        points=len(p),
    )


__all__ = ["LookupTable", "Match", "MatchWindow", "lookup_table", "match"]
