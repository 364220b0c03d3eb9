"""Scan matching on a foreign bag: the poses TF gives (wheel odometry, ``odom -> base_link``)
corrected by matching each scan against the map being built.

``localization.kind`` of a foreign replay's configuration:

- ``gps`` (the default): the scans are placed where TF puts them, as logged;
- ``scan_match``: the stack's :class:`~youbot_logs.localization.localizer.Localizer` (the one the
  recorder and the replay run, not a second matcher) follows the laser. Its first pose is the
  first scan's TF pose (the fixed frame's origin is where the odometry starts); each later TF
  pose is an odometry increment for its EKF's prediction; each scan is then matched against the
  matcher's map of the scans so far, and the match, when it is accepted, corrects the prediction.
  The scan is mapped at the corrected pose and joins the matcher's map there;
- ``ekf`` needs an absolute fix, which a bag of odometry alone does not have: one line, exit 1.

The localizer estimates the laser's pose (its rays are in the laser frame); the base pose
follows through the laser's mounting, the static transform between the two that TF gives.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from youbot_logs import pmath
from youbot_logs.bag.remap import PlacedScan
from youbot_logs.config import Config
from youbot_logs.errors import ConfigError
from youbot_logs.frames import GridSpec, canonical_yaw, compose
from youbot_logs.localization.ekf import EkfNoise
from youbot_logs.localization.localizer import Localizer

Pose = tuple[float, float, float]
KINDS = ("gps", "scan_match")
UNKNOWN_ODOMETRY = EkfNoise(
    fwd_per_m=0.1, lat_per_m=0.1, lat_per_fwd_m=0.05, yaw_per_rad=0.1, yaw_per_m=0.05
)
"""What the EKF is told of a foreign bag's odometry, whose quality nothing in the bag states:
five times the project's own odometry model (:class:`EkfNoise`'s defaults), so that the matches,
not a dead reckoning trusted too far, hold the pose."""


def inverse(p: Pose) -> Pose:
    """The 2-D pose ``p⁻¹`` (``p ∘ p⁻¹`` is the identity)."""
    s, c = pmath.sincos(p[2])
    return (-(c * p[0] + s * p[1]), s * p[0] - c * p[1], -p[2])


def check_kind(cfg: Config, side: str) -> None:
    """One line when ``cfg.localization.kind`` cannot run on a foreign bag."""
    kind = cfg.localization.kind
    if kind == "ekf":
        raise ConfigError(
            f"{side}: localization.kind=ekf needs an absolute fix (GPS-like), which a foreign "
            "bag of odometry alone does not have: use scan_match (odometry corrected by the "
            "scans) or gps (the poses as logged)"
        )
    if kind == "truth":
        raise ConfigError(
            f"{side}: localization.kind=truth needs the true pose (/ground_truth/pose of a "
            "simulated session), which a foreign bag does not have: use scan_match or gps"
        )
    if kind not in KINDS:
        raise ConfigError(
            f"{side}: localization.kind={kind!r} is not one of gps, ekf, scan_match, truth"
        )


class ScanCorrector:
    """``scan_match`` over the placed scans of a foreign bag (module docstring), on a map of
    geometry ``spec``."""

    def __init__(self, cfg: Config, spec: GridSpec) -> None:
        self.loc = Localizer(cfg.localization, spec, 0.0, 0.0, UNKNOWN_ODOMETRY)

    @property
    def matches(self) -> int:
        """Scans whose match corrected the pose."""
        return self.loc.matches

    @property
    def refused(self) -> int:
        """Scans whose match was refused (too low a score, or beyond the gate)."""
        return self.loc.refused

    def place(self, s: PlacedScan) -> PlacedScan:
        """``s`` at the corrected laser and base poses."""
        loc = self.loc
        odom = (s.laser[0], s.laser[1], canonical_yaw(s.laser[2]))
        loc.step(odom, odom if loc.state is None else None)
        sin_a, cos_a = pmath.sincos_array(s.angles)
        ranges = np.asarray(s.ranges, dtype=np.float64)
        x, y, yaw = loc.correct(ranges, cos_a, sin_a)
        laser = (x, y, canonical_yaw(yaw))
        loc.add_scan(laser, ranges, cos_a, sin_a)
        # the mounting (base -> laser) is what TF gives; the base follows the laser
        mount = compose(inverse(s.base), s.laser)
        base = compose(laser, inverse(mount))
        return replace(s, laser=laser, base=base)


__all__ = ["KINDS", "ScanCorrector", "check_kind", "inverse"]
