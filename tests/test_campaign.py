"""Campaigns on a real local Ray runtime (and the local fallback): the same bytes and rows as
single runs, resumable after Ctrl-C, one broken log reported while the rest finish."""

from __future__ import annotations

import json
import os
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
from youbot_logs.replay import workers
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


def test_a_folder_of_another_campaign_is_refused(
    record_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Runs are named without their duration: resuming into the folder with another duration
    would mix two campaigns' sessions, so it is one line and nothing runs."""
    manifest = json.loads((record_dir / "campaign.json").read_text())
    assert manifest == {"campaign": "record", "duration_s": DURATION}
    before = sorted(p.name for p in record_dir.iterdir())
    capsys.readouterr()
    argv = ["campaign", "record", "--scene", "house", "--duration", str(DURATION + 1)]
    assert main([*argv, "-o", str(record_dir), "--backend", "local"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(record_dir) in err[0] and "another campaign" in err[0]
    assert f"duration_s {DURATION!r} there, {DURATION + 1!r} here" in err[0]
    assert sorted(p.name for p in record_dir.iterdir()) == before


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


def test_replay_campaign_plot_counts_whole_and_shares_in_percent() -> None:
    """The figure's axes: plan and cell counts on whole-number ticks (no "12.5 plans"), the
    false-free rate in % as `compare` prints it."""
    from youbot_logs.replay.display.campaign_plot import REPLAY_FIGURES, replay_campaign_figure

    rows = [
        {
            "log": log,
            "mapping.p_free": pf,
            "false_free_replayed": 0.166 - 0.03 * i + 0.05 * j,
            "cells_changed_max": 1000 * i + 7 * j,
            "plans_changed": (0, 12, 25)[i] + j,
        }
        for j, log in enumerate(("a", "b"))
        for i, pf in enumerate(("0.3", "0.35", "0.4"))
    ]
    fig = replay_campaign_figure(pd.DataFrame(rows), [("mapping.p_free", ["0.3", "0.35", "0.4"])])
    fig.canvas.draw()
    for (col, _title), ax in zip(REPLAY_FIGURES, fig.axes, strict=True):
        labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
        assert labels, col
        if col == "false_free_replayed":
            assert all(t.endswith(" %") for t in labels), labels
            lo, hi = ax.get_ylim()
            assert 5.0 < lo < hi < 25.0  # the values are drawn in %, not as fractions
        else:
            ticks = [v for v in ax.get_yticks() if ax.get_ylim()[0] <= v <= ax.get_ylim()[1]]
            assert all(float(v).is_integer() for v in ticks), (col, ticks)


# -- faults: a lost worker, a cluster that is not there, Ray's output ---------------------------


def _run_or_die(index: int, marker_dir: str, always: bool = False) -> cmp.TaskResult:
    """A run that kills its own worker process (SIGKILL) the first time (``always``: every
    time) it runs as index 1."""
    marker = Path(marker_dir) / f"started-{index}"
    if index == 1 and (always or not marker.exists()):
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return cmp.TaskResult(index, f"run{index}", {"run": index})


def test_a_killed_local_worker_process_is_started_again(tmp_path: Path) -> None:
    events: list[str] = []
    out = cmp.run_tasks(
        _run_or_die,
        [(k, str(tmp_path)) for k in range(5)],
        jobs=2,
        backend="local",
        on_event=events.append,
    )
    assert [r.row["run"] for r in out.finished if r.row] == [0, 1, 2, 3, 4]
    assert not out.errors and out.retried == ["run 1"]  # the name a task without one goes by
    assert len(events) == 1 and "worker process died" in events[0] and "run 1" in events[0]
    # A run that kills its worker every time: given up after the retries, the rest finish.
    events.clear()
    out = cmp.run_tasks(
        _run_or_die,
        [(k, str(tmp_path), True) for k in range(4)],
        jobs=2,
        backend="local",
        on_event=events.append,
        retries=1,
    )
    assert [r.row["run"] for r in out.finished if r.row] == [0, 2, 3]
    assert [r.name for r in out.errors] == ["run 1"]
    assert out.errors[0].error is not None and "lost 2 times" in out.errors[0].error
    assert len(events) == 2  # one line each time the pool lost a worker


def test_a_killed_ray_worker_is_started_again_and_ray_stays_off_the_terminal(
    record_dir: Path, tmp_path: Path
) -> None:
    from ray_cluster import ray_processes

    logs = [str(record_dir / "house_seed_s0.mcap"), str(record_dir / "random-1_seed_s0.mcap")]
    out = tmp_path / "faulted"
    argv = [
        sys.executable, "-m", "youbot_logs.cli", "campaign", "replay", *logs,
        "--grid", "mapping.p_free=0.4", "-o", str(out), "--jobs", "2", "--backend", "ray",
        "--json",
    ]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    killed: list[int] = []
    deadline = time.monotonic() + 120
    while not killed and proc.poll() is None and time.monotonic() < deadline:
        killed = ray_processes(proc.pid, "ray::replay_task")[:1]
        time.sleep(0.02)
    assert killed, "no Ray worker was seen running a run"
    os.kill(killed[0], signal.SIGKILL)  # a worker mid-run (Ray names it after its task)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr.decode()[-3000:]
    summary = json.loads(stdout.decode())  # stdout is the JSON alone: no Ray line in it
    assert summary["finished"] == 2 and not summary["failed"] and len(summary["retried"]) == 1
    err = stderr.decode().splitlines()
    assert len(err) == 1, err  # the terminal gets one line: the run started again
    assert summary["retried"][0] in err[0] and "worker process died" in err[0]
    assert "attempt 2 of 3" in err[0]
    # Every row as a single replay's (the same task, in this process), in campaign order.
    rows = pd.read_parquet(out / cmp.REPLAYS_TABLE)
    runs = cmp.ReplayCampaign(tuple(logs), cmp.parse_grid(["mapping.p_free=0.4"])).runs()
    single = [cmp.replay_task(k, r, str(tmp_path / "single")).row for k, r in enumerate(runs)]
    cmp.write_table(pd.DataFrame(single), tmp_path / "single.parquet")
    pd.testing.assert_frame_equal(rows, pd.read_parquet(tmp_path / "single.parquet"))
    assert not list(out.rglob(f"*.{cmp.PARTIAL}*"))  # what the killed run was writing is gone


def test_address_with_no_cluster_is_one_line_and_leaves_nothing(
    record_dir: Path, tmp_path: Path
) -> None:
    from ray_cluster import free_port

    out = tmp_path / "nowhere"
    argv = [
        sys.executable, "-m", "youbot_logs.cli", "campaign", "replay",
        str(record_dir / "house_seed_s0.mcap"), "-o", str(out),
        "--address", f"127.0.0.1:{free_port()}",
    ]  # fmt: skip
    t0 = time.monotonic()
    res = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert time.monotonic() - t0 < 30
    assert res.returncode == 1 and res.stdout == ""
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and "no Ray cluster at 127.0.0.1:" in lines[0], lines
    assert not out.exists()
    with pytest.raises(InputError, match="expected HOST:PORT"):
        cmp.probe_address("127.0.0.1")


def test_output_to_takes_both_descriptors_and_gives_them_back(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "ray.log"
    with workers.output_to(log):
        os.write(1, b"from C to stdout\n")
        os.write(2, b"from C to stderr\n")
        # Ray's threads print to sys.stdout, descriptor 1 in a command (here pytest's own
        # capture stands in sys.stdout: the interpreter's stream is the one on the descriptor).
        print("from Python", file=sys.__stdout__, flush=True)
    os.write(2, b"after\n")
    captured = capfd.readouterr()
    assert captured.out == "" and captured.err == "after\n"
    assert log.read_text().splitlines() == ["from C to stdout", "from C to stderr", "from Python"]


def test_a_resumed_campaign_writes_the_same_table(record_dir: Path, tmp_path: Path) -> None:
    logs = [str(record_dir / "house_seed_s1.mcap")]
    argv = ["campaign", "replay", *logs, "--grid", "mapping.p_free=0.3,0.4", "--json"]
    argv += ["--backend", "local", "--jobs", "1", "-o"]
    assert main([*argv, str(tmp_path / "a")]) == 0
    first = pd.read_parquet(tmp_path / "a" / cmp.REPLAYS_TABLE)
    assert main([*argv, str(tmp_path / "a")]) == 0  # every run read back from its row file
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "a" / cmp.REPLAYS_TABLE), first)
