"""pandas tables, Parquet / CSV export and ``info`` on a synthetic session log."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rich.console import Console
from rich.table import Table

from youbot_logs.cli.info import render_info
from youbot_logs.errors import InputError
from youbot_logs.log import LogReader, LogWriter, info
from youbot_logs.log import tables as T
from youbot_logs.log.info import LogInfo
from youbot_logs.log.messages import Log, MapState
from youbot_logs.log.sample import sample_messages, write_sample

DURATION = 10.0


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("tables") / "session.mcap"
    write_sample(path, DURATION, seed=7)
    return path


def _records(topic: str) -> list[tuple[int, object]]:
    return [(t, r) for tp, t, r in sample_messages(DURATION, seed=7) if tp == topic]


def test_poses_and_commands(log: Path) -> None:
    df = T.poses(log)
    assert list(df.columns) == list(T.POSE_COLUMNS)
    assert len(df) == 201 and df["t"].is_monotonic_increasing
    a = 0.1 * 3 * 0.05
    row = df.iloc[3]
    assert row["x"] == pytest.approx(2 * math.cos(a)) and row["y"] == pytest.approx(2 * math.sin(a))
    assert row["yaw"] == pytest.approx(a + math.pi / 2)
    cmd = T.commands(LogReader(log))
    assert list(cmd.columns) == list(T.COMMAND_COLUMNS)
    assert (cmd["forward"] == 0.2).all() and (cmd["yaw_rate"] == 0.1).all()


def test_events_flatten_scalar_details(log: Path) -> None:
    df = T.events(log)
    assert list(df.columns[:4]) == list(T.EVENT_COLUMNS)
    assert df["kind"].tolist()[-1] == "session_end"
    assert {"candidates", "nodes", "reason", "why", "result"} <= set(df.columns)
    assert "target" not in df.columns  # a list stays in the JSON details
    first = df[df["kind"] == "target_chosen"].iloc[0]
    assert json.loads(first["details"])["candidates"] == 12 == first["candidates"]


def test_plans_join_plan_events_and_prm(log: Path) -> None:
    df = T.plans(log)
    assert list(df.columns) == list(T.PLAN_COLUMNS)
    plans = _records("/plan")
    assert len(df) == len(plans) == 3
    assert df["ok"].tolist() == [True, True, False]
    assert df["node_count"].tolist() == [50, 50, 50]
    ok = df[df["ok"]]
    assert (ok["length"] > 0).all()
    failed = df[~df["ok"]].iloc[0]
    assert math.isnan(failed["length"]) and failed["reason"] == "no path"
    assert not math.isnan(failed["goal_x"]) and not math.isnan(failed["start_x"])


def test_plans_without_events_fall_back_to_paths(tmp_path: Path) -> None:
    path = tmp_path / "noevents.mcap"
    with LogWriter(path) as w:
        for topic, t, rec in sample_messages(7.0):
            if topic != "/events":
                w.write(topic, t, rec)
    df = T.plans(path)
    assert df["ok"].tolist() == [True, True]
    assert (df["length"] > 0).all()
    assert df["reason"].isna().all()


def test_scans_and_maps(log: Path) -> None:
    sc = T.scans(log)
    assert list(sc.columns) == list(T.SCAN_COLUMNS)
    _, scan0 = _records("/scan")[0]
    r = np.asarray(scan0.ranges)  # type: ignore[attr-defined]
    hits = r[np.isfinite(r)]
    assert sc.iloc[0]["n"] == 684 and sc.iloc[0]["n_hits"] == len(hits)
    assert sc.iloc[0]["min_range"] == pytest.approx(hits.min())
    mp = T.maps(log)
    assert list(mp.columns) == list(T.MAP_COLUMNS)
    states = _records("/map/state")
    assert len(mp) == len(states)
    _, st0 = states[-1]
    assert isinstance(st0, MapState)
    last = mp.iloc[-1]
    assert last["source"] == "/map/state"
    assert last["n_free"] == int((st0.logodds < 0).sum())
    assert last["n_free"] + last["n_occupied"] + last["n_unknown"] == 60 * 60


def test_export_parquet_and_csv(log: Path, tmp_path: Path) -> None:
    files = T.export(log, tmp_path / "pq")
    assert [f.name for f in files] == [f"{n}.parquet" for n in T.TABLES]
    back = pd.read_parquet(tmp_path / "pq" / "plans.parquet")
    assert back["node_count"].tolist() == [50, 50, 50]
    csvs = T.export(LogReader(log), tmp_path / "csv", fmt="csv", tables=["poses", "events"])
    assert [f.name for f in csvs] == ["poses.csv", "events.csv"]
    assert len(pd.read_csv(csvs[0])) == 201
    with pytest.raises(InputError, match="format"):
        T.export(log, tmp_path, fmt="xlsx")
    with pytest.raises(InputError, match="unknown table"):
        T.export(log, tmp_path, tables=["nope"])


def test_empty_tables_keep_their_columns(tmp_path: Path) -> None:
    path = tmp_path / "tiny.mcap"
    with LogWriter(path) as w:
        w.write("/events", 0, Log.event(0, "session_end", {"result": "aborted"}))
    for name, fn in T.TABLES.items():
        df = fn(path)
        assert len(df) == (1 if name == "events" else 0), name
    assert list(T.plans(path).columns) == list(T.PLAN_COLUMNS)


def test_info_and_render(log: Path, tmp_path: Path) -> None:
    d = info(log)
    assert isinstance(d, LogInfo) and d.kind == "own"
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.seed = 8  # type: ignore[misc]
    js = d.to_json()
    json.dumps(js)  # JSON-ready
    assert (js["scene"], js["strategy"], js["seed"]) == ("sample", "seed", 7)
    assert (d.scene, d.strategy, d.seed) == ("sample", "seed", 7)
    assert d.session == {"plans": 3, "result": "duration", "sim_time": 10_000_000_000}
    assert js["session"] == dict(d.session)
    assert d.session_end_s == pytest.approx(DURATION)
    assert not d.damaged and not js["damaged"] and d.duration_s == pytest.approx(DURATION)
    scan = next(t for t in d.topics if t.topic == "/scan")
    assert scan.rate_hz == pytest.approx(20.0) and scan.count == 201
    assert next(t for t in js["topics"] if t["topic"] == "/scan")["type"] == scan.type_name
    assert isinstance(render_info(d), Table)
    console = Console(record=True, width=160)
    render_info(d, console)
    out = console.export_text()
    assert "/map/state" in out and "youbot_logs/MapState" in out and "session end" in out
    # not swallowed as rich markup (the title may fold on a long path)
    assert "(scene sample, strategy seed, random seed 7)" in " ".join(out.split())
    narrow = Console(record=True, width=80)
    render_info(d, narrow)
    lines = narrow.export_text().splitlines()
    assert all(len(line) <= 80 for line in lines)
    scan_row = next(line for line in lines if line.strip().startswith("/scan "))
    assert scan_row.split()[-4:] == ["201", "20.00", "0.000", "10.000"]  # numbers stay whole
    # damaged file: flagged, with what was readable
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(log.read_bytes()[: log.stat().st_size // 2])
    dd = info(cut)
    assert dd.damaged and dd.verdict.message_count > 0 and dd.session is None
    assert dd.to_json()["readable"]["messages"] == dd.verdict.message_count
    render_info(dd, console)
    assert "DAMAGED" in console.export_text()
