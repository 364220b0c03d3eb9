"""Random generators derived from the session seed, one stream per purpose and counter.

Every random draw of a session (targets, PRM samples, sensor noise) comes from a
``numpy.random.Generator`` built here. The triple ``(seed, purpose, counter)`` is logged with the
event that used it, so a replay rebuilds exactly the same generator and redraws the same samples.
"""

from __future__ import annotations

import math
from collections.abc import Callable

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
    if pairs <= _SCALAR_PAIRS:  # a few draws (odometry, a fix): the scalar form, same bits
        out_list: list[float] = []
        for a, b in u.tolist():
            radius = math.sqrt(-2.0 * pmath.log(1.0 - a))
            s, c = pmath.sincos((2.0 * pmath.PI) * b)
            out_list += (radius * c, radius * s)
        return np.array(out_list[:size], dtype=np.float64)
    out = np.empty((pairs, 2), dtype=np.float64)
    _box_muller_kernel()(u, out)
    z: NDArray[np.float64] = out.reshape(-1)[:size].copy()
    return z


_SCALAR_PAIRS = 4
"""Up to this many pairs, :func:`standard_normal` runs the scalar form (numpy's per-call cost
dominates a handful of draws); beyond, the compiled one. Both give the numpy form's bits."""


def _box_muller_py(u: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """``out[i] = sqrt(-2 log(1 - u[i, 0])) * (cos, sin)(2 pi u[i, 1])`` with the portable
    log, sin and cos (compiled by numba without fastmath: no FMA, the scalar form's bits)."""
    two_pi = 2.0 * pmath.PI
    for i in range(u.shape[0]):
        radius = math.sqrt(-2.0 * pmath.log(1.0 - u[i, 0]))
        s, c = pmath.sincos(two_pi * u[i, 1])
        out[i, 0] = radius * c
        out[i, 1] = radius * s


_box_muller: Callable[[NDArray[np.float64], NDArray[np.float64]], None] | None = None


def _box_muller_kernel() -> Callable[[NDArray[np.float64], NDArray[np.float64]], None]:
    """The compiled :func:`_box_muller_py` (numba, cached), loaded on first use: a process that
    draws no scan noise never starts numba for it."""
    global _box_muller
    if _box_muller is None:
        from youbot_logs import _numba_init, _pmath_nb  # noqa: F401  (registers pmath's forms)
        from youbot_logs._jitcache import njit

        _numba_init.start_target()
        _box_muller = njit()(_box_muller_py)
    return _box_muller


__all__ = ["PURPOSES", "generator", "standard_normal"]
