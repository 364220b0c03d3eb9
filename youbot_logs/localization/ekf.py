"""A planar extended Kalman filter: wheel odometry predicts, an absolute fix corrects.

The state is the base pose ``(x, y, yaw)`` in the world frame and its 3 × 3 covariance. All
arithmetic is scalar Python floats with the sines and cosines of :mod:`youbot_logs.pmath` and a
fixed order of operations (no BLAS, no ``numpy.linalg``), so an estimate is the same to the bit on
every CPU and a replay reproduces the logged one.

**Predict** with an odometry increment ``(dx, dy, dyaw)`` measured in the base frame at the
previous pose (what a wheel encoder integration gives between two control steps)::

    x' = x + cos(yaw) dx - sin(yaw) dy
    y' = y + sin(yaw) dx + cos(yaw) dy
    yaw' = yaw + dyaw

with the Jacobian ``F`` of that motion and a process noise that grows with the motion, in the
base frame: ``σ_fwd = a_fwd |dx| + b``, ``σ_lat = a_lat |dy| + a_lat_fwd |dx| + b`` (mecanum
rollers slip sideways, so lateral motion drifts faster) and ``σ_yaw = a_yaw |dyaw| + a_yaw_trans
(|dx| + |dy|) + b_yaw``, rotated into the world frame.

**Update** with a full-pose fix ``z = (x, y, yaw)`` of standard deviations ``(σ_xy, σ_xy, σ_yaw)``:
``K = P (P + R)⁻¹``, ``x ← x + K wrap(z - x)``, ``P ← (I - K) P`` (then symmetrised); a fix that
carries no yaw (``yaw=None``) updates ``x, y`` only.
"""

from __future__ import annotations

from dataclasses import dataclass

from youbot_logs import pmath
from youbot_logs.errors import InputError
from youbot_logs.frames import wrap_angle

Mat3 = tuple[float, float, float, float, float, float, float, float, float]
"""A 3 × 3 matrix, row by row."""


@dataclass(frozen=True)
class EkfNoise:
    """Process and measurement noise (standard deviations; metres, radians)."""

    fwd_per_m: float = 0.02
    """Forward odometry error per metre driven forward."""
    lat_per_m: float = 0.05
    """Lateral odometry error per metre driven sideways (mecanum rollers slip)."""
    lat_per_fwd_m: float = 0.01
    """Lateral error per metre driven forward."""
    yaw_per_rad: float = 0.02
    """Yaw error per radian turned."""
    yaw_per_m: float = 0.01
    """Yaw error per metre driven (any direction)."""
    floor_m: float = 1e-4
    """Translation noise added to every step, so the covariance never collapses."""
    floor_rad: float = 1e-4
    """Yaw noise added to every step."""
    bias_walk: float = 1e-6
    """Random walk of each estimated odometry bias per step (:class:`BiasedState`), in its
    own unit: the biases are constant in a session, but a filter that can never move them
    again stops learning."""


@dataclass(frozen=True)
class EkfState:
    """A pose estimate and its covariance (row-major 3 × 3)."""

    x: float
    y: float
    yaw: float
    cov: Mat3

    @classmethod
    def at(cls, x: float, y: float, yaw: float, sigma_xy: float, sigma_yaw: float) -> EkfState:
        """A start at ``(x, y, yaw)`` with independent standard deviations."""
        vxy, vyaw = sigma_xy * sigma_xy, sigma_yaw * sigma_yaw
        return cls(x, y, yaw, (vxy, 0.0, 0.0, 0.0, vxy, 0.0, 0.0, 0.0, vyaw))

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.yaw)


def _mul(a: Mat3, b: Mat3) -> Mat3:
    return (
        a[0] * b[0] + a[1] * b[3] + a[2] * b[6],
        a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
        a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
        a[3] * b[0] + a[4] * b[3] + a[5] * b[6],
        a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
        a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
        a[6] * b[0] + a[7] * b[3] + a[8] * b[6],
        a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
        a[6] * b[2] + a[7] * b[5] + a[8] * b[8],
    )


def _transpose(a: Mat3) -> Mat3:
    return (a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8])


