"""The structure heading (localization.structure_heading): the yaw a scan's walls give in a
building whose walls meet at right angles, its yaw-only EKF update, and its place in a session
and a replay."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import record

from youbot_logs.cli import main
from youbot_logs.config import Config, ConfigError, validate
from youbot_logs.frames import wrap_angle
from youbot_logs.localization import _kernels
from youbot_logs.localization.ekf import (
    BiasedState,
    EkfState,
    update_yaw,
    update_yaw_biased,
)
from youbot_logs.localization.heading import (
    BAND_M,
    BIN_M,
    MIN_LENGTH_M,
    MIN_POINTS,
    RANGE_M,
    Heading,
    structure_heading,
    yaw_of,
)

N_RAYS = 684
ANGLES = np.linspace(-2.0, 2.0, N_RAYS)
COS, SIN = np.cos(ANGLES), np.sin(ANGLES)


def _room_scan(
    rotation: float,
    at: tuple[float, float] = (0.4, -0.3),
    half: tuple[float, float] = (1.8, 1.3),
    noise: float = 0.0,
    seed: int = 0,
) -> np.ndarray:
    """The ranges a laser at ``at`` (room frame) sees of a rectangular room of half-sizes
    ``half`` whose walls run at ``rotation`` to the laser frame's x axis."""
    hx, hy = half
    ranges = np.full(N_RAYS, np.inf)
    c, s = math.cos(rotation), math.sin(rotation)
    for i, a in enumerate(ANGLES):
        # the ray in the room frame: the laser frame turned by -rotation
        dx = math.cos(a) * c + math.sin(a) * s
        dy = -math.cos(a) * s + math.sin(a) * c
        best = math.inf
        for d, p, h in ((dx, at[0], hx), (dy, at[1], hy)):
            if d != 0.0:
                for wall in (-h, h):
                    t = (wall - p) / d
                    if t > 0:
                        best = min(best, t)
        ranges[i] = best
    if noise > 0.0:
        rng = np.random.default_rng(seed)
        ranges = ranges + rng.normal(0.0, 1.0, N_RAYS) * np.maximum(noise, noise * ranges)
    return ranges


@pytest.mark.parametrize("rotation", [0.0, 0.1234, -0.6, 1.2, 2.9])
def test_the_walls_of_a_room_give_its_rotation_modulo_a_right_angle(rotation: float) -> None:
    h = structure_heading(_room_scan(rotation), COS, SIN)
    assert h is not None and h.information > 0
    err = math.remainder(h.phi - rotation, 0.5 * math.pi)
    # exact ranges: within half a milliradian (the points of the wall across, near a corner,
    # that fall in a wall's band tilt its fit a little)
    assert abs(err) < 5e-4
    assert -0.25 * math.pi - 0.01 <= h.phi < 0.25 * math.pi + 0.01


def test_with_the_datasheet_noise_the_error_is_a_few_milliradians() -> None:
    errs = []
    for seed in range(40):
        rot = 0.37 + 0.01 * seed
        h = structure_heading(_room_scan(rot, noise=0.03, seed=seed), COS, SIN)
        assert h is not None
        errs.append(math.remainder(h.phi - rot, 0.5 * math.pi))
    rms = float(np.sqrt(np.mean(np.square(errs))))
    assert rms < 0.004, rms
    assert abs(float(np.mean(errs))) < 0.002  # and no bias to one side


def test_the_kernel_is_its_python_source_to_the_bit() -> None:
    for seed in range(6):
        r = _room_scan(0.2 * seed - 0.5, noise=0.03, seed=seed)
        r[::37] = np.inf  # dropouts
        args = (r, COS, SIN, RANGE_M, BIN_M, BAND_M, MIN_POINTS, MIN_LENGTH_M)
        assert _kernels.heading(*args) == _kernels._heading_py(*args)


def test_no_wall_no_heading() -> None:
    assert structure_heading(np.full(N_RAYS, np.inf), COS, SIN) is None
    # a short piece of wall only: too few points, too short
    r = np.full(N_RAYS, np.inf)
    r[300:340] = 1.0 / np.cos(ANGLES[300:340] - ANGLES[320])
    assert structure_heading(r, COS, SIN) is None


def test_bad_scans_are_refused() -> None:
    r = _room_scan(0.3)
    r[5] = np.nan
    with pytest.raises(Exception, match="NaN"):
        structure_heading(r, COS, SIN)
    with pytest.raises(Exception, match="differ in length"):
        structure_heading(r[:-1], COS, SIN)


