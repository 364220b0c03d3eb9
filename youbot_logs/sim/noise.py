"""World profiles: how imperfect the simulated sensors are (numpy only, no pybullet).

A profile (``world.profile``) names one set of figures for the three inputs of localization:

* the **Hokuyo URG-04LX**: Gaussian range noise of 30 mm below 1 m and 3 % of the range beyond
  (the datasheet's accuracy, taken as one standard deviation; :func:`~.sensors.range_noise`),
  and max-range dropouts: a return lost (``+inf``) with a small probability, larger on surfaces
  seen at a grazing angle (:func:`dropouts`);
* the **youBot's wheel odometry** (:class:`Odometer`): per session a systematic scale error of
  the forward, lateral and yaw increments and a yaw bias per metre driven, drawn once; per
  control step white noise that grows with the motion, larger sideways (mecanum rollers slip);
* a **GPS-like absolute fix** (:func:`fix_every`, :func:`~.sensors.gps_noise`): position and
  heading with their own noise, at their own rate.

``ideal`` is the TRS project's world: exact ranges, exact odometry (the odometry frame is the
world frame) and an exact fix at every control step. Every draw comes from the session's seeded
generators (:mod:`youbot_logs.rng`), so a profile's noise repeats bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from youbot_logs import pmath
from youbot_logs.config import Config
from youbot_logs.errors import ConfigError
from youbot_logs.frames import GridSpec, wrap_angle
from youbot_logs.localization.ekf import EkfNoise
from youbot_logs.localization.localizer import Localizer
from youbot_logs.rng import standard_normal

F64 = NDArray[np.float64]
I64 = NDArray[np.intp]
Pose = tuple[float, float, float]


@dataclass(frozen=True)
class WorldProfile:
    """The figures of one world profile (standard deviations unless said otherwise)."""

    name: str
    range_noise: float = 0.0
    """Scale of the URG-04LX range noise (1: the datasheet's 30 mm / 3 %; 0: exact ranges)."""
    dropout: float = 0.0
    """Probability that a return is lost (reads as no return), any surface."""
    dropout_oblique: float = 0.0
    """Further probability of a lost return on a surface hit beyond ``oblique_deg``."""
    oblique_deg: float = 75.0
    """Incidence angle (from the surface normal) beyond which a surface counts as oblique."""
    odom_scale_fwd: float = 0.0
    """Per session: the forward increments' scale error (a wheel radius off by this much)."""
    odom_scale_lat: float = 0.0
    """Per session: the lateral increments' scale error (mecanum rollers)."""
    odom_scale_yaw: float = 0.0
    """Per session: the yaw increments' scale error (the wheel base's effective size)."""
    odom_yaw_bias_per_m: float = 0.0
    """Per session: a yaw drift per metre driven, rad/m."""
    odom_fwd_per_m: float = 0.0
    """Per step: forward noise per metre driven forward."""
    odom_lat_per_m: float = 0.0
    """Per step: lateral noise per metre driven sideways."""
    odom_lat_per_fwd_m: float = 0.0
    """Per step: lateral noise per metre driven forward."""
    odom_yaw_per_rad: float = 0.0
    """Per step: yaw noise per radian turned."""
    odom_yaw_per_m: float = 0.0
    """Per step: yaw noise per metre driven."""
    fix_rate_hz: float = 0.0
    """Rate of the absolute fix (0: every control step)."""
    fix_xy_m: float = 0.0
    """The fix's position noise, m."""
    fix_yaw_rad: float = 0.0
    """The fix's heading noise, rad."""

    @property
    def ideal(self) -> bool:
        return self.name == "ideal"

    @property
    def odometry_exact(self) -> bool:
        return all(
            getattr(self, k) == 0.0
            for k in (
                "odom_scale_fwd",
                "odom_scale_lat",
                "odom_scale_yaw",
                "odom_yaw_bias_per_m",
                "odom_fwd_per_m",
                "odom_lat_per_m",
                "odom_lat_per_fwd_m",
                "odom_yaw_per_rad",
                "odom_yaw_per_m",
            )
        )

    def scaled(self, name: str, factor: float) -> WorldProfile:
        """This profile with every noise figure (not the rates or angles) times ``factor``."""
        keep = ("name", "oblique_deg", "fix_rate_hz")
        values = {k: getattr(self, k) * factor for k in self.__dataclass_fields__ if k not in keep}
        return replace(self, name=name, **values)


REALISTIC = WorldProfile(
    name="realistic",
    range_noise=1.0,
    dropout=0.002,
    dropout_oblique=0.1,
    oblique_deg=75.0,
    odom_scale_fwd=0.01,
    odom_scale_lat=0.03,
    odom_scale_yaw=0.02,
    odom_yaw_bias_per_m=0.005,
    odom_fwd_per_m=0.02,
    odom_lat_per_m=0.05,
    odom_lat_per_fwd_m=0.01,
    odom_yaw_per_rad=0.02,
    odom_yaw_per_m=0.01,
    fix_rate_hz=5.0,
    fix_xy_m=0.02,
    fix_yaw_rad=0.057,
)
"""docs/configuration.md#world-profiles gives each figure's source."""

PROFILES: dict[str, WorldProfile] = {
    "ideal": WorldProfile(name="ideal"),
    "realistic": REALISTIC,
    "realistic_x2": REALISTIC.scaled("realistic_x2", 2.0),
}


def profile(name: str) -> WorldProfile:
    """The profile called ``name``; ConfigError (one line) for an unknown one."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ConfigError(
            f"world profile {name!r} does not exist (known: {', '.join(PROFILES)})"
        ) from None


def localizer_for(cfg: Config, recorded: Config, spec: GridSpec) -> Localizer:
    """The localizer of ``cfg.localization`` on a map of geometry ``spec``, told the noise of
    the fix and the odometry's per-step noise the session ``recorded`` had (its world profile's
    figures, as a filter is told its sensors' specifications; the per-session biases' figures
    are the prior of their estimate with ``localization.estimate_odometry_bias``), or in the
    ideal world its ``gps.noise_*``."""
    prof = profile(recorded.world.profile)
    if prof.ideal:
        return Localizer(cfg.localization, spec, recorded.gps.noise_xy, recorded.gps.noise_yaw)
    model = replace(
        EkfNoise(),
        fwd_per_m=prof.odom_fwd_per_m,
        lat_per_m=prof.odom_lat_per_m,
        lat_per_fwd_m=prof.odom_lat_per_fwd_m,
        yaw_per_rad=prof.odom_yaw_per_rad,
        yaw_per_m=prof.odom_yaw_per_m,
    )
    bias = (
        prof.odom_scale_fwd,
        prof.odom_scale_lat,
        prof.odom_scale_yaw,
        prof.odom_yaw_bias_per_m,
    )
    return Localizer(cfg.localization, spec, prof.fix_xy_m, prof.fix_yaw_rad, model, bias)


def ideal_inputs(cfg: Config) -> tuple[bool, bool]:
    """Whether the odometry and the fix of a session configured ``cfg`` are the true pose at
    every control step (the ideal world; its fix without ``gps.noise_*``). The log then holds
    neither on ``/odom`` or ``/gps``: ``/ground_truth/pose`` is both."""
    prof = profile(cfg.world.profile)
    exact_fix = prof.ideal and cfg.gps.noise_xy == 0.0 and cfg.gps.noise_yaw == 0.0
    return prof.odometry_exact, exact_fix


def fix_every(prof: WorldProfile, dt: float) -> int:
    """Control steps between two fixes (1: every step)."""
    if prof.fix_rate_hz <= 0.0:
        return 1
    return max(1, round(1.0 / (prof.fix_rate_hz * dt)))


def dropouts(
    ranges: F64,
    cos_incidence: F64 | Callable[[I64], F64] | None,
    prof: WorldProfile,
    rng: np.random.Generator,
) -> F64:
    """``ranges`` with lost returns as ``+inf``: one uniform draw per ray (returns or not); a
    return is lost below ``dropout``, or below ``dropout + dropout_oblique`` where the ray meets
    its surface beyond ``oblique_deg`` (``cos_incidence``: |cos| of the angle between the ray
    and the surface normal, None: no oblique term).

    ``cos_incidence`` may be a function of ray indices instead of an array: it is then asked
    only for the returns whose draw falls between the two thresholds (the only ones the angle
    decides; some tenth of a scan), so a caller need not work out every ray's angle."""
    u = rng.random(ranges.size)
    lost = u < prof.dropout
    if cos_incidence is not None and prof.dropout_oblique > 0.0:
        limit = pmath.cos(prof.oblique_deg * pmath.PI / 180.0)
        undecided = ~lost & (u < prof.dropout + prof.dropout_oblique) & np.isfinite(ranges)
        idx = np.flatnonzero(undecided)
        if idx.size:
            cos_at = cos_incidence(idx) if callable(cos_incidence) else cos_incidence[idx]
            lost[idx] = cos_at < limit
    out: F64 = np.where(lost, np.inf, ranges)
    return out


