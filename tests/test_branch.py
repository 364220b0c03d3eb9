"""``branch``: a closed-loop what-if resumed at a logged instant, exact.

Real recordings (pybullet DIRECT), real checkpoints, real MCAP files: with no change the branch
from T on is the parent from T on, message for message and byte for byte, whether it resumed from
a checkpoint, from an earlier one (the last one damaged) or from 0 (none), also in a process whose
libm runs without FMA.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import record

from youbot_logs.cli import main
from youbot_logs.errors import ConfigError, LogError
from youbot_logs.log import cdr
from youbot_logs.log import messages as msg
from youbot_logs.log.reader import LogReader
from youbot_logs.log.topics import CHECKPOINT_TOPIC, CONFIG_TOPIC, SCENE_TOPIC
from youbot_logs.log.writer import LogWriter
from youbot_logs.recorder import checkpoint
from youbot_logs.recorder.branch import branch_log

LATCHED = (CONFIG_TOPIC, SCENE_TOPIC)
DT_NS = 50_000_000


def streams(path: Path, t_ns: int, after: bool) -> dict[str, list[tuple[int, int, bytes]]]:
    """Per topic (but the configuration and scene): ``(log time, sequence, bytes)`` of the
    messages from ``t_ns`` on (``after``) or before it."""
    out: dict[str, list[tuple[int, int, bytes]]] = {}
    with LogReader(path) as r:
        for m in r.iter_raw():
            if m.topic in LATCHED or (m.log_time_ns >= t_ns) != after:
                continue
            out.setdefault(m.topic, []).append((m.log_time_ns, m.sequence, bytes(m.data)))
    return out


def assert_same_from(parent: Path, child: Path, t_ns: int) -> None:
    """Every message of ``child`` equals ``parent``'s, before and from ``t_ns``."""
    for after in (False, True):
        a, b = streams(parent, t_ns, after), streams(child, t_ns, after)
        assert sorted(a) == sorted(b)
        parted = [t for t in a if a[t] != b[t]]
        assert not parted, f"{'from' if after else 'before'} {t_ns / 1e9} s: {parted} differ"
    assert streams(parent, t_ns, True)["/pose"], "nothing after the branch point"


@pytest.fixture(scope="module")
def best_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """30 s of the best stack on the house."""
    out = tmp_path_factory.mktemp("best") / "best.mcap"
    return record(out, "--preset", "best", duration=30.0)


@pytest.fixture(scope="module")
def family_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """30 s of the best stack on a family scene (office:1), seed 3."""
    out = tmp_path_factory.mktemp("office") / "office.mcap"
    return record(out, "--scene", "office:1", "--preset", "best", duration=30.0, seed=3)


def _branch(log: Path, at: str, out: Path, **kw: object) -> int:
    res = branch_log(log, at, out, **kw)  # type: ignore[arg-type]
    assert out.exists() and not out.with_name(out.name + ".partial").exists()
    return res.at_step * DT_NS


@pytest.mark.parametrize("at", ["3.3", "12.45", "21", "event:plan_ok:4", "38.5"])
def test_no_change_is_the_parent_seed(house_log: Path, tmp_path: Path, at: str) -> None:
    out = tmp_path / "b.mcap"
    assert_same_from(house_log, out, _branch(house_log, at, out))


@pytest.mark.parametrize("at", ["5.05", "17.3", "26"])
def test_no_change_is_the_parent_best(best_log: Path, tmp_path: Path, at: str) -> None:
    out = tmp_path / "b.mcap"
    assert_same_from(best_log, out, _branch(best_log, at, out))


@pytest.mark.parametrize("at", ["2.5", "14.05", "event:target_chosen:3"])
def test_no_change_is_the_parent_family(family_log: Path, tmp_path: Path, at: str) -> None:
    out = tmp_path / "b.mcap"
    assert_same_from(family_log, out, _branch(family_log, at, out))


