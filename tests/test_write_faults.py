"""Faults of the machine around the tool (issue 32): a full disk, a quota, an I/O error or a
read-only file system on every output, and SIGTERM / SIGHUP.

Every output command on a disk that fills up: one line naming the file the user asked for and
the cause, exit 1, no traceback, none of Rerun's own log lines (``--debug`` shows them), nothing
partial left behind; ``record`` leaves what it wrote for ``recover``. The disk is a real small
tmpfs (mounted here when the tests run as root where mounting is allowed, else those tests skip);
the faults no tmpfs gives (EDQUOT, EIO, EROFS in the middle of a write) are raised at the write
call itself.

The commands run as processes (``python -m youbot_logs.cli``), as a user runs them: the exit
status, stderr and what is left on the disk are what is checked.
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from conftest import REFERENCE_LOG

from youbot_logs.cli import main
from youbot_logs.log.reader import LogReader
from youbot_logs.log.tables import TABLES

ROOT = Path(__file__).resolve().parents[1]
ENOSPC = os.strerror(errno.ENOSPC)
RERUN_LINES = ("re_log_encoding", "re_sdk", " ERROR ", " WARN ")


class Disk:
    """A mounted tmpfs of a few hundred KiB: :meth:`fill` leaves it (nearly) no room."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fill(self, leave: int = 0) -> None:
        """Take all the room but ``leave`` bytes (rounded to pages by tmpfs)."""
        st = os.statvfs(self.path)
        room = st.f_bavail * st.f_frsize - leave
        with open(self.path / "filler", "wb") as f:
            try:
                f.write(bytes(max(room, 0)))
                if leave == 0:
                    f.write(bytes(1 << 20))  # whatever rounding left
            except OSError as exc:
                assert exc.errno == errno.ENOSPC

    def left(self) -> list[str]:
        """What the command left on the disk (the filler aside), recursively."""
        return sorted(
            str(p.relative_to(self.path)) for p in self.path.rglob("*") if p.name != "filler"
        )


@pytest.fixture
def tmpfs(tmp_path: Path) -> Iterator[Callable[[str], Disk]]:
    """Mount a real tmpfs of a given size (``"256k"``), unmounted after the test; the test
    skips where none can be mounted (not root, no CAP_SYS_ADMIN, no mount command)."""
    mounted: list[Path] = []

    def mount(size: str) -> Disk:
        where = tmp_path / f"disk{len(mounted)}"
        where.mkdir()
        if shutil.which("mount") is None:
            pytest.skip("no mount command")
        got = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
            capture_output=True,
            text=True,
            check=False,
        )
        if got.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {got.stderr.strip() or got.returncode}")
        mounted.append(where)
        return Disk(where)

    try:
        yield mount
    finally:
        for where in mounted:
            subprocess.run(["umount", "-l", str(where)], check=False)


def _cli(*argv: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
    return subprocess.run(
        [sys.executable, "-m", "youbot_logs.cli", *argv],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        check=False,
    )


def _error_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("youbot-logs: ")]


def assert_one_line(run: subprocess.CompletedProcess[str], path: Path, cause: str = ENOSPC) -> None:
    """Exit 1, and on stderr one error line naming ``path`` and ``cause``; no traceback, no
    partial name, none of Rerun's own lines."""
    err = run.stderr
    assert run.returncode == 1, err
    assert "Traceback" not in err, err
    lines = _error_lines(err)
    assert len(lines) == 1, err
    assert lines[0].startswith(f"youbot-logs: {path}: cannot write ({cause})"), err
    assert ".partial" not in err, err
    assert not any(word in err for word in RERUN_LINES), err


# -- a full disk, command by command -----------------------------------------------------------


def test_record_on_a_full_disk_keeps_what_it_wrote_for_recover(
    tmpfs: Callable[[str], Disk], tmp_path: Path
) -> None:
    disk = tmpfs("300k")
    out = disk.path / "rec.mcap"
    run = _cli("record", "-o", str(out), "--duration", "60", "--quiet")
    assert_one_line(run, out)
    assert "youbot-logs recover" in run.stderr  # the line says how to salvage it
    kept = tmp_path / "rec.mcap"
    shutil.copy(out, kept)
    assert disk.left() == ["rec.mcap"]  # written in place, nothing else beside it
    salvaged = tmp_path / "salvaged.mcap"
    rec = _cli("recover", str(kept), "-o", str(salvaged))
    assert rec.returncode == 3, rec.stderr  # salvaged, with the open chunk lost
    with LogReader(salvaged) as r:
        assert r.indexed and not r.damaged
        assert r.summary.topics["/scan"].count > 10


