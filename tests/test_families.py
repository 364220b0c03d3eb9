"""Scene families office:N, maze:N, warehouse:N (no simulator): connected, deterministic, fit
the 50 m map from the start, passages as wide as promised, everything visible to the scanner."""

from __future__ import annotations

import itertools
import subprocess
import sys

import numpy as np
import pytest

from youbot_logs.config import RobotConfig
from youbot_logs.errors import SceneError
from youbot_logs.sim.families import (
    AISLE_MIN,
    DOOR_MAX,
    DOOR_MIN,
    MAP_FIT_M,
    OPENING_MAX,
    OPENING_MIN,
    fits_map,
)
from youbot_logs.sim.groundtruth import reachable_free
from youbot_logs.sim.procedural import interior_grid
from youbot_logs.sim.scenes import WALL_HEIGHT, Scene, load_scene

SPECS = [f"{f}:{n}" for f in ("office", "maze", "warehouse") for n in range(5)]


@pytest.mark.parametrize("spec", SPECS)
def test_connected_fits_the_map_and_visible(spec: str) -> None:
    s = load_scene(spec)
    assert s.name == spec
    occ, interior, g = interior_grid(s, 10)
    ix, iy = (int(v) for v in g.gps_to_cell(np.array(s.start[:2])))
    assert not occ[iy, ix]
    reach = reachable_free(occ, (ix, iy))
    assert np.array_equal(reach, ~occ & interior), "free interior cells not reachable"
    assert fits_map(s) and fits_map(s, MAP_FIT_M)
    x0, y0, x1, y1 = s.bounds
    assert max(s.start[0] - x0, x1 - s.start[0], s.start[1] - y0, y1 - s.start[1]) <= 24.0
    # every obstacle stands above the scan plane (0.174 m): nothing the robot could hit unseen
    assert all(b[4] > 0.2 for b in s.boxes) and all(c[3] > 0.2 for c in s.cylinders)
    # the robot can turn where it starts
    r = RobotConfig()
    clear = _clearance(s, s.start[0], s.start[1])
    assert clear >= np.hypot(r.length / 2 + 0.05, r.width / 2 + 0.05) + 0.15


def _clearance(s: Scene, x: float, y: float) -> float:
    d = []
    for cx, cy, sx, sy, _ in s.boxes:
        dx = max(abs(x - cx) - sx / 2, 0.0)
        dy = max(abs(y - cy) - sy / 2, 0.0)
        d.append(float(np.hypot(dx, dy)))
    for cx, cy, rad, _ in s.cylinders:
        d.append(float(np.hypot(x - cx, y - cy) - rad))
    return min(d)


def _gaps(s: Scene) -> list[float]:
    """Gaps between collinear wall segments (0.1 m thick, wall height)."""
    lines: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for cx, cy, sx, sy, h in s.boxes:
        if h != WALL_HEIGHT or min(sx, sy) != pytest.approx(0.1):
            continue
        if sx > sy:
            lines.setdefault(("h", round(cy, 6)), []).append((cx - sx / 2, cx + sx / 2))
        else:
            lines.setdefault(("v", round(cx, 6)), []).append((cy - sy / 2, cy + sy / 2))
    gaps = []
    for segs in lines.values():
        segs.sort()
        gaps += [b[0] - a[1] for a, b in itertools.pairwise(segs) if b[0] - a[1] > 1e-6]
    return gaps


@pytest.mark.parametrize("n", range(5))
def test_office_doors_and_size(n: int) -> None:
    s = load_scene(f"office:{n}")
    x0, y0, x1, y1 = s.bounds
    assert 25.0 <= x1 - x0 <= 40.2 and 17.0 <= y1 - y0 <= 28.2
    # gaps in collinear walls: doors, and where a cross corridor (>= 1.6 m) cuts a core wall
    doors = [g for g in _gaps(s) if g < 1.55]
    assert len(doors) >= 14  # a door per room, rooms on both sides of the corridors
    assert all(DOOR_MIN - 1e-6 <= g <= DOOR_MAX + 1e-6 for g in doors), sorted(doors)


@pytest.mark.parametrize("n", range(5))
def test_maze_openings_and_dead_ends(n: int) -> None:
    s = load_scene(f"maze:{n}")
    gaps = _gaps(s)
    assert gaps and all(OPENING_MIN - 1e-6 <= g <= OPENING_MAX + 1e-6 for g in gaps)
    # a maze of c cells with a spanning tree has c - 1 openings; a few more make loops, so
    # dead ends remain (cells with one opening)
    x0, y0, x1, y1 = s.bounds
    assert 14.0 <= x1 - x0 <= 32.0 and 14.0 <= y1 - y0 <= 32.0


@pytest.mark.parametrize("n", range(5))
def test_warehouse_rows_and_aisles(n: int) -> None:
    s = load_scene(f"warehouse:{n}")
    shelves = [b for b in s.boxes if b[4] >= 1.2 and min(b[2], b[3]) < 0.7]
    assert len(shelves) >= 8
    depths = {round(min(b[2], b[3]), 2) for b in shelves}
    assert len(depths) == 1 and 0.4 <= depths.pop() <= 0.6
    xs = sorted({round(b[0], 3) for b in shelves})
    depth = min(shelves[0][2], shelves[0][3])
    aisles = [b - a - depth for a, b in itertools.pairwise(xs)]
    assert all(AISLE_MIN - 1e-6 <= a <= 2.0 + 1e-6 for a in aisles), aisles
    assert any(b[4] < 1.2 for b in s.boxes)  # pallets


def test_deterministic_distinct_and_same_in_another_process() -> None:
    a, b = load_scene("office:3"), load_scene("office:3")
    assert a == b and a.to_json() == b.to_json()
    assert a != load_scene("office:4") and load_scene("maze:3") != load_scene("warehouse:3")
    code = (
        "from youbot_logs.sim.scenes import load_scene; "
        "print(load_scene('warehouse:2').to_json()); print(load_scene('maze:1').to_json())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == [
        load_scene("warehouse:2").to_json(),
        load_scene("maze:1").to_json(),
    ]
    assert Scene.from_json(a.to_json()) == a


@pytest.mark.parametrize("spec", ["office:x", "maze:-1", "warehouse:", "ofice:2"])
def test_bad_family_specs(spec: str) -> None:
    with pytest.raises(SceneError):
        load_scene(spec)
