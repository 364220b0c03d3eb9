"""Scenes and ground truth (no simulator): house, floor plans, random houses, JSON round trip."""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray
from PIL import Image

from youbot_logs.config import RobotConfig
from youbot_logs.errors import SceneError
from youbot_logs.frames import GridSpec
from youbot_logs.sim.floorplan import merge_rectangles
from youbot_logs.sim.groundtruth import ground_truth, reachable_free
from youbot_logs.sim.procedural import DOOR_MIN, interior_grid, is_connected
from youbot_logs.sim.scenes import HOUSE_START, Scene, house_scene, load_scene

ROOT = Path(__file__).resolve().parents[1]


# -- house ------------------------------------------------------------------------------------


def test_house_matches_design() -> None:
    s = load_scene("house")
    assert s.name == "house"
    assert s.start == HOUSE_START == (-2.125, -4.975, -math.pi / 2)
    assert s.bounds == (-7.5, -7.5, 7.5, 7.5)
    assert len(s.boxes) == 10 and len(s.cylinders) == 3
    assert all(b[4] == 0.4 and min(b[2], b[3]) == pytest.approx(0.1) for b in s.boxes)
    assert {(c[0], c[1]) for c in s.cylinders} == {(-3.0, -6.0), (-1.0, -6.0), (-4.5, 2.0)}
    assert all(c[2] == 0.4 and c[3] == 0.185 for c in s.cylinders)
    # Outer walls centred on +-7.45; inner walls on their centre lines with the TRS house's extents.
    rects = {_rect(b) for b in s.boxes}
    expected = {
        (-7.5, -7.5, 7.5, -7.4),
        (-7.5, 7.4, 7.5, 7.5),
        (-7.5, -7.5, -7.4, 7.5),
        (7.4, -7.5, 7.5, 7.5),
        (-7.5, -3.55, -3.5, -3.45),
        (-1.5, -3.55, 0.5, -3.45),
        (2.5, -3.55, 7.5, -3.45),
        (-1.5, 0.45, 5.5, 0.55),
        (0.5, 3.45, 7.5, 3.55),
        (-1.55, -3.5, -1.45, 5.5),
    }
    assert rects == expected


def _rect(b: tuple[float, ...]) -> tuple[float, float, float, float]:
    cx, cy, sx, sy = b[:4]
    return tuple(round(v, 9) for v in (cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2))  # type: ignore[return-value]


def test_house_ground_truth_has_the_walls_where_design_puts_them() -> None:
    s = house_scene()
    spec = GridSpec((0.0, 0.0), 16.0, 5)  # cell edges on multiples of 0.2 m from -8
    occ = ground_truth(s, spec)
    assert occ.shape == spec.shape and occ.dtype == np.bool_

    def cell(x: float, y: float) -> bool:
        ix, iy = spec.gps_to_cell(np.array([x, y]))
        return bool(occ[iy, ix])

    # Inner wall x = -1.5 for y in [-3.5, 5.5]; the 2 m gap above it up to the outer wall.
    assert all(cell(-1.5, y) for y in np.arange(-3.4, 5.4, 0.1))
    assert not cell(-1.5, 6.3)
    # y = -3.5: walls on [-7.5, -3.5], [-1.5, 0.5], [2.5, 7.5]; doors in between.
    assert all(cell(x, -3.5) for x in np.arange(-7.3, -3.6, 0.1))
    assert not any(cell(x, -3.5) for x in (-3.3, -2.5, -1.7, 0.7, 1.5, 2.3))
    assert all(cell(x, -3.5) for x in np.arange(2.6, 7.4, 0.1))
    # y = 0.5 for x in [-1.5, 5.5], y = 3.5 for x in [0.5, 7.5].
    assert all(cell(x, 0.5) for x in np.arange(-1.4, 5.4, 0.1)) and not cell(6.5, 0.5)
    assert all(cell(x, 3.5) for x in np.arange(0.6, 7.4, 0.1)) and not cell(-0.5, 3.5)
    # Outer walls, tables, free start.
    assert all(cell(x, -7.45) and cell(x, 7.45) for x in np.arange(-7.4, 7.4, 0.2))
    assert cell(-3.0, -6.0) and cell(-1.0, -6.0) and cell(-4.5, 2.0)
    assert not cell(*HOUSE_START[:2])
    # The 0.1 m wall x = -1.5 is exactly one 0.2 m cell thick here (cell edges at -1.6, -1.4).
    assert occ[22:47, 32].all() and not occ[3:37, 31].any() and not occ[23:42, 33].any()


