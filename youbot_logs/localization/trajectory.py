"""Trajectory error of an estimate against the truth, as evo defines it.

Both trajectories are planar poses ``(x, y, yaw)`` at the same instants (row ``i`` of one is the
same time as row ``i`` of the other) in the same fixed frame, so no alignment is applied (evo's
``--align`` off: the frames coincide by construction).

- **APE** (absolute pose error): per pose, the translation error ``|t_est - t_true|`` and the yaw
  error ``wrap(yaw_est - yaw_true)``; reported as RMSE and max (translation) and RMSE (yaw).
- **RPE** (relative pose error) over ``delta_m`` metres: the truth is cut into consecutive
  segments each at least ``delta_m`` long by path length (evo's ``delta_unit=m`` without
  ``all_pairs``: the first pose, then each pose at which the path since the last chosen one
  reaches ``delta_m``). For each segment ``(i, j)`` the error is the relative motion of the
  estimate composed with the inverse of the truth's, ``E = (Q_i⁻¹ Q_j)⁻¹ (P_i⁻¹ P_j)``: its
  translation's norm and its angle; reported as RMSE over the segments. ``None`` where the truth
  travels less than ``delta_m`` (no segment).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from youbot_logs import pmath
from youbot_logs.errors import InputError

F64 = NDArray[np.float64]


def wrap(a: F64) -> F64:
    """Angles wrapped to ``[-pi, pi)``, elementwise (as :func:`youbot_logs.frames.wrap_angle`)."""
    out: F64 = (a + math.pi) % (2.0 * math.pi) - math.pi
    return out


@dataclass(frozen=True)
class TrajectoryError:
    """APE and RPE figures of one estimate (metres and radians)."""

    poses: int
    ape_rmse_m: float
    ape_max_m: float
    ape_mean_m: float
    ape_yaw_rmse_rad: float
    rpe_delta_m: float
    rpe_pairs: int
    rpe_rmse_m: float | None
    rpe_yaw_rmse_rad: float | None

    def as_dict(self) -> dict[str, float | int | None]:
        return {
            "poses": self.poses,
            "ape_rmse_m": self.ape_rmse_m,
            "ape_max_m": self.ape_max_m,
            "ape_mean_m": self.ape_mean_m,
            "ape_yaw_rmse_rad": self.ape_yaw_rmse_rad,
            "rpe_delta_m": self.rpe_delta_m,
            "rpe_pairs": self.rpe_pairs,
            "rpe_rmse_m": self.rpe_rmse_m,
            "rpe_yaw_rmse_rad": self.rpe_yaw_rmse_rad,
        }


def _poses(a: ArrayLike, what: str) -> F64:
    p = np.asarray(a, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"{what}: expected an (N, 3) array of x, y, yaw, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError(f"{what}: poses must be finite")
    return p


def _rms(v: F64) -> float:
    return float(np.sqrt(np.mean(v * v)))


def segment_ends(truth: ArrayLike, delta_m: float) -> list[int]:
    """Indices starting each RPE segment, and the last one's end (see the module's text)."""
    q = _poses(truth, "truth")
    step = pmath.hypot_array(np.diff(q[:, 0]), np.diff(q[:, 1]))
    ids = [0]
    run = 0.0
    for i, d in enumerate(step.tolist(), start=1):
        run += d
        if run >= delta_m:
            ids.append(i)
            run = 0.0
    return ids


def _relative(p: F64, i: NDArray[np.intp], j: NDArray[np.intp]) -> tuple[F64, F64, F64]:
    """``P_i⁻¹ P_j`` for each pair: translation in frame ``i`` and the yaw difference."""
    s, c = pmath.sincos_array(p[i, 2])
    dx = p[j, 0] - p[i, 0]
    dy = p[j, 1] - p[i, 1]
    return c * dx + s * dy, -s * dx + c * dy, wrap(p[j, 2] - p[i, 2])


def trajectory_error(
    estimate: ArrayLike, truth: ArrayLike, *, delta_m: float = 1.0
) -> TrajectoryError:
    """APE and RPE of ``estimate`` against ``truth`` (rows at the same instants)."""
    p = _poses(estimate, "estimate")
    q = _poses(truth, "truth")
    if p.shape != q.shape:
        raise InputError(f"estimate has {len(p)} poses, truth {len(q)}: they must pair up")
    if len(p) == 0:
        raise InputError("no poses to compare")
    if not delta_m > 0.0:
        raise InputError(f"RPE delta must be positive, got {delta_m}")
    t_err = pmath.hypot_array(p[:, 0] - q[:, 0], p[:, 1] - q[:, 1])
    yaw_err = wrap(p[:, 2] - q[:, 2])
    ids = np.asarray(segment_ends(q, delta_m), dtype=np.intp)
    rpe_t: float | None = None
    rpe_yaw: float | None = None
    if len(ids) > 1:
        i, j = ids[:-1], ids[1:]
        ex, ey, eyaw = _relative(p, i, j)
        tx, ty, tyaw = _relative(q, i, j)
        # E = (Q_i⁻¹ Q_j)⁻¹ (P_i⁻¹ P_j) has the translation R_q(j)ᵀ (t_p - t_q): a rotation of
        # the difference, so its norm is the difference's
        rpe_t = _rms(pmath.hypot_array(ex - tx, ey - ty))
        rpe_yaw = _rms(wrap(eyaw - tyaw))
    return TrajectoryError(
        poses=len(p),
        ape_rmse_m=_rms(t_err),
        ape_max_m=float(np.max(t_err)),
        ape_mean_m=float(np.mean(t_err)),
        ape_yaw_rmse_rad=_rms(yaw_err),
        rpe_delta_m=float(delta_m),
        rpe_pairs=max(0, len(ids) - 1),
        rpe_rmse_m=rpe_t,
        rpe_yaw_rmse_rad=rpe_yaw,
    )


__all__ = ["TrajectoryError", "segment_ends", "trajectory_error", "wrap"]
