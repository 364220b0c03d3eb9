"""The per-tile map comparison of a replay (youbot_logs.replay.tally) gives, at every instant,
exactly the whole-grid figures of youbot_logs.metrics (the false-free rate against the solid
truth too), and the sink the same diff."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import REFERENCE_LOG, record
from numpy.typing import NDArray

from youbot_logs import cells, metrics
from youbot_logs.frames import GridSpec
from youbot_logs.mapping import OccupancyGrid
from youbot_logs.replay.engine import resample_to
from youbot_logs.replay.run import replay_file
from youbot_logs.replay.tally import LOGGED_TRUTH_KEYS, changed_box
from youbot_logs.sim.groundtruth import ground_truth, reachable_free, solid_truth
from youbot_logs.sim.scenes import Scene


class _Capture:
    """A sink keeping copies of both maps and the diff at every instant."""

    def __init__(self) -> None:
        self.instants: list[tuple[OccupancyGrid, OccupancyGrid, NDArray[np.uint8]]] = []

    def maps(
        self, t: float, logged: OccupancyGrid, replayed: OccupancyGrid, diff: NDArray[np.uint8]
    ) -> None:
        self.instants.append((logged.copy(), replayed.copy(), diff.copy()))

    def scans(self, t: list[float], poses: list[Any], points: list[Any]) -> None: ...

    def plans(self, t: float, logged: Any, replayed: Any, goal: tuple[float, float]) -> None: ...

    def event(self, t: float, kind: str, text: str) -> None: ...

    def metrics(self, t: Any, columns: Any) -> None: ...


def _expected(
    logged: OccupancyGrid,
    rep: OccupancyGrid,
    truth: tuple[Any, Any, Any],
    logged_truth: tuple[Any, Any, Any],
) -> tuple[dict[str, Any], NDArray[np.uint8]]:
    """The instant's row from whole-grid metrics. The cells compare on the replayed grid (the
    logged map resampled to it); each map's truth figures are on its own grid."""
    spec = rep.spec
    rep_cls = rep.classes()
    logged_cls = resample_to(logged.classes(), logged.spec, spec, cells.UNKNOWN)
    logged_p = resample_to(logged.probabilities(), logged.spec, spec, 0.5)
    diff = metrics.diff_classes(logged_cls, rep_cls)
    row: dict[str, Any] = {
        "cells_changed": metrics.cells_changed(logged_cls, rep_cls),
        "occupied_iou": metrics.occupied_iou(logged_cls, rep_cls),
        "max_abs_dp": metrics.max_abs_dp(logged_p, rep.probabilities()),
    }
    counts = np.bincount(diff.ravel(), minlength=len(metrics.DIFF_LABELS))
    for cid in metrics.DIFF_LABELS:
        if cid != metrics.DIFF_SAME:
            row[metrics.diff_column(cid)] = int(counts[cid])
    for who, cls, (occ, reach, solid) in (
        ("logged", logged.classes(), logged_truth),
        ("replayed", rep_cls, truth),
    ):
        row[f"coverage_{who}"] = metrics.coverage(cls, reach)
        row[f"accuracy_{who}"] = metrics.accuracy(cls, occ)
        row[f"false_free_{who}"] = metrics.false_free_rate(cls, occ)
        row[f"false_free_solid_{who}"] = metrics.false_free_rate(cls, solid)
    return row, diff


def _check(log: Path, overrides: list[str]) -> int:
    sink = _Capture()
    result = replay_file(log, overrides, sink=sink)
    assert len(sink.instants) == len(result.map_rows) > 0
    # Without a sink (no diffs made), and in the caller's thread alone: the same table.
    assert replay_file(log, overrides).map_rows == result.map_rows
    assert replay_file(log, overrides, sink=_Capture(), background=False).map_rows == (
        result.map_rows
    )
    scene_json = None
    from youbot_logs.log.reader import LogReader

    with LogReader(log) as reader:
        scene_json = reader.attachments()["scene.json"]
    scene = Scene.from_json(scene_json, source="scene.json")
    truths: dict[GridSpec, tuple[Any, Any, Any]] = {}

    def truth_at(spec: GridSpec) -> tuple[Any, Any, Any]:
        if spec not in truths:
            occ = ground_truth(scene, spec)
            solid = solid_truth(scene, spec)
            assert 0 < solid.sum() < occ.sum() and not np.any(solid & ~occ)
            start = spec.gps_to_cell(np.array(scene.start[:2]))
            truths[spec] = (occ, reachable_free(occ, (int(start[0]), int(start[1]))), solid)
        return truths[spec]

    changed = 0
    for (logged, rep, diff), row in zip(sink.instants, result.map_rows, strict=True):
        want, want_diff = _expected(logged, rep, truth_at(rep.spec), truth_at(logged.spec))
        got = {k: row[k] for k in want}
        assert got == want, (row["t"], {k: (got[k], want[k]) for k in want if got[k] != want[k]})
        assert np.array_equal(diff, want_diff)
        changed += int(row["cells_changed"])
    return changed