@pytest.mark.parametrize("origin", [(-2.125, -4.975), (0.03, -0.07)])
def test_ground_truth_any_overlap_on_unaligned_grids(origin: tuple[float, float]) -> None:
    """Every point inside an obstacle lies in an occupied cell; far points lie in free ones."""
    s = house_scene()
    spec = GridSpec(origin, 50.0, 5)
    occ = ground_truth(s, spec)
    rng = np.random.default_rng(0)
    for cx, cy, sx, sy, _ in s.boxes:
        pts = np.stack(
            [
                rng.uniform(cx - sx / 2, cx + sx / 2, 200),
                rng.uniform(cy - sy / 2, cy + sy / 2, 200),
            ],
            axis=1,
        )
        c = spec.gps_to_cell(pts)
        assert occ[c[:, 1], c[:, 0]].all()
    for cx, cy, r, _ in s.cylinders:
        a, d = rng.uniform(0, 2 * math.pi, 200), r * np.sqrt(rng.uniform(0, 1, 200))
        c = spec.gps_to_cell(np.stack([cx + d * np.cos(a), cy + d * np.sin(a)], axis=1))
        assert occ[c[:, 1], c[:, 0]].all()
    # Cells whose square is farther than a cell from every obstacle are free.
    pts = rng.uniform(-7.3, 7.3, (3000, 2))
    far = _distance_to_obstacles(s, pts) > spec.resolution * math.sqrt(2)
    c = spec.gps_to_cell(pts[far])
    assert not occ[c[:, 1], c[:, 0]].any()


def _distance_to_obstacles(s: Scene, pts: NDArray[np.float64]) -> NDArray[np.float64]:
    d = np.full(len(pts), np.inf)
    for cx, cy, sx, sy, _ in s.boxes:
        dx = np.maximum(np.abs(pts[:, 0] - cx) - sx / 2, 0)
        dy = np.maximum(np.abs(pts[:, 1] - cy) - sy / 2, 0)
        d = np.minimum(d, np.hypot(dx, dy))
    for cx, cy, r, _ in s.cylinders:
        d = np.minimum(d, np.maximum(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - r, 0))
    return d


def test_touching_edges_do_not_mark_cells() -> None:
    spec = GridSpec((1.0, 1.0), 2.0, 5)  # cells [0, 0.2), [0.2, 0.4), ...
    s = Scene("t", ((0.5, 0.5, 0.2, 0.2, 0.4),), (), (1.5, 1.5, 0.0), (0.0, 0.0, 2.0, 2.0))
    occ = ground_truth(s, spec)
    # The box [0.4, 0.6]^2 coincides with cell (2, 2) only.
    assert np.argwhere(occ).tolist() == [[2, 2]]
    s2 = Scene("t", ((0.5, 0.5, 0.22, 0.02, 0.4),), (), (1.5, 1.5, 0.0), (0.0, 0.0, 2.0, 2.0))
    assert np.argwhere(ground_truth(s2, spec)).tolist() == [[2, 1], [2, 2], [2, 3]]


def test_reachable_free_is_four_connected() -> None:
    occ = np.zeros((5, 5), dtype=np.bool_)
    occ[2, :] = True
    occ[2, 4] = False  # a gap at ix = 4
    occ[0, 1] = occ[1, 0] = True  # (0, 0) is cut off (diagonal neighbours do not count)
    reach = reachable_free(occ, (4, 4))
    assert reach[4, 4] and reach[0, 4] and reach[1, 1] and not reach[0, 0]
    assert not reachable_free(occ, (0, 2)).any()  # start on an occupied cell
    with pytest.raises(Exception, match="outside"):
        reachable_free(occ, (5, 0))