def test_record_on_a_disk_with_no_room_for_the_header_leaves_nothing(
    tmpfs: Callable[[str], Disk],
) -> None:
    disk = tmpfs("256k")
    disk.fill()
    out = disk.path / "rec.mcap"
    run = _cli("record", "-o", str(out), "--duration", "5", "--quiet")
    assert_one_line(run, out)
    assert disk.left() == []


@pytest.mark.parametrize("command", ["replay", "view"])
def test_rrd_on_a_full_disk(tmpfs: Callable[[str], Disk], command: str) -> None:
    disk = tmpfs("128k")
    out = disk.path / "out.rrd"
    run = _cli(command, str(REFERENCE_LOG), "--rrd", str(out), timeout=120)
    assert_one_line(run, out)
    assert disk.left() == []


def test_rerun_lines_show_with_debug(tmpfs: Callable[[str], Disk]) -> None:
    """Rerun's own account of the fault is there, for --debug only."""
    disk = tmpfs("128k")
    out = disk.path / "out.rrd"
    run = _cli("--debug", "replay", str(REFERENCE_LOG), "--rrd", str(out), timeout=120)
    assert run.returncode == 1
    assert "re_log_encoding" in run.stderr and "No space left on device" in run.stderr
    assert disk.left() == []


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_replay_metrics_on_a_full_disk(tmpfs: Callable[[str], Disk], suffix: str) -> None:
    disk = tmpfs("256k")
    disk.fill()
    out = disk.path / f"m{suffix}"
    run = _cli("replay", str(REFERENCE_LOG), "--metrics", str(out), "--json")
    assert_one_line(run, out)
    assert disk.left() == []


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_export_on_a_full_disk(tmpfs: Callable[[str], Disk], fmt: str) -> None:
    disk = tmpfs("256k")
    disk.fill()
    out = disk.path / "tables"
    run = _cli("export", str(REFERENCE_LOG), "-o", str(out), "--format", fmt)
    assert_one_line(run, out / f"{next(iter(TABLES))}.{fmt}")  # the first table
    assert disk.left() == []  # the folder it created went too


def test_recover_on_a_full_disk(tmpfs: Callable[[str], Disk]) -> None:
    disk = tmpfs("256k")
    disk.fill(leave=40 << 10)  # the header fits, the chunks do not
    out = disk.path / "r.mcap"
    run = _cli("recover", str(REFERENCE_LOG), "-o", str(out))
    assert_one_line(run, out)
    assert disk.left() == []


@pytest.mark.parametrize("option,name", [
    ("--csv", "c.csv"),
    ("--parquet", "c.parquet"),
    ("--plot", "c.png"),
    ("--plot", "c.svg"),
    ("--rrd", "c.rrd"),
])  # fmt: skip
def test_compare_on_a_full_disk(
    tmpfs: Callable[[str], Disk], tmp_path: Path, option: str, name: str
) -> None:
    disk = tmpfs("64k")
    disk.fill()
    other = tmp_path / "other.mcap"
    shutil.copy(REFERENCE_LOG, other)
    out = disk.path / name
    run = _cli("compare", str(REFERENCE_LOG), str(other), option, str(out))
    assert_one_line(run, out)
    assert disk.left() == []


def test_compare_names_the_output_that_did_not_fit(
    tmpfs: Callable[[str], Disk], tmp_path: Path
) -> None:
    """Several outputs: the line names the one whose write failed, and none is left."""
    disk = tmpfs("256k")
    disk.fill(leave=4 << 10)  # the CSV (under 1 KiB) fits, the figure does not
    other = tmp_path / "other.mcap"
    shutil.copy(REFERENCE_LOG, other)
    csv, png = disk.path / "c.csv", disk.path / "c.png"
    run = _cli("compare", str(REFERENCE_LOG), str(other), "--csv", str(csv), "--plot", str(png))
    assert_one_line(run, png)
    assert disk.left() == []