def test_checkpoints_are_on_the_log(house_log: Path) -> None:
    with LogReader(house_log) as r:
        cps = [(t, rec) for _tp, t, rec in r.iter_messages([CHECKPOINT_TOPIC])]
    assert len(cps) >= 5
    for t_ns, rec in cps:
        assert isinstance(rec, msg.SessionCheckpoint)
        tree = checkpoint.peek(rec)
        assert tree["step"] == rec.step == t_ns // DT_NS
        assert rec.version == checkpoint.VERSION


BRANCH_FMA = """
import sys
from youbot_logs.recorder.branch import branch_log
for i, at in enumerate(sys.argv[2:]):
    res = branch_log(sys.argv[1], at, f"{sys.argv[1]}.fma{i}.mcap")
    print(res.at_step)
"""


def test_branch_without_fma_is_the_parent(house_log: Path, best_log: Path) -> None:
    """Parents recorded here; branches made in a process whose libm has no FMA."""
    env = dict(os.environ, GLIBC_TUNABLES="glibc.cpu.hwcaps=-FMA")
    for log, ats in ((house_log, ["9.2", "27"]), (best_log, ["11"])):
        proc = subprocess.run(
            [sys.executable, "-c", BRANCH_FMA, str(log), *ats],
            env=env,
            capture_output=True,
            text=True,
            check=True,
            timeout=600,
        )
        steps = [int(s) for s in proc.stdout.split()]
        for i, k in enumerate(steps):
            child = Path(f"{log}.fma{i}.mcap")
            assert_same_from(log, child, k * DT_NS)
            child.unlink()


def test_no_checkpoints_resimulates_from_zero(tmp_path: Path) -> None:
    log = record(
        tmp_path / "old.mcap",
        "--set",
        "log.checkpoint_period_s=0",
        "--set",
        "log.checkpoint_plans=false",
        duration=15.0,
    )
    notes: list[str] = []
    out = tmp_path / "b.mcap"
    res = branch_log(log, "11", out, note=notes.append)
    assert res.resumed_from is None
    assert len(notes) == 1 and "re-simulating from 0" in notes[0]
    assert_same_from(log, out, res.at_step * DT_NS)


def _rewrite(src: Path, dst: Path, edit: object) -> None:
    """``src`` copied to ``dst`` message by message, each through ``edit(topic, t, data)``
    (returns the bytes to write); metadata and attachments as they are (``edit`` may change
    metadata: called with topic None and the records)."""
    with LogReader(src) as r:
        meta, atts = r.records()
        defs = r.channel_definitions()
        with LogWriter(dst) as w:
            for name, values in edit(None, 0, meta):  # type: ignore[operator]
                w.add_metadata(name, values)
            for a in atts:
                w.add_attachment(a.name, a.media_type, bytes(a.data), a.log_time, a.create_time)
            for m in r.iter_raw():
                ch, sc = defs[m.topic]
                data = edit(m.topic, m.log_time_ns, m.data)  # type: ignore[operator]
                assert sc is not None
                w.write_encoded(
                    m.topic,
                    m.schema_name,
                    sc.encoding,
                    sc.data,
                    m.message_encoding,
                    data,
                    m.log_time_ns,
                    m.publish_time_ns,
                    m.sequence,
                    dict(ch.metadata),
                )