def _add(a: Mat3, b: Mat3) -> Mat3:
    return (
        a[0] + b[0],
        a[1] + b[1],
        a[2] + b[2],
        a[3] + b[3],
        a[4] + b[4],
        a[5] + b[5],
        a[6] + b[6],
        a[7] + b[7],
        a[8] + b[8],
    )


def _symmetric(a: Mat3) -> Mat3:
    """``(A + Aᵀ) / 2``: keeps a covariance symmetric against rounding."""
    m01 = 0.5 * (a[1] + a[3])
    m02 = 0.5 * (a[2] + a[6])
    m12 = 0.5 * (a[5] + a[7])
    return (a[0], m01, m02, m01, a[4], m12, m02, m12, a[8])


def _inverse(a: Mat3) -> Mat3:
    """The inverse by the adjugate (``a`` is a covariance plus noise: positive definite)."""
    c00 = a[4] * a[8] - a[5] * a[7]
    c01 = a[5] * a[6] - a[3] * a[8]
    c02 = a[3] * a[7] - a[4] * a[6]
    det = a[0] * c00 + a[1] * c01 + a[2] * c02
    if not det > 0.0:
        raise InputError(f"EKF: the innovation covariance is not positive definite (det {det})")
    inv = 1.0 / det
    return (
        c00 * inv,
        (a[2] * a[7] - a[1] * a[8]) * inv,
        (a[1] * a[5] - a[2] * a[4]) * inv,
        c01 * inv,
        (a[0] * a[8] - a[2] * a[6]) * inv,
        (a[2] * a[3] - a[0] * a[5]) * inv,
        c02 * inv,
        (a[1] * a[6] - a[0] * a[7]) * inv,
        (a[0] * a[4] - a[1] * a[3]) * inv,
    )


def _step_sigmas(dx: float, dy: float, dyaw: float, noise: EkfNoise) -> tuple[float, float, float]:
    """The process noise's standard deviations of one increment: forward, lateral, yaw."""
    adx, ady = abs(dx), abs(dy)
    sf = noise.fwd_per_m * adx + noise.floor_m
    sl = noise.lat_per_m * ady + noise.lat_per_fwd_m * adx + noise.floor_m
    sy = noise.yaw_per_rad * abs(dyaw) + noise.yaw_per_m * (adx + ady) + noise.floor_rad
    return sf, sl, sy


def predict(
    state: EkfState, dx: float, dy: float, dyaw: float, noise: EkfNoise = EkfNoise()
) -> EkfState:
    """The state after an odometry increment ``(dx, dy, dyaw)`` in the base frame."""
    s, c = pmath.sincos(state.yaw)
    x = state.x + (c * dx - s * dy)
    y = state.y + (s * dx + c * dy)
    yaw = wrap_angle(state.yaw + dyaw)
    # F = d(x', y', yaw') / d(x, y, yaw)
    f: Mat3 = (1.0, 0.0, -s * dx - c * dy, 0.0, 1.0, c * dx - s * dy, 0.0, 0.0, 1.0)
    sf, sl, sy = _step_sigmas(dx, dy, dyaw, noise)
    # Q = G diag(sf², sl², sy²) Gᵀ, G the base -> world rotation
    vf, vl = sf * sf, sl * sl
    q: Mat3 = (
        c * c * vf + s * s * vl,
        c * s * (vf - vl),
        0.0,
        c * s * (vf - vl),
        s * s * vf + c * c * vl,
        0.0,
        0.0,
        0.0,
        sy * sy,
    )
    cov = _symmetric(_add(_mul(_mul(f, state.cov), _transpose(f)), q))
    return EkfState(x, y, yaw, cov)


