"""The structure heading: the yaw a scan's walls give in a building whose walls meet at right
angles (a Manhattan world).

Indoors most walls run along two perpendicular directions. A scan shows them at some
orientation ``phi`` in the laser frame, known modulo a right angle; if the building's walls run
along ``walls`` (and at right angles to it) in the fixed frame, the laser's yaw is
``walls - phi`` modulo a right angle, and the estimate's own yaw picks the multiple. The
measurement needs no map and keeps no state: each scan gives it afresh, so its error does not
drift and a branch or a checkpoint has nothing of it to hold.

:func:`structure_heading` finds ``phi`` as the orientation at which the scan's points pile up
most sharply in 2 cm bins along both axes (the sum of the squared bin counts: every wall along
an axis fills few bins), searched over whole degrees and refined in quarter steps, then refined
by least-squares fits of the walls this finds (the points within 6 cm of a bin whose count is a
peak, spanning 30 cm or more), weighted by how well each fit fixes its angle. On the realistic
world's URG-04LX ranges (30 mm noise) its median error is 1.8–2.8 mrad, its 90th percentile
5.6–9.6 mrad (``bench/heading.py`` on 16 floors, ``docs/explore-stack.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import _numba_init
from youbot_logs.errors import InputError
from youbot_logs.frames import wrap_angle
from youbot_logs.localization import _kernels

F64 = NDArray[np.float64]
RANGE_M = 3.0
"""Returns beyond this range are not used (the range noise grows with it), m."""
BIN_M = 0.02
"""Width of the bins the points are counted in along each axis, m."""
BAND_M = 0.06
"""Half-width of the band of points a wall's line is fitted to, m (twice the noise)."""
MIN_POINTS = 15
"""Points a wall needs (a scan needs four times as many within :data:`RANGE_M`)."""
MIN_LENGTH_M = 0.3
"""Length a wall's points must span (as the spread of a uniform segment), m."""
QUARTER = 0.5 * math.pi


@dataclass(frozen=True)
class Heading:
    """The walls' orientation in the laser frame, modulo a right angle."""

    phi: float
    """In about ``[-pi/4, pi/4)``, rad."""
    information: float
    """The sum of the wall fits' weights (the inverse variance of their angles), rad⁻²."""


def _f64(a: ArrayLike, what: str) -> F64:
    out = np.ascontiguousarray(a, dtype=np.float64)
    if out.ndim != 1:
        raise InputError(f"structure heading: {what} must be one-dimensional")
    return out


def structure_heading(
    ranges: ArrayLike, cos_a: ArrayLike, sin_a: ArrayLike, range_m: float = RANGE_M
) -> Heading | None:
    """The structure heading of one scan (``ranges``, ``+inf`` = no return; the rays' cos and
    sin in the laser frame), or None when it shows no wall long enough."""
    r, c, s = _f64(ranges, "ranges"), _f64(cos_a, "cos_a"), _f64(sin_a, "sin_a")
    if not r.shape == c.shape == s.shape:
        raise InputError("structure heading: ranges, cos_a and sin_a differ in length")
    if np.isnan(r).any():
        raise InputError("structure heading: a range is NaN")
    _numba_init.start_target()
    phi, info = _kernels.heading(r, c, s, float(range_m), BIN_M, BAND_M, MIN_POINTS, MIN_LENGTH_M)
    if not info > 0.0:
        return None
    return Heading(float(phi), float(info))


def yaw_of(heading: Heading, walls_rad: float, near_yaw: float) -> float:
    """The laser's yaw this heading gives in a building whose walls run along ``walls_rad``
    (and at right angles to it): of ``walls_rad - phi`` plus a multiple of a right angle, the
    one nearest ``near_yaw``, wrapped to ``[-pi, pi)``."""
    base = walls_rad - heading.phi
    k = round((near_yaw - base) / QUARTER)
    return wrap_angle(base + k * QUARTER)


__all__ = ["Heading", "structure_heading", "yaw_of"]
