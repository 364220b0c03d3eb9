"""Configuration: defaults are the seed's, TOML round trip, overrides, clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from youbot_logs import config
from youbot_logs.errors import ConfigError, YoubotLogsError


def test_seed_defaults() -> None:
    c = config.Config()
    flat = c.flat()
    assert flat["mapping.size_m"] == 50.0
    assert flat["mapping.cells_per_m"] == 5
    assert flat["mapping.p_free"] == 0.3
    assert flat["mapping.p_end"] == 0.5
    assert flat["mapping.p_occ"] == 0.7
    assert flat["mapping.update"] == "per_ray"
    assert flat["planner.nodes"] == 50
    assert flat["planner.connection_distance"] == 5.0
    assert flat["planner.extra_nodes"] == 10
    assert flat["control.speed"] == 1.0
    assert flat["control.max_yaw_rate"] == 1.0
    assert flat["control.lookahead"] == 1.0
    assert flat["control.waypoint_radius"] == 0.25
    assert "mapping.scan_stride" in flat
    assert "robot.radius" in flat


def test_toml_round_trip_exact() -> None:
    c = config.Config().with_overrides(["mapping.p_free=0.35", "mapping.update=per_cell"])
    assert config.loads(c.to_toml()) == c
    assert config.from_flat(c.flat()) == c


def test_override_value_types() -> None:
    c = config.Config().with_overrides(
        [
            "mapping.cells_per_m=10",
            "control.speed=2",
            "sensor.noise=true",
            "mapping.update=per_cell",
        ]
    )
    assert c.mapping.cells_per_m == 10
    assert c.control.speed == 2.0 and isinstance(c.control.speed, float)
    assert c.sensor.noise is True
    assert c.mapping.update == "per_cell"


@pytest.mark.parametrize(
    ("assignment", "needle"),
    [
        ("mapping.pfree=0.3", "did you mean mapping.p_free?"),
        ("maping.p_free=0.3", "did you mean mapping.p_free?"),
        ("planner.node=60", "did you mean planner.nodes?"),
        ("mapping.p_free=abc", "wrong type"),
        ("mapping.cells_per_m=2.5", "wrong type"),
        ("mapping.update=per_cel", "did you mean 'per_cell'"),
        ("mapping.p_free=1.5", "strictly between 0 and 1"),
        ("mapping.p_free", "expected key=value"),
    ],
)
def test_bad_overrides(assignment: str, needle: str) -> None:
    with pytest.raises(ConfigError) as exc:
        config.Config().with_overrides([assignment])
    assert needle in str(exc.value)
    assert isinstance(exc.value, YoubotLogsError)


def test_toml_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such config file"):
        config.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[mapping]\np_fre = 0.3\n")
    with pytest.raises(ConfigError, match=r"bad\.toml: unknown key 'mapping.p_fre'.*p_free"):
        config.load(bad)
    broken = tmp_path / "broken.toml"
    broken.write_text("[mapping\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        config.load(broken)


def test_layering_and_diff(tmp_path: Path) -> None:
    f = tmp_path / "c.toml"
    f.write_text("[mapping]\np_free = 0.4\n[planner]\nnodes = 80\n")
    base = config.Config().with_overrides(["mapping.update=per_cell"])
    c = config.load(f, base=base).with_overrides(["planner.nodes=90"])
    assert c.mapping.update == "per_cell"
    assert c.mapping.p_free == 0.4
    assert c.planner.nodes == 90
    assert base.diff(c) == [("mapping.p_free", 0.3, 0.4), ("planner.nodes", 50, 90)]


def test_frozen() -> None:
    c = config.Config()
    with pytest.raises(AttributeError):
        c.mapping.p_free = 0.1  # type: ignore[misc]
