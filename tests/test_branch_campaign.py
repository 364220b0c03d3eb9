"""``campaign branch``: every log at every matching instant over a grid, on a real local Ray
runtime (and local worker processes), resumable, each run the single ``branch`` run's bytes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest
from conftest import record

from youbot_logs.cli import main
from youbot_logs.compare import session_figures
from youbot_logs.recorder.branch import branch_points
from youbot_logs.replay import branch_campaign as bcmp
from youbot_logs.replay import campaign as cmp

pytest.importorskip("ray")

FAILING = ("--set", "planner.nodes=20", "--set", "planner.max_retries=0")
"""A PRM too small to find every path: the seed stack's plans fail twice in the first second."""
AFTER = ("coverage_gain_after", "distance_m_after", "plans_ok_after", "plans_failed_after")
AFTER += ("replans_after", "collisions_after", "coverage_at_branch")


@pytest.fixture(scope="module")
def failing_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """25 s of the TRS stack on the house, with plan failures."""
    return record(tmp_path_factory.mktemp("fail") / "fail.mcap", *FAILING, duration=25.0)


def _argv(log: Path, out: Path, backend: str) -> list[str]:
    return [
        "campaign", "branch", str(log), "--at", "event:plan_failed",
        "--grid", "planner.kind=prm,astar", "--duration", "4", "-o", str(out),
        "--backend", backend, "--jobs", "2" if backend == "ray" else "1", "--json",
    ]  # fmt: skip


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def test_rows_resume_and_a_no_change_row_is_the_single_branch(
    failing_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    points = branch_points(failing_log, "event:plan_failed")
    assert len(points) >= 2 and all(p.event.startswith("plan_failed:") for p in points)
    out = tmp_path / "camp"
    capsys.readouterr()
    assert main(_argv(failing_log, out, "ray")) == 0
    first = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    n = 2 * len(points)
    assert first["finished"] == n and first["skipped"] == 0 and first["backend"] == "ray"
    rows = pd.read_parquet(out / bcmp.BRANCHES_TABLE)
    assert list(rows.columns[:6]) == [*bcmp.ID_COLUMNS, "planner.kind"]
    # The campaign's order: the log, then T, then the grid point.
    assert list(rows["at_step"]) == [p.step for p in points for _ in range(2)]
    assert list(rows["event"]) == [p.event for p in points for _ in range(2)]
    assert list(rows["planner.kind"]) == ["prm", "astar"] * len(points)
    assert list(rows["changes"]) == ["", "planner.kind=astar"] * len(points)
    for row in rows.to_dict(orient="records"):
        after = session_figures(row["path"]).after(row["branch_at_s"])
        assert all(_same(row[k], after[k]) for k in AFTER), row["path"]
        assert row["duration_s"] == pytest.approx(row["branch_at_s"] + 4.0)

    # A no-change row is what one `branch` run gives: the same file and the same figures.
    bp = points[1]
    single = tmp_path / "single.mcap"
    argv = ["branch", str(failing_log), "--at", bp.spec, "--duration", "4", "-o", str(single)]
    assert main([*argv, "--json", "--set", "planner.kind=prm"]) == 0
    row = rows.iloc[2].to_dict()
    assert Path(row["path"]).read_bytes() == single.read_bytes()
    fig = session_figures(single)
    want = {**fig.row("fail", ""), **fig.after(bp.at)}
    assert all(_same(row[k], v) for k, v in want.items() if k not in ("log",)), row

    # Resumable: one run lost (its row and its log gone), the same command runs it alone.
    lost = Path(rows.iloc[1]["path"])
    lost.unlink()
    (out / cmp.RUNS_DIR / "fail" / f"{lost.stem}.json").unlink()
    capsys.readouterr()
    assert main(_argv(failing_log, out, "local")) == 0
    again = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert again["finished"] == n and again["skipped"] == n - 1 and lost.exists()
    pd.testing.assert_frame_equal(pd.read_parquet(out / bcmp.BRANCHES_TABLE), rows)


def test_bad_input_is_one_line_and_leaves_nothing(
    failing_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "o"
    base = ["campaign", "branch", str(failing_log), "-o", str(out), "--backend", "local"]
    capsys.readouterr()
    assert main([*base, "--at", "event:collision"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert "fail.mcap: no branch point for --at event:collision" in err[0]
    assert "names no instant in any of the 1 log(s)" in err[-1] and len(err) == 2
    assert main([*base, "--at", "3", "--grid", "mapping.p_free=0.3,0.4"]) == 1
    assert "mapping.p_free cannot change at a branch point" in capsys.readouterr().err
    assert main([*base, "--at", "soon"]) == 1
    assert "--at 'soon'" in capsys.readouterr().err
    assert main([*base, "--at", "3", "--duration", "-1"]) == 1
    assert "--duration -1" in capsys.readouterr().err
    foreign = tmp_path / "foreign.mcap"
    foreign.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 100)
    assert main(["campaign", "branch", str(foreign), *base[2:], "--at", "3"]) == 1
    assert "foreign.mcap" in capsys.readouterr().err
    afile = tmp_path / "a-file"
    afile.write_text("")
    assert main([*base[:3], "-o", str(afile), "--at", "3"]) == 1
    assert "exists and is not a folder" in capsys.readouterr().err
    assert not out.exists()
