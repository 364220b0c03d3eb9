"""The command line: help, version, and one-line errors (exit 1, no traceback) on bad input."""

from __future__ import annotations

import json
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import cut_log, run_json

from youbot_logs import __version__
from youbot_logs.cli import main
from youbot_logs.log import messages as msg
from youbot_logs.log.reader import LogReader
from youbot_logs.log.writer import LogWriter

ROOT = Path(__file__).resolve().parents[1]


def test_help_and_version() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "youbot_logs.cli", "--help"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert out.returncode == 0
    for cmd in ("record", "replay", "view", "info", "export", "recover", "config"):
        assert cmd in out.stdout
    v = subprocess.run(
        [sys.executable, "-m", "youbot_logs.cli", "--version"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert v.stdout.strip() == f"youbot-logs {__version__}"


@pytest.fixture
def bad_files(tmp_path: Path) -> dict[str, Path]:
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_text("this is not an MCAP file\n")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    only_pose = tmp_path / "only_pose.mcap"
    with LogWriter(only_pose) as w:
        for k in range(5):
            w.write(
                "/pose",
                k * 50_000_000,
                msg.PoseStamped.planar(k * 50_000_000, "world", 0.0, 0.0, 0.0),
            )
    no_messages = tmp_path / "no_messages.mcap"
    with LogWriter(no_messages):
        pass
    return {
        "no_messages": no_messages,
        "missing": tmp_path / "nope.mcap",
        "not_mcap": not_mcap,
        "empty": empty,
        "no_topics": only_pose,
    }


COMMANDS = {
    "info": lambda p, d: ["info", str(p)],
    "export": lambda p, d: ["export", str(p), "-o", str(d / "out")],
    "recover": lambda p, d: ["recover", str(p), "-o", str(d / "rec.mcap")],
    "replay": lambda p, d: ["replay", str(p), "--json"],
    "view": lambda p, d: ["view", str(p), "--rrd", str(d / "v.rrd")],
}


BAD_KINDS = ["missing", "not_mcap", "empty", "no_topics", "no_messages"]
# A log with only /pose is not bad input for recover, which needs no particular topic: see
# test_recover_salvages_a_log_without_the_stack_topics.
# Nor for info, export and view, which read any MCAP (issue 10): a file with /pose alone is a
# bag this tool did not write; its topics are listed, exported, drawn (tests/test_bag_cli.py).
# A valid file with no messages is not bad input for info and recover either (issue 32): info
# lists what it holds, recover rewrites it (see test_info_and_recover_take_a_file_without_messages).
BAD_CASES = [
    (c, k)
    for c in sorted(COMMANDS)
    for k in BAD_KINDS
    if not (k == "no_topics" and c in ("recover", "info", "export", "view"))
    and not (k == "no_messages" and c in ("recover", "info"))
]


def test_info_and_recover_take_a_file_without_messages(
    bad_files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = bad_files["no_messages"]
    capsys.readouterr()
    assert main(["info", str(path), "--json"]) == 0
    got = capsys.readouterr()
    d = json.loads(got.out)
    assert (d["message_count"], d["damaged"], got.err) == (0, False, "")
    out = tmp_path / "rec.mcap"
    assert main(["recover", str(path), "-o", str(out), "--json"]) == 0
    got = capsys.readouterr()
    r = json.loads(got.out)
    assert (r["messages_kept"], r["damaged"], r["lost"], got.err) == (0, False, False, "")
    assert out.is_file()


@pytest.mark.parametrize(("command", "kind"), BAD_CASES)
def test_bad_input_is_one_line(
    command: str,
    kind: str,
    bad_files: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = bad_files[kind]
    capsys.readouterr()
    rc = main(COMMANDS[command](path, tmp_path))
    err = capsys.readouterr().err.strip()
    assert rc == 1, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("youbot-logs: ")
    assert path.name in lines[0]
    assert "Traceback" not in err


def test_recover_salvages_a_log_without_the_stack_topics(
    bad_files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rec.mcap"
    argv = ["recover", str(bad_files["no_topics"]), "-o", str(out), "--json"]
    rc, report = run_json(argv, capsys)
    assert rc == 0
    with LogReader(out) as r:
        assert r.summary.indexed and not r.summary.damaged
        assert set(r.summary.topics) == {"/pose"}
        assert r.summary.topics["/pose"].count == report["messages"]["/pose"] > 0


def test_debug_shows_traceback(bad_files: dict[str, Path]) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "youbot_logs.cli", "--debug", "info", str(bad_files["missing"])],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert out.returncode == 1
    assert "Traceback" in out.stderr


def test_unknown_config_key_in_replay(house_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    rc = main(["replay", str(house_log), "--set", "planner.node=80", "--json"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "did you mean planner.nodes?" in err


def test_info_json_and_table(house_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, d = run_json(["info", str(house_log), "--json"], capsys)
    assert rc == 0
    text = json.dumps(d)
    for topic in ("/scan", "/map/state", "/events"):
        assert topic in text
    capsys.readouterr()
    assert main(["info", str(house_log)]) == 0
    assert "/scan" in capsys.readouterr().out


def test_export_tables(house_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "tables"
    assert main(["export", str(house_log), "-o", str(out), "--format", "csv"]) == 0
    names = {p.stem for p in out.iterdir()}
    assert {"poses", "commands", "events", "plans", "scans", "maps"} <= names


def test_config_command(house_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    assert main(["config", str(house_log), "--set", "mapping.p_free=0.25"]) == 0
    out = capsys.readouterr().out
    assert "p_free = 0.25" in out and "[planner]" in out


def test_export_of_a_truncated_log_says_so_and_exports_what_it_can(
    house_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import pandas as pd

    cut = cut_log(house_log, tmp_path / "cut.mcap")
    capsys.readouterr()
    assert main(["export", str(cut), "-o", str(tmp_path / "cut")]) == 0
    assert main(["export", str(house_log), "-o", str(tmp_path / "full")]) == 0
    err = " ".join(capsys.readouterr().err.split())
    assert f"{cut}: damaged" in err and "exporting what can be read" in err
    assert f"{house_log}: damaged" not in err
    part = pd.read_parquet(tmp_path / "cut" / "poses.parquet")
    full = pd.read_parquet(tmp_path / "full" / "poses.parquet")
    assert 0 < len(part) < len(full)
    pd.testing.assert_frame_equal(part, full.iloc[: len(part)].reset_index(drop=True))


def _limit_file_size() -> None:
    """In the child: files may not grow past 200 kB, and writing past that is an error
    (EFBIG) rather than a SIGXFSZ that kills the process: a full disk, without one."""
    resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


def test_a_full_disk_is_one_line(tmp_path: Path) -> None:
    out = tmp_path / "full.mcap"
    run = subprocess.run(
        [sys.executable, "-m", "youbot_logs.cli", "record", "-o", str(out), "--quiet"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        preexec_fn=_limit_file_size,
        timeout=120,
    )
    assert run.returncode == 1, run.stderr
    (line,) = run.stderr.splitlines()
    assert line.startswith(f"youbot-logs: {out}: cannot write (File too large); "), line
    assert f"`youbot-logs recover {out} -o OUT.mcap`" in line  # what was recorded is salvageable


def test_recover_never_replaces_what_is_not_a_regular_file(
    house_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import os

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    folder = tmp_path / "folder"
    folder.mkdir()
    for target in (fifo, folder):
        rc = main(["recover", str(house_log), "-o", str(target), "--force"])
        err = capsys.readouterr().err.strip()
        assert rc == 1 and "is not a regular file" in err and len(err.splitlines()) == 1
    assert fifo.is_fifo() and folder.is_dir()
    assert not list(tmp_path.glob("*.partial"))