def test_campaign_record_on_a_full_disk(tmpfs: Callable[[str], Disk]) -> None:
    disk = tmpfs("200k")
    out = disk.path / "camp"
    run = _cli(
        "campaign", "record", "--seed", "0", "--duration", "8", "-o", str(out),
        "--backend", "local", "--jobs", "1",
    )  # fmt: skip
    assert run.returncode == 1, run.stderr
    assert "Traceback" not in run.stderr
    log = out / "house_seed_s0.mcap"
    assert f"house_seed_s0: {log}: cannot write ({ENOSPC})" in run.stderr, run.stderr
    assert ".partial" not in run.stderr
    assert [p for p in disk.left() if p != "camp"] == []  # no partial log a resume would take


def test_campaign_replay_on_a_full_disk(tmpfs: Callable[[str], Disk]) -> None:
    disk = tmpfs("256k")
    out = disk.path / "camp"
    out.mkdir()
    disk.fill()
    run = _cli(
        "campaign", "replay", str(REFERENCE_LOG), "--grid", "mapping.p_free=0.3", "-o", str(out),
        "--backend", "local", "--jobs", "1",
    )  # fmt: skip
    assert run.returncode == 1, run.stderr
    assert "Traceback" not in run.stderr
    assert f"cannot write ({ENOSPC})" in run.stderr, run.stderr
    assert ".partial" not in run.stderr
    assert not [p for p in disk.left() if p.endswith((".partial", ".parquet", ".json"))]


def test_a_read_only_folder_is_refused_before_any_work(tmpfs: Callable[[str], Disk]) -> None:
    disk = tmpfs("64k")
    subprocess.run(["mount", "-o", "remount,ro", str(disk.path)], check=True)
    out = disk.path / "out.rrd"
    run = _cli("replay", str(REFERENCE_LOG), "--rrd", str(out))
    assert run.returncode == 1
    assert _error_lines(run.stderr) == [
        f"youbot-logs: {out}: cannot write in folder {disk.path} (read-only file system)"
    ]


_STUCK_SCRIPT = """
import os, sys, time
os.environ["RUST_LOG"] = "off"
import numpy as np
import rerun as rr
from youbot_logs.errors import RerunOutputError
from youbot_logs.replay.display import rerun_out as ro

disk = sys.argv[1]
for attempt in range(3):
    path = os.path.join(disk, f"x{attempt}.rrd")
    sink = ro.RerunSink.to_file(path, ro.view_blueprint())
    rng = np.random.default_rng(attempt)
    for i in range(40):  # 1.6 MB of incompressible pixels: far more than the disk holds
        sink.stream.log("img", rr.Image(rng.integers(0, 255, (200, 200), dtype=np.uint8)))
    t = time.monotonic()
    try:
        sink.close()
        print("closed", flush=True)
    except RerunOutputError as exc:
        print(f"{exc} after {time.monotonic() - t:.1f} s", flush=True)
    os.unlink(path)
print("stuck", ro.stuck_recordings(), flush=True)
os._exit(0)  # as the CLI ends when a stream is stuck (youbot_logs.cli.main.run)
"""


