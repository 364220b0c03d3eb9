"""explore.frontier_reach_m has a floor: below it no frontier can have a goal, so it is refused."""

from __future__ import annotations

import numpy as np
import pytest

from youbot_logs.config import Config, frontier_reach_floor
from youbot_logs.errors import ConfigError
from youbot_logs.explore import FREE, FrontierParams, analyze_frontiers
from youbot_logs.explore.frontier import OCCUPIED, UNKNOWN, FrontierAnalysis
from youbot_logs.frames import GridSpec
from youbot_logs.mapping import inflate, inflation_radius_cells
from youbot_logs.presets import preset_config

RADIUS = 0.35


def nav_free(cls: np.ndarray, cells_per_m: int) -> np.ndarray:
    """The stack's traversable mask: inflated by the robot radius, unknown blocked."""
    prob = np.where(cls == FREE, 0.2, np.where(cls == OCCUPIED, 0.8, 0.5))
    return inflate(prob, inflation_radius_cells(RADIUS, cells_per_m)) < 0.5


def peninsula(spec: GridSpec) -> np.ndarray:
    """Free floor walled round, an unknown block in the east and, reaching west out of it, a
    one-cell-wide unknown strip: round its tip a goal can lie as near a frontier cell as the
    inflation allows at all (along the block's straight edge it cannot)."""
    n = spec.cells
    cls = np.full(spec.shape, FREE, dtype=np.int8)
    cls[0, :] = cls[-1, :] = cls[:, 0] = cls[:, -1] = OCCUPIED
    mid = n // 2
    cls[1:-1, mid + 8 : -1] = UNKNOWN
    cls[mid, mid : mid + 8] = UNKNOWN
    return cls


@pytest.mark.parametrize("cells_per_m", [5, 10, 20])
def test_floor_is_where_the_explorer_finds_its_nearest_goal(cells_per_m: int) -> None:
    spec = GridSpec((0.0, 0.0), 8.0, cells_per_m)
    cls = peninsula(spec)
    free = nav_free(cls, cells_per_m)
    pose = (-2.5, 0.0, 0.0)
    floor = frontier_reach_floor(RADIUS, cells_per_m)

    def analysis(reach: float) -> FrontierAnalysis:
        params = FrontierParams(reach_m=reach, split_m=0.0, min_travel_m=0.0)
        return analyze_frontiers(cls, spec, pose, free, params)

    assert analysis(floor - 1e-3).goals.shape[0] == 0
    fa = analysis(floor + 1e-6)
    assert fa.goals.shape[0] == 1
    fy, fx = np.nonzero(fa.frontier)
    gx, gy = fa.goals[0]
    nearest = np.sqrt(np.min((fx - gx) ** 2 + (fy - gy) ** 2)) / cells_per_m
    assert nearest == pytest.approx(floor)
    assert analysis(0.5).goals.shape[0] == 1


def test_floor_values() -> None:
    # 10 cells/m, 0.35 m: the inflation blocks 4 cells round an unknown cell; the nearest goal
    # is 3 cells back and 1 aside of the frontier cell: sqrt(10) cells
    assert frontier_reach_floor(0.35, 10) == pytest.approx(np.sqrt(10) / 10)
    assert frontier_reach_floor(0.35, 5) == pytest.approx(np.sqrt(2) / 5)
    # 0.6 m at 5 cells/m is 3 cells, not 4 (the inflation's own rounding)
    assert frontier_reach_floor(0.6, 5) == pytest.approx(np.sqrt(5) / 5)


def test_a_reach_below_the_floor_is_one_line() -> None:
    cfg = preset_config("robust")
    with pytest.raises(ConfigError) as err:
        cfg.with_values({"explore.frontier_reach_m": 0.3}, source="--set")
    text = str(err.value)
    assert "explore.frontier_reach_m = 0.3 must be at least 0.316 m" in text
    assert "robot.radius = 0.35" in text and "\n" not in text
    # the floor follows the robot and the map
    cfg.with_values({"explore.frontier_reach_m": 0.3, "robot.radius": 0.3}, source="--set")
    cfg.with_values({"explore.frontier_reach_m": 0.3, "mapping.cells_per_m": 5}, source="--set")


def test_no_floor_where_goals_need_no_clearance_from_the_unknown() -> None:
    robust = preset_config("robust")
    robust.with_values(
        {"explore.frontier_reach_m": 0.1, "planner.unknown_is_free": True}, source="--set"
    )
    # the seed's targets are not frontier goals
    Config().with_values({"explore.frontier_reach_m": 0.1}, source="--set")
    for name in ("seed", "best", "robust"):
        preset_config(name)
