"""The seed's target choice: limits, free cells only, widening, no target, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from youbot_logs.config import ExploreConfig
from youbot_logs.errors import InputError
from youbot_logs.explore import FREE, TargetChoice, choose_target
from youbot_logs.frames import GridSpec, wrap_angle

SPEC = GridSpec((1.3, -0.7), 50.0, 5)
CFG = ExploreConfig()
OCCUPIED, UNKNOWN = 1, -1


def all_free() -> np.ndarray:
    return np.full(SPEC.shape, FREE, dtype=np.int8)


def mesh_point_in_cell(
    pose: tuple[float, float, float], cell: np.ndarray, half_deg: float, cfg: ExploreConfig
) -> bool:
    """Independent restatement of the candidate rule: some mesh point of this cell qualifies."""
    x, y, yaw = pose
    n = math.ceil(cfg.d_max / SPEC.resolution)
    k = np.arange(-n, n + 1) * SPEC.resolution
    for dx in k:
        for dy in k:
            d = math.hypot(dx, dy)
            if not cfg.d_min < d < cfg.d_max:
                continue
            if abs(wrap_angle(math.atan2(dy, dx) - yaw)) > math.radians(half_deg):
                continue
            if np.array_equal(SPEC.gps_to_cell((x + dx, y + dy)), cell):
                return True
    return False


@settings(max_examples=25, deadline=None)
@given(
    x=st.floats(-5.0, 5.0),
    y=st.floats(-5.0, 5.0),
    yaw=st.floats(-math.pi, math.pi),
    seed=st.integers(0, 2**32 - 1),
)
def test_target_limits(x: float, y: float, yaw: float, seed: int) -> None:
    res = choose_target(all_free(), SPEC, (x, y, yaw), CFG, np.random.default_rng(seed))
    assert res.found and res.target is not None
    assert res.half_angle_deg == CFG.half_angle_deg
    tx, ty = res.target
    cell = SPEC.gps_to_cell(res.target)
    np.testing.assert_allclose(SPEC.cell_to_gps(cell), res.target)  # a cell centre
    half_diag = SPEC.resolution / math.sqrt(2.0)
    d = math.hypot(tx - x, ty - y)
    assert CFG.d_min - half_diag < d < CFG.d_max + half_diag
    bearing = abs(wrap_angle(math.atan2(ty - y, tx - x) - yaw))
    assert bearing <= math.radians(CFG.half_angle_deg) + math.asin(half_diag / (CFG.d_min - 0.2))
    assert mesh_point_in_cell((x, y, yaw), cell, CFG.half_angle_deg, CFG)
    # a 60 deg wedge of a 3-4 m ring holds about pi/6 * (16 - 9) m^2 = 3.7 m^2 = ~92 cells
    assert 70 < res.candidates < 115


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_only_known_free_cells(seed: int) -> None:
    rng = np.random.default_rng(seed)
    classes = rng.choice(np.array([FREE, OCCUPIED, UNKNOWN], dtype=np.int8), size=SPEC.shape)
    pose = (0.5, 0.2, 2.0)
    res = choose_target(classes, SPEC, pose, CFG, rng)
    assert res.found and res.target is not None
    ix, iy = SPEC.gps_to_cell(res.target)
    assert classes[iy, ix] == FREE
    # about a third of the ~92 cells of the wedge are free
    assert 10 < res.candidates < 60


def test_widening_finds_a_target_behind() -> None:
    """Free cells only behind the robot: the cone widens by 10 deg steps until it reaches them."""
    classes = np.full(SPEC.shape, UNKNOWN, dtype=np.int8)
    x, y = 0.0, 0.0
    # a free patch 3.5 m straight behind a robot facing +x, bearing ~180 deg
    ix, iy = SPEC.gps_to_cell((x - 3.5, y))
    classes[iy - 1 : iy + 2, ix - 1 : ix + 2] = FREE
    res = choose_target(classes, SPEC, (x, y, 0.0), CFG, np.random.default_rng(0))
    assert res.found and res.target is not None
    assert res.half_angle_deg > 150.0
    assert (res.half_angle_deg - CFG.half_angle_deg) % CFG.widen_deg == 0.0 or (
        res.half_angle_deg == 180.0
    )
    tx, ty = res.target
    assert abs(math.degrees(math.atan2(ty - y, tx - x))) > 150.0
    # and off to the left: found at the first angle that includes bearing ~90 deg
    classes2 = np.full(SPEC.shape, UNKNOWN, dtype=np.int8)
    jx, jy = SPEC.gps_to_cell((x, y + 3.5))
    classes2[jy, jx] = FREE
    res2 = choose_target(classes2, SPEC, (x, y, 0.0), CFG, np.random.default_rng(0))
    assert res2.found and res2.half_angle_deg == 90.0 and res2.candidates == 1
    assert res2.target is not None
    np.testing.assert_allclose(np.array(res2.target), SPEC.cell_to_gps((jx, jy)))


def test_no_target_is_a_value() -> None:
    classes = np.full(SPEC.shape, UNKNOWN, dtype=np.int8)
    ix, iy = SPEC.gps_to_cell((0.0, 0.0))
    classes[iy, ix] = FREE  # under the robot: d < d_min
    rng = np.random.default_rng(7)
    res = choose_target(classes, SPEC, (0.0, 0.0, 1.0), CFG, rng)
    assert res == TargetChoice(found=False, target=None, half_angle_deg=180.0, candidates=0)
    # no draw was consumed
    assert rng.integers(0, 1 << 30) == np.random.default_rng(7).integers(0, 1 << 30)


def test_off_the_map_edge() -> None:
    """A robot at the map edge: candidates off the map are dropped, not wrapped."""
    corner = SPEC.cell_to_gps((0, 0))
    res = choose_target(
        all_free(), SPEC, (corner[0], corner[1], math.pi), CFG, np.random.default_rng(0)
    )
    assert res.found and res.target is not None
    assert np.all(SPEC.contains(SPEC.gps_to_cell(res.target)))
    assert res.half_angle_deg >= 90.0  # ahead is off the map until the cone opens


def test_determinism() -> None:
    classes = all_free()
    pose = (0.3, -0.2, 0.7)
    a = [choose_target(classes, SPEC, pose, CFG, np.random.default_rng(5)) for _ in range(3)]
    assert a[0] == a[1] == a[2]
    rng = np.random.default_rng(5)
    seq1 = [choose_target(classes, SPEC, pose, CFG, rng).target for _ in range(5)]
    rng = np.random.default_rng(5)
    seq2 = [choose_target(classes, SPEC, pose, CFG, rng).target for _ in range(5)]
    assert seq1 == seq2
    many = {
        choose_target(classes, SPEC, pose, CFG, np.random.default_rng(s)).target for s in range(40)
    }
    assert len(many) > 20


def test_bad_inputs() -> None:
    with pytest.raises(InputError):
        choose_target(np.zeros((10, 10), np.int8), SPEC, (0, 0, 0), CFG, np.random.default_rng(0))
    with pytest.raises(InputError):
        choose_target(all_free().astype(float), SPEC, (0, 0, 0), CFG, np.random.default_rng(0))
    with pytest.raises(InputError):
        choose_target(all_free(), SPEC, (0, 0), CFG, np.random.default_rng(0))
    with pytest.raises(InputError):
        choose_target(all_free(), SPEC, (0, math.nan, 0), CFG, np.random.default_rng(0))
