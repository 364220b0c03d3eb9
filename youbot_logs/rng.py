"""Random generators derived from the session seed, one stream per purpose and counter.

Every random draw of a session (targets, PRM samples, sensor noise) comes from a
``numpy.random.Generator`` built here. The triple ``(seed, purpose, counter)`` is logged with the
event that used it, so a replay rebuilds exactly the same generator and redraws the same samples.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from youbot_logs import pmath

PURPOSES: dict[str, int] = {
    "target": 1,
    "plan": 2,
    "sensor_noise": 3,
    "gps_noise": 4,
    "scene": 5,
    "office_scene": 6,
    "maze_scene": 7,
    "warehouse_scene": 8,
    "odometry": 9,
    "odometry_bias": 10,
}


def generator(seed: int, purpose: str, counter: int = 0) -> np.random.Generator:
    """The generator for draw number ``counter`` of ``purpose`` in a session seeded ``seed``."""
    if purpose not in PURPOSES:
        raise ValueError(f"unknown random purpose {purpose!r}")
    if seed < 0 or counter < 0:
        raise ValueError("seed and counter must be non-negative")
    return np.random.default_rng(np.random.SeedSequence([seed, PURPOSES[purpose], counter]))


def standard_normal(rng: np.random.Generator, size: int) -> NDArray[np.float64]:
    """``size`` standard normal draws, the same bits on every CPU.

    numpy's own ``Generator.standard_normal`` (ziggurat) calls the C library's ``exp`` and
    ``log`` on its slow paths, whose last bits depend on the CPU. This is Box–Muller on
    ``ceil(size / 2)`` pairs of ``rng.random()`` draws with :mod:`youbot_logs.pmath`'s log,
    sin and cos: ``sqrt(-2 log(1 - u)) * (cos, sin)(2 pi v)``, pairs interleaved. It consumes
    exactly ``2 * ceil(size / 2)`` uniforms.
    """
    if size < 0:
        raise ValueError("size must be non-negative")
    pairs = (size + 1) // 2
    u = rng.random((pairs, 2))
    radius = np.sqrt(-2.0 * pmath.log_array(1.0 - u[:, 0]))
    s, c = pmath.sincos_array((2.0 * pmath.PI) * u[:, 1])
    out = np.empty((pairs, 2), dtype=np.float64)
    out[:, 0] = radius * c
    out[:, 1] = radius * s
    z: NDArray[np.float64] = out.reshape(-1)[:size].copy()
    return z


__all__ = ["PURPOSES", "generator", "standard_normal"]
