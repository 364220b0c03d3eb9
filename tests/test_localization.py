"""youbot_logs.localization: trajectory error as evo defines it, and the planar EKF.

The references here use what the kernels must not (homogeneous matrices, numpy.linalg): the
closed forms of the package are held against the textbook definitions."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from youbot_logs.errors import InputError
from youbot_logs.localization import (
    EkfNoise,
    EkfState,
    predict,
    trajectory_error,
    update_fix,
)
from youbot_logs.localization.trajectory import segment_ends


def _se2(x: float, y: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def _walk(rng: np.random.Generator, n: int) -> np.ndarray:
    yaw = np.cumsum(rng.normal(0.0, 0.05, n))
    step = rng.uniform(0.02, 0.08, n)
    return np.stack([np.cumsum(step * np.cos(yaw)), np.cumsum(step * np.sin(yaw)), yaw], axis=1)


def test_a_perfect_estimate_has_no_error() -> None:
    q = _walk(np.random.default_rng(0), 200)
    e = trajectory_error(q, q)
    assert e.ape_rmse_m == e.ape_max_m == e.ape_yaw_rmse_rad == 0.0
    assert e.rpe_pairs > 3 and e.rpe_rmse_m == 0.0 and e.rpe_yaw_rmse_rad == 0.0


def test_a_constant_offset_is_all_absolute_and_no_relative_error() -> None:
    q = _walk(np.random.default_rng(1), 300)
    p = q + np.array([0.03, -0.04, 0.0])
    e = trajectory_error(p, q)
    assert e.ape_rmse_m == pytest.approx(0.05, abs=1e-12)
    assert e.ape_max_m == pytest.approx(0.05, abs=1e-12)
    assert e.rpe_rmse_m == pytest.approx(0.0, abs=1e-12)


def test_a_scale_error_shows_in_the_relative_error_per_metre() -> None:
    x = np.arange(0.0, 5.0001, 0.05)
    q = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)
    p = q * np.array([1.02, 1.0, 1.0])  # odometry 2 % long
    e = trajectory_error(p, q, delta_m=1.0)
    assert e.rpe_pairs == 5
    assert e.rpe_rmse_m == pytest.approx(0.02, rel=1e-9)
    assert e.ape_max_m == pytest.approx(0.1, rel=1e-9)


def test_yaw_errors_wrap() -> None:
    q = np.zeros((3, 3))
    p = np.array([[0.0, 0.0, 2 * math.pi - 0.01], [0.0, 0.0, -0.01], [0.0, 0.0, 0.01]])
    assert trajectory_error(p, q).ape_yaw_rmse_rad == pytest.approx(0.01, rel=1e-9)


@given(st.integers(0, 2**32 - 1), st.floats(0.3, 2.0))
def test_rpe_is_evos_definition(seed: int, delta: float) -> None:
    """RPE = RMSE over the segments of |trans((Q_i⁻¹ Q_j)⁻¹ (P_i⁻¹ P_j))| (and its angle),
    with homogeneous matrices, on random trajectories."""
    rng = np.random.default_rng(seed)
    q = _walk(rng, 150)
    p = q + rng.normal(0.0, [0.02, 0.02, 0.01], q.shape)
    e = trajectory_error(p, q, delta_m=delta)
    ids = segment_ends(q, delta)
    t_err, r_err = [], []
    for i, j in itertools.pairwise(ids):
        qi, qj, pi, pj = (_se2(*v) for v in (q[i], q[j], p[i], p[j]))
        err = np.linalg.inv(np.linalg.inv(qi) @ qj) @ (np.linalg.inv(pi) @ pj)
        t_err.append(math.hypot(err[0, 2], err[1, 2]))
        r_err.append(math.atan2(err[1, 0], err[0, 0]))
    assert e.rpe_pairs == len(t_err)
    if t_err:
        assert e.rpe_rmse_m == pytest.approx(math.sqrt(np.mean(np.square(t_err))), rel=1e-9)
        assert e.rpe_yaw_rmse_rad == pytest.approx(
            math.sqrt(np.mean(np.square(r_err))), rel=1e-7, abs=1e-12
        )
    ape = np.hypot(*(p[:, :2] - q[:, :2]).T)
    assert e.ape_rmse_m == pytest.approx(math.sqrt(np.mean(ape**2)), rel=1e-12)


def test_segments_follow_the_path_length() -> None:
    x = np.array([0.0, 0.4, 0.8, 1.2, 1.6, 2.0, 2.4])
    q = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)
    assert segment_ends(q, 1.0) == [0, 3, 6]


def test_no_segment_when_the_robot_stays_put() -> None:
    q = np.zeros((10, 3))
    e = trajectory_error(q, q)
    assert e.rpe_pairs == 0 and e.rpe_rmse_m is None and e.rpe_yaw_rmse_rad is None


@pytest.mark.parametrize(
    ("est", "truth", "words"),
    [
        (np.zeros((3, 3)), np.zeros((4, 3)), "pair up"),
        (np.zeros((3, 2)), np.zeros((3, 2)), "(N, 3)"),
        (np.full((3, 3), np.nan), np.zeros((3, 3)), "finite"),
        (np.zeros((0, 3)), np.zeros((0, 3)), "no poses"),
    ],
)
def test_bad_trajectories_are_one_clear_error(
    est: np.ndarray, truth: np.ndarray, words: str
) -> None:
    with pytest.raises(InputError, match=words.replace("(", r"\(").replace(")", r"\)")):
        trajectory_error(est, truth)


# -- the EKF ------------------------------------------------------------------------------------


def test_predict_moves_in_the_base_frame() -> None:
    s0 = EkfState.at(1.0, 2.0, math.pi / 2, 0.01, 0.01)
    s1 = predict(s0, 1.0, 0.5, 0.1)  # 1 m forward = +y, 0.5 m left = -x
    assert (s1.x, s1.y) == pytest.approx((0.5, 3.0), abs=1e-12)
    assert s1.yaw == pytest.approx(math.pi / 2 + 0.1, abs=1e-12)


@given(st.integers(0, 2**32 - 1))
def test_the_covariance_is_the_textbook_one(seed: int) -> None:
    """P' = F P Fᵀ + G Q Gᵀ, then K = P (P + R)⁻¹ and (I - K) P, against numpy.linalg."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(3, 3))
    p0 = a @ a.T * 0.01 + np.eye(3) * 1e-4
    yaw = float(rng.uniform(-3, 3))
    state = EkfState(0.3, -0.2, yaw, tuple(p0.ravel().tolist()))  # type: ignore[arg-type]
    dx, dy, dyaw = (float(v) for v in rng.normal(0.0, [0.05, 0.02, 0.03]))
    noise = EkfNoise()
    s1 = predict(state, dx, dy, dyaw, noise)
    c, s = math.cos(yaw), math.sin(yaw)
    f = np.array([[1, 0, -s * dx - c * dy], [0, 1, c * dx - s * dy], [0, 0, 1.0]])
    g = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    sf = noise.fwd_per_m * abs(dx) + noise.floor_m
    sl = noise.lat_per_m * abs(dy) + noise.lat_per_fwd_m * abs(dx) + noise.floor_m
    sy = noise.yaw_per_rad * abs(dyaw) + noise.yaw_per_m * (abs(dx) + abs(dy)) + noise.floor_rad
    want = f @ p0 @ f.T + g @ np.diag([sf**2, sl**2, sy**2]) @ g.T
    assert np.allclose(np.array(s1.cov).reshape(3, 3), want, rtol=1e-9, atol=1e-15)
    z = (s1.x + 0.02, s1.y - 0.01, s1.yaw + 0.005)
    s2 = update_fix(s1, *z, sigma_xy=0.03, sigma_yaw=0.01)
    p1 = np.array(s1.cov).reshape(3, 3)
    r = np.diag([0.03**2, 0.03**2, 0.01**2])
    k = p1 @ np.linalg.inv(p1 + r)
    want_x = np.array(s1.pose) + k @ (np.array(z) - np.array(s1.pose))
    assert s2.pose == pytest.approx(tuple(want_x), abs=1e-12)
    assert np.allclose(np.array(s2.cov).reshape(3, 3), (np.eye(3) - k) @ p1, rtol=1e-7, atol=1e-15)


