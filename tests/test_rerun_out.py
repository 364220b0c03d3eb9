"""replay.rerun_out: real .rrd files written in tmp_path and read back (never a viewer)."""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rerun as rr
import rrd_readback as rb

from youbot_logs import metrics as m
from youbot_logs.errors import YoubotLogsError
from youbot_logs.replay.display import columns
from youbot_logs.replay.display import rerun_out as ro
from youbot_logs.replay.display.events import event_line, parse_details

H, W, RES = 40, 30, 0.05
ORIGIN = (-1.25, 2.5)
MAP_TIMES = (0.0, 1.6, 32.8)  # 32.8 s: float seconds * 1e9 truncates to ...799999999 ns
T_SCALARS = 1100  # reaches 32.8 s at 0.032 s a step


@pytest.fixture(autouse=True)
def _strict() -> Iterator[None]:
    before = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(before)


def _ros(k: int) -> np.ndarray[Any, np.dtype[np.int8]]:
    g = np.full((H, W), -1, dtype=np.int8)
    g[: 10 + 5 * k, :] = 0
    g[3, 2:20] = 100
    g[0, 0] = 37
    return g


def _classes(k: int) -> np.ndarray[Any, np.dtype[np.uint8]]:
    c = np.zeros((H, W), dtype=np.uint8)
    c[0, :] = k + 1  # the lowest-y row
    c[H - 1, W - 1] = m.DIFF_KNOWN_TO_UNKNOWN
    return c


def _write_replay(path: Path) -> None:
    with ro.RerunSink.to_file(path, ro.replay_blueprint(), name="test replay") as sink:
        assert sink.stream is not rr.get_global_data_recording()
        for k, t in enumerate(MAP_TIMES):
            sink.log_map(ro.LOGGED_MAP, t, _ros(k), ORIGIN, RES)
            sink.log_map(ro.REPLAYED_MAP, t, _ros(k + 1), ORIGIN, RES)
            sink.log_diff(ro.DIFF, t, _classes(k), ORIGIN, RES)
            sink.log_scan(ro.SCAN, t, [[0.0, 3.0], [np.inf, 1.0], [0.5, 3.5]])
            sink.log_pose(ro.ROBOT, t, 0.1 * k, 3.0, 0.5)
            sink.log_goal(ro.GOAL, t, (0.2, 3.4) if k < 2 else None)
            sink.log_path(ro.LOGGED_PLAN, t, [[0.0, 3.0], [0.2, 3.4]], ro.LOGGED_COLOR)
            waypoints = [] if k == 1 else [[0.0, 3.0], [0.1, 3.2], [0.2, 3.4]]
            sink.log_path(ro.REPLAYED_PLAN, t, waypoints, ro.REPLAYED_COLOR)
            sink.log_roadmap(ro.REPLAYED_PRM, t, [[0.0, 3.0], [0.2, 3.4], [0.4, 3.0]], [[0, 1]])
            sink.log_event(t, "collision" if k == 1 else "plan_ok", f"event {k}")
        times = np.arange(T_SCALARS) * 0.032
        sink.log_scalars(
            ro.METRICS,
            times,
            {"iou": np.linspace(1.0, 0.5, T_SCALARS), "cells_changed": np.arange(T_SCALARS)},
        )


def _rows(path: Path, entity: str, component: str) -> list[tuple[int, Any]]:
    """(sim_time ns, value) of one component of one entity, sorted by time."""
    out: list[tuple[int, Any]] = []
    for chunk in rr.chunk.RrdReader(path).stream():
        if chunk.entity_path != f"/{entity}" or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if component not in batch.schema.names:
            continue
        times = batch.column(ro.TIMELINE).cast("int64").to_pylist()
        values = batch.column(component).to_pylist()
        out.extend(zip(times, values, strict=True))
    return sorted(out, key=lambda r: r[0])


@pytest.fixture(scope="module")
def replay_rrd(tmp_path_factory: pytest.TempPathFactory) -> Path:
    before = rr.strict_mode()
    rr.set_strict_mode(True)  # module fixtures are set up before the autouse one
    path = tmp_path_factory.mktemp("rrd") / "replay.rrd"
    try:
        _write_replay(path)
    finally:
        rr.set_strict_mode(before)
    return path


