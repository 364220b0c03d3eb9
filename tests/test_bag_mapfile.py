"""map_server files (YAML + trinary PGM): round trip, ``record --scene`` loads them, nothing
partial on failure; comparisons against a bag's map and a map_server ground truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from bag_world import bag, write_truth

from youbot_logs.bag import open_bag, remap
from youbot_logs.bag.compare import agreement, resample, ros_classes, truth_figures
from youbot_logs.bag.mapfile import load_map, save_map
from youbot_logs.config import Config
from youbot_logs.errors import OutputError, YoubotLogsError
from youbot_logs.log.messages import Header, MapMetaData, OccupancyGrid, Pose, Time
from youbot_logs.sim.scenes import load_scene

CFG = Config().with_values({"mapping.cells_per_m": 20, "mapping.size_m": 20.0})


@pytest.fixture(scope="module")
def world_map():  # type: ignore[no-untyped-def]
    return remap(open_bag(bag("world", splits=2)), [CFG])


def _pgm(path: Path) -> tuple[str, np.ndarray]:
    """An independent P5 reader: header fields, then the raster."""
    raw = path.read_bytes()
    fields: list[bytes] = []
    pos = 0
    while len(fields) < 4:
        while raw[pos : pos + 1].isspace():
            pos += 1
        if raw[pos : pos + 1] == b"#":
            pos = raw.index(b"\n", pos) + 1
            continue
        end = pos
        while not raw[end : end + 1].isspace():
            end += 1
        fields.append(raw[pos:end])
        pos = end
    w, h = int(fields[1]), int(fields[2])
    data = np.frombuffer(raw[pos + 1 :], dtype=np.uint8).reshape(h, w)
    return fields[0].decode(), data


def test_save_and_load_round_trip(world_map, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    g = world_map.grids[0]
    y, pgm = save_map(tmp_path / "room.yaml", g)
    assert pgm == tmp_path / "room.pgm"
    magic, img = _pgm(pgm)
    assert magic == "P5" and set(np.unique(img).tolist()) <= {0, 205, 254}
    c = g.classes()
    assert np.array_equal(img[::-1] == 0, c == 1)
    assert np.array_equal(img[::-1] == 254, c == 0)
    import yaml

    meta = yaml.safe_load(y.read_text())
    assert meta["image"] == "room.pgm" and meta["mode"] == "trinary"
    assert meta["resolution"] == 0.05 and meta["negate"] == 0
    assert meta["origin"] == [g.spec.corner[0], g.spec.corner[1], 0.0]
    assert meta["occupied_thresh"] == 0.65
    # map_server's rule occ = (255 - v) / 255 must give back the three classes
    for v, want in ((0, "occ"), (254, "free"), (205, "unknown")):
        occ = (255 - v) / 255
        got = "occ" if occ > 0.65 else "free" if occ < meta["free_thresh"] else "unknown"
        assert got == want
    back = load_map(y)
    assert np.array_equal(back.classes, c)
    assert back.origin == pytest.approx(g.spec.corner) and back.resolution == 0.05
    assert not list(tmp_path.glob("*.partial"))


def test_record_scene_loads_the_saved_map(world_map, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    y, _pgm_path = save_map(tmp_path / "room.yaml", world_map.grids[0])
    scene = load_scene(str(y))
    assert len(scene.boxes) > 10
    xs = [b[0] for b in scene.boxes]
    assert min(xs) < 0.5 and max(xs) > 7.5  # the west and east walls are there


def test_save_map_leaves_nothing_on_failure(world_map, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    missing = tmp_path / "no_such_folder" / "m.yaml"
    with pytest.raises((OSError, YoubotLogsError)):
        save_map(missing, world_map.grids[0])
    assert not list(tmp_path.rglob("*"))


def test_truth_figures_against_a_map_server_ground_truth(world_map, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    # the truth at 20 px/m over the room (outside the room and its walls: unknown)
    truth = load_map(write_truth(tmp_path))
    g = world_map.grids[0]
    f = truth_figures(g.classes(), g.spec, truth, tuple(world_map.base_poses[0, :2]))
    assert f.accuracy >= 0.97  # pixels not aligned with the cells: sampled at cell centres
    assert 0.0 < f.false_free < 0.15  # the seed's per-ray update erodes walls a little
    assert f.coverage > 0.95
    assert f.known_cells > 15_000


def test_agreement_with_a_map_topic(world_map) -> None:  # type: ignore[no-untyped-def]
    g = world_map.grids[0]
    s = g.spec
    msg = OccupancyGrid(
        header=Header(stamp=Time(0, 0), frame_id="odom"),
        info=MapMetaData(
            resolution=s.resolution,
            width=s.cells,
            height=s.cells,
            origin=Pose.planar(s.corner[0], s.corner[1], 0.0),
        ),
        data=g.to_ros().ravel(),
    )
    other = resample(ros_classes(msg, free_max=49, occupied_min=51), s)
    a = agreement(g.classes(), other)
    assert a.agreement == 1.0 and a.occupied_iou == 1.0
    assert a.only_other == 0 and a.only_replayed == 0


def test_output_error_is_a_one_liner(tmp_path: Path) -> None:
    from youbot_logs.outputs import Output, check_outputs

    (tmp_path / "m.yaml").write_text("x")
    with pytest.raises(OutputError):
        check_outputs([Output(tmp_path / "m.yaml", "--save-map")], force=False)