def test_a_position_fix_is_the_two_row_update() -> None:
    s1 = EkfState(0.0, 0.0, 0.2, (4e-4, 1e-5, 2e-5, 1e-5, 3e-4, -1e-5, 2e-5, -1e-5, 1e-4))
    s2 = update_fix(s1, 0.05, -0.02, None, sigma_xy=0.02)
    p = np.array(s1.cov).reshape(3, 3)
    h = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    k = p @ h.T @ np.linalg.inv(h @ p @ h.T + np.eye(2) * 0.02**2)
    want = np.array(s1.pose) + k @ np.array([0.05, -0.02])
    assert s2.pose == pytest.approx(tuple(want), abs=1e-12)
    assert s2.cov[0] < s1.cov[0] and s2.cov[4] < s1.cov[4]


def test_fusion_beats_odometry_and_the_fix_alone() -> None:
    """A drive with a 3 % odometry scale error, a 0.002 rad/s yaw bias and white noise, and a
    1 Hz fix with 5 cm noise: the EKF is closer to the truth than either input (APE RMSE).
    (The filter has no bias states: a larger systematic yaw bias than its process noise covers
    makes it overconfident in yaw.)"""
    rng = np.random.default_rng(7)
    dt, n = 0.05, 2400  # 120 s
    truth = np.zeros((n, 3))
    odom = np.zeros((n, 3))
    est = np.zeros((n, 3))
    fix_only = np.zeros((n, 3))
    state = EkfState.at(0.0, 0.0, 0.0, 0.01, 0.01)
    last_fix = (0.0, 0.0, 0.0)
    for k in range(1, n):
        v, w = 0.5, 0.3 * math.sin(k * dt * 0.2)
        dx, dyaw = v * dt, w * dt
        x, y, yaw = truth[k - 1]
        truth[k] = (x + dx * math.cos(yaw), y + dx * math.sin(yaw), yaw + dyaw)
        mdx = dx * 1.03 + rng.normal(0, 0.002)
        mdy = rng.normal(0, 0.002)
        mdyaw = dyaw + 0.002 * dt + rng.normal(0, 0.001)  # a 0.002 rad/s yaw bias
        ox, oy, oyaw = odom[k - 1]
        c, s = math.cos(oyaw), math.sin(oyaw)
        odom[k] = (ox + c * mdx - s * mdy, oy + s * mdx + c * mdy, oyaw + mdyaw)
        state = predict(state, mdx, mdy, mdyaw)
        if k % 20 == 0:
            fx, fy = truth[k, :2] + rng.normal(0, 0.05, 2)
            state = update_fix(state, float(fx), float(fy), None, sigma_xy=0.05)
            last_fix = (float(fx), float(fy), float(truth[k, 2]))
        est[k] = state.pose
        fix_only[k] = last_fix
    e_ekf = trajectory_error(est, truth).ape_rmse_m
    e_odom = trajectory_error(odom, truth).ape_rmse_m
    e_fix = trajectory_error(fix_only, truth).ape_rmse_m
    assert e_ekf < 0.5 * e_fix < e_odom, (e_ekf, e_fix, e_odom)


def test_the_estimate_repeats_to_the_bit() -> None:
    def run() -> tuple[float, ...]:
        st_ = EkfState.at(0.1, 0.2, 0.3, 0.01, 0.01)
        for k in range(500):
            st_ = predict(st_, 0.02, 0.001 * (k % 3), 0.003)
            if k % 10 == 0:
                st_ = update_fix(st_, 0.1 + 0.02 * k, 0.2, 0.3 + 0.003 * k, 0.03, 0.01)
        return (st_.x, st_.y, st_.yaw, *st_.cov)

    assert run() == run()


def test_a_fix_without_a_spread_is_refused() -> None:
    with pytest.raises(InputError, match="positive"):
        update_fix(EkfState.at(0, 0, 0, 0.1, 0.1), 0, 0, 0, sigma_xy=0.0, sigma_yaw=0.1)