def test_entities_and_instants(replay_rrd: Path) -> None:
    counts = rb.rrd_entity_counts(replay_rrd)
    for entity in (
        ro.LOGGED_MAP,
        ro.REPLAYED_MAP,
        ro.DIFF,
        ro.SCAN,
        ro.ROBOT,
        ro.GOAL,
        ro.LOGGED_PLAN,
        ro.REPLAYED_PLAN,
        f"{ro.REPLAYED_PRM}/nodes",
        f"{ro.REPLAYED_PRM}/edges",
    ):
        assert counts[entity] == len(MAP_TIMES), entity
    assert counts[ro.EVENTS] == len(MAP_TIMES)
    assert counts[f"{ro.METRICS}/iou"] == T_SCALARS
    assert counts[f"{ro.METRICS}/cells_changed"] == T_SCALARS
    assert counts[ro.WORLD] == 0  # static only: the y-flip
    assert not any(e.startswith("__") for e in counts)

    summary = rb.rrd_summary(replay_rrd)
    # one row per instant: image and transform share a row; the palette/context is static
    assert summary.rows[ro.DIFF] == len(MAP_TIMES)
    assert summary.rows[ro.LOGGED_MAP] == len(MAP_TIMES)
    assert summary.rows[f"{ro.METRICS}/iou"] == T_SCALARS
    assert {ro.WORLD, ro.DIFF, ro.LOGGED_MAP, ro.REPLAYED_MAP} <= summary.static
    assert summary.application_ids == (ro.APPLICATION_ID,)


def test_blueprint_is_stored(replay_rrd: Path) -> None:
    assert rb.rrd_has_blueprint(replay_rrd)
    assert rb.rrd_summary(replay_rrd).blueprints == 1


def test_view_blueprint_file(tmp_path: Path) -> None:
    path = tmp_path / "view.rrd"
    with ro.RerunSink.to_file(path, ro.view_blueprint()) as sink:
        sink.log_map(ro.LOGGED_MAP, 0.0, _ros(0), ORIGIN, RES)
        sink.log_roadmap(ro.LOGGED_PRM, 0.0, np.zeros((0, 2)), np.zeros((0, 2), dtype=np.int64))
    assert rb.rrd_has_blueprint(path)
    counts = rb.rrd_entity_counts(path)
    assert counts[ro.LOGGED_MAP] == 1
    assert counts[f"{ro.LOGGED_PRM}/edges"] == 1


def test_time_stamps_are_rounded_nanoseconds(replay_rrd: Path) -> None:
    expected = [round(t * 1e9) for t in MAP_TIMES]
    assert [t for t, _ in _rows(replay_rrd, ro.DIFF, "SegmentationImage:buffer")] == expected
    scalar_times = [t for t, _ in _rows(replay_rrd, f"{ro.METRICS}/iou", "Scalars:scalars")]
    assert scalar_times == [round(k * 0.032 * 1e9) for k in range(T_SCALARS)]
    assert 32_800_000_000 in scalar_times  # the naive float → timedelta64 cast gives ...799999999


def test_grid_payloads_keep_ros_row_order(replay_rrd: Path) -> None:
    maps = _rows(replay_rrd, ro.LOGGED_MAP, "SegmentationImage:buffer")
    fmt = _rows(replay_rrd, ro.LOGGED_MAP, "SegmentationImage:format")[0][1][0]
    assert (fmt["width"], fmt["height"]) == (W, H)
    for k, (_, value) in enumerate(maps):
        data = np.asarray(value[0], dtype=np.uint8).reshape(H, W)
        np.testing.assert_array_equal(data, _ros(k).view(np.uint8))
        assert data[0, 0] == 37 and data[H - 1, 0] == 255  # -1 unknown → 255
    diffs = _rows(replay_rrd, ro.DIFF, "SegmentationImage:buffer")
    for k, (_, value) in enumerate(diffs):
        np.testing.assert_array_equal(np.asarray(value[0]).reshape(H, W), _classes(k))
    (_, translation), *_ = _rows(replay_rrd, ro.DIFF, "Transform3D:translation")
    (_, scale), *_ = _rows(replay_rrd, ro.DIFF, "Transform3D:scale")
    np.testing.assert_allclose(translation[0], [*ORIGIN, 0.0], rtol=1e-6)
    np.testing.assert_allclose(scale[0], [RES, RES, 1.0], rtol=1e-6)