@pytest.mark.parametrize(
    "overrides",
    [
        [],
        ["mapping.update=per_cell"],
        ["mapping.cells_per_m=10"],
        ["mapping.cells_per_m=3", "mapping.size_m=40"],
        ["mapping.p_occ=0.9", "mapping.scan_stride=3"],
    ],
)
def test_every_row_equals_the_whole_grid_figures(overrides: list[str]) -> None:
    changed = _check(REFERENCE_LOG, overrides)
    assert (changed == 0) == (overrides == [])


@pytest.mark.parametrize(
    "overrides", [["mapping.cells_per_m=10"], ["mapping.cells_per_m=3", "mapping.size_m=40"]]
)
def test_the_logged_figures_do_not_depend_on_the_replays_grid(overrides: list[str]) -> None:
    """A replay on another grid scores the logged map as the recording did (on its own grid):
    the same logged coverage, accuracy and false-free rates, at every instant and at the end,
    as a replay with the logged configuration."""
    own = replay_file(REFERENCE_LOG, [])
    other = replay_file(REFERENCE_LOG, overrides)
    assert other.map_rows[0]["cells_changed"] > 0  # another grid indeed
    for a, b in zip(own.map_rows, other.map_rows, strict=True):
        assert {k: a[k] for k in LOGGED_TRUTH_KEYS} == {k: b[k] for k in LOGGED_TRUTH_KEYS}
    for k in ("coverage_logged", "accuracy_logged", "false_free_logged"):
        assert getattr(other.summary, k) == getattr(own.summary, k)


def test_a_longer_log_with_an_override(tmp_path: Path) -> None:
    log = record(tmp_path / "r.mcap", duration=40.0)
    assert _check(log, ["mapping.update=per_cell"]) > 0


def test_changed_box() -> None:
    a = np.zeros((5, 7), dtype=np.int16)
    assert changed_box(a, a.copy()) is None
    b = a.copy()
    b[1, 2] = 3
    b[3, 5] = -1
    assert changed_box(a, b) == (1, 4, 2, 6)


def _box_by_numpy(a: np.ndarray, b: np.ndarray) -> tuple[int, int, int, int] | None:
    ne = a != b
    rows, cols = np.flatnonzero(ne.any(axis=1)), np.flatnonzero(ne.any(axis=0))
    if rows.size == 0:
        return None
    return (int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1)


def test_changed_box_is_the_bounding_box_of_the_differences() -> None:
    """The compiled box against numpy's on random grids: odd and even sizes, one row or
    column, a difference in a corner or an edge, one cell or many, none; read-only and
    strided views too."""
    rng = np.random.default_rng(3)
    for _ in range(300):
        h, w = (int(v) for v in rng.integers(1, 40, 2))
        a = rng.integers(-5, 5, (h, w)).astype(np.int16)
        b = a.copy()
        for _ in range(int(rng.integers(0, 4))):
            y, x = int(rng.integers(0, h)), int(rng.integers(0, w))
            b[y, x] += int(rng.choice([-1, 1]))
        assert changed_box(a, b) == _box_by_numpy(a, b)
        a.setflags(write=False)
        assert changed_box(a, b) == _box_by_numpy(a, b)
    big = rng.integers(-9, 9, (60, 80)).astype(np.int16)
    other = big.copy()
    other[59, 0] = 100
    assert changed_box(big[::2, ::3], other[::2, ::3]) == _box_by_numpy(
        big[::2, ::3], other[::2, ::3]
    )
    assert changed_box(big, other) == (59, 60, 0, 1)
    with pytest.raises(ValueError):
        changed_box(big, other[:, :79])
