"""Issue 12, case by case ("What was seen"): damaged files and careless hands on real recordings.

Every case runs the real commands in-process on a short real recording (or a mutated copy of
it): no traceback, one line per error, a damage note on every damaged file, recover keeping
everything readable, the output-file rules, the exit codes, the help texts.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import rerun as rr
from conftest import record, run_json
from mcap.opcode import Opcode

from youbot_logs.cli import build_parser, main
from youbot_logs.errors import LogError
from youbot_logs.log import mutations as mu
from youbot_logs.log.reader import LogReader
from youbot_logs.log.recover import recover
from youbot_logs.log.writer import LogWriter

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _strict_rerun() -> None:
    rr.set_strict_mode(True)


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 6 s recording (7 chunks of at most 1 s) on the TRS house: shared, read-only."""
    return record(tmp_path_factory.mktemp("small") / "small.mcap", duration=6.0)


@pytest.fixture(scope="module")
def fmap(small: Path) -> mu.FileMap:
    return mu.file_map(small)


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    capsys.readouterr()
    rc = main(argv)
    got = capsys.readouterr()
    return rc, got.out, got.err


def _patched(src: Path, dst: Path, at: int, new: bytes) -> Path:
    data = bytearray(src.read_bytes())
    data[at : at + len(new)] = new
    dst.write_bytes(bytes(data))
    return dst


def _all_commands(path: Path, tmp: Path) -> dict[str, list[str]]:
    return {
        "info": ["info", str(path), "--json"],
        "replay": ["replay", str(path), "--json"],
        "export": ["export", str(path), "-o", str(tmp / "tables"), "--force"],
        "view": ["view", str(path), "--rrd", str(tmp / "v.rrd"), "--force"],
        "recover": ["recover", str(path), "-o", str(tmp / "rec.mcap"), "--force", "--json"],
    }


def _damage_noted(cmd: str, out: str, err: str) -> bool:
    if cmd in ("info", "replay", "recover"):
        return bool(json.loads(out)["damaged"])
    return "damaged (" in err


# -- tracebacks on a corrupt Header ----------------------------------------------------------------

HEADER_CASES = {
    "profile byte not UTF-8": (8 + 9 + 4, b"\xff"),
    "library byte not UTF-8": (8 + 9 + 4 + 4 + 4, b"\xff"),
    "library length too short": (8 + 9 + 4 + 4, (5).to_bytes(4, "little")),
    "huge profile length": (8 + 9, (0xFFFFFFFF).to_bytes(4, "little")),
    "huge record length": (9, (2**60).to_bytes(8, "little")),
}


