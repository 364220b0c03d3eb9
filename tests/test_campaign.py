"""Campaigns on a real local Ray runtime (and the local fallback): the same bytes and rows as
single runs, resumable after Ctrl-C, one broken log reported while the rest finish."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import message_digest, record, run_json
from PIL import Image

from youbot_logs.cli import main
from youbot_logs.errors import InputError
from youbot_logs.replay import campaign as cmp
from youbot_logs.replay.display.compare_plot import log_colour

ROOT = Path(__file__).resolve().parents[1]
DURATION = 6.0

pytest.importorskip("ray")


@pytest.fixture(scope="module")
def record_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("campaign") / "rec"
    rc = main(
        [
            "campaign", "record", "--scene", "house,random:1", "--strategy", "seed",
            "--seed", "0,1", "--duration", str(DURATION), "-o", str(out), "--jobs", "2",
            "--backend", "ray", "--json", "--plot", str(out.parent / "rec.png"),
        ]
    )  # fmt: skip
    assert rc == 0
    return out


def _has_colour(png: Path, hex_colour: str) -> bool:
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    rgb = np.array([int(hex_colour.lstrip("#")[i : i + 2], 16) for i in (0, 2, 4)])
    return int((np.abs(img - rgb).sum(axis=-1) < 30).sum()) > 200


def test_record_campaign_matches_single_records(record_dir: Path, tmp_path: Path) -> None:
    sessions = pd.read_parquet(record_dir / cmp.SESSIONS_TABLE)
    expected = [
        ("house_seed_s0", "house", 0),
        ("house_seed_s1", "house", 1),
        ("random-1_seed_s0", "random:1", 0),
        ("random-1_seed_s1", "random:1", 1),
    ]
    assert list(sessions["log"]) == [name for name, _, _ in expected]  # campaign order
    for name, scene, seed in expected:
        single = record(tmp_path / f"{name}.mcap", "--scene", scene, duration=DURATION, seed=seed)
        assert message_digest(record_dir / f"{name}.mcap") == message_digest(single), name
    assert list(sessions["scene"]) == ["house", "house", "random:1", "random:1"]
    assert (sessions["duration_s"] == DURATION).all()
    assert sessions["coverage_end"].between(0.01, 1.0).all()
    assert _has_colour(record_dir.parent / "rec.png", log_colour(0))  # the one strategy's curve


def test_replay_campaign_matches_single_replays(
    record_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    logs = [record_dir / "house_seed_s0.mcap", record_dir / "random-1_seed_s1.mcap"]
    out = tmp_path / "rep"
    rc, outcome = run_json(
        [
            "campaign", "replay", *map(str, logs), "--grid", "mapping.p_free=0.3,0.4",
            "-o", str(out), "--backend", "ray", "--json", "--plot", str(tmp_path / "rep.svg"),
        ],
        capsys,
    )  # fmt: skip
    svg = (tmp_path / "rep.svg").read_text()
    for k in range(2):  # each log drawn in each of the three panels
        assert svg.lower().count(f"stroke: {log_colour(k).lower()}") >= 3
    assert rc == 0 and outcome["finished"] == 4 and outcome["backend"] == "ray"
    rows = pd.read_parquet(out / cmp.REPLAYS_TABLE)
    assert list(zip(rows["log"], rows["mapping.p_free"], strict=True)) == [
        ("house_seed_s0", "0.3"),
        ("house_seed_s0", "0.4"),
        ("random-1_seed_s1", "0.3"),
        ("random-1_seed_s1", "0.4"),
    ]
    for k, (log, p_free) in enumerate(
        [(logs[0], "0.3"), (logs[0], "0.4"), (logs[1], "0.3"), (logs[1], "0.4")]
    ):
        rc, single = run_json(
            ["replay", str(log), "--set", f"mapping.p_free={p_free}", "--json"], capsys
        )
        assert rc == 0
        row = rows.iloc[k]
        for key, value in single.items():
            if key == "log":
                assert row["path"] == value
            elif isinstance(value, bool | int | float | str) and key in row:
                assert row[key] == value, (log.name, p_free, key)
    # The logged value replays with no difference; the other does.
    assert rows["cells_changed_max"].tolist()[0] == 0
    assert rows["cells_changed_max"].tolist()[1] > 0
    # The per-instant dataset, partitioned by log and configuration.
    inst = pd.read_parquet(out / cmp.INSTANTS_DIR)
    assert set(inst["log"].astype(str)) == {"house_seed_s0", "random-1_seed_s1"}
    assert set(inst["config"].astype(str)) == {"p_free-0.3", "p_free-0.4"}
    assert {"t", "cells_changed", "coverage_replayed"} <= set(inst.columns)


def test_local_backend_gives_the_same_rows(record_dir: Path, tmp_path: Path) -> None:
    logs = [str(record_dir / "house_seed_s0.mcap"), str(record_dir / "house_seed_s1.mcap")]
    a, b = tmp_path / "ray", tmp_path / "local"
    base = ["campaign", "replay", *logs, "--grid", "mapping.update=per_ray,per_cell", "--json"]
    assert main([*base, "-o", str(a), "--backend", "ray"]) == 0
    assert main([*base, "-o", str(b), "--backend", "local", "--jobs", "2"]) == 0
    pd.testing.assert_frame_equal(
        pd.read_parquet(a / cmp.REPLAYS_TABLE), pd.read_parquet(b / cmp.REPLAYS_TABLE)
    )


def test_interrupt_then_resume_gives_the_full_set_once(record_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "resume"
    logs = [
        str(record_dir / f"{s}.mcap")
        for s in ("house_seed_s0", "house_seed_s1", "random-1_seed_s0")
    ]
    argv = [
        sys.executable, "-m", "youbot_logs.cli", "campaign", "replay", *logs,
        "--grid", "mapping.p_free=0.3,0.35,0.4", "-o", str(out), "--jobs", "1",
        "--backend", "ray", "--json",
    ]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / cmp.RUNS_DIR).glob("*/*.json"))) < 2:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode in (-signal.SIGINT, 130), stderr.decode()[:3000]
    first = json.loads(stdout.decode().strip().splitlines()[-1])
    # Two runs had written their rows; the driver may have collected only the first of them.
    # Ray can hold the interrupt while it waits and raise it later, at the latest in its
    # shutdown after the last run: then every run finished, and the result says interrupted.
    assert first["interrupted"] and 1 <= first["finished"] <= 9
    kept = pd.read_parquet(out / cmp.REPLAYS_TABLE)  # finished results are kept
    assert len(kept) == first["finished"]
    # The same command again: only what is missing runs.
    again = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert again.returncode == 0, again.stderr[-2000:]
    second = json.loads(again.stdout.strip().splitlines()[-1])
    assert second["finished"] == 9 and second["skipped"] >= first["finished"]
    rows = pd.read_parquet(out / cmp.REPLAYS_TABLE)
    pairs = list(zip(rows["log"], rows["mapping.p_free"], strict=True))
    assert len(pairs) == len(set(pairs)) == 9


def test_one_broken_log_is_reported_and_the_rest_finish(
    record_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 100)
    good = record_dir / "house_seed_s0.mcap"
    out = tmp_path / "mixed"
    capsys.readouterr()
    rc = main(
        [
            "campaign", "replay", str(good), str(broken), "--grid", "mapping.p_free=0.3,0.4",
            "-o", str(out), "--backend", "local", "--jobs", "2",
        ]
    )  # fmt: skip
    assert rc == 1
    err = [ln for ln in capsys.readouterr().err.splitlines() if "broken" in ln]
    assert len(err) == 2 and all("broken.mcap" in ln for ln in err)  # one line per failed run
    rows = pd.read_parquet(out / cmp.REPLAYS_TABLE)
    assert list(rows["log"]) == ["house_seed_s0", "house_seed_s0"]


def test_spec_file_and_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "c.toml"
    spec.write_text(
        'scenes = ["house", "random:2"]\nstrategies = ["seed"]\nseeds = [3]\nduration = 20\n'
        '[grid]\n"mapping.p_free" = [0.3, 0.35]\n'
    )
    camp = cmp.load_spec(spec)
    names = [s.name for s in camp.sessions()]
    assert names == [
        "house_seed_s3_p_free-0.3",
        "house_seed_s3_p_free-0.35",
        "random-2_seed_s3_p_free-0.3",
        "random-2_seed_s3_p_free-0.35",
    ]
    assert camp.sessions()[0].duration == 20.0
    bad = tmp_path / "bad.toml"
    bad.write_text("scenes = ['house']\nseed = [1]\n")
    capsys.readouterr()
    assert main(["campaign", "record", str(bad), "-o", str(tmp_path / "o")]) == 1
    assert "unknown key(s) seed" in capsys.readouterr().err
    assert (
        main(["campaign", "record", "--grid", "mapping.pfree=0.3", "-o", str(tmp_path / "o")]) == 1
    )
    assert "did you mean mapping.p_free" in capsys.readouterr().err
    assert main(["campaign", "record", "--scene", "castle", "-o", str(tmp_path / "o")]) == 1
    assert "castle" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()  # checked before any work, nothing created
    assert main(["campaign", "replay", str(tmp_path / "none.mcap"), "-o", str(tmp_path / "o")]) == 1
    assert "none.mcap" in capsys.readouterr().err


def test_runs_start_longest_first_and_come_back_in_campaign_order() -> None:
    assert cmp.submission_order(4, None) == [0, 1, 2, 3]
    assert cmp.submission_order(5, [1.0, 3.0, 2.0, 3.0, 0.5]) == [1, 3, 2, 0, 4]  # ties in order
    started: list[int] = []

    def fn(index: int) -> cmp.TaskResult:
        started.append(index)
        return cmp.TaskResult(index, f"run{index}", {"run": index})

    seen: list[int] = []
    out = cmp.run_tasks(
        fn,
        [(k,) for k in range(4)],
        jobs=1,
        backend="local",
        costs=[10.0, 30.0, 20.0, 30.0],
        on_result=lambda r: seen.append(r.index),
    )
    assert started == seen == [1, 3, 2, 0]
    assert [r.row["run"] for r in out.finished if r.row] == [0, 1, 2, 3]
    with pytest.raises(InputError, match="2 costs for 4 runs"):
        cmp.run_tasks(fn, [(k,) for k in range(4)], jobs=1, backend="local", costs=[1.0, 2.0])
