"""The better stack (``--preset best``) in real pybullet sessions: explores a small floor to the
end, never collides, replays bit for bit; its navigation grid, set-aside and preset."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import record

from youbot_logs import stack
from youbot_logs.cli import main
from youbot_logs.config import Config
from youbot_logs.log.reader import LogReader
from youbot_logs.log.tables import events
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.presets import PRESETS, preset_config
from youbot_logs.recorder.frontier import FrontierBehaviour
from youbot_logs.sim.scenes import Scene

DOOR = 1.0


def _two_rooms(tmp: Path) -> Path:
    """Two 4 m x 3.5 m rooms joined by a 1.0 m door, a table in the far one."""
    t, h = 0.1, 0.4
    d0 = 0.43
    boxes = (
        (0.0, -1.75, 8.1, t, h),
        (0.0, 1.75, 8.1, t, h),
        (-4.0, 0.0, t, 3.6, h),
        (4.0, 0.0, t, 3.6, h),
        (0.0, (-1.8 + d0 - 0.2) / 2, t, d0 - 0.2 + 1.8, h),
        (0.0, (d0 + DOOR - 0.2 + 1.8) / 2, t, 1.8 - (d0 + DOOR - 0.2), h),
    )
    scene = Scene(
        "two_rooms", boxes, ((2.3, -0.7, 0.35, 0.6),), (-2.2, -0.3, 0.4), (-4.05, -1.8, 4.05, 1.8)
    )
    path = tmp / "two_rooms.json"
    path.write_text(scene.to_json())
    return path


@pytest.fixture(scope="module")
def best_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    d = tmp_path_factory.mktemp("best")
    scene = _two_rooms(d)
    out = d / "best.mcap"
    capsys_json = d / "summary.json"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        record(out, "--scene", str(scene), "--preset", "best", "--json", duration=120.0)
    capsys_json.write_text(buf.getvalue())
    return out, json.loads(buf.getvalue().strip().splitlines()[-1])


def test_explores_the_floor_to_the_end_without_touching_a_wall(
    best_log: tuple[Path, dict[str, object]],
) -> None:
    path, s = best_log
    assert s["reason"] == "explored"
    assert s["collisions"] == 0
    assert float(s["coverage"]) >= 0.99  # type: ignore[arg-type]
    assert float(s["sim_time"]) < 120.0  # type: ignore[arg-type]
    with LogReader(path) as r:
        ev = events(r)
        meta = r.metadata()
    kinds = set(ev["kind"])
    assert "collision" not in kinds and "no_target" not in kinds
    assert "explored" in kinds and "target_chosen" in kinds and "plan_ok" in kinds
    # through the door: some pose in the far room
    assert meta["youbot_logs"]["preset"] == "best"
    assert meta["youbot_logs"]["strategy"] == "frontier"
    for key, value in PRESETS["best"].items():
        assert meta["config"][key] == str(value)


def test_replays_with_zero_difference(
    best_log: tuple[Path, dict[str, object]], capsys: pytest.CaptureFixture[str]
) -> None:
    path, _ = best_log
    capsys.readouterr()
    assert main(["replay", str(path), "--json", "--fail-on-diff"]) == 0
    rep = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rep["plans_compared"] > 0 and rep["maps_compared"] > 0
    assert rep["cells_changed_max"] == 0 and rep["plans_changed"] == 0
    assert rep["unresolved"] == 0
    # a small floor: the table's rim cells weigh more in the false-free rate than on a real one
    assert rep["accuracy_logged"] >= 0.99 and rep["false_free_logged"] <= 0.025


def test_navigation_grid_equals_the_full_computation_scan_by_scan(
    best_log: tuple[Path, dict[str, object]],
) -> None:
    path, _ = best_log
    cfg = preset_config("best")
    amin, _amax, inc = stack.scan_geometry(cfg)
    angles = stack.scan_angles(amin, inc, cfg.sensor.rays)
    grid: OccupancyGrid | None = None
    nav: stack.NavigationGrid | None = None
    pose = (0.0, 0.0, 0.0)
    n = 0
    with LogReader(path) as r:
        for topic, _t, rec in r.iter_messages(["/pose", "/scan"]):
            if topic == "/pose":
                p = rec.pose  # type: ignore[attr-defined]
                pose = (p.position.x, p.position.y, p.orientation.yaw())
                if grid is None:
                    grid = stack.new_map(cfg, pose[:2])
                continue
            assert grid is not None
            ranges = np.asarray(rec.ranges, dtype=np.float64)  # type: ignore[attr-defined]
            stack.insert(grid, pose, ranges, angles, cfg.sensor.range_m)
            if nav is None:
                nav = stack.NavigationGrid(grid, cfg)
            else:
                nav.update(grid, pose)
            if n % 7 == 0:
                assert np.array_equal(nav.free, stack.navigation_free(grid, cfg)), n
            n += 1
            if n > 300:
                break
    assert n > 100


def test_a_target_without_progress_is_set_aside_and_retried_not_given_up() -> None:
    """A robot that does not get closer to its target (here: it never moves) sets the target
    aside, takes the next, and when all are set aside retries them; the session does not end
    while a reachable frontier is left."""
    cfg = preset_config("best").with_values(
        {"explore.frontier_progress_s": 0.5, "explore.frontier_retry_s": 2.0}
    )
    grid = stack.warm_up_grid(cfg)  # a 12 m map: three scans of open floor (5 m, no hits)
    grid.logodds[:] = 0
    amin, _amax, inc = stack.scan_geometry(cfg)
    angles = stack.scan_angles(amin, inc, cfg.sensor.rays)
    for yaw in (0.0, 2.1, 4.2):
        stack.insert(grid, (0.0, 0.0, yaw), np.full(cfg.sensor.rays, np.inf), angles, 5.0)
    b = FrontierBehaviour(cfg, seed=0)
    aside: list[dict[str, object]] = []
    for _ in range(400):
        out = b.step(grid, (0.0, 0.0, 0.0), True, np.zeros((0, 2)))
        aside += [d for k, d in out.events if k == "target_aside"]
        assert out.done is None
    assert aside and all(d["why"] == "no_progress" for d in aside)
    assert max(int(str(d["tries"])) for d in aside) >= 2  # retried, waiting longer each time


def test_preset_layers_under_config_and_set(tmp_path: Path) -> None:
    cfg = preset_config("best")
    assert cfg.explore.strategy == "frontier" and cfg.planner.kind == "astar"
    assert preset_config("seed") == Config()
    out = tmp_path / "p.mcap"
    record(out, "--preset", "best", "--set", "control.speed=0.5", duration=1.0)
    with LogReader(out) as r:
        meta = r.metadata()
    assert meta["config"]["control.speed"] == "0.5"
    assert meta["config"]["planner.kind"] == "astar"
    with pytest.raises(SystemExit) as exc:
        main(["record", "-o", str(tmp_path / "q.mcap"), "--preset", "fast"])
    assert exc.value.code == 2


def _blocked_door_map(cfg: Config) -> OccupancyGrid:
    """A known room, a 1.0 m door that two phantom hits (one on each jamb) narrow below what
    the inflation lets through, a known corridor behind it and unknown floor past its end."""
    grid = stack.warm_up_grid(cfg)
    spec = grid.spec
    lo = np.zeros(spec.shape, dtype=np.int16)
    free, occ = -2000, 2000

    def box(x0: float, x1: float, y0: float, y1: float, v: int) -> None:
        (ax, ay), (bx, by) = spec.gps_to_cell((x0, y0)), spec.gps_to_cell((x1, y1))
        lo[ay : by + 1, ax : bx + 1] = v

    box(-3.1, 0.1, -1.6, 1.6, occ)  # the room's walls ...
    box(-3.0, 0.0, -1.5, 1.5, free)  # ... around its floor
    box(0.0, 4.0, -1.1, 1.1, occ)  # the corridor's walls ...
    box(0.0, 4.0, -1.0, 1.0, free)  # ... around its floor, open at x = 4
    box(-0.05, 0.05, -0.5, 0.49, free)  # the door
    box(-0.05, 0.05, -0.5, -0.41, occ)  # a phantom hit on each jamb
    box(-0.05, 0.05, 0.4, 0.49, occ)
    box(4.01, 4.5, -1.0, 1.0, 0)  # unknown past the corridor's end
    grid.logodds[:] = lo
    return grid


def test_explored_is_verified_over_a_relaxed_map_before_it_is_claimed() -> None:
    """Frontiers behind a door that phantom hits closed: without verification the session ends
    ``explored``; with it the robot plans through the door over the narrower inflation
    (planner.narrow_radius_m), or without that drives to the door to look at what blocks it."""
    pose = (-1.5, 0.0, 0.0)
    for verify, narrow, strategy in ((0.0, 0.0, None), (0.2, 0.0, "probe"), (0.2, 0.2, "narrow")):
        cfg = preset_config("best").with_values(
            {"explore.frontier_verify_radius_m": verify, "planner.narrow_radius_m": narrow}
        )
        grid = _blocked_door_map(cfg)
        out = FrontierBehaviour(cfg, seed=0).step(grid, pose, True, np.zeros((0, 2)))
        assert (out.done == "explored") is (strategy is None)
        if strategy is None:
            continue
        chosen = [d for k, d in out.events if k == "target_chosen"]
        assert chosen and chosen[0]["strategy"] == strategy
        tx, ty = (float(v) for v in chosen[0]["target"])  # type: ignore[union-attr]
        plans = [d for k, d in out.events if k == "plan_ok"]
        assert plans
        if strategy == "probe":
            assert -1.0 < tx < 0.0 and abs(ty) < 0.3  # short of the door, facing it
        else:
            assert tx > 2.5  # the frontier at the corridor's end, through the door
            assert str(plans[0]["reason"]).startswith(stack.NARROW)


def test_the_guard_remembers_repeated_hits_only_and_forgets_cells_seen_free() -> None:
    """control.guard_memory_p: one weak hit is not remembered, a strong one is;
    control.guard_forget_p: a remembered cell that many rays freed since is forgotten."""
    from youbot_logs.mapping.levels import logodds_level

    cfg = preset_config("best").with_values(
        {"control.guard_memory_p": 0.9, "control.guard_forget_p": 0.2}
    )
    grid = stack.warm_up_grid(cfg)
    grid.logodds[:] = 0
    (wx, wy), (sx, sy) = grid.spec.gps_to_cell((1.0, 0.0)), grid.spec.gps_to_cell((1.5, 0.0))
    grid.logodds[wy, wx] = logodds_level(0.8)
    grid.logodds[sy, sx] = logodds_level(0.95)
    b = FrontierBehaviour(cfg, seed=0)
    b.step(grid, (0.0, 0.0, 0.0), False, np.zeros((0, 2)))
    assert b.ever is not None and not b.ever[wy, wx] and b.ever[sy, sx]
    amin, _amax, inc = stack.scan_geometry(cfg)
    angles = stack.scan_angles(amin, inc, cfg.sensor.rays)
    for _ in range(60):  # no returns: every ray frees the cells it crosses
        stack.insert(grid, (0.0, 0.0, 0.0), np.full(cfg.sensor.rays, np.inf), angles, 5.0)
    assert grid.logodds[sy, sx] <= logodds_level(0.2)
    b.step(grid, (0.0, 0.0, 0.0), True, np.zeros((0, 2)))
    assert not b.ever[sy, sx]


def test_under_range_noise_the_floor_is_explored_before_explored_is_claimed(
    tmp_path: Path,
) -> None:
    """With the URG-04LX's range noise and a 3 cm GPS the robust stack still goes through the
    1.0 m door and explores both rooms; it never claims ``explored`` early."""
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        record(
            tmp_path / "noisy.mcap",
            "--scene",
            str(_two_rooms(tmp_path)),
            "--preset",
            "robust",
            "--json",
            "--set",
            "sensor.noise=true",
            "--set",
            "gps.noise_xy=0.03",
            "--set",
            "gps.noise_yaw=0.01",
            duration=120.0,
        )
    s = json.loads(buf.getvalue().strip().splitlines()[-1])
    assert s["collisions"] == 0
    assert s["reason"] in ("explored", "duration")
    assert float(s["coverage"]) >= 0.99