def test_scan_drops_non_finite_and_empty_path_clears(replay_rrd: Path) -> None:
    scans = _rows(replay_rrd, ro.SCAN, "Points2D:positions")
    assert all(len(v) == 2 for _, v in scans)
    plans = _rows(replay_rrd, ro.REPLAYED_PLAN, "LineStrips2D:strips")
    assert [t for t, _ in plans] == [round(MAP_TIMES[0] * 1e9), round(MAP_TIMES[2] * 1e9)]
    clears = [
        c
        for c in rr.chunk.RrdReader(replay_rrd).stream()
        if c.entity_path == f"/{ro.REPLAYED_PLAN}"
        and "Clear:is_recursive" in c.to_record_batch().schema.names
    ]
    assert clears


def test_event_levels(replay_rrd: Path) -> None:
    levels = [v[0] for _, v in _rows(replay_rrd, ro.EVENTS, "TextLog:level")]
    texts = [v[0] for _, v in _rows(replay_rrd, ro.EVENTS, "TextLog:text")]
    assert levels == ["INFO", "WARN", "INFO"]
    assert texts[1] == "collision: event 1"  # not JSON: shown as it is, no details kept
    assert ro.event_level("plan_failed") == "WARN"
    assert ro.event_level("sim_error") == "ERROR"
    assert ro.event_level("session_end") == "INFO"


def test_diff_classes_table() -> None:
    free, occ, unk = 0, 1, -1
    logged = np.array([[free, free, occ, occ, unk, unk, unk, free, occ]], dtype=np.int8)
    replayed = np.array([[free, occ, free, occ, occ, free, unk, unk, unk]], dtype=np.int8)
    expected = [
        m.DIFF_SAME,
        m.DIFF_FREE_TO_OCC,
        m.DIFF_OCC_TO_FREE,
        m.DIFF_SAME,
        m.DIFF_UNKNOWN_TO_OCC,
        m.DIFF_UNKNOWN_TO_FREE,
        m.DIFF_SAME,
        m.DIFF_KNOWN_TO_UNKNOWN,
        m.DIFF_KNOWN_TO_UNKNOWN,
    ]
    assert m.diff_classes(logged, replayed).tolist() == [expected]
    assert set(ro.DIFF_CLASSES) == set(range(6))
    assert ro.DIFF_CLASSES[m.DIFF_SAME][1][3] == 0  # transparent
    assert all(rgba[3] == 255 for k, (_, rgba) in ro.DIFF_CLASSES.items() if k != 0)


def test_bad_inputs(tmp_path: Path) -> None:
    with ro.RerunSink.to_file(tmp_path / "bad.rrd", ro.view_blueprint()) as sink:
        floats: Any = np.zeros((3, 3))
        with pytest.raises(ValueError, match="int8"):
            sink.log_map(ro.LOGGED_MAP, 0.0, floats, ORIGIN, RES)
        with pytest.raises(ValueError, match=r"0\.\.100"):
            sink.log_map(ro.LOGGED_MAP, 0.0, np.full((3, 3), 101, np.int8), ORIGIN, RES)
        with pytest.raises(ValueError, match="resolution"):
            sink.log_diff(ro.DIFF, 0.0, np.zeros((3, 3), np.uint8), ORIGIN, 0.0)
        with pytest.raises(ValueError, match=r"\(N, 2\)"):
            sink.log_scan(ro.SCAN, 0.0, np.zeros((4, 3)))
        with pytest.raises(ValueError, match="out of range"):
            sink.log_roadmap(ro.LOGGED_PRM, 0.0, [[0.0, 0.0]], [[0, 1]])
        with pytest.raises(ValueError, match="values for"):
            sink.log_scalars(ro.METRICS, [0.0, 1.0], {"x": [1.0]})
    sink.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        sink.log_event(1.0, "plan_ok", "late")


def test_unwritable_path_is_a_clean_error(tmp_path: Path) -> None:
    with pytest.raises(ro.RerunOutputError, match="is not a regular file") as info:
        ro.RerunSink.to_file(tmp_path, ro.view_blueprint())  # a directory
    assert isinstance(info.value, YoubotLogsError)
    (tmp_path / "a_file").write_text("")
    with pytest.raises(ro.RerunOutputError, match="cannot write"):  # its folder cannot exist
        ro.RerunSink.to_file(tmp_path / "a_file" / "x.rrd", ro.view_blueprint())


