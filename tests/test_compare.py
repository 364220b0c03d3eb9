"""``youbot-logs compare`` on real recordings: two strategies on one scene, two seeds."""

from __future__ import annotations

import json
import math
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import rrd_readback as rb
from conftest import record, run_json
from PIL import Image

from youbot_logs.cli import main
from youbot_logs.compare import (
    CURVE_COLUMNS,
    FIGURE_COLUMNS,
    compare,
    config_changes,
    curves,
    short_names,
)
from youbot_logs.log import tables
from youbot_logs.replay.display.compare_plot import log_colour

DURATION = 40.0


@pytest.fixture(scope="module")
def logs(house_log: Path, tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """house seed 0 with the seed strategy (the shared 40 s log), the frontier strategy, and
    seed 1 with the seed strategy."""
    d = tmp_path_factory.mktemp("compare")
    seed0 = d / "house_seed_0.mcap"
    shutil.copy(house_log, seed0)
    frontier = record(d / "house_frontier_0.mcap", "--strategy", "frontier", duration=DURATION)
    seed1 = record(d / "house_seed_1.mcap", duration=DURATION, seed=1)
    return [seed0, frontier, seed1]


def test_columns_and_identity(logs: list[Path]) -> None:
    df = compare(logs)
    assert list(df.columns) == list(FIGURE_COLUMNS)
    assert list(df["log"]) == ["seed_0", "frontier_0", "seed_1"]
    assert list(df["strategy"]) == ["seed", "frontier", "seed"]
    assert list(df["seed"]) == [0, 0, 1]
    assert list(df["scene"]) == ["house"] * 3
    assert df["changes"][0] == ""
    assert "explore.strategy=frontier" in df["changes"][1]
    assert df["changes"][2] == ""  # the seed is not a configuration key
    assert (df["duration_s"] == DURATION).all()
    assert (df["end_reason"] == "duration").all()
    assert (df["collisions"] == 0).all()
    # 40 s sessions: coverage at 60 s and later is not available, and said so.
    assert df["coverage_60s"].isna().all()
    assert all("coverage at 60, 120, 300, 600 s" in u for u in df["unavailable"])
    assert df["coverage_end"].between(0.05, 1.0).all()
    # The two strategies explore differently.
    assert df["coverage_end"][0] != df["coverage_end"][1]


def test_numbers_agree_with_replay_and_export(
    logs: list[Path], capsys: pytest.CaptureFixture[str]
) -> None:
    df = compare(logs)
    for k, log in enumerate(logs):
        rc, s = run_json(["replay", str(log), "--json"], capsys)
        assert rc == 0
        row = df.iloc[k]
        assert row["coverage_end"] == s["coverage_logged"]
        assert row["accuracy_end"] == s["accuracy_logged"]
        assert row["false_free_end"] == s["false_free_logged"]
        plans = tables.plans(log)
        assert row["plans_ok"] == int(plans["ok"].sum())
        assert row["plans_failed"] == int((~plans["ok"].astype(bool)).sum())
        poses = tables.poses(log)
        xy = poses[["x", "y"]].to_numpy()
        assert math.isclose(
            row["distance_m"], float(np.hypot(*np.diff(xy, axis=0).T).sum()), rel_tol=1e-12
        )
        events = tables.events(log)
        assert row["replans"] == int((events["kind"] == "replan").sum())


def test_cli_json_csv_parquet_and_jobs(
    logs: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv, pq = tmp_path / "c.csv", tmp_path / "c.parquet"
    args = ["compare", *map(str, logs), "--csv", str(csv), "--parquet", str(pq)]
    rc, out = run_json([*args, "--json"], capsys)
    assert isinstance(out, dict) and list(out) == ["logs"]  # one object, as every --json
    rows = out["logs"]
    assert rc == 0 and [r["log"] for r in rows] == ["seed_0", "frontier_0", "seed_1"]
    assert rows[0]["coverage_600s"] is None  # NaN is null in JSON
    assert pd.read_csv(csv)["coverage_end"].tolist() == [r["coverage_end"] for r in rows]
    assert pd.read_parquet(pq)["log"].tolist() == ["seed_0", "frontier_0", "seed_1"]
    rc, out2 = run_json(
        ["compare", *map(str, logs), "--json", "--jobs", "2"], capsys
    )  # worker processes: the same rows in the same order
    assert rc == 0 and out2["logs"] == rows
    # The terminal table fits 80 columns and names the logs.
    capsys.readouterr()
    assert main(["compare", *map(str, logs[:2])]) == 0
    out = capsys.readouterr().out
    assert "frontier" in out and "coverage at end" in out
    assert max(len(line) for line in out.splitlines()) <= 80


def _pixels_of(img: np.ndarray, hex_colour: str) -> int:  # type: ignore[type-arg]
    h = hex_colour.lstrip("#")
    rgb = np.array([int(h[i : i + 2], 16) for i in (0, 2, 4)])
    return int((np.abs(img[..., :3].astype(int) - rgb).sum(axis=-1) < 30).sum())


def test_plot_png_has_one_curve_per_log(logs: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "cmp.png"
    assert main(["compare", *map(str, logs), "--plot", str(out)]) == 0
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape[0] > 600 and img.shape[1] > 900
    counts = [_pixels_of(img, log_colour(k)) for k in range(len(logs))]
    assert all(c > 500 for c in counts), counts  # every log drew its curves
    assert _pixels_of(img, log_colour(len(logs))) < 50  # and no fourth log


def test_plot_svg_has_one_line_per_log_and_panel(logs: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "cmp.svg"
    assert main(["compare", *map(str, logs), "--plot", str(out)]) == 0
    root = ET.parse(out).getroot()
    text = ET.tostring(root, encoding="unicode")
    for k in range(len(logs)):
        # Each log: one line in each of the four panels (and one legend sample).
        assert text.lower().count(f"stroke: {log_colour(k).lower()}") >= 4
    assert "Coverage of the reachable free area" in text


def test_rrd_holds_one_map_entity_per_log(logs: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "cmp.rrd"
    assert main(["compare", *map(str, logs), "--rrd", str(out)]) == 0
    counts = rb.rrd_entity_counts(out)
    names = ["seed_0", "frontier_0", "seed_1"]
    for name in names:
        assert counts[f"world/logs/{name}/map"] > 0
        assert counts[f"world/logs/{name}/robot"] > 0
        assert counts[f"coverage/{name}"] > 0
    maps = [e for e in counts if re.fullmatch(r"world/logs/[^/]+/map", e)]
    assert sorted(maps) == sorted(f"world/logs/{n}/map" for n in names)
    assert rb.rrd_has_blueprint(out)


def test_bad_input_one_line_and_nothing_left_behind(
    logs: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv = tmp_path / "x.csv"
    missing = tmp_path / "missing.mcap"
    capsys.readouterr()
    assert main(["compare", str(logs[0]), str(missing), "--csv", str(csv)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.mcap" in err[0]
    assert not csv.exists() and not list(tmp_path.glob("*.partial"))
    assert main(["compare", str(logs[0]), "--plot", str(tmp_path / "x.jpg")]) == 1
    assert ".png or .svg" in capsys.readouterr().err
    csv.write_text("keep")
    assert main(["compare", str(logs[0]), "--csv", str(csv)]) == 1
    assert "already exists" in capsys.readouterr().err and csv.read_text() == "keep"
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_text("hello")
    assert main(["compare", str(not_mcap)]) == 1
    assert "notes.mcap" in capsys.readouterr().err


def test_curves_long_table(logs: list[Path]) -> None:
    c = curves(logs[:2])
    assert list(c.columns) == list(CURVE_COLUMNS)
    assert set(c["log"]) == {"seed", "frontier"}
    for _, part in c.groupby("log"):
        assert part["t"].is_monotonic_increasing
        assert part["distance"].is_monotonic_increasing
        assert part["coverage"].between(0, 1).all()


def test_helpers() -> None:
    assert short_names(["r/a_seed_0.mcap", "r/a_frontier_0.mcap"]) == ["seed", "frontier"]
    assert short_names(["x/l0.mcap", "x/l3.mcap"]) == ["l0", "l3"]
    assert short_names(["x/s.mcap", "y/s.mcap"]) == ["x/s.mcap", "y/s.mcap"]
    assert config_changes({"a": "1", "b": "2"}, {"a": "1", "b": "3", "c": "4"}) == "b=3; c=4"


def test_docs_compare_snippet_runs(
    logs: list[Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    page = (Path(__file__).resolve().parents[1] / "docs" / "campaigns.md").read_text()
    section = page.split("## Compare", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```python\n(.*?)```", section, re.S)
    assert code is not None
    # the logs the commands above the snippet record
    recorded = re.findall(r"record -o (\S+\.mcap)", section)
    assert recorded == ["trs.mcap", "best.mcap"]
    for log, name in zip(logs[:2], recorded, strict=True):
        shutil.copy(log, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    scope: dict[str, object] = {}
    exec(compile(code.group(1), "docs/campaigns.md", "exec"), scope)
    assert list(scope["df"]["log"]) == ["trs", "best"]  # type: ignore[index]
    assert len(scope["c"]) > 10  # type: ignore[arg-type]


def test_json_rows_are_valid_json(logs: list[Path], capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    assert main(["compare", str(logs[0]), "--json"]) == 0
    json.loads(capsys.readouterr().out)  # strict: no NaN tokens


def test_truth_scores_against_another_scene(logs: list[Path]) -> None:
    own = compare(logs[:1])
    same = compare(logs[:1], truth="house")
    assert same["coverage_end"][0] == own["coverage_end"][0]
    other = compare(logs[:1], truth="random:3")  # a different floor: a different score
    assert other["accuracy_end"][0] != own["accuracy_end"][0]


def test_a_session_that_finished_keeps_its_final_coverage(tmp_path: Path) -> None:
    """An explored session (the best preset finishes the house in about 80 s) has coverage at
    120 / 300 / 600 s: its final map; a session cut at its duration has none after its end."""
    done = record(tmp_path / "best.mcap", "--preset", "best", duration=150.0)
    short = record(tmp_path / "cut.mcap", duration=5.0)
    df = compare([done, short])
    best, cut = df.iloc[0], df.iloc[1]
    if best["end_reason"] != "explored":
        pytest.skip(f"the best preset did not finish the house in 150 s ({best['end_reason']})")
    assert best["duration_s"] < 150.0
    for t in (120, 300, 600):
        assert best[f"coverage_{t}s"] == best["coverage_end"]
    assert best["unavailable"] == ""
    assert math.isnan(cut["coverage_60s"]) and "a 5 s session" in cut["unavailable"]
