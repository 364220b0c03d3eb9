"""Replay: bit-exact with the logged configuration, honest differences with changed ones."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import rerun as rr
import rrd_readback as rb
from conftest import cut_log, run_json

from youbot_logs.cli import EXIT_DIFF, main
from youbot_logs.log.reader import LogReader
from youbot_logs.replay.display import rerun_out as ro
from youbot_logs.replay.display.rerun_replay import RerunReplaySink
from youbot_logs.replay.run import logged_grid, open_inputs, replay_file

KEYS = {
    "scans",
    "maps_compared",
    "cells_changed_max",
    "cells_changed_final",
    "occupied_iou_final",
    "plans_compared",
    "plans_changed",
    "coverage_logged",
    "coverage_replayed",
    "accuracy_logged",
    "accuracy_replayed",
}


@pytest.fixture(autouse=True)
def _strict_rerun() -> None:
    rr.set_strict_mode(True)


def test_logged_config_reproduces_everything(
    house_log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, s = run_json(["replay", str(house_log), "--json", "--fail-on-diff"], capsys)
    assert rc == 0
    assert set(s) >= KEYS
    with LogReader(house_log) as r:
        n_scans = r.summary.topics["/scan"].count
        n_states = r.summary.topics["/map/state"].count
    assert s["scans"] == n_scans
    assert s["maps_compared"] == n_states
    assert s["plans_compared"] > 3
    assert s["cells_changed_max"] == 0
    assert s["plans_changed"] == 0
    assert s["max_abs_dp_max"] == 0.0
    assert s["occupied_iou_final"] == 1.0
    assert s["coverage_logged"] == s["coverage_replayed"] > 0
    assert s["accuracy_logged"] == s["accuracy_replayed"]
    assert s["unresolved"] == 0
    assert s["changes"] == {}


@pytest.mark.parametrize("override", ["mapping.update=per_cell", "mapping.p_free=0.4"])
def test_changed_parameter_shows_in_rrd_and_tables(
    house_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], override: str
) -> None:
    rrd = tmp_path / "diff.rrd"
    metrics = tmp_path / "m.parquet"
    argv = [
        "replay",
        str(house_log),
        "--set",
        override,
        "--rrd",
        str(rrd),
        "--metrics",
        str(metrics),
        "--json",
    ]
    rc, s = run_json(argv, capsys)
    assert rc == 0
    assert s["cells_changed_max"] > 0
    key = override.split("=")[0]
    assert key in s["changes"]
    maps = pd.read_parquet(metrics)
    plans = pd.read_parquet(tmp_path / "m_plans.parquet")
    assert len(maps) == s["maps_compared"] and len(plans) == s["plans_compared"]
    assert (maps["cells_changed"] > 0).any()
    assert {"occupied_iou", "max_abs_dp", "coverage_replayed", "false_free_logged"} <= set(maps)
    assert {"success_flip", "hausdorff", "length_logged", "identical"} <= set(plans)
    counts = rb.rrd_entity_counts(rrd)
    assert counts[ro.DIFF] == s["maps_compared"]
    assert counts[ro.LOGGED_MAP] == s["maps_compared"]
    assert counts[ro.REPLAYED_MAP] == s["maps_compared"]
    assert counts[ro.SCAN] == s["scans"]
    assert any(k.startswith("metrics/") for k in counts)
    assert counts[ro.EVENTS] > 0
    assert rb.rrd_has_blueprint(rrd)
    # The same replay fails a regression check.
    assert main(["replay", str(house_log), "--set", override, "--json", "--fail-on-diff"]) == (
        EXIT_DIFF
    )


def test_csv_metrics(house_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "m.csv"
    assert main(["replay", str(house_log), "--json", "--metrics", str(out)]) == 0
    assert (pd.read_csv(out)["cells_changed"] == 0).all()
    assert pd.read_csv(tmp_path / "m_plans.csv")["identical"].all()


def test_float_columns_are_the_tables_columns(house_log: Path) -> None:
    """What the Rerun sink gets as metric series (without pandas) is the maps table's columns."""
    from youbot_logs.replay.engine import float_columns

    rows = [{"t": 0.5, "a": 1, "b": True}, {"t": 1.0, "a": 2, "c": None}, {"t": 1.5, "c": 0.25}]
    cols = float_columns(rows)
    table = pd.DataFrame(rows)
    assert list(cols) == list(table.columns)
    for c in table.columns:
        np.testing.assert_array_equal(cols[c], table[c].to_numpy(dtype=np.float64))
    res = replay_file(house_log)
    real = float_columns(res.map_rows)
    assert list(real) == list(res.maps.columns) and len(real["t"]) == len(res.maps) > 10
    for c in res.maps.columns:
        assert real[c].tobytes() == res.maps[c].to_numpy(dtype=np.float64).tobytes(), c


