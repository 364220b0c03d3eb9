"""``--preset best`` is the best stack for the session's scanner: the per-cell map on an exact
scanner, robust's values on one with range noise (``sensor.noise`` or a world profile other than
``ideal``), and an EKF that learns the odometry's biases and takes each scan's walls as a
measurement of its yaw, with a 15 cells/m map, in a world profile other than ``ideal``.
``--config`` and ``--set`` still win, the log holds the resolved values (a replay needs no
preset), and the other presets do not change with the world."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import record

from youbot_logs.config import Config
from youbot_logs.errors import ConfigError
from youbot_logs.log.logged import logged_config
from youbot_logs.log.reader import LogReader
from youbot_logs.presets import PRESETS, noisy_ranges, preset_config, preset_values
from youbot_logs.recorder.record import resolve_config
from youbot_logs.replay.run import replay_file


def test_best_on_an_exact_scanner_is_its_own_values() -> None:
    assert preset_values("best") == dict(PRESETS["best"])
    assert preset_values("best", Config()) == dict(PRESETS["best"])
    assert resolve_config("best") == preset_config("best")
    assert resolve_config("best").mapping.update == "per_cell"
    assert resolve_config("best").localization.kind == "gps"


@pytest.mark.parametrize(("world", "tol"), [("realistic", 0.06), ("realistic_x2", 0.12)])
def test_best_in_a_noisy_world_is_robust_with_a_biased_ekf_a_structure_heading_and_smoothed_scans(
    world: str, tol: float
) -> None:
    got = resolve_config("best", world=world)
    want = resolve_config(
        "robust",
        overrides=[
            "localization.kind=ekf",
            "localization.estimate_odometry_bias=true",
            "localization.structure_heading=true",
            "mapping.cells_per_m=15",
            "mapping.smooth_rays=10",
            f"mapping.smooth_tol_m={tol}",
            "mapping.update=per_cell",
            "mapping.p_free=0.4",
            "mapping.p_occ=0.7",
        ],
        world=world,
    )
    assert got == want
    assert got.mapping.update == "per_cell" and got.mapping.max_laser_range_m == 1.75
    assert got.mapping.dropout_max_rays == 3 and got.mapping.min_chord_m == 0.05
    assert got.localization.kind == "ekf" and got.mapping.cells_per_m == 15
    assert got.mapping.smooth_rays == 10 and got.mapping.smooth_tol_m == tol
    assert got.localization.estimate_odometry_bias and got.localization.structure_heading
    # the world set through --set or --config counts as --world does
    assert resolve_config("best", overrides=[f"world.profile={world}"]) == want


def test_range_noise_alone_takes_robusts_map_but_keeps_the_fix(tmp_path: Path) -> None:
    got = resolve_config("best", overrides=["sensor.noise=true"])
    assert got == resolve_config("robust", overrides=["sensor.noise=true"])
    assert got.localization.kind == "gps"  # the ideal world's exact fix
    toml = tmp_path / "noisy.toml"
    toml.write_text("[sensor]\nnoise = true\n")
    assert resolve_config("best", config_file=str(toml)) == got


def test_config_and_set_still_win_over_the_preset() -> None:
    got = resolve_config(
        "best",
        overrides=["localization.kind=scan_match", "mapping.max_laser_range_m=2.5"],
        world="realistic",
    )
    assert got.localization.kind == "scan_match"
    assert got.mapping.max_laser_range_m == 2.5
    assert got.mapping.update == "per_cell"


@pytest.mark.parametrize("name", ["seed", "robust"])
def test_the_other_presets_do_not_change_with_the_world(name: str) -> None:
    realistic = Config().with_values({"world.profile": "realistic"})
    assert preset_values(name, realistic) == dict(PRESETS[name])


def test_noisy_ranges_and_unknown_names() -> None:
    assert not noisy_ranges(Config())
    assert noisy_ranges(Config().with_values({"sensor.noise": True}))
    assert noisy_ranges(Config().with_values({"world.profile": "realistic"}))
    with pytest.raises(ConfigError, match="unknown preset 'fast'"):
        preset_values("fast", Config())


def test_a_realistic_best_log_holds_the_resolved_values_and_replays_exactly(
    tmp_path: Path,
) -> None:
    log = record(tmp_path / "best.mcap", "--world", "realistic", "--preset", "best", duration=8.0)
    with LogReader(log) as r:
        cfg = logged_config(r, log)
    assert cfg == resolve_config("best", world="realistic")
    same = replay_file(log, background=False).summary
    assert same.cells_changed_max == 0 and same.plans_changed == 0 and same.poses_changed == 0
