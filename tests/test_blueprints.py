"""The default blueprints, read back from real .rrd files of `replay` and `view`: map views
framed to the explored area, the time cursor at the end, whole-session time axes, one colour
per series, legends with room, the diff key, readable events (issue 16)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rerun as rr
import rerun.blueprint as rrb
import rrd_readback as rb

from youbot_logs import metrics
from youbot_logs.cli import main
from youbot_logs.log import messages as msg
from youbot_logs.log.reader import LogReader
from youbot_logs.replay.display import blueprints as bp
from youbot_logs.replay.display import palette
from youbot_logs.replay.display import rerun_out as ro

Views = dict[str, dict[str, Any]]


@pytest.fixture(scope="module")
def replay_rrd(house_log: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    rrd = tmp_path_factory.mktemp("bp") / "pfree.rrd"
    argv = ["replay", str(house_log), "--set", "mapping.p_free=0.4", "--rrd", str(rrd), "--json"]
    assert main(argv) == 0
    return rrd


@pytest.fixture(scope="module")
def view_rrd(house_log: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    rrd = tmp_path_factory.mktemp("bp") / "view.rrd"
    assert main(["view", str(house_log), "--rrd", str(rrd)]) == 0
    return rrd


def _views(rrd: Path) -> tuple[dict[str, dict[str, Any]], Views]:
    """The last blueprint, and its views by display name (each with its sub-entities)."""
    store = rb.rrd_blueprint(rrd)
    views: Views = {}
    for entity, comps in store.items():
        if entity.count("/") == 1 and entity.startswith("view/"):
            name = comps["ViewBlueprint:display_name"][0]
            subs = {e[len(entity) + 1 :]: c for e, c in store.items() if e.startswith(f"{entity}/")}
            views[name] = {"self": comps, **subs}
    return store, views


def _explored(log: Path) -> tuple[float, float, float, float]:
    """Known cells of every logged /map and every /pose, as a world box."""
    xs: list[float] = []
    ys: list[float] = []
    with LogReader(log) as r:
        for topic, _, rec in r.iter_messages(("/map", "/pose")):
            if isinstance(rec, msg.OccupancyGrid):
                known = rec.grid != -1
                rows, cols = np.flatnonzero(known.any(axis=1)), np.flatnonzero(known.any(axis=0))
                o, res = rec.info.origin.position, rec.info.resolution
                xs += [o.x + res * cols[0], o.x + res * (cols[-1] + 1)]
                ys += [o.y + res * rows[0], o.y + res * (rows[-1] + 1)]
            elif topic == "/pose" and isinstance(rec, msg.PoseStamped):
                xs.append(rec.pose.position.x)
                ys.append(rec.pose.position.y)
    return min(xs), min(ys), max(xs), max(ys)


def _bounds(view: dict[str, Any]) -> tuple[list[float], list[float]]:
    rng = view["VisualBounds2D"]["VisualBounds2D:range"][0]
    return rng["x_range"], rng["y_range"]


def _series_styles(rrd: Path) -> dict[str, dict[str, Any]]:
    """Series entity (``metrics/...``) → the static components its recording gives it (the
    style its plot draws it in)."""
    out: dict[str, dict[str, Any]] = {}
    for entity, rows in rb.rrd_rows(rrd).items():
        if entity.startswith("metrics/"):
            for t, comps in rows:
                if t is None:
                    out.setdefault(entity, {}).update(comps)
    return out


def _packed(c: palette.Rgba) -> int:
    return (c[0] << 24) | (c[1] << 16) | (c[2] << 8) | c[3]


@pytest.mark.parametrize("which", ["replay", "view"])
def test_map_views_are_framed_to_the_explored_area(
    which: str, replay_rrd: Path, view_rrd: Path, house_log: Path
) -> None:
    _, views = _views(replay_rrd if which == "replay" else view_rrd)
    names = (
        ["Logged map", "Replayed map", "Diff logged → replayed"] if which == "replay" else ["Map"]
    )
    x0, y0, x1, y1 = _explored(house_log)
    margin = bp.MARGIN_M + bp.MARGIN_SHARE * max(x1 - x0, y1 - y0)
    bounds = [_bounds(views[n]) for n in names]
    assert all(b == bounds[0] for b in bounds)  # logged | replayed | diff line up
    (vx0, vx1), (vy0, vy1) = bounds[0]
    # World y is flipped in the views: world [y0, y1] is view [-y1, -y0].
    np.testing.assert_allclose(
        [vx0, vx1, vy0, vy1], [x0 - margin, x1 + margin, -y1 - margin, -y0 + margin], atol=1e-3
    )
    assert vx1 - vx0 < 20.0 and vy1 - vy0 < 20.0  # the house, not the 50 m grid


@pytest.mark.parametrize("which", ["replay", "view"])
def test_time_cursor_at_the_end_and_whole_session_on_time_axes(
    which: str, replay_rrd: Path, view_rrd: Path
) -> None:
    store, views = _views(replay_rrd if which == "replay" else view_rrd)
    panel = store["time_panel"]
    assert panel["TimePanelBlueprint:timeline"] == [ro.TIMELINE]
    assert panel["TimePanelBlueprint:play_state"] == [rrb.components.PlayState.Following.value]
    plots = [
        v for v in views.values() if v["self"]["ViewBlueprint:class_identifier"] == ["TimeSeries"]
    ]
    assert len(plots) == (len(bp.REPLAY_PLOTS) if which == "replay" else len(bp.VIEW_PLOTS))
    for v in plots:
        assert v["TimeAxis"]["TimeAxis:view_range"] == [{"start": None, "end": None}]  # infinite
        ranges = v["VisibleTimeRanges"]["VisibleTimeRanges:ranges"]
        assert ranges == [{"timeline": ro.TIMELINE, "range": {"start": None, "end": None}}]


def test_series_colours_distinct_and_from_the_palette(replay_rrd: Path) -> None:
    _, views = _views(replay_rrd)
    recorded = set(rb.rrd_entity_counts(replay_rrd))
    styles = _series_styles(replay_rrd)
    seen: dict[str, int] = {}
    for plot in bp.REPLAY_PLOTS:
        view = views[plot.title]
        # the series draw in their recording's style: no override per series in the blueprint
        assert not [sub for sub in view if "overrides/" in f"{sub}/"], plot.title
        colours = {
            f"metrics/{s}": styles[f"metrics/{s}"]["SeriesLines:colors"][0] for s in plot.series
        }
        assert set(colours) <= recorded  # every plotted series is in the recording
        for s in plot.series:
            style = palette.series_style(s)
            got = styles[f"metrics/{s}"]
            assert got["SeriesLines:widths"] == [style.width]
            assert got["SeriesLines:names"] == [s]
            # a series with markers has both visualizers' components, in the same colour
            assert ("SeriesPoints:markers" in got) == (style.marker is not None), s
            if style.marker is not None:
                assert got["SeriesPoints:colors"] == got["SeriesLines:colors"]
                assert got["SeriesPoints:marker_sizes"] == [style.marker_size]
        assert len(set(colours.values())) == len(colours), plot.title  # distinct in one plot
        for entity, c in colours.items():
            assert c == _packed(palette.series_style(entity.split("/")[-1]).colour)
        seen.update(colours)
    # one colour per metric over the whole blueprint
    assert len(set(seen.values())) == len(seen)
    # the class counts take the diff classes' colours, as the key shows them
    for cid in metrics.DIFF_LABELS:
        if cid != metrics.DIFF_SAME:
            assert seen[f"metrics/{metrics.diff_column(cid)}"] == _packed(palette.DIFF[cid])
    # a series that can coincide with another has markers
    assert "SeriesPoints:markers" in styles["metrics/coverage_replayed"]


def test_legends_only_where_needed_and_with_room(replay_rrd: Path, house_log: Path) -> None:
    from youbot_logs.replay import replay_file

    maps = replay_file(house_log, ["mapping.p_free=0.4"]).maps
    _, views = _views(replay_rrd)
    for plot in bp.REPLAY_PLOTS:
        v = views[plot.title]
        legend = v["PlotLegend"]
        if len(plot.series) < 2 or plot.legend is None:
            assert legend["PlotLegend:visible"] == [False]
            continue
        assert legend["PlotLegend:visible"] == [True]
        lo, hi = v["ScalarAxis"]["ScalarAxis:range"][0]
        data = maps[list(plot.series)].to_numpy(dtype=float)
        dlo, dhi = np.nanmin(data), np.nanmax(data)
        span = max(dhi - dlo, plot.min_span)
        room = (dlo - lo) if "Bottom" in plot.legend else (hi - dhi)
        assert room >= 0.5 * span, plot.title  # the legend's corner is empty axis room
        assert lo <= dlo and hi >= dhi


def test_diff_key_and_overlay_colours(replay_rrd: Path) -> None:
    _, views = _views(replay_rrd)
    assert "Diff key (logged → replayed)" in views
    chunks = {c.entity_path: c.to_record_batch() for c in rr.chunk.RrdReader(replay_rrd).stream()}
    discs, names = chunks[f"/{ro.DIFF_KEY}"], chunks[f"/{ro.DIFF_KEY}/names"]
    labels = names.column("Points2D:labels").to_pylist()[0]
    colours = discs.column("Points2D:colors").to_pylist()[0]
    assert names.column("Points2D:colors").to_pylist()[0] == colours  # names in class colours
    shown = [k for k in metrics.DIFF_LABELS if k != metrics.DIFF_SAME]
    assert labels == [metrics.DIFF_LABELS[k] for k in shown]
    assert colours == [_packed(palette.DIFF[k]) for k in shown]
    assert palette.overlays_avoid_diff_classes()


def test_events_are_readable_text_with_json_kept(replay_rrd: Path, house_log: Path) -> None:
    texts: list[str] = []
    details: list[str] = []
    for chunk in rr.chunk.RrdReader(replay_rrd).stream():
        if chunk.entity_path != f"/{ro.EVENTS}" or chunk.is_static:
            continue
        b = chunk.to_record_batch()
        texts += [v[0] for v in b.column("TextLog:text").to_pylist()]
        names = [n for n in b.schema.names if n.endswith("details")]
        assert names, b.schema.names
        details += [v[0] for v in b.column(names[0]).to_pylist()]
    with LogReader(house_log) as r:
        logged = [
            (rec.name, rec.msg)
            for _, _, rec in r.iter_messages(("/events",))
            if rec.name != "waypoint_reached"
        ]
    assert len(texts) == len(logged) == len(details)
    for text, detail, (kind, raw) in zip(texts, details, logged, strict=True):
        assert text.startswith(f"{kind}: ") and "{" not in text
        assert json.loads(detail) == json.loads(raw)
    plan = next(t for t, (k, _) in zip(texts, logged, strict=True) if k == "plan_ok")
    assert " m, " in plan and "goal (" in plan


def test_event_lines() -> None:
    from youbot_logs.replay.display.events import event_line

    failed = '{"counter":3,"attempts":11,"goal":[-2.43,1.31],"reason":"no path","nodes":110}'
    assert (
        event_line("plan_failed", failed)
        == "plan_failed: plan 3, 11 attempts, goal (-2.4, 1.3); no path"
    )
    assert event_line("replan", '{"why":"blocked"}') == "replan: blocked"
    assert event_line("custom", '{"a":1.23456,"b":[1,2,3,4]}') == "custom: a=1.23, b=…"
    assert event_line("note", "not json") == "note: not json"
    assert event_line("plan_ok", '{"goal":"odd"}').startswith("plan_ok: ")  # odd details: no error


def test_palette_families_are_distinct() -> None:
    assert len(set(palette.LOG_COLOURS)) == len(palette.LOG_COLOURS)
    styles = {
        n: s.colour
        for n, s in palette.SERIES.items()
        if not n.startswith(("cmd_", "coverage")) and not n.endswith(("_a", "_b"))
    }
    assert len(set(styles.values())) == len(styles)
    for m in ("coverage", "false_free", "accuracy"):  # a foreign replay's A and B: the same hues
        assert palette.SERIES[f"{m}_a"] == palette.SERIES[f"{m}_logged"]
        assert palette.SERIES[f"{m}_b"] == palette.SERIES[f"{m}_replayed"]
    for m in ("map_agreement", "map_iou"):
        a, b = palette.SERIES[f"{m}_a"], palette.SERIES[f"{m}_b"]
        assert sum(a.colour[:3]) < sum(b.colour[:3]) and a.width > b.width
        assert a.colour not in styles.values() and b.colour not in styles.values()
    for m in ("coverage", "false_free", "accuracy"):  # one hue pair: dark logged, light replayed
        dark, light = palette.SERIES[f"{m}_logged"].colour, palette.SERIES[f"{m}_replayed"].colour
        assert sum(dark[:3]) < sum(light[:3])
        assert palette.SERIES[f"{m}_logged"].width > palette.SERIES[f"{m}_replayed"].width
