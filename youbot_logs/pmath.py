"""Portable maths: sin, cos, atan2, exp, log and hypot from + − × ÷ and sqrt alone.

Why it exists: the C maths library picks a variant of each transcendental function per CPU at
start-up (glibc on x86-64: an FMA build, an AVX build, an SSE2 build), numpy has SIMD loops of
its own (SVML on AVX-512), and their last bits differ. A recording that calls them is only
reproducible on the CPU that made it. IEEE 754 rounds the basic operations (+ − × ÷ sqrt) the
same on every CPU, so a function built from them alone, evaluated in a fixed order and never
contracted to a fused multiply-add, gives the same bits everywhere. Box2D v3 keeps its
simulation identical across platforms the same way. Everything of the stack whose result
reaches the log or a decision uses this module instead of ``math`` / ``numpy`` transcendentals.

**Three forms, bit-identical to each other** (``tests/test_pmath.py`` checks it):

* scalar: :func:`sin`, :func:`cos`, :func:`sincos`, :func:`atan2`, :func:`exp`, :func:`log`,
  :func:`hypot` on Python floats;
* numpy: :func:`sin_array`, :func:`cos_array`, :func:`atan2_array`, :func:`exp_array`,
  :func:`hypot_array`, elementwise over float64 arrays;
* numba: the scalar functions themselves, callable from ``@njit`` code once
  :mod:`youbot_logs._pmath_nb` is imported (it registers them with ``register_jitable``; numba
  never contracts to FMA without ``fastmath``, which the project never sets; a test reads the
  machine code of every compiled kernel to make sure).

The polynomial kernels are written once and shared by the three forms (they take floats or
arrays alike), so only the branch logic differs between them.

**Method and accuracy.** The argument reductions are Cody–Waite with constants split so that
the products with the reduction integer are exact; the kernels are the minimax polynomials of
Sun's fdlibm (coefficients as published there). Measured against ``math`` over 10⁶ arguments
and by hypothesis: ``sin`` / ``cos`` within 1 ulp on ``[−4π, 4π]`` (the reduction loses
accuracy slowly beyond ``±8·10⁵`` and the functions return NaN for ``|x| ≥ 1e15``);
``atan2`` within 2 ulp; ``exp`` within 1 ulp; ``log`` within 1 ulp; ``hypot`` =
``sqrt(x*x + y*y)``: within 1 ulp, no overflow protection (the stack's values are metres).
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]
_T = TypeVar("_T", float, F64)

# -- constants ---------------------------------------------------------------------------------

PI = 3.141592653589793
"""The double nearest π (the same value as ``math.pi``)."""
_PI_LO = 1.2246467991473532e-16  # π − PI
_PIO2_HI = 1.5707963267948966  # the double nearest π/2
_PIO2_LO = 6.123233995736766e-17
_PIO4_HI = 7.85398163397448278999e-01
_PIO4_LO = 3.06161699786838301793e-17

_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00  # first 33 bits of π/2: k * _PIO2_1 exact for |k| < 2**20
_PIO2_2 = 6.07710050630396597660e-11  # next 33 bits
_PIO2_3 = 2.02226624871116645580e-21  # third 33 bits
_PIO2_3T = 8.47842766036889956997e-32  # π/2 − (_PIO2_1 + _PIO2_2 + _PIO2_3)
_TRIG_LIMIT = 1e15

_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10

_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11

_AT0 = 3.33333333333329318027e-01
_AT1 = -1.99999999998764832476e-01
_AT2 = 1.42857142725034663711e-01
_AT3 = -1.11111104054623557880e-01
_AT4 = 9.09088713343650656196e-02
_AT5 = -7.69187620504482999495e-02
_AT6 = 6.66107313738753120669e-02
_AT7 = -5.83357013379057348645e-02
_AT8 = 4.97687799461593236017e-02
_AT9 = -3.65315727442169155270e-02
_AT10 = 1.62858201153657823623e-02
_ATAN_SPLIT = 0.4375  # 7/16: above it atan(a) = π/4 + atan((a − 1) / (a + 1))

_LN2_HI = 6.93147180369123816490e-01  # 32 bits: k * _LN2_HI exact for |k| < 2**21
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00
_EXP_MAX = 709.78  # exp above overflows (ln of the largest double is 709.7827...)
_EXP_MIN = -745.1332191019412
_P1 = 1.66666666666666019037e-01
_P2 = -2.77777777770155933842e-03
_P3 = 6.61375632143793436117e-05
_P4 = -1.65339022054652515390e-06
_P5 = 4.13813679705723846039e-08

_SQRT_HALF = 0.7071067811865476
_LG1 = 6.666666666666735130e-01
_LG2 = 3.999999999940941908e-01
_LG3 = 2.857142874366239149e-01
_LG4 = 2.222219843214978396e-01
_LG5 = 1.818357216161805012e-01
_LG6 = 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01

_INF = math.inf
_NAN = math.nan

# -- kernels shared by every form (floats or arrays, basic operations only) --------------------


def _reduce_pio2(x: _T, k: _T) -> _T:
    """``x − k·π/2`` in four steps (the first three products exact); a subtraction that
    cancels is exact too, so ``x`` near a multiple of π/2 keeps its full relative accuracy."""
    return (((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3) - k * _PIO2_3T


def _ksin(r: _T) -> _T:
    """sin on ``[−π/4, π/4]``."""
    z = r * r
    v = z * r
    p = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    return r + v * (_S1 + z * p)


def _kcos(r: _T) -> _T:
    """cos on ``[−π/4, π/4]``."""
    z = r * r
    w = z * z
    q = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w1 = 1.0 - hz
    return w1 + (((1.0 - w1) - hz) + z * q)


def _katan(u: _T) -> _T:
    """``u · (s1 + s2)`` where ``atan(u) = u − u·(s1 + s2)`` on ``|u| ≤ 7/16``."""
    z = u * u
    w = z * z
    s1 = z * (_AT0 + w * (_AT2 + w * (_AT4 + w * (_AT6 + w * (_AT8 + w * _AT10)))))
    s2 = w * (_AT1 + w * (_AT3 + w * (_AT5 + w * (_AT7 + w * _AT9))))
    return u * (s1 + s2)


def _kexp(r: _T, hi: _T, lo: _T) -> _T:
    """``exp(r)`` for ``r = hi − lo``, ``|r| ≤ ln2 / 2``."""
    t = r * r
    c = r - t * (_P1 + t * (_P2 + t * (_P3 + t * (_P4 + t * _P5))))
    return 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)


def _klog(f: _T, e: _T) -> _T:
    """``log((1 + f) · 2**e)`` for ``1 + f`` in ``[√½, √2)``."""
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
    t2 = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
    big_r = t2 + t1
    hfsq = 0.5 * f * f
    return e * _LN2_HI - ((hfsq - (s * (hfsq + big_r) + e * _LN2_LO)) - f)


# -- scalar form (also the numba form: see youbot_logs._pmath_nb) ------------------------------


def sincos(x: float) -> tuple[float, float]:
    """``(sin(x), cos(x))`` from one argument reduction."""
    if not abs(x) < _TRIG_LIMIT:
        return _NAN, _NAN
    k = math.floor(x * _INV_PIO2 + 0.5)
    r = _reduce_pio2(x, float(k))
    s = _ksin(r)
    c = _kcos(r)
    n = k & 3
    if n == 0:
        return s, c
    if n == 1:
        return c, -s
    if n == 2:
        return -s, -c
    return -c, s


def sin(x: float) -> float:
    """Portable ``sin``."""
    return sincos(x)[0]


def cos(x: float) -> float:
    """Portable ``cos``."""
    return sincos(x)[1]


def atan2(y: float, x: float) -> float:
    """Portable ``atan2``: the angle of ``(x, y)`` in ``[−π, π]`` (signed zeros as C's)."""
    if x != x or y != y:
        return _NAN
    ax = abs(x)
    ay = abs(y)
    neg_x = x < 0.0 or (x == 0.0 and math.copysign(1.0, x) < 0.0)
    neg_y = y < 0.0 or (y == 0.0 and math.copysign(1.0, y) < 0.0)
    if ay == 0.0:
        res = PI if neg_x else 0.0
        return -res if neg_y else res
    if ax == 0.0:
        return -_PIO2_HI if neg_y else _PIO2_HI
    swap = ay > ax
    if ax == _INF and ay == _INF:
        a = 1.0
    elif swap:
        a = ax / ay
    else:
        a = ay / ax
    if a > _ATAN_SPLIT:
        u = (a - 1.0) / (a + 1.0)
        res = _PIO4_HI - ((_katan(u) - _PIO4_LO) - u)
    else:
        res = a - _katan(a)
    if swap:
        res = _PIO2_HI - (res - _PIO2_LO)
    if neg_x:
        res = PI - (res - _PI_LO)
    return -res if neg_y else res


def exp(x: float) -> float:
    """Portable ``exp``."""
    if x != x:
        return _NAN
    if x > _EXP_MAX:
        return _INF
    if x < _EXP_MIN:
        return 0.0
    k = math.floor(x * _INV_LN2 + 0.5)
    fk = float(k)
    hi = x - fk * _LN2_HI
    lo = fk * _LN2_LO
    return math.ldexp(_kexp(hi - lo, hi, lo), k)


def log(x: float) -> float:
    """Portable natural ``log`` (``-inf`` at 0, NaN below)."""
    if x != x or x < 0.0:
        return _NAN
    if x == 0.0:
        return -_INF
    if x == _INF:
        return _INF
    m, e = math.frexp(x)
    if m < _SQRT_HALF:
        m = m * 2.0
        e = e - 1
    return _klog(m - 1.0, float(e))


def hypot(x: float, y: float) -> float:
    """``sqrt(x*x + y*y)`` (no overflow protection)."""
    return math.sqrt(x * x + y * y)


# -- numpy form --------------------------------------------------------------------------------


def _f64(a: ArrayLike) -> F64:
    return np.asarray(a, dtype=np.float64)


def sincos_array(a: ArrayLike) -> tuple[F64, F64]:
    """Elementwise ``(sin(a), cos(a))``, bit-identical to :func:`sincos`."""
    x = _f64(a)
    ok = np.abs(x) < _TRIG_LIMIT
    x = np.where(ok, x, 0.0)
    k = np.floor(x * _INV_PIO2 + 0.5)
    r = _reduce_pio2(x, k)
    s = _ksin(r)
    c = _kcos(r)
    n = k.astype(np.int64) & 3
    sin_out = np.where(n == 0, s, np.where(n == 1, c, np.where(n == 2, -s, -c)))
    cos_out = np.where(n == 0, c, np.where(n == 1, -s, np.where(n == 2, -c, s)))
    sin_out = np.where(ok, sin_out, np.nan)
    cos_out = np.where(ok, cos_out, np.nan)
    return sin_out, cos_out


def sin_array(a: ArrayLike) -> F64:
    """Elementwise portable ``sin``."""
    return sincos_array(a)[0]


def cos_array(a: ArrayLike) -> F64:
    """Elementwise portable ``cos``."""
    return sincos_array(a)[1]


def atan2_array(y: ArrayLike, x: ArrayLike) -> F64:
    """Elementwise portable ``atan2``, bit-identical to :func:`atan2`."""
    yy, xx = np.broadcast_arrays(_f64(y), _f64(x))
    ax = np.abs(xx)
    ay = np.abs(yy)
    neg_x = np.signbit(xx)
    neg_y = np.signbit(yy)
    swap = ay > ax
    num = np.where(swap, ax, ay)
    den = np.where(swap, ay, ax)
    both_inf = (ax == _INF) & (ay == _INF)
    safe = (den != 0.0) & ~both_inf
    a = np.where(safe, num / np.where(safe, den, 1.0), np.where(both_inf, 1.0, 0.0))
    big = a > _ATAN_SPLIT
    u = (a - 1.0) / (a + 1.0)
    res = np.where(big, _PIO4_HI - ((_katan(u) - _PIO4_LO) - u), a - _katan(a))
    res = np.where(swap, _PIO2_HI - (res - _PIO2_LO), res)
    res = np.where(neg_x, PI - (res - _PI_LO), res)
    # Zero arguments, as the scalar form's early returns.
    res = np.where(ay == 0.0, np.where(neg_x, PI, 0.0), res)
    res = np.where((ax == 0.0) & (ay != 0.0), _PIO2_HI, res)
    res = np.where(neg_y, -res, res)
    out: F64 = np.where(np.isnan(xx) | np.isnan(yy), np.nan, res)
    return out


def exp_array(a: ArrayLike) -> F64:
    """Elementwise portable ``exp``, bit-identical to :func:`exp`."""
    x = _f64(a)
    inside = (x <= _EXP_MAX) & (x >= _EXP_MIN)
    xs = np.where(inside, x, 0.0)
    k = np.floor(xs * _INV_LN2 + 0.5)
    hi = xs - k * _LN2_HI
    lo = k * _LN2_LO
    y = np.ldexp(_kexp(hi - lo, hi, lo), k.astype(np.int64))
    out: F64 = np.where(inside, y, np.where(x > _EXP_MAX, np.inf, np.where(x < 0, 0.0, np.nan)))
    return out


def log_array(a: ArrayLike) -> F64:
    """Elementwise portable natural ``log``, bit-identical to :func:`log`."""
    x = _f64(a)
    normal = (x > 0.0) & (x < _INF)
    m, e = np.frexp(np.where(normal, x, 1.0))
    low = m < _SQRT_HALF
    m = np.where(low, m * 2.0, m)
    ef = np.where(low, e - 1, e).astype(np.float64)
    y = _klog(m - 1.0, ef)
    out: F64 = np.where(normal, y, np.where(x == 0.0, -np.inf, np.where(x == _INF, np.inf, np.nan)))
    return out


def hypot_array(x: ArrayLike, y: ArrayLike) -> F64:
    """Elementwise ``sqrt(x*x + y*y)``, bit-identical to :func:`hypot`."""
    xx = _f64(x)
    yy = _f64(y)
    out: F64 = np.sqrt(xx * xx + yy * yy)
    return out


__all__ = [
    "PI",
    "atan2",
    "atan2_array",
    "cos",
    "cos_array",
    "exp",
    "exp_array",
    "hypot",
    "hypot_array",
    "log",
    "log_array",
    "sin",
    "sin_array",
    "sincos",
    "sincos_array",
]