def update_fix(
    state: EkfState,
    x: float,
    y: float,
    yaw: float | None,
    sigma_xy: float,
    sigma_yaw: float = 0.0,
) -> EkfState:
    """The state corrected by an absolute fix (``yaw=None``: a position-only fix)."""
    if not sigma_xy > 0.0 or (yaw is not None and not sigma_yaw > 0.0):
        raise InputError("EKF: a fix needs positive standard deviations")
    p = state.cov
    vxy = sigma_xy * sigma_xy
    if yaw is None:
        # H = [[1,0,0],[0,1,0]]: a 2 × 2 innovation
        s00, s01, s11 = p[0] + vxy, p[1], p[4] + vxy
        det = s00 * s11 - s01 * s01
        i00, i01, i11 = s11 / det, -s01 / det, s00 / det
        # K = P Hᵀ S⁻¹ (3 × 2)
        k = [
            (p[3 * r] * i00 + p[3 * r + 1] * i01, p[3 * r] * i01 + p[3 * r + 1] * i11)
            for r in range(3)
        ]
        ex, ey = x - state.x, y - state.y
        nx = state.x + (k[0][0] * ex + k[0][1] * ey)
        ny = state.y + (k[1][0] * ex + k[1][1] * ey)
        nyaw = wrap_angle(state.yaw + (k[2][0] * ex + k[2][1] * ey))
        ikh: Mat3 = (
            1.0 - k[0][0],
            -k[0][1],
            0.0,
            -k[1][0],
            1.0 - k[1][1],
            0.0,
            -k[2][0],
            -k[2][1],
            1.0,
        )
    else:
        r: Mat3 = (vxy, 0.0, 0.0, 0.0, vxy, 0.0, 0.0, 0.0, sigma_yaw * sigma_yaw)
        kg = _mul(p, _inverse(_add(p, r)))
        e = (x - state.x, y - state.y, wrap_angle(yaw - state.yaw))
        nx = state.x + (kg[0] * e[0] + kg[1] * e[1] + kg[2] * e[2])
        ny = state.y + (kg[3] * e[0] + kg[4] * e[1] + kg[5] * e[2])
        nyaw = wrap_angle(state.yaw + (kg[6] * e[0] + kg[7] * e[1] + kg[8] * e[2]))
        ikh = (
            1.0 - kg[0],
            -kg[1],
            -kg[2],
            -kg[3],
            1.0 - kg[4],
            -kg[5],
            -kg[6],
            -kg[7],
            1.0 - kg[8],
        )
    return EkfState(nx, ny, nyaw, _symmetric(_mul(ikh, p)))


def _yaw_only(
    cov: tuple[float, ...], n: int, e: float, var: float, learn: bool
) -> tuple[list[float], tuple[float, ...]]:
    """A measurement of the yaw alone (``H`` picks state 2) of innovation ``e`` and variance
    ``var`` on an ``n``-state covariance: the state's increments and the new covariance.
    ``learn=False`` gives the states past the pose a zero gain (the consider update of
    :func:`update_fix_biased`)."""
    s = cov[2 * n + 2] + var
    k = [cov[r * n + 2] / s for r in range(n)]
    if not learn:
        for r in range(3, n):
            k[r] = 0.0
    out = [cov[r * n + col] - k[r] * cov[2 * n + col] for r in range(n) for col in range(n)]
    if not learn:
        for r in range(3, n):
            for col in range(3):
                out[r * n + col] = out[col * n + r]
    return [kr * e for kr in k], _symmetric_n(out, n)


def update_yaw(state: EkfState, yaw: float, sigma_yaw: float) -> EkfState:
    """The state corrected by a measurement of its yaw alone (standard deviation
    ``sigma_yaw``)."""
    if not sigma_yaw > 0.0:
        raise InputError("EKF: a yaw measurement needs a positive standard deviation")
    d, cov = _yaw_only(state.cov, 3, wrap_angle(yaw - state.yaw), sigma_yaw * sigma_yaw, True)
    return EkfState(
        state.x + d[0],
        state.y + d[1],
        wrap_angle(state.yaw + d[2]),
        cov,  # type: ignore[arg-type]
    )


N_STATE = 7
"""The augmented state: ``x, y, yaw`` and the odometry's four systematic errors."""