def test_damaged_checkpoint_falls_back(house_log: Path, tmp_path: Path) -> None:
    with LogReader(house_log) as r:
        times = [t for _tp, t, _rec in r.iter_messages([CHECKPOINT_TOPIC])]
    at_ns = times[3]
    bad = tmp_path / "bad.mcap"

    def edit(topic: str | None, t_ns: int, data: object) -> object:
        if topic == CHECKPOINT_TOPIC and t_ns == at_ns:
            rec = cdr.decode(msg.SessionCheckpoint.TYPE, bytes(data))  # type: ignore[arg-type]
            assert isinstance(rec, msg.SessionCheckpoint)
            flipped = rec.state.replace('"step":', '"step":1', 1)  # the CRC no longer holds
            return cdr.encode(
                msg.SessionCheckpoint(
                    rec.header, rec.version, rec.step, rec.crc32, flipped, rec.data
                )
            )
        return data

    _rewrite(house_log, bad, edit)
    notes: list[str] = []
    out = tmp_path / "b.mcap"
    res = branch_log(bad, repr(at_ns / 1e9), out, note=notes.append)
    assert len(notes) == 1 and "damaged" in notes[0] and "the one before" in notes[0]
    assert res.resumed_from == times[2] / 1e9
    assert_same_from(house_log, out, res.at_step * DT_NS)


def test_checkpoint_names_only_its_classes() -> None:
    """A checkpoint builds plain values and the classes it lists, nothing else."""
    from youbot_logs.config import Config

    cfg = Config()
    with pytest.raises(checkpoint.CheckpointError, match="may not"):
        checkpoint.decode('{"b": {"O": "Popen", "d": {}}}', b"", cfg, None)
    with pytest.raises(checkpoint.CheckpointError, match="outside"):
        checkpoint.decode('{"a": {"A": [0, 80], "dtype": "<f8", "shape": [10]}}', b"", cfg, None)
    state, data = checkpoint.encode({"x": (1.5, float("inf"), np.arange(3)), "c": cfg.planner}, cfg)
    back = checkpoint.decode(state, data, cfg, None)
    assert back["x"][:2] == (1.5, float("inf")) and back["c"] is cfg.planner
    assert np.array_equal(back["x"][2], np.arange(3))