def test_truncated_log_replays_what_it_can(
    house_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cut = cut_log(house_log, tmp_path / "cut.mcap")
    with LogReader(house_log) as r:
        full_scans = r.summary.topics["/scan"].count
        full_s = r.summary.duration_s
    rc, s = run_json(["replay", str(cut), "--json"], capsys)
    assert rc == 0
    assert s["damaged"] is True
    assert 0 < s["scans"] < full_scans
    assert 0 < s["sim_time_s"] < full_s
    assert s["cells_changed_max"] == 0 and s["plans_changed"] == 0
    rc = main(["replay", str(cut), "--quiet"])
    err = " ".join(capsys.readouterr().err.split())
    assert rc == 0
    assert f"{cut}: damaged" in err
    assert f"replayed {s['scans']:,} scans (sim time 0 to {s['sim_time_s']:.1f} s)" in err


def test_no_viewer_says_so_and_still_reports(
    house_log: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    capsys.readouterr()
    rc = main(["replay", str(house_log), "--quiet"])
    out = capsys.readouterr()
    assert rc == 0
    assert "--rrd" in out.err
    assert "cells changed" in out.out


def test_view_writes_rrd(house_log: Path, tmp_path: Path) -> None:
    rrd = tmp_path / "view.rrd"
    assert main(["view", str(house_log), "--rrd", str(rrd)]) == 0
    counts = rb.rrd_entity_counts(rrd)
    with LogReader(house_log) as r:
        topics = r.summary.topics
    assert counts[ro.LOGGED_MAP] == topics["/map"].count
    assert counts[ro.SCAN] == topics["/scan"].count
    assert counts[ro.LOGGED_PLAN] > 0
    assert rb.rrd_has_blueprint(rrd)


def _copy_with_nan_scan(src: Path, dst: Path, scan_index: int, ray: int) -> float:
    """Copy ``src`` record for record (schemas, channels, metadata, attachments, messages) to
    ``dst``, with one NaN in the ``scan_index``-th ``/scan``; returns that scan's log time (s)."""
    import dataclasses

    import numpy as np
    from mcap.reader import make_reader
    from mcap.writer import Writer

    from youbot_logs.log import cdr
    from youbot_logs.log.messages import LaserScan

    t_bad = -1.0
    with src.open("rb") as f, dst.open("wb") as g:
        r = make_reader(f)
        summary = r.get_summary()
        assert summary is not None
        w = Writer(g)
        w.start(profile="ros2", library="test")
        schemas = {
            s.id: w.register_schema(s.name, s.encoding, s.data) for s in summary.schemas.values()
        }
        channels = {
            c.id: w.register_channel(
                c.topic, c.message_encoding, schemas[c.schema_id], dict(c.metadata)
            )
            for c in summary.channels.values()
        }
        for m in r.iter_metadata():
            w.add_metadata(m.name, dict(m.metadata))
        for a in r.iter_attachments():
            w.add_attachment(a.log_time, a.create_time, a.name, a.media_type, a.data)
        n = 0
        for _, c, m in r.iter_messages(log_time_order=False):
            data = m.data
            if c.topic == "/scan":
                if n == scan_index:
                    rec = cdr.decode(LaserScan.TYPE, data)
                    assert isinstance(rec, LaserScan)
                    ranges = rec.ranges.copy()
                    ranges[ray] = np.nan
                    data = cdr.encode(dataclasses.replace(rec, ranges=ranges))
                    t_bad = m.log_time / 1e9
                n += 1
            w.add_message(channels[c.id], m.log_time, data, m.publish_time, m.sequence)
        w.finish()
    return t_bad


def test_nan_in_a_logged_scan_is_one_line_naming_file_and_time(
    house_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "nan.mcap"
    t_bad = _copy_with_nan_scan(house_log, bad, scan_index=30, ray=5)
    assert t_bad > 0
    rc = main(["replay", str(bad), "--json"])
    err = capsys.readouterr().err.strip()
    assert rc == 1
    assert len(err.splitlines()) == 1, err
    assert str(bad) in err and "NaN" in err and f"t = {t_bad:.3f} s" in err
    assert "Traceback" not in err


def test_a_key_the_replay_does_not_rerun_is_flagged(
    house_log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["replay", str(house_log), "--set", "control.speed=0.5", "--json", "--fail-on-diff"]
    rc, s = run_json(argv, capsys)
    assert rc == 0
    assert s["changes"] == {"control.speed": [1.0, 0.5]}
    assert s["changes_without_effect"] == ["control.speed"]
    assert s["cells_changed_max"] == 0 and s["plans_changed"] == 0
    rc, s = run_json(["replay", str(house_log), "--set", "robot.radius=0.3", "--json"], capsys)
    assert rc == 0 and s["changes_without_effect"] == []
    assert s["plans_changed"] > 0  # a smaller inflation changes the navigation map


def test_readme_python_snippet_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import re

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = readme.split("## From Python", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S)
    assert code is not None
    monkeypatch.chdir(tmp_path)  # the snippet records session.mcap itself
    scope: dict[str, object] = {}
    exec(compile(code.group(1), "README.md", "exec"), scope)
    result = scope["result"]
    assert result.summary.cells_changed_max > 0
    assert len(scope["plans"]) > 0  # type: ignore[arg-type]
    assert scope["session"].sim_time == 20.0  # type: ignore[attr-defined]


def test_many_logs_one_table_errors_do_not_stop_the_others(
    house_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from conftest import record

    other = record(tmp_path / "r3.mcap", "--scene", "random:3", duration=10.0)
    missing = tmp_path / "missing.mcap"
    logs = [str(house_log), str(missing), str(other)]
    argv = ["replay", *logs, "--json", "--fail-on-diff", "--metrics", str(tmp_path / "m.csv")]
    rc, out = run_json(argv, capsys)
    assert rc == 1  # one log failed: an error outranks the (absent) differences
    assert [s["log"] for s in out["logs"]] == logs
    assert out["replayed"] == 2 and out["failed"] == 1 and out["differ"] == 0
    assert str(missing) in out["logs"][1]["error"]
    single = run_json(["replay", str(house_log), "--json"], capsys)[1]
    assert out["logs"][0] == single  # each log is replayed exactly as it would be alone
    maps = pd.read_csv(tmp_path / "m.csv")
    assert list(maps.columns[:2]) == ["log", "t"]
    assert set(maps["log"]) == {str(house_log), str(other)}

    # A change, two worker processes: the same rows, in the order given.
    both = [str(other), str(house_log)]
    argv = ["replay", *both, "--set", "mapping.p_free=0.4", "--json", "--fail-on-diff"]
    rc, par = run_json([*argv, "--jobs", "2"], capsys)
    assert rc == EXIT_DIFF and par["differ"] == 2
    rc, seq = run_json(argv, capsys)
    assert rc == EXIT_DIFF and seq == par


def test_many_logs_refuse_rrd_and_check_the_overrides_once(
    house_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    logs = [str(house_log), str(house_log)]
    assert main(["replay", *logs, "--rrd", str(tmp_path / "x.rrd")]) == 1
    assert "--rrd writes one recording" in capsys.readouterr().err
    assert main(["replay", *logs, "--set", "mapping.pfree=0.4", "--json"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did you mean mapping.p_free?" in err[0]
    assert not (tmp_path / "x.rrd").exists()


def test_blueprint_series_split_names_real_columns(house_log: Path) -> None:
    """The blueprint's 'Cells changed' view lists metric entities by name: they must be columns
    the replay writes, and every other column must be a [0, 1] quantity."""
    from youbot_logs.replay import replay_file

    maps = replay_file(house_log, ["mapping.update=per_cell"]).maps
    counts = set(ro.COUNT_SERIES)
    assert counts <= set(maps.columns)
    rest = [c for c in maps.columns if c not in counts | {"t", "scans"}]
    assert rest and ((maps[rest] >= 0) & (maps[rest] <= 1)).all().all()


def test_rrd_holds_one_frame_per_instant(house_log: Path, tmp_path: Path) -> None:
    """The ``.rrd`` of a replay (maps and scans sent as columns, in batches) holds one map
    image per compared instant at that instant, for each of the three maps: the logged one is
    the logged state in ROS values, the replayed one the same (an exact replay), the diff all
    "same"; one scan and one pose row per scan."""
    rrd = tmp_path / "frames.rrd"
    with ro.RerunSink.to_file(rrd, ro.replay_blueprint()) as out:
        res = replay_file(house_log, sink=RerunReplaySink(out))
    assert res.summary.cells_changed_max == 0
    instants = [round(t * 1e9) for t in res.maps["t"]]
    assert len(instants) == res.summary.maps_compared > 5
    with LogReader(house_log) as reader:
        inputs = open_inputs(reader, house_log, None, [])
        states = [
            logged_grid(inputs.logged, rec) for _, _, rec in reader.iter_messages(["/map/state"])
        ]
        scan_times = [t for _, t, _ in reader.iter_messages(["/scan"])]
    logged = rb.rrd_images(rrd, ro.LOGGED_MAP)
    replayed = rb.rrd_images(rrd, ro.REPLAYED_MAP)
    diff = rb.rrd_images(rrd, ro.DIFF)
    for frames in (logged, replayed, diff):
        assert [t for t, _ in frames] == instants
    assert len(states) == len(instants)
    for (_, px), state, (_, again) in zip(logged, states, replayed, strict=True):
        np.testing.assert_array_equal(px, state.to_ros().view(np.uint8))
        np.testing.assert_array_equal(again, px)
    assert all(not px.any() for _, px in diff)
    counts = rb.rrd_summary(rrd).rows
    assert counts[ro.SCAN] == counts[ro.ROBOT] == res.scans == len(scan_times)
    scans = rb.rrd_entity_counts(rrd)[ro.SCAN]
    assert scans == len(set(scan_times))


def test_rrd_maps_of_a_changed_replay_are_each_grids_ros_values(
    house_log: Path, tmp_path: Path
) -> None:
    """With a changed parameter the replayed map differs from the logged one at every instant:
    its frames (looked up only where its levels changed since the frame before) are each the
    replayed grid's to_ros, as the logged frames are the logged grid's."""

    class Keeping(RerunReplaySink):
        def __init__(self, out: ro.RerunSink) -> None:
            super().__init__(out)
            self.grids: list[tuple[np.ndarray, np.ndarray]] = []

        def maps(self, t: float, logged: Any, replayed: Any, diff: Any) -> None:
            self.grids.append((logged.to_ros(), replayed.to_ros()))
            super().maps(t, logged, replayed, diff)

    rrd = tmp_path / "changed.rrd"
    with ro.RerunSink.to_file(rrd, ro.replay_blueprint()) as out:
        sink = Keeping(out)
        res = replay_file(house_log, ["mapping.update=per_cell"], sink=sink)
    assert res.summary.cells_changed_max > 0 and len(sink.grids) > 5
    logged = rb.rrd_images(rrd, ro.LOGGED_MAP)
    replayed = rb.rrd_images(rrd, ro.REPLAYED_MAP)
    assert len(logged) == len(replayed) == len(sink.grids)
    for (_, lp), (_, rp), (lros, rros) in zip(logged, replayed, sink.grids, strict=True):
        np.testing.assert_array_equal(lp, lros.view(np.uint8))
        np.testing.assert_array_equal(rp, rros.view(np.uint8))
