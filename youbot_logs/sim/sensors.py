"""The Hokuyo scan record and the sensor noise models (numpy only, no pybullet).

Scan angles follow the log's conventions (docs/log-format.md): ray ``i`` at
``angle_min + i * angle_increment`` with ``angle_min = -fov / 2`` and
``angle_increment = fov / (rays - 1)``, in the laser frame (= the robot frame in the plane). A ray
with no return within ``range_m`` has range ``+inf``, contact False and the TRS endpoint at
``range_m``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from youbot_logs.config import GpsConfig, SensorConfig
from youbot_logs.frames import wrap_angle
from youbot_logs.rng import standard_normal

F64 = NDArray[np.float64]

URG_SIGMA_NEAR = 0.03
"""URG-04LX accuracy below 1 m: 30 mm (one sigma here)."""
URG_SIGMA_FAR = 0.03
"""URG-04LX accuracy beyond 1 m: 3 % of the range."""


@dataclass(frozen=True)
class Scan:
    """One Hokuyo scan; arrays are read-only.

    ``ranges`` (N,) float64, ``+inf`` = no return; ``angles`` (N,) float64 in the robot frame;
    ``points`` (3, N) float64 endpoints in the robot frame (the seed's ``pts``: x forward, y
    left, z = 0 in the scan plane; a no-return ray gives its point at ``range_m``); ``contacts``
    (N,) bool, True where the ray hit something. ``points`` and ``contacts`` are computed on
    first use (the recorder reads the ranges only).
    """

    ranges: F64
    angles: F64
    cos_a: F64 = field(repr=False)
    """``cos`` of the angles (what :attr:`points` is built from)."""
    sin_a: F64 = field(repr=False)
    range_m: float = field(repr=False)

    @functools.cached_property
    def contacts(self) -> NDArray[np.bool_]:
        contacts = np.isfinite(self.ranges)
        contacts.setflags(write=False)
        return contacts

    @functools.cached_property
    def points(self) -> F64:
        reach = np.where(self.contacts, self.ranges, self.range_m)
        points = np.zeros((3, self.ranges.size), dtype=np.float64)
        points[0] = reach * self.cos_a
        points[1] = reach * self.sin_a
        points.setflags(write=False)
        return points


def scan_angles(sensor: SensorConfig) -> F64:
    """The ray angles of ``sensor`` (read-only array)."""
    fov = math.radians(sensor.fov_deg)
    angle_min = -fov / 2.0
    inc = fov / (sensor.rays - 1) if sensor.rays > 1 else 0.0
    angles = angle_min + np.arange(sensor.rays, dtype=np.float64) * inc
    angles.setflags(write=False)
    return angles


def make_scan(
    ranges: F64,
    angles: F64,
    cos_a: F64,
    sin_a: F64,
    range_m: float,
) -> Scan:
    """Assemble a :class:`Scan` from ranges (``+inf`` = no return) and the angles' cos / sin."""
    ranges.setflags(write=False)
    return Scan(ranges=ranges, angles=angles, cos_a=cos_a, sin_a=sin_a, range_m=range_m)


def range_noise(ranges: F64, range_m: float, rng: np.random.Generator, scale: float = 1.0) -> F64:
    """URG-04LX-like Gaussian range noise: sigma 30 mm below 1 m, 3 % of the range beyond
    (both times ``scale``).

    Draws exactly one standard normal per ray (returns or not), so the generator advances the
    same way whatever the scene. Noisy ranges are clipped to ``[0, range_m]``; ``+inf`` stays.
    """
    z = standard_normal(rng, ranges.size)
    hit = np.isfinite(ranges)
    r = np.where(hit, ranges, 0.0)
    sigma = np.where(r < 1.0, URG_SIGMA_NEAR * scale, (URG_SIGMA_FAR * scale) * r)
    noisy = np.clip(r + sigma * z, 0.0, range_m)
    out: F64 = np.where(hit, noisy, np.inf)
    return out


def gps_noise(
    pose: tuple[float, float, float], gps: GpsConfig, rng: np.random.Generator
) -> tuple[float, float, float]:
    """``pose`` plus Gaussian noise (``noise_xy`` on x and y, ``noise_yaw`` on yaw, wrapped).

    Draws exactly three standard normals per reading.
    """
    z = standard_normal(rng, 3)
    x = pose[0] + gps.noise_xy * float(z[0])
    y = pose[1] + gps.noise_xy * float(z[1])
    yaw = wrap_angle(pose[2] + gps.noise_yaw * float(z[2]))
    return (x, y, yaw)


__all__ = [
    "URG_SIGMA_FAR",
    "URG_SIGMA_NEAR",
    "Scan",
    "gps_noise",
    "make_scan",
    "range_noise",
    "scan_angles",
]