def test_a_change_runs_and_replays_exactly(
    house_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "astar.mcap"
    change = ["--set", "planner.kind=astar", "-o", str(out), "--json"]
    rc = main(["branch", str(house_log), "--at", "event:plan_ok:3", *change])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert res["changes"] == [["planner.kind", "prm", "astar"]]
    with LogReader(out) as r:
        meta = r.metadata()
        assert meta["branch"]["at"] == repr(res["at"])
        assert meta["branch"]["changes"] == "planner.kind=astar"
        assert meta["youbot_logs"]["branch_parent_sha256"] == res["parent_sha256"]
    t_ns = res["at_step"] * DT_NS
    before = streams(house_log, t_ns, False)
    assert before == streams(out, t_ns, False)  # the prefix is the parent's
    assert streams(house_log, t_ns, True)["/plan"] != streams(out, t_ns, True)["/plan"]
    capsys.readouterr()
    rc = main(["replay", str(out), "--json", "--fail-on-diff", "--quiet"])
    rep = json.loads(capsys.readouterr().out)
    assert rc == 0, rep
    assert rep["plans_changed"] == 0 and rep["cells_changed_max"] == 0
    rc = main(["info", str(out), "--json"])
    info = json.loads(capsys.readouterr().out)
    assert info["branch"]["at_s"] == res["at"] and info["branch"]["changes"] == [
        "planner.kind=astar"
    ]
    from youbot_logs.compare import compare

    rows = compare([house_log, out]).to_dict("records")
    assert [r["branch_at_s"] for r in rows] == [res["at"], res["at"]]
    with LogReader(house_log) as r:
        ok_after = sum(
            1 for _tp, t, rec in r.iter_messages(["/events"]) if rec.name == "plan_ok" and t >= t_ns
        )
    assert rows[0]["plans_ok_after"] == ok_after
    assert rows[0]["coverage_at_branch"] == rows[1]["coverage_at_branch"]


@pytest.mark.parametrize(
    ("argv", "what"),
    [
        (["--at", "400"], "outside the log"),
        (["--at", "-1"], "outside the log"),
        (["--at", "event:collision"], "no collision event"),
        (["--at", "event:plan_ok:999"], "only"),
        (["--at", "5", "--set", "mapping.p_occ=0.8"], "cannot change"),
        (["--at", "soon"], "expected seconds"),
    ],
)
def test_bad_input_is_one_line(
    house_log: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
    what: str,
) -> None:
    out = tmp_path / "b.mcap"
    rc = main(["branch", str(house_log), *argv, "-o", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 1
    assert what in err and len(err.splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []


def test_foreign_and_other_version_logs(house_log: Path, tmp_path: Path) -> None:
    foreign = tmp_path / "foreign.mcap"
    with LogWriter(foreign) as w:
        w.write("/pose", 0, msg.PoseStamped())

    def version(topic: str | None, t_ns: int, data: object) -> object:
        if topic is None:
            return [
                (n, dict(v, format_version="0") if n == "youbot_logs" else v)
                for n, v in data  # type: ignore[attr-defined]
            ]
        return data

    old = tmp_path / "v0.mcap"
    _rewrite(house_log, old, version)
    for log, what in ((foreign, "foreign bag"), (old, "format version 0")):
        out = tmp_path / "b.mcap"
        with pytest.raises(LogError, match=what):
            branch_log(log, "5", out)
        assert not out.exists() and not (tmp_path / "b.mcap.partial").exists()
    with pytest.raises(ConfigError):
        branch_log(house_log, "5", tmp_path / "b.mcap", duration=-1.0)


def test_branch_file_is_whole_and_valid(house_log: Path, tmp_path: Path) -> None:
    """The prefix's chunks are copied as they are: the file verifies, its summary counts every
    message, and Foxglove's reader takes it."""
    import shutil

    from conftest import foxglove_check_tool

    out = tmp_path / "b.mcap"
    branch_log(house_log, "30", out)
    with LogReader(out) as r, LogReader(house_log) as p:
        s = r.verify()
        assert s.indexed and not s.damaged
        assert {t: i.count for t, i in s.topics.items()} == {
            t: i.count for t, i in p.summary.topics.items()
        }
    tool = foxglove_check_tool()
    if shutil.which("node") is None or not tool.exists():
        pytest.skip("node or foxglove-check not available")
    check = subprocess.run([str(tool), str(out)], capture_output=True, text=True)
    if check.returncode == 2:
        pytest.skip(f"foxglove-check could not install its libraries: {check.stderr.strip()}")
    assert check.returncode == 0 and not json.loads(check.stdout)["errors"]


@pytest.fixture(scope="module", params=["seed", "best"])
def long_log(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """300 s of a house session, seed and best stacks (the best one may end ``explored``)."""
    out = tmp_path_factory.mktemp(f"long-{request.param}") / f"{request.param}.mcap"
    return record(out, "--preset", request.param, duration=300.0)


def _window(path: Path, t_ns: int, end_ns: int) -> list[tuple[str, int, int, bytes]]:
    with LogReader(path) as r:
        return sorted(
            (m.topic, m.log_time_ns, m.sequence, bytes(m.data))
            for m in r.iter_raw(since_ns=t_ns)
            if t_ns <= m.log_time_ns < end_ns and m.topic not in LATCHED
        )


def test_no_change_at_five_instants_of_a_long_session(long_log: Path, tmp_path: Path) -> None:
    """Five instants spread over a 300 s session: each branch, resumed from the checkpoint
    before it, continues for 4 s exactly as the parent did (every topic, byte for byte)."""
    with LogReader(long_log) as r:
        assert r.summary.end_ns is not None
        end_s = r.summary.end_ns / 1e9
    for k, share in enumerate((0.12, 0.33, 0.54, 0.76, 0.95)):
        at = f"{round(share * (end_s - 5.0), 2)}"
        out = tmp_path / f"b{k}.mcap"
        t_ns = _branch(long_log, at, out, duration=4.0)
        window = _window(long_log, t_ns, t_ns + 4_000_000_000)
        assert window and [m[0] for m in window].count("/scan") >= 30
        assert _window(out, t_ns, t_ns + 4_000_000_000) == window, f"at {at} s"