def test_house_reachable_free_covers_the_interior() -> None:
    assert is_connected(house_scene())


# -- random houses ----------------------------------------------------------------------------


@pytest.mark.parametrize("n", range(20))
def test_random_house_connected_with_free_start(n: int) -> None:
    s = load_scene(f"random:{n}")
    assert s.name == f"random:{n}"
    occ, interior, spec = interior_grid(s, 5)
    ix, iy = (int(v) for v in spec.gps_to_cell(np.array(s.start[:2])))
    assert not occ[iy, ix]
    reach = reachable_free(occ, (ix, iy))
    assert np.array_equal(reach, ~occ & interior), "free interior cells not reachable"
    assert interior.sum() > 0.75 * (~occ & interior).sum() > 0
    # The start has room for the robot.
    pts = np.array([s.start[:2]])
    assert _distance_to_obstacles(s, pts)[0] >= RobotConfig().radius
    # Doors at least DOOR_MIN wide: gaps between collinear wall segments.
    for gap in _door_gaps(s):
        assert gap >= DOOR_MIN - 1e-9


def _door_gaps(s: Scene) -> list[float]:
    lines: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for cx, cy, sx, sy, h in s.boxes:
        if h != 0.4 or min(sx, sy) != pytest.approx(0.1):
            continue
        if sx > sy:
            lines.setdefault(("h", round(cy, 9)), []).append((cx - sx / 2, cx + sx / 2))
        else:
            lines.setdefault(("v", round(cx, 9)), []).append((cy - sy / 2, cy + sy / 2))
    gaps = []
    for segs in lines.values():
        segs.sort()
        gaps += [b[0] - a[1] for a, b in itertools.pairwise(segs) if b[0] - a[1] > 1e-9]
    return gaps


def test_random_is_deterministic_and_seeds_differ() -> None:
    a, b, c = load_scene("random:7"), load_scene("random:7"), load_scene("random:8")
    assert a == b and a.to_json() == b.to_json()
    assert a != c


def test_random_scene_is_identical_in_another_process() -> None:
    code = "from youbot_logs.sim.scenes import load_scene; print(load_scene('random:11').to_json())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == load_scene("random:11").to_json()


# -- JSON --------------------------------------------------------------------------------------


@pytest.mark.parametrize("spec", ["house", "random:0", "random:13"])
def test_scene_json_round_trip(spec: str, tmp_path: Path) -> None:
    s = load_scene(spec)
    text = s.to_json()
    back = Scene.from_json(text)
    assert back == s and back.to_json() == text
    assert "\n" not in text
    f = tmp_path / "scene.json"
    f.write_text(text)
    assert load_scene(str(f)) == s


def test_scene_json_round_trip_is_bit_exact() -> None:
    s = Scene("odd", ((0.1 + 0.2, 1 / 3, 1e-3, math.pi, 0.4),), ((2 / 7, -1e-17, 0.4, 0.185),),
              (-2.125, -4.975, -math.pi / 2), (-1.0, -1.0, 1.0, 1.0))  # fmt: skip
    back = Scene.from_json(s.to_json())
    assert back.boxes[0][0] == 0.1 + 0.2 and back.cylinders[0][1] == -1e-17
    assert back == s


@pytest.mark.parametrize(
    "text",
    [
        "not json",
        "[]",
        '{"format": "other"}',
        '{"format": "youbot-logs/scene", "version": 99}',
        '{"format": "youbot-logs/scene", "version": 1, "name": "x"}',
        '{"format": "youbot-logs/scene", "version": 1, "name": "x", "boxes": [[1, 2, 3]],'
        ' "cylinders": [], "start": [0, 0, 0], "bounds": [0, 0, 1, 1]}',
        '{"format": "youbot-logs/scene", "version": 1, "name": "x", "boxes": [],'
        ' "cylinders": [[0, 0, -1, 1]], "start": [0, 0, 0], "bounds": [0, 0, 1, 1]}',
        '{"format": "youbot-logs/scene", "version": 1, "name": "x", "boxes": [],'
        ' "cylinders": [], "start": [0, 0, "a"], "bounds": [0, 0, 1, 1]}',
    ],
)
def test_bad_scene_json_raises_scene_error(text: str) -> None:
    with pytest.raises(SceneError) as err:
        Scene.from_json(text)
    assert "\n" not in str(err.value)