def compose(pose: Pose, inc: Pose) -> Pose:
    """``pose`` moved by a base-frame increment ``inc``, yaw wrapped (the inverse of
    :func:`~youbot_logs.frames.body_increment` up to rounding)."""
    s, c = pmath.sincos(pose[2])
    return (
        pose[0] + (c * inc[0] - s * inc[1]),
        pose[1] + (s * inc[0] + c * inc[1]),
        wrap_angle(pose[2] + inc[2]),
    )


def odometry_bias(
    prof: WorldProfile, rng: np.random.Generator
) -> tuple[float, float, float, float]:
    """The session's systematic errors ``(scale_fwd, scale_lat, scale_yaw, yaw_per_m)``: four
    normal draws."""
    z = standard_normal(rng, 4)
    return (
        prof.odom_scale_fwd * float(z[0]),
        prof.odom_scale_lat * float(z[1]),
        prof.odom_scale_yaw * float(z[2]),
        prof.odom_yaw_bias_per_m * float(z[3]),
    )


def odometry_step(
    inc: Pose, bias: tuple[float, ...], prof: WorldProfile, rng: np.random.Generator
) -> Pose:
    """The odometry's reading of a true base-frame increment ``inc``: scaled by the session's
    errors, biased, plus white noise (three normal draws, whatever the motion)."""
    z = standard_normal(rng, 3)
    dx, dy, dyaw = inc
    adx, ady = abs(dx), abs(dy)
    dist = adx + ady
    sf = prof.odom_fwd_per_m * adx
    sl = prof.odom_lat_per_m * ady + prof.odom_lat_per_fwd_m * adx
    sy = prof.odom_yaw_per_rad * abs(dyaw) + prof.odom_yaw_per_m * dist
    return (
        dx * (1.0 + bias[0]) + sf * float(z[0]),
        dy * (1.0 + bias[1]) + sl * float(z[1]),
        dyaw * (1.0 + bias[2]) + bias[3] * dist + sy * float(z[2]),
    )


__all__ = [
    "PROFILES",
    "REALISTIC",
    "WorldProfile",
    "compose",
    "dropouts",
    "fix_every",
    "ideal_inputs",
    "localizer_for",
    "odometry_bias",
    "odometry_step",
    "profile",
]
