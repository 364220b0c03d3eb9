"""The stack's localization (``localization.kind``): the pose the stack maps and plans with.

One :class:`Localizer` is fed, at each control step, the odometry pose and (when one came) the
absolute fix, both as the log holds them; then, at a scan step with ``scan_match``, the scan
and the map as it is before that scan is inserted. The recorder and the replay feed it the same
values in the same order, so a replay re-makes the estimate bit for bit.

- ``gps``: the estimate is the latest fix, held between fixes (the TRS project's exact GPS when
  the fix comes every step);
- ``truth``: the estimate is the true pose, given as an exact fix at every step (its caller
  feeds it the simulator's pose, or a log's ``/ground_truth/pose``): the ``gps`` kind held to
  no fix but the truth;
- ``ekf``: :mod:`.ekf`'s filter, predicted by each odometry increment (the motion between two
  consecutive odometry poses, in the base frame), corrected by each fix;
- with ``estimate_odometry_bias``, the EKF of both kinds is :class:`.ekf.BiasedState`'s: it
  also estimates the odometry's scale errors and yaw drift from the fixes (a match corrects the
  pose but teaches the biases nothing), and predicts with the odometry corrected by them;
- with ``structure_heading`` (``ekf``, ``scan_match``), at each scan first the structure
  heading (:mod:`.heading`): the yaw the scan's walls give in a building whose walls meet at
  right angles, a yaw-only measurement that keeps no state;
- ``scan_match``: the EKF, and at each scan a correlative match (:mod:`.scan_match`) from the
  EKF's estimate against the current map, used as a further fix of standard deviations
  ``match_sigma_m`` / ``match_sigma_rad`` when its score reaches ``match_min_score``.

The matcher keeps a map of its own (:meth:`add_scan`): every cell of the ``match_cells_per_m``
grid that a return of an earlier scan fell in (taken at the pose the stack used), and its look-up
table, to which each newly hit cell adds its kernel (a grey dilation is a maximum, so adding
cells one by one gives the values a rebuild from all the hits gives). The stack's occupancy map
is too coarse for a match at its 5 cells/m, and this one costs a bit per cell in a checkpoint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from youbot_logs import _numba_init, pmath
from youbot_logs.config import LocalizationConfig
from youbot_logs.errors import InputError
from youbot_logs.frames import GridSpec, body_increment, compose, wrap_angle
from youbot_logs.localization import _kernels
from youbot_logs.localization.ekf import (
    N_STATE,
    BiasedState,
    EkfNoise,
    EkfState,
    Mat3,
    inverse,
    predict,
    predict_biased,
    update_fix,
    update_fix_biased,
    update_yaw,
    update_yaw_biased,
)
from youbot_logs.localization.heading import structure_heading, yaw_of
from youbot_logs.localization.scan_match import LookupTable, MatchWindow, match

F64 = NDArray[np.float64]
Pose = tuple[float, float, float]
FLOOR_XY = 0.005
"""Standard deviation given to an exact fix (the ideal world's), m: the filter needs one > 0."""
FLOOR_YAW = 0.002
"""The same for its heading, rad."""
NEEDS_ODOMETRY = ("ekf", "scan_match")
"""Kinds that need the odometry (a log's ``/odom``)."""
HOLDS_FIX = ("gps", "truth")
"""Kinds whose estimate is the latest fix, held (no filter, no covariance)."""
GATE = 11.34
"""The chi-square value of 3 degrees of freedom at 99 %: a match beyond it is refused."""
HEADING_GATE = 9.0
"""A structure heading beyond 3 standard deviations of the innovation is refused."""


@dataclass
class LocalizerState:
    """What a checkpoint holds of a :class:`Localizer` (the table is re-made from the map)."""

    estimate: Pose
    cov: tuple[float, ...]
    odom: Pose | None
    matches: int
    refused: int
    hits: NDArray[np.bool_]
    full: tuple[float, ...] = ()
    """With the odometry's biases estimated: the four biases, then the 7 × 7 covariance."""


class Localizer:
    """The estimate of ``cfg.kind`` on a map of geometry ``spec`` (module docstring);
    ``fix_xy_m`` / ``fix_yaw_rad`` are the fix's standard deviations (0: an exact fix), ``noise``
    the odometry's per-step noise as the EKF models it."""

    def __init__(
        self,
        cfg: LocalizationConfig,
        spec: GridSpec,
        fix_xy_m: float,
        fix_yaw_rad: float,
        noise: EkfNoise | None = None,
        bias_sigma: tuple[float, float, float, float] | None = None,
    ) -> None:
        self.cfg = cfg
        self.kind = cfg.kind
        self.bias_sigma = (
            bias_sigma
            if bias_sigma is not None and cfg.estimate_odometry_bias and cfg.kind in NEEDS_ODOMETRY
            else None
        )
        """The odometry biases' prior standard deviations when they are estimated (else None:
        the 3-state filter)."""
        self.full: BiasedState | None = None
        """The augmented filter's state (:attr:`bias_sigma` set), of which :attr:`state` is the
        pose part."""
        spec = GridSpec(spec.origin_pos, spec.size_m, cfg.match_cells_per_m)
        self.spec = spec
        """The matcher's own grid: the map's extent at ``match_cells_per_m``."""
        cov = [0.0] * 36
        cov[0] = cov[7] = float(fix_xy_m) * float(fix_xy_m)
        cov[35] = float(fix_yaw_rad) * float(fix_yaw_rad)
        self.fix_cov6 = tuple(cov)
        """The fix's noise as a 6 x 6 covariance (x, y, z, roll, pitch, yaw), row by row."""
        self.fix_xy = max(float(fix_xy_m), FLOOR_XY)
        self.fix_yaw = max(float(fix_yaw_rad), FLOOR_YAW)
        self.noise = EkfNoise() if noise is None else noise
        """The EKF's process noise (the odometry's per-step figures)."""
        self.state: EkfState | None = None
        self.odom: Pose | None = None
        self.matches = 0
        """Scans whose match was used."""
        self.heading_on = cfg.structure_heading and cfg.kind in NEEDS_ODOMETRY
        """Whether scans correct the yaw by their walls (``structure_heading``, a filter)."""
        self.walls_rad = math.radians(cfg.structure_walls_deg)
        self.refused = 0
        """Scans whose match scored below ``match_min_score``."""
        self.window = MatchWindow(
            xy_m=cfg.match_xy_m,
            yaw_rad=cfg.match_yaw_rad,
            step_m=1.0 / spec.cells_per_m,
            step_rad=max(cfg.match_yaw_rad / 4.0, 1e-3),
            levels=2,
            min_score=cfg.match_min_score,
            refine_steps=1,
        )
        self.sigma_m = 1.0 / spec.cells_per_m
        """The look-up table's blur: one cell of the matcher's grid."""
        self.radius = max(1, math.ceil(3.0 * self.sigma_m * spec.cells_per_m))
        k = np.arange(-self.radius, self.radius + 1, dtype=np.float64) / spec.cells_per_m
        d2 = k[None, :] * k[None, :] + k[:, None] * k[:, None]
        self._kernel = pmath.exp_array(-d2 / (2.0 * self.sigma_m * self.sigma_m))
        self.hits = np.zeros(spec.shape if self.kind == "scan_match" else (0, 0), dtype=np.bool_)
        """The matcher's map: the cells any return of a scan so far fell in."""
        self.mapped = False
        """Whether any cell of :attr:`hits` is set."""
        self._table = np.zeros(self.hits.shape, dtype=np.float64)

    # -- the estimate --------------------------------------------------------------------------

    @property
    def pose(self) -> Pose:
        assert self.state is not None, "the localizer has not started"
        return self.state.pose

    @property
    def covariance(self) -> tuple[float, ...]:
        """The estimate's 3 x 3 covariance, row by row (zeros for ``gps``)."""
        assert self.state is not None
        return tuple(self.state.cov) if self.kind not in HOLDS_FIX else (0.0,) * 9

    def step(self, odom: Pose | None, fix: Pose | None) -> Pose:
        """One control step: the odometry pose now (None: no odometry) and a fix if one came
        (the first step needs one)."""
        if self.state is None:
            if fix is None:
                raise ValueError("the first localization step needs a fix")
            self.state = EkfState.at(fix[0], fix[1], fix[2], self.fix_xy, self.fix_yaw)
            if self.bias_sigma is not None:
                self.full = BiasedState.at(
                    fix[0], fix[1], fix[2], self.fix_xy, self.fix_yaw, self.bias_sigma
                )
                self.state = self.full.pose_state()
            self.odom = odom
            return self.state.pose
        if self.kind in HOLDS_FIX:
            if fix is not None:
                self.state = EkfState(fix[0], fix[1], fix[2], self.state.cov)
                self.odom = odom  # the odometry when the held fix came (:meth:`ahead`)
            return self.state.pose
        if odom is not None and self.odom is not None:
            dx, dy, dyaw = body_increment(self.odom, odom)
            if self.full is not None:
                self.full = predict_biased(self.full, dx, dy, dyaw, self.noise)
                self.state = self.full.pose_state()
            else:
                self.state = predict(self.state, dx, dy, dyaw, self.noise)
        self.odom = odom
        if fix is not None:
            self._update(fix[0], fix[1], fix[2], self.fix_xy, self.fix_yaw)
        return self.state.pose

    def _update(
        self,
        x: float,
        y: float,
        yaw: float,
        sigma_xy: float,
        sigma_yaw: float,
        learn: bool = True,
    ) -> None:
        """The filter corrected by a full-pose fix (or a match) of these deviations; ``learn``:
        the correction moves the odometry biases too (a fix does, a match does not: its error
        follows the map's, drawn at the poses before)."""
        assert self.state is not None
        if self.full is not None:
            self.full = update_fix_biased(self.full, x, y, yaw, sigma_xy, sigma_yaw, learn)
            self.state = self.full.pose_state()
        else:
            self.state = update_fix(self.state, x, y, yaw, sigma_xy, sigma_yaw)

    @property
    def odometry_bias(self) -> tuple[float, float, float, float] | None:
        """The estimated odometry biases (forward, lateral, yaw scale errors; yaw drift per
        metre), or None when they are not estimated."""
        return None if self.full is None else self.full.bias

    def ahead(self, odom: Pose | None) -> Pose:
        """Where the base is now by the freshest inputs: for ``gps``, the held fix moved on by
        the odometry increment since the fix came (``odom``: the odometry pose now); the
        estimate itself for the other kinds (they predict with every increment already), or
        without odometry. The collision guard checks its sweeps from here: between two fixes
        of a 5 Hz GPS the fix is up to three 0.05 s control periods old, 0.12 m at 0.8 m/s."""
        pose = self.pose
        if self.kind != "gps" or odom is None or self.odom is None:
            return pose
        inc = body_increment(self.odom, odom)
        if inc == (0.0, 0.0, 0.0):
            return pose
        x, y, yaw = compose(pose, inc)
        return (x, y, wrap_angle(yaw))

    @property
    def uses_scans(self) -> bool:
        """Whether :meth:`correct` takes the scans: ``scan_match``, or a filter with
        ``structure_heading``."""
        return self.kind == "scan_match" or self.heading_on

    def correct(self, ranges: F64, cos_a: F64, sin_a: F64) -> Pose:
        """The estimate corrected by the scan (``ranges``, ``+inf`` = no return; the rays' cos
        / sin): with ``structure_heading``, its yaw by the scan's walls (:meth:`_heading`);
        then, for ``scan_match``, the pose by a match against the table of the map so far."""
        assert self.state is not None
        if self.heading_on:
            self._heading(ranges, cos_a, sin_a)
        if self.kind != "scan_match" or not self.mapped:
            return self.state.pose
        stride = self.cfg.match_stride
        r = ranges[::stride]
        hit = np.isfinite(r) & (r <= self.cfg.match_range_m)
        if not np.any(hit):
            self.refused += 1
            return self.state.pose
        pts = np.empty((int(hit.sum()), 2), dtype=np.float64)
        pts[:, 0] = r[hit] * cos_a[::stride][hit]
        pts[:, 1] = r[hit] * sin_a[::stride][hit]
        table = LookupTable(self._table, self.spec, self.sigma_m)
        m = match(table, pts, self.state.pose, self.window)
        if not m.accepted or not self._plausible(m.x, m.y, m.yaw):
            self.refused += 1
            return self.state.pose
        self.matches += 1
        self._update(m.x, m.y, m.yaw, self.cfg.match_sigma_m, self.cfg.match_sigma_rad, False)
        return self.state.pose

    def _heading(self, ranges: F64, cos_a: F64, sin_a: F64) -> None:
        """The yaw corrected by the structure heading of the scan (:mod:`.heading`), a
        measurement of standard deviation ``structure_sigma_rad`` that teaches the odometry
        biases nothing; none when the scan shows no wall long enough, or when its heading lies
        beyond 3 standard deviations of the innovation."""
        assert self.state is not None
        h = structure_heading(ranges, cos_a, sin_a)
        if h is None:
            return
        sigma = self.cfg.structure_sigma_rad
        z = yaw_of(h, self.walls_rad, self.state.yaw)
        e = wrap_angle(z - self.state.yaw)
        if e * e > HEADING_GATE * (self.state.cov[8] + sigma * sigma):
            return
        if self.full is not None:
            self.full = update_yaw_biased(self.full, z, sigma, learn=False)
            self.state = self.full.pose_state()
        else:
            self.state = update_yaw(self.state, z, sigma)

    @property
    def settled(self) -> bool:
        """Whether the estimate is as certain as a match (its position and yaw standard
        deviations within ``match_sigma_m`` / ``match_sigma_rad``): only then do scans join the
        matcher's map, so that the map is not drawn at the first fixes' error (a map rotated
        by the first heading's error would hold every later match to it)."""
        assert self.state is not None
        p = self.state.cov
        sm, sr = self.cfg.match_sigma_m, self.cfg.match_sigma_rad
        return max(p[0], p[4]) <= sm * sm and p[8] <= sr * sr

    def _plausible(self, x: float, y: float, yaw: float) -> bool:
        """The chi-square gate of a match as a fix: its Mahalanobis distance to the estimate,
        with the estimate's and the match's covariance, is within :data:`GATE` (a match that
        would move the pose further than both allow is taken for a mismatch)."""
        assert self.state is not None
        sm, sr = self.cfg.match_sigma_m, self.cfg.match_sigma_rad
        p = self.state.cov
        s_: Mat3 = (
            p[0] + sm * sm,
            p[1],
            p[2],
            p[3],
            p[4] + sm * sm,
            p[5],
            p[6],
            p[7],
            p[8] + sr * sr,
        )
        e = (x - self.state.x, y - self.state.y, wrap_angle(yaw - self.state.yaw))
        try:
            inv = inverse(s_)
        except InputError:
            return False
        d2 = 0.0
        for i in range(3):
            for j in range(3):
                d2 += e[i] * inv[3 * i + j] * e[j]
        return d2 <= GATE

    # -- the matcher's map ----------------------------------------------------------------

    def add_scan(self, pose: Pose, ranges: F64, cos_a: F64, sin_a: F64) -> None:
        """The scan taken at ``pose`` (the pose the stack used) joins the matcher's map: the
        cells of its returns are marked hit, and the look-up table follows where they lie
        (``scan_match`` only)."""
        if self.kind != "scan_match" or not self.settled:
            return
        s, c = pmath.sincos(pose[2])
        cx, cy = self.spec.corner
        _numba_init.start_target()
        if _kernels.add_hits(
            self.hits,
            self._table,
            self._kernel,
            self.radius,
            np.ascontiguousarray(ranges, dtype=np.float64),
            np.ascontiguousarray(cos_a, dtype=np.float64),
            np.ascontiguousarray(sin_a, dtype=np.float64),
            float(self.cfg.match_range_m),
            (float(pose[0]), float(pose[1]), s, c),
            (float(cx), float(cy), float(self.spec.cells_per_m)),
        ):
            self.mapped = True

    def _rebuild(self) -> None:
        """The look-up table re-made from the hits."""
        _numba_init.start_target()
        self._table = _kernels.stamp(np.ascontiguousarray(self.hits), self._kernel, self.radius)

    # -- checkpoints ---------------------------------------------------------------------------

    def save(self) -> LocalizerState:
        assert self.state is not None
        return LocalizerState(
            estimate=self.state.pose,
            cov=tuple(self.state.cov),
            odom=self.odom,
            matches=self.matches,
            refused=self.refused,
            hits=self.hits.copy(),
            full=() if self.full is None else (*self.full.bias, *self.full.cov),
        )

    def load(self, st: LocalizerState) -> None:
        """Back to a saved state (the table re-made from its hits)."""
        x, y, yaw = (float(v) for v in st.estimate)
        c = tuple(float(v) for v in st.cov)
        if len(c) != 9:
            raise ValueError("a localizer covariance has 9 values")
        self.state = EkfState(x, y, yaw, c)  # type: ignore[arg-type]
        full = tuple(float(v) for v in st.full)
        if (len(full) != 0) != (self.bias_sigma is not None):
            raise ValueError("the localizer's odometry biases are not the configuration's")
        if full:
            if len(full) != 4 + N_STATE * N_STATE:
                raise ValueError("a localizer's biased state has 53 values")
            self.full = BiasedState(x, y, yaw, full[:4], full[4:])  # type: ignore[arg-type]
            if self.full.pose_state() != self.state:
                raise ValueError("the localizer's biased state is not its estimate")
        self.odom = (
            None if st.odom is None else (float(st.odom[0]), float(st.odom[1]), float(st.odom[2]))
        )
        self.matches, self.refused = int(st.matches), int(st.refused)
        hits = np.asarray(st.hits, dtype=np.bool_)
        if hits.shape != self.hits.shape:
            raise ValueError("the matcher's map has another shape")
        self.hits = hits.copy()
        self.mapped = bool(np.any(hits))
        self._rebuild()


__all__ = ["HOLDS_FIX", "NEEDS_ODOMETRY", "Localizer", "LocalizerState"]
