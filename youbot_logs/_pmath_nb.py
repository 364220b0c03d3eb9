"""The numba form of :mod:`youbot_logs.pmath`: import this module before compiling a kernel.

It registers the scalar functions of :mod:`youbot_logs.pmath` (and their polynomial kernels)
with ``numba.extending.register_jitable``, so ``@njit`` code calls the very same source, which
is what makes the scalar and compiled forms bit-identical. numba compiles without ``fastmath``
here and so never fuses a multiply and an add into an FMA (``tests/test_pmath.py`` reads the
machine code to check).
"""

from __future__ import annotations

from numba.extending import register_jitable

from youbot_logs import pmath

for _fn in (
    pmath._reduce_pio2,
    pmath._ksin,
    pmath._kcos,
    pmath._katan,
    pmath._kexp,
    pmath._klog,
    pmath.sincos,
    pmath.sin,
    pmath.cos,
    pmath.atan2,
    pmath.exp,
    pmath.log,
    pmath.hypot,
):
    register_jitable(_fn)

sin = pmath.sin
cos = pmath.cos
sincos = pmath.sincos
atan2 = pmath.atan2
exp = pmath.exp
log = pmath.log
hypot = pmath.hypot

__all__ = ["atan2", "cos", "exp", "hypot", "log", "sin", "sincos"]