@dataclass(frozen=True)
class BiasedState:
    """A pose estimate augmented with the wheel odometry's systematic errors, the four the
    realistic world draws per session: forward, lateral and yaw scale errors and a yaw drift
    per metre driven. An odometry reading ``(dx, dy, dyaw)`` of a true increment
    ``(tx, ty, tyaw)`` is ``(tx (1 + b0), ty (1 + b1), tyaw (1 + b2) + b3 (|dx| + |dy|))``, so
    the filter predicts with the reading corrected by its current biases; the fixes make the
    biases observable over the first tens of metres (a match, :func:`update_fix_biased` with
    ``learn=False``, does not move them). ``cov`` is the 7 × 7
    covariance, row by row."""

    x: float
    y: float
    yaw: float
    bias: tuple[float, float, float, float]
    cov: tuple[float, ...]

    @classmethod
    def at(
        cls,
        x: float,
        y: float,
        yaw: float,
        sigma_xy: float,
        sigma_yaw: float,
        bias_sigma: tuple[float, float, float, float],
    ) -> BiasedState:
        """A start at ``(x, y, yaw)``, biases 0 with standard deviations ``bias_sigma``."""
        diag = (
            sigma_xy * sigma_xy,
            sigma_xy * sigma_xy,
            sigma_yaw * sigma_yaw,
            *(b * b for b in bias_sigma),
        )
        cov = [0.0] * (N_STATE * N_STATE)
        for i in range(N_STATE):
            cov[i * N_STATE + i] = diag[i]
        return cls(x, y, yaw, (0.0, 0.0, 0.0, 0.0), tuple(cov))

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.yaw)

    def pose_state(self) -> EkfState:
        """The pose and its 3 × 3 block of the covariance."""
        c, n = self.cov, N_STATE
        block: Mat3 = (
            c[0], c[1], c[2], c[n], c[n + 1], c[n + 2], c[2 * n], c[2 * n + 1], c[2 * n + 2]
        )  # fmt: skip
        return EkfState(self.x, self.y, self.yaw, block)


def _symmetric_n(a: list[float], n: int) -> tuple[float, ...]:
    for i in range(n):
        for j in range(i + 1, n):
            m = 0.5 * (a[i * n + j] + a[j * n + i])
            a[i * n + j] = m
            a[j * n + i] = m
    return tuple(a)


def predict_biased(
    state: BiasedState, dx: float, dy: float, dyaw: float, noise: EkfNoise = EkfNoise()
) -> BiasedState:
    """:func:`predict` with the reading corrected by the state's biases, and the biases'
    share of the uncertainty carried by the Jacobian."""
    n = N_STATE
    bf, bl, by, bd = state.bias
    adx, ady = abs(dx), abs(dy)
    dist = adx + ady
    gf, gl, gy = 1.0 / (1.0 + bf), 1.0 / (1.0 + bl), 1.0 / (1.0 + by)
    tx, ty = dx * gf, dy * gl
    tyaw = (dyaw - bd * dist) * gy
    s, c = pmath.sincos(state.yaw)
    x = state.x + (c * tx - s * ty)
    y = state.y + (s * tx + c * ty)
    yaw = wrap_angle(state.yaw + tyaw)
    # F = I + E; E has rows 0-2 only: d(x', y', yaw') / d(yaw, biases)
    dtx, dty = -tx * gf, -ty * gl
    e = [0.0] * (3 * n)
    e[2] = -s * tx - c * ty
    e[3] = c * dtx
    e[4] = -s * dty
    e[n + 2] = c * tx - s * ty
    e[n + 3] = s * dtx
    e[n + 4] = c * dty
    e[2 * n + 5] = -tyaw * gy
    e[2 * n + 6] = -dist * gy
    p = state.cov
    a = list(p)  # A = F P: rows 0-2 gain E P
    for i in range(3):
        for k in range(n):
            acc = a[i * n + k]
            for j in range(n):
                acc += e[i * n + j] * p[j * n + k]
            a[i * n + k] = acc
    b = list(a)  # B = A Fᵀ: columns 0-2 gain A Eᵀ
    for r in range(n):
        for i in range(3):
            acc = b[r * n + i]
            for j in range(n):
                acc += a[r * n + j] * e[i * n + j]
            b[r * n + i] = acc
    sf, sl, sy = _step_sigmas(dx, dy, dyaw, noise)
    vf, vl = sf * sf, sl * sl
    b[0] += c * c * vf + s * s * vl
    b[1] += c * s * (vf - vl)
    b[n] += c * s * (vf - vl)
    b[n + 1] += s * s * vf + c * c * vl
    b[2 * n + 2] += sy * sy
    w = noise.bias_walk * noise.bias_walk
    for i in range(3, n):
        b[i * n + i] += w
    return BiasedState(x, y, yaw, state.bias, _symmetric_n(b, n))


