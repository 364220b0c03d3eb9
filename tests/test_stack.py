"""The shared stack helpers: the region a plan can reach."""

from __future__ import annotations

import numpy as np
import pytest

from youbot_logs import stack
from youbot_logs.config import Config
from youbot_logs.frames import GridSpec
from youbot_logs.planning import plan_prm

SPEC = GridSpec((0.0, 0.0), 10.0, 5)  # 50 x 50 cells of 0.2 m, x and y in [-5, 5]


def two_rooms(door: bool) -> np.ndarray:
    """Free everywhere but a wall along x in [0, 0.2) (cells ix 25); a door of 5 cells if asked."""
    nav = np.ones(SPEC.shape, dtype=np.bool_)
    nav[:, 25] = False
    if door:
        nav[20:25, 25] = True
    return nav


def test_region_is_the_robots_side_of_a_wall() -> None:
    nav = two_rooms(door=False)
    left = stack.reachable_region(nav, SPEC, (-2.0, 0.3), 0.3)
    right = stack.reachable_region(nav, SPEC, (2.0, 0.3), 0.3)
    assert left[:, :25].all() and not left[:, 25:].any()
    assert right[:, 26:].all() and not right[:, :26].any()
    assert (
        stack.reachable_region(two_rooms(door=True), SPEC, (-2.0, 0.3), 0.3).sum() == nav.sum() + 5
    )


def test_region_follows_the_planners_snap_rule() -> None:
    nav = two_rooms(door=False)
    # (0.1, 0) is in the wall: the nearest free cell centre within 0.3 m is on the left (ties go
    # to the lowest index, as in the planners).
    snapped = stack.reachable_region(nav, SPEC, (0.1, 0.0), 0.3)
    assert snapped[:, :25].all() and not snapped[:, 26:].any()
    assert not stack.reachable_region(nav, SPEC, (0.1, 0.0), 0.05).any()  # no cell within 5 cm
    assert not stack.reachable_region(nav, SPEC, (50.0, 0.0), 0.3).any()  # off the map


def test_diagonal_contact_is_not_a_passage() -> None:
    """Two free cells touching at a corner: PRM segments cannot pass, nor does the region."""
    nav = np.zeros(SPEC.shape, dtype=np.bool_)
    nav[10:20, 10:20] = True
    nav[20:30, 20:30] = True  # touches the first block only at the corner (20, 20)
    region = stack.reachable_region(nav, SPEC, tuple(SPEC.cell_to_gps((12, 12))), 0.3)
    assert region[10:20, 10:20].all() and not region[20:30, 20:30].any()
    plan = plan_prm(
        nav,
        SPEC,
        SPEC.cell_to_gps((12, 12)),
        SPEC.cell_to_gps((27, 27)),
        Config().planner,
        np.random.default_rng(0),
    )
    assert not plan.ok


@pytest.mark.parametrize("strategy", ["seed", "frontier"])
def test_warm_up_runs_the_real_first_decisions(strategy: str) -> None:
    """The warm-up must reach the kernels a session uses: a map with free and occupied cells,
    a target, a successful plan and a non-zero command."""
    from youbot_logs.recorder.behaviour import SeedBehaviour
    from youbot_logs.recorder.record import warm_up

    cfg = Config().with_overrides([f"explore.strategy={strategy}"])
    grid = stack.warm_up_grid(cfg)
    classes = grid.classes()
    assert (classes == 0).sum() > 1000 and (classes == 1).sum() > 50
    out = SeedBehaviour(cfg, seed=0).step(grid, (0.0, 0.0, 0.0), True, np.zeros((0, 2)))
    assert [e[0] for e in out.events] == ["target_chosen", "plan_ok"]
    assert any(out.command)
    warm_up(cfg)  # and the function itself runs