@pytest.mark.parametrize("case", sorted(HEADER_CASES))
def test_corrupt_header_is_noted_by_every_command_never_a_traceback(
    case: str, small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    at, new = HEADER_CASES[case]
    bad = _patched(small, tmp_path / "header.mcap", at, new)
    for cmd, argv in _all_commands(bad, tmp_path).items():
        rc, out, err = _run(argv, capsys)
        assert rc == 0, (cmd, err)
        assert "Traceback" not in err
        assert _damage_noted(cmd, out, err), cmd
    _, info = run_json(["info", str(bad), "--json"], capsys)
    assert "Header" in info["damage"]
    assert info["message_count"] == LogReader(small).summary.message_count
    # recover rewrites it whole, with a fresh header
    rr_ = LogReader(tmp_path / "rec.mcap")
    assert rr_.indexed and not rr_.damaged and rr_.summary.profile == "ros2"


# -- silent damage ---------------------------------------------------------------------------------


def _chunk_with(fm: mu.FileMap, small: Path, topic: str) -> mu.Record:
    """The first chunk holding a message on ``topic`` (by its time)."""
    r = LogReader(small)
    t = next(t for tp, t, _ in r.iter_messages([topic]) if tp == topic and t > 0)
    with open(small, "rb") as f:
        data = f.read()
    for c in fm.chunks:
        start = int.from_bytes(data[c.offset + 9 : c.offset + 17], "little")
        end = int.from_bytes(data[c.offset + 17 : c.offset + 25], "little")
        if start <= t <= end:
            return c
    raise AssertionError(topic)


def _flip_in_data(src: Path, c: mu.Record, dst: Path) -> Path:
    data = bytearray(src.read_bytes())
    data[c.end - 100] ^= 0x10  # inside the compressed data
    dst.write_bytes(bytes(data))
    return dst


def test_a_chunk_failing_its_crc_is_reported_by_every_command(
    small: Path, fmap: mu.FileMap, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    c = _chunk_with(fmap, small, "/map/state")
    bad = _flip_in_data(small, c, tmp_path / "crc.mcap")
    assert LogReader(bad).indexed  # the summary is intact: only reading the chunk shows it
    for cmd, argv in _all_commands(bad, tmp_path).items():
        rc, out, err = _run(argv, capsys)
        assert rc == (3 if cmd == "recover" else 0), (cmd, err)
        assert _damage_noted(cmd, out, err), cmd
    rc, d = run_json(["info", str(bad), "--json"], capsys)
    assert d["damaged"] and d["verified"]
    assert "CRC mismatch" in d["damage"] or "zstd" in d["damage"]
    (loss,) = d["losses"]
    assert loss["offset"] == c.offset and loss["messages"] == c.messages
    assert {t["topic"] for t in loss["topics"]} >= {"/pose", "/scan", "/map/state"}
    assert d["message_count"] == fmap.messages - c.messages
    # --quick trusts the summary, which checks out: its counts are shown, and only the last
    # chunk holding /events (the session_end) is read
    rc, q = run_json(["info", str(bad), "--json", "--quick"], capsys)
    assert rc == 0 and not q["verified"] and q["message_count"] == fmap.messages
    assert not q["damaged"] and q["session"]["reason"] == "duration"


def _statistics(fm: mu.FileMap) -> mu.Record:
    return fm.of(int(Opcode.STATISTICS))[0]


def _no_summary_crc(path: Path) -> None:
    """Zero the footer's summary CRC (a writer that sets none): only consistency checks are left."""
    data = bytearray(path.read_bytes())
    crc_at = len(data) - 8 - 4
    data[crc_at : crc_at + 4] = bytes(4)
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("crc", [True, False])
def test_absurd_statistics_are_flagged_and_the_real_figures_shown(
    crc: bool, small: Path, fmap: mu.FileMap, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    st = _statistics(fmap)
    bad = tmp_path / "stats.mcap"
    # message_count 1.6e18, end time 1e10 s later
    bad = _patched(small, bad, st.offset + 9, (1_600_000_000_000_000_000).to_bytes(8, "little"))
    end_at = st.offset + 9 + 8 + 2 + 16 + 8
    _patched(bad, bad, end_at, (10**19).to_bytes(8, "little"))
    if not crc:
        _no_summary_crc(bad)
    rc, d = run_json(["info", str(bad), "--json", "--quick"], capsys)
    assert rc == 0 and d["damaged"]
    assert ("CRC" in d["damage"]) if crc else ("disagrees" in d["damage"])
    intact = LogReader(small).summary
    assert d["message_count"] == intact.message_count == fmap.messages
    assert d["duration_s"] == pytest.approx(intact.duration_s)
    rc, rep = run_json(["recover", str(bad), "-o", str(tmp_path / "r.mcap"), "--json"], capsys)
    assert rc == 0 and rep["messages_kept"] == fmap.messages and not rep["lost"]


@pytest.mark.parametrize("crc", [True, False])
def test_zeroed_chunk_index_bytes_lose_no_table_row(
    crc: bool, small: Path, fmap: mu.FileMap, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """12 bytes zeroed in the chunk index of a chunk holding a /map/state, over its message
    index offsets: the reader must not skip that chunk for /map/state."""
    c = _chunk_with(fmap, small, "/map/state")
    data = small.read_bytes()
    ci = next(
        r
        for r in fmap.of(int(Opcode.CHUNK_INDEX))
        if int.from_bytes(data[r.offset + 9 + 16 : r.offset + 9 + 24], "little") == c.offset
    )
    bad = _patched(small, tmp_path / "ci.mcap", ci.offset + 9 + 36, bytes(12))
    if not crc:
        _no_summary_crc(bad)
    rc, _, err = _run(["export", str(bad), "-o", str(tmp_path / "bad")], capsys)
    assert rc == 0 and "damaged (" in err
    assert main(["export", str(small), "-o", str(tmp_path / "good")]) == 0
    got = pd.read_parquet(tmp_path / "bad" / "maps.parquet")
    want = pd.read_parquet(tmp_path / "good" / "maps.parquet")
    pd.testing.assert_frame_equal(got, want)


# -- recover gives up too early --------------------------------------------------------------------


def test_recover_keeps_every_chunk_but_the_flipped_one_and_names_the_loss(
    small: Path, fmap: mu.FileMap, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for k in (0, 3, len(fmap.chunks) - 1):  # the first chunk defines the channels
        c = fmap.chunks[k]
        data = bytearray(small.read_bytes())
        # a whole byte of the compressed data: a single bit can be one zstd never reads (the
        # chunk then decompresses to the same records and nothing is lost)
        data[c.end - 100] ^= 0xFF
        cut = data[: fmap.summary_start - 13]  # and no DataEnd, no summary: the survey alone
        bad = tmp_path / f"flip{k}.mcap"
        bad.write_bytes(bytes(cut))
        out = tmp_path / f"rec{k}.mcap"
        rc, rep = run_json(["recover", str(bad), "-o", str(out), "--json"], capsys)
        assert rc == 3 and rep["lost"]
        assert rep["messages_kept"] == fmap.messages - c.messages
        lost = dict(rep["lost_by_topic"])
        # a cut file may have lost whatever followed its last record: "?" from there on
        assert lost.pop("?") == {"messages": None, "spans_ns": [[rep["last_log_time_ns"], None]]}
        assert sum(v["messages"] for v in lost.values()) == c.messages
        assert "/scan" in lost and all(len(v["spans_ns"]) == 1 for v in lost.values())
        with LogReader(out) as r:
            assert r.indexed and not r.damaged
            assert r.summary.message_count == rep["messages_kept"]
    rc, text, _ = _run(["recover", str(bad), "-o", str(tmp_path / "x.mcap")], capsys)
    assert rc == 3 and "lost at" in text and "something was lost: exit code 3" in text


@pytest.mark.parametrize("kind", ["METADATA", "ATTACHMENT"])
@pytest.mark.parametrize("length", [2**62, 5, "flip"])
def test_a_bad_metadata_or_attachment_length_before_the_chunks_costs_nothing(
    kind: str,
    length: int | str,
    small: Path,
    fmap: mu.FileMap,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    rec = fmap.of(int(getattr(Opcode, kind)))[0]
    value = (rec.length - 9) ^ (1 << 20) if length == "flip" else int(length)
    bad = _patched(small, tmp_path / "md.mcap", rec.offset + 1, value.to_bytes(8, "little"))
    rc, rep = run_json(["recover", str(bad), "-o", str(tmp_path / "r.mcap"), "--json"], capsys)
    assert rc == 0 and rep["damaged"] and not rep["lost"]
    assert rep["messages_kept"] == fmap.messages
    assert sorted(rep["metadata_kept"]) == ["config", "youbot_logs"]
    assert sorted(rep["attachments_kept"]) == ["config.toml", "scene.json"]
    assert "repaired" in rep["damage"]
    # and the recovered log replays exactly
    rc, s = run_json(["replay", str(tmp_path / "r.mcap"), "--json", "--fail-on-diff"], capsys)
    assert rc == 0 and s["maps_compared"] > 0


def test_a_duplicated_range_gives_no_duplicate_messages(
    small: Path, fmap: mu.FileMap, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = small.read_bytes()
    a, b = fmap.chunks[1].offset - 50, fmap.chunks[3].offset + 70  # two whole chunks and bits
    bad = tmp_path / "dup.mcap"
    bad.write_bytes(data[:b] + data[a:b] + data[b:])
    rc, rep = run_json(["recover", str(bad), "-o", str(tmp_path / "r.mcap"), "--json"], capsys)
    assert rep["messages_kept"] == fmap.messages
    assert rc == 0 and not rep["lost"] and "repeats an earlier one" in rep["damage"]
    assert [m.topic for m in LogReader(tmp_path / "r.mcap").iter_raw()] == [
        m.topic for m in LogReader(small).iter_raw()
    ]


# -- bad scans accepted ----------------------------------------------------------------------------


@pytest.mark.parametrize("how", ["short_ranges", "long_ranges", "zero_increment", "inf_range_max"])
def test_an_inconsistent_laserscan_is_one_line_naming_file_topic_and_time(
    how: str, small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "scan.mcap"
    mu.bad_scan(small, bad, how, 20)
    t = [t for _, t, _ in LogReader(small).iter_messages(["/scan"])][20]
    for argv in (
        ["replay", str(bad), "--json"],
        ["export", str(bad), "-o", str(tmp_path / "t")],
        ["view", str(bad), "--rrd", str(tmp_path / "v.rrd")],
    ):
        rc, out, err = _run(argv, capsys)
        assert rc == 1 and out == ""
        (line,) = err.splitlines()
        assert line.startswith(f"youbot-logs: {bad}: /scan message at {t / 1e9:.3f} s: LaserScan")
    # nothing partial left behind by the failed commands
    assert not (tmp_path / "t").exists() and not (tmp_path / "v.rrd").exists()
    assert not list(tmp_path.glob("*.partial"))


# -- messages that break the one-line rule ---------------------------------------------------------


def test_warnings_and_reports_stay_one_line_each_at_80_columns(
    small: Path,
    fmap: mu.FileMap,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("COLUMNS", "80")
    deep = tmp_path / ("a-rather-long-folder-name-" * 3)
    deep.mkdir()
    bad = _flip_in_data(small, fmap.chunks[2], deep / "damaged-session-recording.mcap")
    bad.write_bytes(bad.read_bytes()[: fmap.summary_start - 5])  # cut the summary too
    for argv, doing in (
        (["view", str(bad), "--rrd", str(tmp_path / "v.rrd")], "showing what can be read"),
        (["replay", str(bad), "--quiet"], "replaying up to the damage"),
        (["export", str(bad), "-o", str(tmp_path / "t")], "exporting what can be read"),
    ):
        rc, out, err = _run(argv, capsys)
        assert rc == 0, err
        (warning,) = [ln for ln in err.splitlines() if "damaged (" in ln]
        assert warning.startswith(f"{bad}: damaged (") and warning.endswith(doing)
        assert len(warning) > 80  # long, and still one line
    # replay's closing note, one line
    rc, out, err = _run(["replay", str(bad), "--quiet"], capsys)
    (note,) = [ln for ln in err.splitlines() if ln.startswith("replayed ")]
    assert "skipped" in note
    # the recover report: a table, then its notes as whole lines (no 37-column caption box)
    rc, out, err = _run(["recover", str(bad), "-o", str(tmp_path / "r.mcap")], capsys)
    assert rc == 3
    lines = out.splitlines()
    assert all(len(ln) <= 80 for ln in lines if "│" in ln or "─" in ln)
    assert any(ln.startswith("damage: ") and len(ln) > 80 for ln in lines)
    assert any(ln.startswith("kept ") and "bytes readable" in ln for ln in lines)
    # the many-logs footer: lines of their own that fit 80 columns
    rc, out, err = _run(["replay", str(small), str(bad), "--quiet"], capsys)
    assert rc == 0, err
    footer = out.splitlines()[-5:]
    assert footer[0].startswith("2 replayed, 0 differ from their log, 0 failed")
    assert footer[-1] == "*: damaged log, replayed up to its first damage"
    assert all(len(ln) <= 80 for ln in out.splitlines())


# -- Ctrl-C in record ------------------------------------------------------------------------------


def test_ctrl_c_in_record_stops_a_shell_loop_of_recordings(tmp_path: Path) -> None:
    """The README's many-sessions loop: Ctrl-C (SIGINT to the whole foreground group) must
    finish the file, end with status 130, and stop the loop (the process dies by SIGINT after
    cleaning up, so bash stops too)."""
    exe = Path(sys.executable).with_name("youbot-logs")
    cli = f"{exe}" if exe.exists() else f"{sys.executable} -m youbot_logs.cli"
    done = tmp_path / "done"
    script = (
        f"for i in 1 2 3; do {cli} record -o {tmp_path}/r$i.mcap --duration 600 --quiet; "
        f'echo "$i $?" >> {done}; done'
    )
    proc = subprocess.Popen(
        ["bash", "-c", script], start_new_session=True, cwd=ROOT, stderr=subprocess.PIPE
    )
    first = tmp_path / "r1.mcap"
    deadline = time.monotonic() + 60
    while not (first.exists() and first.stat().st_size > 200_000):
        assert time.monotonic() < deadline, "the recording did not start"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGINT, err
    assert not done.exists()  # the loop stopped: no second recording, no "echo"
    assert sorted(p.name for p in tmp_path.glob("r*.mcap")) == ["r1.mcap"]
    assert b"is finished and readable up to" in err
    with LogReader(first) as r:
        assert r.indexed and not r.damaged


@pytest.mark.parametrize("command", ["replay", "view"])
def test_an_interrupted_rrd_writer_exits_130_and_keeps_what_it_wrote(
    command: str, house_log: Path, tmp_path: Path
) -> None:
    rrd = tmp_path / "out.rrd"
    proc = subprocess.Popen(
        [sys.executable, "-m", "youbot_logs.cli", command, str(house_log), "--rrd", str(rrd)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    partial = tmp_path / "out.rrd.partial"
    deadline = time.monotonic() + 60
    while not partial.exists():
        assert proc.poll() is None, "finished before it could be interrupted"
        assert time.monotonic() < deadline
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGINT, err
    assert b"Traceback" not in err
    assert rrd.is_file() and not partial.exists()


# -- checked too late or not at all ----------------------------------------------------------------


def test_outputs_and_options_are_checked_before_any_work(
    small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # --metrics with a bad suffix fails before the log is even opened (here: it does not exist)
    rc, _, err = _run(["replay", str(tmp_path / "nope.mcap"), "--metrics", "x.txt"], capsys)
    assert rc == 1 and err.splitlines() == [
        "youbot-logs: --metrics x.txt: the file name must end in .parquet or .csv"
    ]
    for jobs in ("0", "-1", "two"):
        with pytest.raises(SystemExit) as exc:
            main(["replay", str(small), str(small), "--jobs", jobs])
        assert exc.value.code == 2
        assert "--jobs" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("override", "needle"),
    [
        ("mapping.p_free=0.6", "mapping.p_free = 0.6 must lie below 0.5"),
        ("mapping.p_occ=0.45", "mapping.p_occ = 0.45 must lie above 0.5"),
        ("mapping.p_min=0.35", "must lie above mapping.p_min = 0.35"),
        ("mapping.p_max=0.65", "must lie below mapping.p_max = 0.65"),
        ("mapping.p_end=0.9999", "mapping.p_end = 0.9999 must lie between"),
        ("mapping.p_free=0.49999", "rounds to 0 log-odds levels"),
        ("gps.noise_xy=-0.1", "gps.noise_xy = -0.1 must not be negative"),
        ("mapping.hit_offset_m=-0.05", "mapping.hit_offset_m = -0.05 must lie above -0.05"),
        ("sensor.rays=1", "sensor.rays = 1 must be at least 2"),
        ("explore.half_angle_deg=200", "explore.half_angle_deg = 200.0 must lie in (0, 180]"),
        ("mapping.size_m=50.1", "must be a whole number of cells"),
    ],
)
def test_semantic_config_checks_are_one_line_before_recording(
    override: str, needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "s.mcap"
    rc, _, err = _run(["record", "-o", str(out), "--quiet", "--set", override], capsys)
    assert rc == 1 and not out.exists()
    (line,) = err.splitlines()
    assert needle in line, line


def test_a_replay_rejects_a_meaningless_override_too(
    small: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, _, err = _run(["replay", str(small), "--json", "--set", "mapping.p_free=0.6"], capsys)
    assert rc == 1 and "must lie below 0.5" in err and len(err.splitlines()) == 1


# -- one rule set for output files -----------------------------------------------------------------


def _writers(small: Path, tmp: Path) -> dict[str, tuple[list[str], list[Path]]]:
    """Every command that writes files: its argv (without --force) and the files it writes."""
    t = tmp / "tables"
    return {
        "record": (
            ["record", "-o", str(tmp / "rec.mcap"), "--duration", "1", "--quiet"],
            [tmp / "rec.mcap"],
        ),
        "recover": (["recover", str(small), "-o", str(tmp / "fix.mcap")], [tmp / "fix.mcap"]),
        "replay --rrd": (
            ["replay", str(small), "--rrd", str(tmp / "r.rrd"), "--quiet"],
            [tmp / "r.rrd"],
        ),
        "replay --metrics": (
            ["replay", str(small), "--json", "--metrics", str(tmp / "m.csv")],
            [tmp / "m.csv", tmp / "m_plans.csv"],
        ),
        "export": (["export", str(small), "-o", str(t), "--format", "csv"], [t / "poses.csv"]),
        "view --rrd": (["view", str(small), "--rrd", str(tmp / "v.rrd")], [tmp / "v.rrd"]),
    }


def _elsewhere(arg: str, tmp: Path, small: Path) -> str:
    """An output argument moved into a folder that does not exist."""
    if arg == str(small) or not arg.startswith(str(tmp)):
        return arg
    return arg.replace(str(tmp), str(tmp / "no" / "such"), 1)


def test_every_output_follows_one_rule_set(
    small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for name, (argv, files) in _writers(small, tmp_path).items():
        # an existing file is not replaced without --force
        files[0].parent.mkdir(exist_ok=True)
        files[0].write_bytes(b"keep me")
        rc, _, err = _run(argv, capsys)
        assert rc == 1, name
        assert err.splitlines() == [
            f"youbot-logs: {files[0]}: already exists (use --force to replace it)"
        ], name
        assert files[0].read_bytes() == b"keep me"
        # with --force it is
        rc, _, err = _run([*argv, "--force"], capsys)
        assert rc == 0, (name, err)
        assert all(f.stat().st_size > 100 for f in files), name
        # a folder that does not exist is never created
        missing = [_elsewhere(a, tmp_path, small) for a in argv]
        rc, _, err = _run([*missing, "--force"], capsys)
        assert rc == 1, name
        (line,) = err.splitlines()
        assert "does not exist (create it first)" in line, (name, line)
        assert not (tmp_path / "no").exists()
        # and an output is never one of the inputs
        if name != "record":
            onto = [str(small) if a in (str(files[0]), str(files[0].parent)) else a for a in argv]
            rc, _, err = _run([*onto, "--force"], capsys)
            assert rc == 1, name
        assert not list(tmp_path.rglob("*.partial")), name


def test_nothing_partial_is_left_behind_by_a_failing_replay(
    small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "scan.mcap"
    mu.bad_scan(small, bad, "zero_increment", 30)
    rrd, metrics = tmp_path / "r.rrd", tmp_path / "m.parquet"
    rc, _, err = _run(
        ["replay", str(bad), "--quiet", "--rrd", str(rrd), "--metrics", str(metrics)], capsys
    )
    assert rc == 1 and err.splitlines()[-1].startswith(f"youbot-logs: {bad}: /scan message")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scan.mcap"]


# -- smaller ---------------------------------------------------------------------------------------


def test_every_command_has_a_description_and_every_option_a_help_text() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    choices: dict[str, Any] = sub.choices  # type: ignore[assignment]
    for name, p in choices.items():
        assert p.description and len(p.description) > 60, name
        for action in p._actions:
            if action.dest != "help" and action.option_strings:
                assert action.help, f"{name} {action.option_strings}"
    text = choices["record"].format_help()
    assert "{seed,frontier}" in text
    assert "parquet" in choices["export"].format_help()


def test_record_and_info_both_speak_binary_units(
    small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, out, _ = _run(
        ["record", "-o", str(tmp_path / "s.mcap"), "--duration", "1", "--quiet"], capsys
    )
    assert rc == 0 and " KiB" in out and " MB" not in out
    rc, out, _ = _run(["info", str(small)], capsys)
    assert rc == 0 and " KiB" in out


def test_csv_times_are_the_decimal_log_times(
    small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["export", str(small), "-o", str(tmp_path / "t"), "--format", "csv"]) == 0
    text = (tmp_path / "t" / "poses.csv").read_text().splitlines()
    times = [ln.split(",")[0] for ln in text[1:]]
    assert times[:8] == ["0.0", "0.05", "0.1", "0.15", "0.2", "0.25", "0.3", "0.35"]
    assert all(len(t) <= 5 for t in times), [t for t in times if len(t) > 5][:3]
    rc, _ = run_json(["replay", str(small), "--json", "--metrics", str(tmp_path / "m.csv")], capsys)
    assert rc == 0
    mt = [ln.split(",")[0] for ln in (tmp_path / "m.csv").read_text().splitlines()[1:]]
    assert all(len(t) <= 5 for t in mt), mt


def test_view_says_which_topics_it_leaves_out(
    small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, out, _ = _run(["view", str(small), "--rrd", str(tmp_path / "v.rrd")], capsys)
    assert rc == 0
    (line,) = out.splitlines()
    assert "messages of /tf" not in line
    skipped = line.split("not shown: ")[1].split(")")[0].split(", ")
    assert set(skipped) == {
        "/tf",
        "/tf_static",
        "/map/state",
        "/map/inflated",
        "/ground_truth/map",
        "/ground_truth/pose",
        "/youbot_logs/config",
        "/youbot_logs/scene",
        "/youbot_logs/checkpoint",
    }


def test_recover_library_refuses_nothing_readable(tmp_path: Path) -> None:
    empty = tmp_path / "empty.mcap"
    with LogWriter(empty):
        pass
    cut = tmp_path / "cut.mcap"  # damaged, and nothing in it was readable
    cut.write_bytes(empty.read_bytes()[: empty.stat().st_size // 2])
    out = tmp_path / "out.mcap"
    out.write_bytes(b"keep me")
    with pytest.raises(LogError, match="nothing to salvage"):
        recover(cut, out, require_messages=True)
    assert out.read_bytes() == b"keep me"
    assert not list(tmp_path.glob("*.partial"))
    # an intact file with nothing in it is valid: recovered as an empty file, no damage
    report = recover(empty, out, require_messages=True)
    assert not report.damaged and not report.lost and report.messages_kept == 0
    assert LogReader(out).summary.message_count == 0


def test_info_names_what_the_damage_hid_in_words(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A cut file hides which topics followed its last record: ``info`` says so in words, not
    ``lost ?: ? messages``."""
    ref = Path(__file__).parent / "data" / "house_seed0_10s.mcap"
    cut = tmp_path / "cut.mcap"
    data = ref.read_bytes()
    cut.write_bytes(data[: len(data) * 3 // 5])
    capsys.readouterr()
    assert main(["info", str(cut)]) == 0
    out = capsys.readouterr().out
    lost = [ln for ln in out.splitlines() if ln.startswith("lost")]
    assert lost and any("messages of unknown topics" in ln for ln in lost), out
    assert not any("?" in ln for ln in lost), lost