def update_yaw_biased(
    state: BiasedState, yaw: float, sigma_yaw: float, learn: bool = True
) -> BiasedState:
    """:func:`update_yaw` of the augmented state (``learn``: as in :func:`update_fix_biased`)."""
    if not sigma_yaw > 0.0:
        raise InputError("EKF: a yaw measurement needs a positive standard deviation")
    e = wrap_angle(yaw - state.yaw)
    d, cov = _yaw_only(state.cov, N_STATE, e, sigma_yaw * sigma_yaw, learn)
    bias = (
        state.bias[0] + d[3],
        state.bias[1] + d[4],
        state.bias[2] + d[5],
        state.bias[3] + d[6],
    )
    return BiasedState(state.x + d[0], state.y + d[1], wrap_angle(state.yaw + d[2]), bias, cov)


def update_fix_biased(
    state: BiasedState,
    x: float,
    y: float,
    yaw: float,
    sigma_xy: float,
    sigma_yaw: float,
    learn: bool = True,
) -> BiasedState:
    """:func:`update_fix` (a full-pose fix) of the augmented state: the innovation moves the
    biases too, by their correlation with the pose. ``learn=False`` keeps the biases and their
    covariance as they are (a Schmidt "consider" update: the pose's gain is the optimal one, the
    biases' zero): for a correction whose error is not independent of the pose's, as a scan
    match against the map drawn at the poses before is not."""
    if not (sigma_xy > 0.0 and sigma_yaw > 0.0):
        raise InputError("EKF: a fix needs positive standard deviations")
    n = N_STATE
    p = state.cov
    vxy = sigma_xy * sigma_xy
    sm: Mat3 = (
        p[0] + vxy, p[1], p[2],
        p[n], p[n + 1] + vxy, p[n + 2],
        p[2 * n], p[2 * n + 1], p[2 * n + 2] + sigma_yaw * sigma_yaw,
    )  # fmt: skip
    si = _inverse(sm)
    # K = P Hᵀ S⁻¹ (n × 3): P's first three columns times S⁻¹
    k = [0.0] * (3 * n)
    for r in range(n):
        for j in range(3):
            k[r * 3 + j] = p[r * n] * si[j] + p[r * n + 1] * si[3 + j] + p[r * n + 2] * si[6 + j]
    ev = (x - state.x, y - state.y, wrap_angle(yaw - state.yaw))
    if not learn:
        for i in range(9, 3 * n):
            k[i] = 0.0
    d = [k[r * 3] * ev[0] + k[r * 3 + 1] * ev[1] + k[r * 3 + 2] * ev[2] for r in range(n)]
    # P ← P - K (H P): H P is P's first three rows
    out = list(p)
    for r in range(n):
        for col in range(n):
            out[r * n + col] = p[r * n + col] - (
                k[r * 3] * p[col] + k[r * 3 + 1] * p[n + col] + k[r * 3 + 2] * p[2 * n + col]
            )
    if not learn:
        # The Joseph form with the optimal pose gain and the biases' gain 0: the pose block and
        # the pose-bias block shrink by (I - K_pose) (as above), the bias block stays, and the
        # bias-pose block is the pose-bias block's transpose (above, rows 3-6 kept P's).
        for r in range(3, n):
            for col in range(3):
                out[r * n + col] = out[col * n + r]
    bias = (
        state.bias[0] + d[3],
        state.bias[1] + d[4],
        state.bias[2] + d[5],
        state.bias[3] + d[6],
    )
    return BiasedState(
        state.x + d[0],
        state.y + d[1],
        wrap_angle(state.yaw + d[2]),
        bias,
        _symmetric_n(out, n),
    )


inverse = _inverse
"""The inverse of a positive definite 3 x 3 matrix (InputError otherwise)."""

__all__ = [
    "N_STATE",
    "BiasedState",
    "EkfNoise",
    "EkfState",
    "Mat3",
    "inverse",
    "predict",
    "predict_biased",
    "update_fix",
    "update_fix_biased",
    "update_yaw",
    "update_yaw_biased",
]