def test_spawn_without_display_fails_cleanly(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_spawn(**_: object) -> None:
        raise AssertionError("must not try to spawn")

    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(rr, "spawn", no_spawn)
    with pytest.raises(ro.ViewerUnavailable) as info:
        ro.RerunSink.spawn(ro.replay_blueprint())
    assert isinstance(info.value, RuntimeError) and isinstance(info.value, YoubotLogsError)
    assert "\n" not in str(info.value) and "DISPLAY" in str(info.value)


def test_spawn_failure_is_wrapped(monkeypatch: pytest.MonkeyPatch) -> None:
    def failing_spawn(**_: object) -> None:
        raise RuntimeError("Failed to find Rerun Viewer executable in PATH.")

    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(rr, "spawn", failing_spawn)
    with pytest.raises(ro.ViewerUnavailable, match="cannot start the Rerun viewer"):
        ro.RerunSink.spawn(ro.view_blueprint())


def test_batched_scans_and_poses_keep_every_row(tmp_path: Path) -> None:
    """Scans and poses go out as columns, BATCH_ROWS at a time: every row keeps its own time,
    points (empty scans included) and pose geometry, across batch boundaries and at close."""
    n = 2 * ro.BATCH_ROWS + 7
    rng = np.random.default_rng(3)
    times = np.arange(n) * 0.1
    scans = [rng.normal(size=(int(k % 5) * 3, 2)) for k in range(n)]  # every 5th is empty
    poses = rng.uniform(-5, 5, size=(n, 3))
    path = tmp_path / "batched.rrd"
    with ro.RerunSink.to_file(path, ro.replay_blueprint()) as sink:
        for t, p, q in zip(times, scans, poses, strict=True):
            sink.log_scan(ro.SCAN, float(t), p)
            sink.log_pose(ro.ROBOT, float(t), *q)
    ns = [round(t * 1e9) for t in times]
    got = _rows(path, ro.SCAN, "Points2D:positions")
    assert [t for t, _ in got] == ns
    for (_, v), p in zip(got, scans, strict=True):
        np.testing.assert_array_equal(
            np.asarray(v, dtype=np.float32).reshape(-1, 2), p.astype(np.float32)
        )
    origins = _rows(path, ro.ROBOT, "Arrows2D:origins")
    strips = _rows(path, ro.ROBOT, "LineStrips2D:strips")
    assert [t for t, _ in origins] == ns == [t for t, _ in strips]
    length, width = ro.YOUBOT_FOOTPRINT
    for (_, o), (_, s), (x, y, yaw) in zip(origins, strips, poses, strict=True):
        np.testing.assert_allclose(np.asarray(o).reshape(2), [x, y], atol=1e-5)
        outline = np.asarray(s[0], dtype=np.float64)
        assert outline.shape == (5, 2)
        np.testing.assert_allclose(outline[0], outline[4])
        # the first corner is the front-left one: (l/2, w/2) rotated by yaw
        c, sn = np.cos(yaw), np.sin(yaw)
        hl, hw = length / 2, width / 2
        np.testing.assert_allclose(
            outline[0], [x + hl * c - hw * sn, y + hl * sn + hw * c], atol=1e-5
        )


def test_runs_of_scans_and_poses_write_the_rows_one_call_each_writes(tmp_path: Path) -> None:
    """log_scans / log_poses (what a replay sends per run of scans) write exactly the rows of
    a log_scan / log_pose call per scan, across batch boundaries (float32 points too); a bad
    pose is refused."""
    n = ro.BATCH_ROWS + 45
    rng = np.random.default_rng(8)
    times = [float(t) for t in np.arange(n) * 0.1]
    scans = [rng.normal(size=(int(k % 4) * 5, 2)) for k in range(n)]
    poses = [(float(x), float(y), float(a)) for x, y, a in rng.uniform(-5, 5, size=(n, 3))]
    one, runs = tmp_path / "one.rrd", tmp_path / "runs.rrd"
    with ro.RerunSink.to_file(one, ro.replay_blueprint()) as sink:
        for t, p, q in zip(times, scans, poses, strict=True):
            sink.log_pose(ro.ROBOT, t, *q)
            sink.log_scan(ro.SCAN, t, p)
    with ro.RerunSink.to_file(runs, ro.replay_blueprint()) as sink:
        k = 0
        while k < n:
            m = int(rng.integers(1, 90))
            sink.log_poses(ro.ROBOT, times[k : k + m], poses[k : k + m])
            sink.log_scans(ro.SCAN, times[k : k + m], scans[k : k + m])
            k += m
        with pytest.raises(ValueError, match="finite"):
            sink.log_poses(ro.ROBOT, [99.0], [(0.0, math.nan, 0.0)])
    # float32 points (what a replay's mapping thread makes) are the rows Rerun's own cast of
    # the float64 ones gives, also with float64 runs in the same batch
    f32 = tmp_path / "f32.rrd"
    with ro.RerunSink.to_file(f32, ro.replay_blueprint()) as sink:
        k = 0
        while k < n:
            m = int(rng.integers(1, 90))
            run = scans[k : k + m]
            if (k // 90) % 3:
                run = [p.astype(np.float32) for p in run]
            sink.log_scans(ro.SCAN, times[k : k + m], run, copy=False)
            k += m
    assert _rows(f32, ro.SCAN, "Points2D:positions") == _rows(one, ro.SCAN, "Points2D:positions")
    for entity, component in (
        (ro.SCAN, "Points2D:positions"),
        (ro.ROBOT, "Arrows2D:origins"),
        (ro.ROBOT, "Arrows2D:vectors"),
        (ro.ROBOT, "LineStrips2D:strips"),
    ):
        assert _rows(runs, entity, component) == _rows(one, entity, component)


def _log_row_by_row(path: Path, rows: list[tuple[str, float, Any]]) -> None:
    """The reference: each row with its own ``log`` call, as the sink wrote them before it
    buffered maps, diffs, paths, goals and events into columns."""
    rec = rr.RecordingStream(ro.APPLICATION_ID)
    rec.save(path)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    for kind, t, payload in rows:
        rec.set_time(ro.TIMELINE, duration=np.timedelta64(round(t * 1e9), "ns"))
        if kind in ("map", "diff"):
            entity, image, (ox, oy), res = payload
            z = -20.0 if kind == "map" else -10.0
            rec.log(
                entity,
                rr.SegmentationImage(image.view(np.uint8), opacity=1.0, draw_order=z),
                rr.Transform3D(translation=[ox, oy, 0.0], scale=[res, res, 1.0]),
            )
        elif kind == "path":
            entity, p, color = payload
            if len(p) == 0:
                rec.log(entity, rr.Clear(recursive=False))
            else:
                z = 21.0 if entity == ro.REPLAYED_PLAN else 20.0
                rec.log(
                    entity,
                    rr.LineStrips2D([p], radii=0.03, colors=[color], draw_order=z),
                    rr.Points2D(p, radii=0.05, colors=[color], draw_order=z),
                )
        elif kind == "goal":
            if payload is None:
                rec.log(ro.GOAL, rr.Clear(recursive=False))
            else:
                rec.log(
                    ro.GOAL,
                    rr.Points2D(
                        np.asarray(payload, dtype=np.float64).reshape(1, 2),
                        radii=0.14,
                        colors=[ro.GOAL_COLOR],
                        labels=["goal"],
                        show_labels=False,
                        draw_order=45.0,
                    ),
                )
        else:
            event, text = payload
            line = rr.TextLog(event_line(event, text), level=ro.event_level(event))
            if parse_details(text) is not None:
                rec.log(ro.EVENTS, line, rr.AnyValues(details=text))
            else:
                rec.log(ro.EVENTS, line)
    rec.flush()
    rec.disconnect()


def test_batched_rows_are_the_rows_logged_one_by_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Maps, diffs, paths, goals and events go out as columns (a batch per BATCH_ROWS rows or
    IMAGE_BATCH_BYTES pixels, flushed at close): read back, the file holds exactly the rows one
    ``log`` call per row gives — the same frames at the same times, the same pixels, transforms
    and styles, rows sharing an instant in their order (a failed plan's clear, then the next
    path) — across batch boundaries, a change of grid size and at close."""
    monkeypatch.setattr(ro, "BATCH_ROWS", 7)
    monkeypatch.setattr(ro, "IMAGE_BATCH_BYTES", 5 * H * W)
    rng = np.random.default_rng(5)
    rows: list[tuple[str, float, Any]] = []
    for k in range(23):
        t = 0.5 * k + (0.0 if k % 5 else 1e-9)  # odd nanoseconds too
        if k % 9 == 8:
            t = rows[-1][1]  # an instant shared with the previous one
        h, w = (H, W) if k < 15 else (H + 6, W - 4)  # the grid grows
        ros = rng.integers(-1, 101, size=(h, w)).astype(np.int8)
        origin = (ORIGIN[0] - 0.05 * (k >= 15), ORIGIN[1])
        rows.append(("map", t, (ro.LOGGED_MAP, ros, origin, RES)))
        rows.append(("map", t, (ro.REPLAYED_MAP, np.flipud(ros).copy(), origin, RES)))
        diff = rng.integers(0, 6, size=(h, w)).astype(np.uint8)
        rows.append(("diff", t, (ro.DIFF, diff, origin, RES)))
        path = rng.normal(size=(int(k % 4) * 2, 2))  # every 4th is empty: a clear
        rows.append(("path", t, (ro.LOGGED_PLAN, path, ro.LOGGED_COLOR)))
        rows.append(("path", t, (ro.REPLAYED_PLAN, path[::-1].copy(), (10, 200, 30))))
        rows.append(("goal", t, None if k % 6 == 5 else (float(k), -1.0)))
        text = f'{{"k": {k}}}' if k % 3 else f"plain {k}"
        rows.append(("event", t, ("collision" if k % 7 == 3 else "plan_ok", text)))
    batched, reference = tmp_path / "batched.rrd", tmp_path / "reference.rrd"
    with ro.RerunSink.to_file(batched, ro.replay_blueprint()) as sink:
        for kind, t, payload in rows:
            if kind == "map":
                sink.log_map(*payload[:1], t, *payload[1:])
            elif kind == "diff":
                sink.log_diff(*payload[:1], t, *payload[1:])
            elif kind == "path":
                sink.log_path(payload[0], t, payload[1], payload[2])
            elif kind == "goal":
                sink.log_goal(ro.GOAL, t, payload)
            else:
                sink.log_event(t, *payload)
    _log_row_by_row(reference, rows)
    got, want = rb.rrd_rows(batched), rb.rrd_rows(reference)
    for entity in (ro.LOGGED_MAP, ro.REPLAYED_MAP, ro.DIFF, ro.LOGGED_PLAN, ro.GOAL, ro.EVENTS):
        temporal = [r for r in got[entity] if r[0] is not None]
        assert temporal == [r for r in want[entity] if r[0] is not None], entity
    assert len([r for r in got[ro.LOGGED_MAP] if r[0] is not None]) == 23
    assert got[ro.REPLAYED_PLAN] == want[ro.REPLAYED_PLAN]
    chunks = [c for c in rr.chunk.RrdReader(batched).stream() if c.entity_path == "/world/diff"]
    assert 1 < len([c for c in chunks if not c.is_static]) < 23  # batched, not one per row


def test_image_columns_are_the_columns_rerun_builds() -> None:
    """An image batch's columns, built as arrow arrays at once, are exactly (descriptors, types,
    values) what ``SegmentationImage.columns`` and ``Transform3D.columns`` make of the same
    rows: mixed and uniform shapes, any origin, resolution and draw order."""
    import pyarrow as pa

    rng = np.random.default_rng(21)
    for trial in range(12):
        n = int(rng.integers(1, 70))
        shapes = [(int(rng.integers(1, 300)), int(rng.integers(1, 300))) for _ in range(n)]
        if trial % 2:
            shapes = [shapes[0]] * n
        cells = [
            (float(rng.normal() * 20), float(rng.normal() * 20), float(rng.uniform(0.01, 1.0)))
            for _ in range(n)
        ]
        offsets = np.concatenate([[0], np.cumsum([h * w for h, w in shapes])]).astype(np.int32)
        pixels = rng.integers(0, 256, int(offsets[-1]), dtype=np.uint8)
        blobs = pa.ListArray.from_arrays(
            pa.array(offsets), pa.array(pixels), type=columns.BLOB_TYPE
        )
        z = float(rng.normal())
        c = np.asarray(cells)
        zeros, ones = np.zeros((n, 1)), np.ones((n, 1))
        want = [
            *rr.SegmentationImage.columns(
                buffer=blobs,
                format=[columns.u8_format(h, w) for h, w in shapes],
                opacity=np.ones(n, dtype=np.float32),
                draw_order=np.full(n, z, dtype=np.float32),
            ),
            *rr.Transform3D.columns(
                translation=np.hstack([c[:, :2], zeros]),
                scale=np.hstack([c[:, 2:], c[:, 2:], ones]),
            ),
        ]
        got = columns.image_columns(blobs, shapes, cells, z)
        assert len(got) == len(want)
        for a, b in zip(got, want, strict=True):
            da, db = a.component_descriptor(), b.component_descriptor()
            assert (da.archetype, da.component, da.component_type) == (
                db.archetype,
                db.component,
                db.component_type,
            )
            assert a.as_arrow_array().type == b.as_arrow_array().type, db.component
            assert a.as_arrow_array().equals(b.as_arrow_array()), db.component
