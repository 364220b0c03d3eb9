"""``localization.estimate_odometry_bias``: the EKF that learns the wheel odometry's systematic
errors.

A synthetic drive with the realistic world's odometry model (numpy only) shows the filter
recovering the session's biases and beating the 3-state filter. A real realistic-profile
recording with the key (pybullet DIRECT, kept short) replays bit for bit, also in a process
without FMA, and a branch resumes it exactly: the biases and their covariance are in the
checkpoints.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import record
from test_noise import REALISTIC, assert_exact_and_branches, assert_exact_without_fma

from youbot_logs.config import Config
from youbot_logs.frames import GridSpec, compose
from youbot_logs.localization.ekf import (
    N_STATE,
    EkfNoise,
    predict,
    predict_biased,
    update_fix_biased,
)
from youbot_logs.localization.localizer import Localizer, LocalizerState
from youbot_logs.replay.run import replay_file
from youbot_logs.sim import noise

BIASED = (
    "--set",
    "localization.kind=scan_match",
    "--set",
    "localization.estimate_odometry_bias=true",
)
PROF = noise.profile("realistic")
SIGMAS = (PROF.odom_scale_fwd, PROF.odom_scale_lat, PROF.odom_scale_yaw, PROF.odom_yaw_bias_per_m)


def _drive(seed: int, steps: int = 6000) -> tuple[list, list, list]:
    """Truth, odometry and 5 Hz fixes of a drive of forward arcs and sideways legs (0.05 s
    steps), with the biases the realistic world draws for ``seed``."""
    rng = np.random.default_rng(seed)
    bias = noise.odometry_bias(PROF, np.random.default_rng(seed + 100))
    truth, odom = [(0.0, 0.0, 0.0)], [(0.0, 0.0, 0.0)]
    fixes: list = [(0.0, 0.0, 0.0)]
    for k in range(1, steps):
        phase = (k // 200) % 3
        inc = ((0.03, 0.0, 0.02), (0.0, 0.02, 0.0), (0.025, 0.005, -0.03))[phase]
        truth.append(compose(truth[-1], inc))
        odom.append(compose(odom[-1], noise.odometry_step(inc, bias, PROF, rng)))
        if k % 4 == 0:
            t = truth[-1]
            z = rng.standard_normal(3)
            fixes.append((t[0] + 0.02 * z[0], t[1] + 0.02 * z[1], t[2] + 0.057 * z[2]))
        else:
            fixes.append(None)
    return truth, odom, fixes


def _run(estimate: bool, truth: list, odom: list, fixes: list) -> tuple[float, Localizer]:
    cfg = Config().with_values(
        {"localization.kind": "ekf", "localization.estimate_odometry_bias": estimate}
    )
    model = EkfNoise(
        fwd_per_m=PROF.odom_fwd_per_m,
        lat_per_m=PROF.odom_lat_per_m,
        lat_per_fwd_m=PROF.odom_lat_per_fwd_m,
        yaw_per_rad=PROF.odom_yaw_per_rad,
        yaw_per_m=PROF.odom_yaw_per_m,
    )
    spec = GridSpec((0.0, 0.0), 50.0, 10)
    loc = Localizer(cfg.localization, spec, 0.02, 0.057, model, SIGMAS)
    err = []
    for t, o, f in zip(truth, odom, fixes, strict=True):
        p = loc.step(o, f)
        err.append(math.hypot(p[0] - t[0], p[1] - t[1]))
    half = len(err) // 2
    return float(np.sqrt(np.mean(np.square(err[half:])))), loc


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_filter_learns_the_biases_and_localizes_better(seed: int) -> None:
    drive = _drive(seed)
    plain, loc0 = _run(False, *drive)
    learned, loc = _run(True, *drive)
    assert loc0.odometry_bias is None and loc.full is not None
    true_bias = noise.odometry_bias(PROF, np.random.default_rng(seed + 100))
    est = loc.odometry_bias
    assert est is not None
    for i in range(4):  # each within a quarter of itself, or a tenth of its prior
        assert abs(est[i] - true_bias[i]) < 0.25 * abs(true_bias[i]) + 0.1 * SIGMAS[i], (i, est)
    assert learned < 0.6 * plain, (learned, plain)


def test_the_biased_prediction_is_the_plain_one_at_zero_bias_and_certainty() -> None:
    """With the biases 0 and certain (no walk), the pose part predicts as the 3-state filter."""
    from youbot_logs.localization.ekf import BiasedState, EkfState

    quiet = EkfNoise(bias_walk=0.0)
    b = BiasedState.at(1.0, 2.0, 0.3, 0.02, 0.05, (0.0, 0.0, 0.0, 0.0))
    e = EkfState.at(1.0, 2.0, 0.3, 0.02, 0.05)
    for inc in ((0.04, 0.0, 0.01), (0.0, 0.03, -0.02), (0.02, -0.01, 0.0)):
        b = predict_biased(b, *inc, quiet)
        e = predict(e, *inc, quiet)
    ps = b.pose_state()
    assert ps.pose == e.pose
    assert np.allclose(ps.cov, e.cov, rtol=1e-12, atol=0.0)
    assert len(b.cov) == N_STATE * N_STATE


def test_a_match_corrects_the_pose_but_teaches_the_biases_nothing() -> None:
    """The Schmidt update: the pose part as a learning update's, the biases and their block
    kept, the covariance symmetric and positive semi-definite."""
    truth, odom, fixes = _drive(1, steps=600)
    _, loc = _run(True, truth, odom, fixes)
    full = loc.full
    assert full is not None
    z = (full.x + 0.03, full.y - 0.02, full.yaw + 0.01)
    learnt = update_fix_biased(full, *z, 0.1, 0.03)
    kept = update_fix_biased(full, *z, 0.1, 0.03, learn=False)
    assert kept.pose == learnt.pose and kept.pose_state().cov == learnt.pose_state().cov
    assert kept.bias == full.bias and learnt.bias != full.bias
    n = N_STATE
    cov = np.array(kept.cov).reshape(n, n)
    assert np.array_equal(cov[3:, 3:], np.array(full.cov).reshape(n, n)[3:, 3:])
    assert np.array_equal(cov, cov.T)
    assert np.linalg.eigvalsh(cov).min() > -1e-15


def test_a_checkpoint_holds_the_biases() -> None:
    truth, odom, fixes = _drive(0, steps=800)
    _, loc = _run(True, truth, odom, fixes)
    st = loc.save()
    assert len(st.full) == 4 + N_STATE * N_STATE
    cfg = Config().with_values(
        {"localization.kind": "ekf", "localization.estimate_odometry_bias": True}
    )
    again = Localizer(cfg.localization, loc.spec, 0.02, 0.057, loc.noise, SIGMAS)
    again.load(LocalizerState(**{**st.__dict__}))
    assert again.full == loc.full and again.state == loc.state
    plain = Localizer(
        Config().with_values({"localization.kind": "ekf"}).localization, loc.spec, 0.02, 0.057
    )
    with pytest.raises(ValueError, match="biases"):
        plain.load(st)


@pytest.fixture(scope="module")
def biased_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """12 s of the seed stack on the house, realistic profile, scan matching with the EKF
    learning the biases from the fixes."""
    out = tmp_path_factory.mktemp("bias") / "biased.mcap"
    return record(out, *REALISTIC, *BIASED, duration=12.0)


def test_a_biased_log_replays_exactly_and_branches_as_its_parent(
    biased_log: Path, tmp_path: Path
) -> None:
    s = assert_exact_and_branches(biased_log, "scan_match", "6.05", tmp_path / "b.mcap")
    assert s.ape_rmse_m_logged > 0.0
    plain = replay_file(
        biased_log, ["localization.estimate_odometry_bias=false"], background=False
    ).summary
    assert plain.poses_changed > 100


def test_a_biased_log_is_exact_without_fma(biased_log: Path) -> None:
    assert_exact_without_fma(biased_log)