def test_unknown_scene_suggests() -> None:
    with pytest.raises(SceneError, match="did you mean 'house'"):
        load_scene("hosue")
    with pytest.raises(SceneError, match="random:3"):
        load_scene("random:x")
    with pytest.raises(SceneError, match="random:3"):
        load_scene("random")
    with pytest.raises(SceneError, match="expected one of"):
        load_scene("office.png")


def test_scenes_do_not_import_pybullet() -> None:
    code = (
        "import sys, youbot_logs.sim, youbot_logs.sim.scenes, youbot_logs.sim.groundtruth, "
        "youbot_logs.sim.floorplan, youbot_logs.sim.procedural, youbot_logs.sim.geometry; "
        "youbot_logs.sim.load_scene('random:2'); "
        "assert 'pybullet' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


# -- floor plans --------------------------------------------------------------------------------

RES = 0.2
ORIGIN = (-3.0, -2.0)


def _plan_pixels() -> NDArray[np.uint8]:
    """A 40 x 30 px plan (rows top = max y): walls, a room with a door, clutter, unknown."""
    h, w = 30, 40
    img = np.full((h, w), 254, dtype=np.uint8)  # free
    img[0, :] = img[-1, :] = 0
    img[:, 0] = img[:, -1] = 0
    img[:, 20] = 0
    img[12:17, 20] = 254  # a 1 m door
    rng = np.random.default_rng(3)
    clutter = rng.random((h, w)) < 0.03
    clutter[10:20, 5:15] = False  # keep the middle of the left room clear
    img[clutter] = 0
    img[2:5, 30:36] = 205  # unknown (grey): not an obstacle
    img[22:25, 25:28] = 100  # occupancy (255-100)/255 = 0.61: unknown between the thresholds
    return img


def _write_plan(tmp_path: Path, img: NDArray[np.uint8], extra: str = "", fmt: str = "pgm") -> Path:
    Image.fromarray(img).save(tmp_path / f"plan.{fmt}")
    y = tmp_path / "plan.yaml"
    y.write_text(
        f"image: plan.{fmt}\nresolution: {RES}\norigin: [{ORIGIN[0]}, {ORIGIN[1]}, 0.0]\n"
        f"negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}"
    )
    return y


@pytest.mark.parametrize("fmt", ["pgm", "png"])
def test_floorplan_ground_truth_equals_its_image(tmp_path: Path, fmt: str) -> None:
    img = _plan_pixels()
    s = load_scene(str(_write_plan(tmp_path, img, fmt=fmt)))
    occupied_px = (255 - img.astype(float)) / 255 > 0.65
    h, w = img.shape
    assert s.name == "plan.yaml" and s.cylinders == ()
    assert s.bounds == pytest.approx((-3.0, -2.0, -3.0 + w * RES, -2.0 + h * RES))
    # Merged into rectangles: far fewer bodies than occupied pixels.
    assert len(s.boxes) < occupied_px.sum() / 3
    assert all(b[4] == 0.4 for b in s.boxes)
    size = 10.0
    spec = GridSpec((ORIGIN[0] + size / 2, ORIGIN[1] + size / 2), size, round(1 / RES))
    gt = ground_truth(s, spec)
    assert np.array_equal(gt[:h, :w], occupied_px[::-1])
    assert not gt[h:, :].any() and not gt[:, w:].any()
    # Start: free, near the image centre, with room for the robot.
    x, y, yaw = s.start
    assert yaw == 0.0
    assert _distance_to_obstacles(s, np.array([[x, y]]))[0] >= RobotConfig().radius
    assert math.hypot(x - (-3.0 + w * RES / 2), y - (-2.0 + h * RES / 2)) < 3.0


def test_floorplan_negate_and_start_key(tmp_path: Path) -> None:
    img = _plan_pixels()
    plain = load_scene(str(_write_plan(tmp_path, img)))
    neg = tmp_path / "neg"
    neg.mkdir()
    y = _write_plan(neg, 255 - img, extra="start: [-1.5, 1.0, 0.5]\n")
    y.write_text(y.read_text().replace("negate: 0", "negate: 1"))
    s = load_scene(str(y))
    assert s.boxes == plain.boxes
    assert s.start == (-1.5, 1.0, 0.5)


def test_merge_rectangles_covers_exactly() -> None:
    rng = np.random.default_rng(5)
    mask = rng.random((64, 80)) < 0.3
    mask[10:30, 10:50] = True
    rects = merge_rectangles(mask)
    cover = np.zeros(mask.shape, dtype=np.int64)
    for x0, y0, x1, y1 in rects:
        cover[y0:y1, x0:x1] += 1
    assert np.array_equal(cover, mask.astype(np.int64))  # exact cover, no overlap
    assert len(rects) < mask.sum() / 2
    assert merge_rectangles(np.zeros((3, 3), dtype=np.bool_)).shape == (0, 4)


_GOOD = "image: plan.pgm\nresolution: 0.2\norigin: [0, 0, 0]\nnegate: 0\n"
_TH = "occupied_thresh: 0.65\nfree_thresh: 0.196\n"


@pytest.mark.parametrize(
    ("yaml_text", "match"),
    [
        ("resolution: 0.2\norigin: [0, 0, 0]\n" + _TH, "image"),
        (_GOOD.replace("plan.pgm", "missing.pgm") + _TH, "not found"),
        (_GOOD + "occupied_thresh: 0.1\nfree_thresh: 0.5\n", "thresh"),
        (_GOOD + "occupied_thresh: 1.5\nfree_thresh: 0.5\n", "thresh"),
        (_GOOD + "occupied_thresh: 0.65\n", "free_thresh"),
        ("image: [unclosed\n", "invalid YAML"),
        ("- just\n- a list\n", "mapping"),
        (_GOOD.replace("0.2", "-0.2") + _TH, "resolution"),
        (_GOOD.replace("[0, 0, 0]", "[0, 0, 0.3]") + _TH, "rotated"),
        (_GOOD.replace("[0, 0, 0]", "nowhere") + _TH, "origin"),
        (_GOOD + _TH + "mode: fancy\n", "mode"),
        (_GOOD + _TH + "start: [0.1, 0.1, 0]\n", "start"),
    ],
)
def test_malformed_floorplans_raise_scene_error(tmp_path: Path, yaml_text: str, match: str) -> None:
    img = _plan_pixels()
    Image.fromarray(img).save(tmp_path / "plan.pgm")
    y = tmp_path / "bad.yaml"
    y.write_text(yaml_text)
    with pytest.raises(SceneError, match=match) as err:
        load_scene(str(y))
    msg = str(err.value)
    assert "\n" not in msg and str(y) in msg


def test_floorplan_without_free_space(tmp_path: Path) -> None:
    y = _write_plan(tmp_path, np.zeros((20, 20), dtype=np.uint8))
    with pytest.raises(SceneError, match="no free pixel"):
        load_scene(str(y))
    tight = np.zeros((20, 20), dtype=np.uint8)
    tight[5:8, 5:8] = 254  # free, but no room for a 0.35 m robot at 0.2 m per pixel
    y = _write_plan(tmp_path, tight)
    with pytest.raises(SceneError, match="room for the robot"):
        load_scene(str(y))


def test_floorplan_missing_or_broken_files(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(str(tmp_path / "nope.yaml"))
    (tmp_path / "plan.pgm").write_bytes(b"not an image")
    y = tmp_path / "plan.yaml"
    y.write_text(_GOOD + _TH)
    with pytest.raises(SceneError, match="cannot read map image"):
        load_scene(str(y))
