"""Random generators derived from the session seed, one stream per purpose and counter.

Every random draw of a session (targets, PRM samples, sensor noise) comes from a
``numpy.random.Generator`` built here. The triple ``(seed, purpose, counter)`` is logged with the
event that used it, so a replay rebuilds exactly the same generator and redraws the same samples.
"""

from __future__ import annotations

import numpy as np

PURPOSES: dict[str, int] = {
    "target": 1,
    "plan": 2,
    "sensor_noise": 3,
    "gps_noise": 4,
    "scene": 5,
}


def generator(seed: int, purpose: str, counter: int = 0) -> np.random.Generator:
    """The generator for draw number ``counter`` of ``purpose`` in a session seeded ``seed``."""
    if purpose not in PURPOSES:
        raise ValueError(f"unknown random purpose {purpose!r}")
    if seed < 0 or counter < 0:
        raise ValueError("seed and counter must be non-negative")
    return np.random.default_rng(np.random.SeedSequence([seed, PURPOSES[purpose], counter]))


__all__ = ["PURPOSES", "generator"]
