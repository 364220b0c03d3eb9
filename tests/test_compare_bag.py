"""``compare`` on bags this tool did not write (issue 13): a rosbag2 folder written by rosbags is
re-mapped from its TF poses and scored against a map_server ground truth; the figures a bag
cannot give are named, not invented."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from bag_world import bag, path_length, write_truth

from youbot_logs.cli import main
from youbot_logs.compare import compare, curves, is_foreign
from youbot_logs.config import Config

CFG = Config().with_values({"mapping.cells_per_m": 20, "mapping.size_m": 20.0})
SETS = ["--set", "mapping.cells_per_m=20", "--set", "mapping.size_m=20"]


@pytest.fixture(scope="module")
def world() -> Path:
    return bag("world", splits=2)


@pytest.fixture(scope="module")
def truth(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_truth(tmp_path_factory.mktemp("truth"))


def test_a_bag_is_scored_against_its_ground_truth(world: Path, truth: Path) -> None:
    assert is_foreign(world) and is_foreign(world / "metadata.yaml")
    row = compare([world], truth=str(truth), config=CFG).iloc[0]
    assert row["coverage_end"] > 0.95
    assert row["accuracy_end"] >= 0.97  # truth pixels sampled at the map's cell centres
    assert 0.0 <= row["false_free_end"] < 0.15
    # distance driven from the TF poses at the scans, against the analytic trajectory
    assert row["distance_m"] == pytest.approx(path_length(row["duration_s"]), rel=0.02)
    for col in ("strategy", "end_reason", "plans_ok", "collisions"):
        assert row[col] is None or (isinstance(row[col], float) and math.isnan(row[col]))
    assert "strategy, seed, end reason" in row["unavailable"]
    assert "collisions" in row["unavailable"]
    c = curves([world], truth=str(truth), config=CFG)
    assert len(c) >= int(row["duration_s"]) - 1  # one instant per second of the bag
    assert c["coverage"].is_monotonic_increasing or c["coverage"].diff().min() > -0.01
    assert c["distance"].is_monotonic_increasing


def test_without_truth_the_map_figures_are_named_missing(world: Path) -> None:
    row = compare([world], config=CFG).iloc[0]
    assert math.isnan(row["coverage_end"]) and math.isnan(row["accuracy_end"])
    assert "give --truth PLAN.yaml" in row["unavailable"]
    assert row["distance_m"] > 1.0


def test_cli_json_and_a_bag_beside_an_own_log(
    world: Path, truth: Path, house_log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["compare", str(house_log), str(world), "--truth", str(truth), *SETS, "--json"])
    assert rc == 0, capsys.readouterr().err
    rows = json.loads(capsys.readouterr().out)["logs"]
    assert len(rows) == 2
    own, foreign = rows
    # the own log keeps its logged maps (the foreign mapping keys do not apply to it) but the
    # --truth PLAN.yaml is a scene for it: a map_server plan of another world scores it badly
    assert own["strategy"] == "seed" and foreign["strategy"] is None
    assert foreign["coverage_end"] > 0.95
    assert foreign["plans_ok"] is None


def test_cli_table_says_what_a_bag_cannot_give(
    world: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["compare", str(world), *SETS])
    assert rc == 0
    out = capsys.readouterr().out
    assert "no strategy, seed, end reason" in out
    assert "give --truth PLAN.yaml" in out


def test_a_truth_that_is_not_a_map_server_plan_is_one_line(
    world: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["compare", str(world), "--truth", "house", *SETS])
    assert rc == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "map_server PLAN.yaml" in err[0] and str(world) in err[0]