def test_the_yaw_is_the_multiple_nearest_the_estimate() -> None:
    h = Heading(phi=0.1, information=1.0)
    assert yaw_of(h, 0.0, 0.0) == pytest.approx(-0.1)
    assert yaw_of(h, 0.0, 1.5) == pytest.approx(0.5 * math.pi - 0.1)
    assert yaw_of(h, 0.0, -3.0) == pytest.approx(wrap_angle(-math.pi - 0.1))
    walls = math.radians(30.0)
    assert yaw_of(h, walls, 0.3) == pytest.approx(walls - 0.1)


def test_a_yaw_measurement_is_the_scalar_kalman_update() -> None:
    cov = (4e-4, 1e-5, 2e-5, 1e-5, 3e-4, -1e-5, 2e-5, -1e-5, 1e-4)
    st = EkfState(1.0, 2.0, 0.3, cov)
    out = update_yaw(st, 0.31, 0.01)
    s = cov[8] + 1e-4
    gain = (cov[2] / s, cov[5] / s, cov[8] / s)
    assert out.x == pytest.approx(1.0 + gain[0] * 0.01)
    assert out.y == pytest.approx(2.0 + gain[1] * 0.01)
    assert out.yaw == pytest.approx(0.3 + gain[2] * 0.01)
    assert out.cov[8] == pytest.approx(cov[8] * 1e-4 / s)
    assert out.cov[0] == pytest.approx(cov[0] - cov[2] * cov[2] / s)
    assert out.cov[2] == out.cov[6]
    with pytest.raises(Exception, match="positive"):
        update_yaw(st, 0.3, 0.0)


def test_a_yaw_measurement_that_may_not_teach_keeps_the_biases() -> None:
    st = BiasedState.at(0.0, 0.0, 0.2, 0.02, 0.05, (0.01, 0.03, 0.02, 0.005))
    # some correlation between the yaw and the biases, as driving makes it
    cov = list(st.cov)
    n = 7
    cov[2 * n + 5] = cov[5 * n + 2] = 1e-4
    cov[2 * n + 6] = cov[6 * n + 2] = 5e-5
    st = BiasedState(0.0, 0.0, 0.2, st.bias, tuple(cov))
    kept = update_yaw_biased(st, 0.25, 0.01, learn=False)
    assert kept.bias == st.bias
    for r in range(3, n):
        for c in range(3, n):
            assert kept.cov[r * n + c] == st.cov[r * n + c]
    assert kept.yaw != st.yaw and kept.cov[2 * n + 2] < st.cov[2 * n + 2]
    taught = update_yaw_biased(st, 0.25, 0.01, learn=True)
    assert taught.bias[2] != st.bias[2] and taught.bias[3] != st.bias[3]
    # the pose is corrected the same way in both
    assert taught.yaw == pytest.approx(kept.yaw)


def test_the_configuration_keys_are_checked() -> None:
    with pytest.raises(ConfigError, match="structure_sigma_rad"):
        validate(Config().with_overrides(["localization.structure_sigma_rad=0"]))
    with pytest.raises(ConfigError, match="structure_walls_deg"):
        validate(Config().with_overrides(["localization.structure_walls_deg=nan"]))


def test_a_bad_key_is_one_line_and_exit_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x.mcap"
    rc = main(
        ["record", "-o", str(out), "--duration", "1", "--quiet",
         "--set", "localization.structure_sigma_rad=-1"]
    )  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1 and "structure_sigma_rad" in err[0]
    assert not out.exists()


def _replay_json(log: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> dict:
    capsys.readouterr()
    assert main(["replay", str(log), "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_a_session_with_it_replays_exactly_and_its_yaw_is_better(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Realistic world, the EKF: the recording with the structure heading replays with zero
    difference; replaying the one without it with the key set brings the yaw error down."""
    on = record(
        tmp_path / "on.mcap",
        "--world", "realistic", "--set", "localization.kind=ekf",
        "--set", "localization.structure_heading=true",
        duration=30.0,
    )  # fmt: skip
    d = _replay_json(on, capsys)
    assert d["poses_changed"] == 0 and d["cells_changed_max"] == 0 and d["plans_changed"] == 0
    off = record(
        tmp_path / "off.mcap", "--world", "realistic", "--set", "localization.kind=ekf",
        duration=30.0,
    )  # fmt: skip
    d = _replay_json(off, capsys, "--set", "localization.structure_heading=true")
    assert d["poses_changed"] > 0
    assert d["ape_yaw_rmse_rad_replayed"] < 0.6 * d["ape_yaw_rmse_rad_logged"]