def test_a_dead_rerun_file_writer_is_one_error_never_a_hang(
    tmpfs: Callable[[str], Disk],
) -> None:
    """rerun-sdk 0.41: a flush queued before its file writer died on a full disk waits
    forever. RerunSink.close tells a dead writer from a slow one and raises the write fault,
    every time, within seconds."""
    disk = tmpfs("100k")
    run = subprocess.run(
        [sys.executable, "-c", _STUCK_SCRIPT, str(disk.path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert len(lines) == 4, run.stdout + run.stderr
    for k, line in enumerate(lines[:3]):
        assert line.startswith(f"{disk.path / f'x{k}.rrd'}: cannot write ({ENOSPC}) after "), line
        assert float(line.split(" after ")[1].split()[0]) < 30
    assert lines[3].startswith("stuck ")
    assert disk.left() == []


# -- faults a tmpfs does not give: raised at the write call ------------------------------------


@pytest.fixture
def failing_writes(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[int]]:
    """Make the writes of the output files fail with the errno put in the yielded list:
    pandas' and pyarrow's table writers and matplotlib's savefig (the calls the commands make),
    and the log writer's file writes."""
    import matplotlib.figure
    import pandas as pd

    from youbot_logs.log import writer as log_writer

    code: list[int] = []

    def fail(*args: object, **kwargs: object) -> None:
        raise OSError(code[0], os.strerror(code[0]))

    monkeypatch.setattr(pd.DataFrame, "to_parquet", fail)
    monkeypatch.setattr(pd.DataFrame, "to_csv", fail)
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", fail)
    real_open = open

    class FailingFile:
        def __init__(self, f: object) -> None:
            self._f = f

        def write(self, data: bytes) -> int:
            raise OSError(code[0], os.strerror(code[0]))

        def __getattr__(self, name: str) -> object:
            return getattr(self._f, name)

    def failing_open(path: object, mode: str = "r", *a: object, **k: object) -> object:
        f = real_open(path, mode, *a, **k)  # type: ignore[call-overload]
        return FailingFile(f) if "w" in mode else f

    monkeypatch.setattr(log_writer, "open", failing_open, raising=False)
    yield code


@pytest.mark.parametrize("code", [errno.EDQUOT, errno.EIO, errno.EROFS])
def test_injected_faults_name_the_output_and_leave_nothing(
    code: int,
    failing_writes: list[int],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    failing_writes.append(code)
    cause = os.strerror(code)
    other = tmp_path / "other.mcap"
    shutil.copy(REFERENCE_LOG, other)
    log = str(REFERENCE_LOG)
    first_table = f"{next(iter(TABLES))}.parquet"
    cases = {
        "export": (["export", log, "-o", str(tmp_path / "t")], tmp_path / "t" / first_table),
        "metrics": (["replay", log, "--metrics", str(tmp_path / "m.csv"), "--json"], None),
        "recover": (["recover", log, "-o", str(tmp_path / "r.mcap")], tmp_path / "r.mcap"),
        "csv": (["compare", log, str(other), "--csv", str(tmp_path / "c.csv")], None),
        "plot": (["compare", log, str(other), "--plot", str(tmp_path / "c.png")], None),
    }
    for name, (argv, named) in cases.items():
        before = sorted(tmp_path.iterdir())
        capsys.readouterr()
        assert main(argv) == 1, name
        err = capsys.readouterr().err
        target = named if named is not None else Path(argv[-1] if name != "metrics" else argv[3])
        assert err.splitlines() == [f"youbot-logs: {target}: cannot write ({cause})"], name
        assert sorted(tmp_path.iterdir()) == before, name  # nothing partial left behind


# -- signals ------------------------------------------------------------------------------------


def _cli_argv() -> list[str]:
    exe = Path(sys.executable).with_name("youbot-logs")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "youbot_logs.cli"]


def test_timeout_sigterm_leaves_a_finished_recording(tmp_path: Path) -> None:
    """``timeout -s TERM 3 youbot-logs record ...``: the file is finished (info calls it
    intact), one line says so, and the status is 143 (128 + SIGTERM)."""
    if shutil.which("timeout") is None:
        pytest.skip("no timeout command")
    out = tmp_path / "rec.mcap"
    argv = ["timeout", "--preserve-status", "-s", "TERM", "3", *_cli_argv()]
    run = subprocess.run(
        [*argv, "record", "-o", str(out), "--duration", "600", "--quiet", "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert run.returncode == 128 + signal.SIGTERM, run.stderr
    assert "Traceback" not in run.stderr
    assert f"stopped by SIGTERM: {out} is finished" in run.stderr
    info = _cli("info", str(out), "--json")
    assert info.returncode == 0, info.stderr
    assert '"damaged": false' in info.stdout and "DAMAGED" not in info.stderr
    with LogReader(out) as r:
        assert r.indexed and not r.damaged and r.summary.topics["/scan"].count > 0


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_finishes_the_rrd_like_ctrl_c(tmp_path: Path, sig: int) -> None:
    rrd = tmp_path / "out.rrd"
    proc = subprocess.Popen(
        [*_cli_argv(), "replay", str(REFERENCE_LOG), "--rrd", str(rrd)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    partial = tmp_path / "out.rrd.partial"
    deadline = time.monotonic() + 60
    while not partial.exists():
        assert proc.poll() is None, "finished before it could be stopped"
        assert time.monotonic() < deadline
        time.sleep(0.01)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == -sig, err  # the shell sees 128 + sig
    assert "Traceback" not in err
    assert f"youbot-logs: stopped by {signal.Signals(sig).name}" in err
    assert rrd.is_file() and not partial.exists()
