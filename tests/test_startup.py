"""Start-up: a command imports only what it uses (issue 15; bench/startup.py times it)."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
from pathlib import Path

from conftest import REFERENCE_LOG

ROOT = Path(__file__).resolve().parents[1]

_PROBE = r"""
import contextlib, io, json, sys
from youbot_logs.cli import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    rc = main(sys.argv[1:])
heavy = ("rerun", "pandas", "pyarrow", "matplotlib", "ray", "pybullet")
heavy = [m for m in heavy if m in sys.modules]
compiled = [m for m in ("numba", "scipy", "scipy.ndimage", "scipy.linalg") if m in sys.modules]
print(json.dumps({"rc": rc, "heavy": heavy, "compiled": compiled}))
"""


def _loaded(*argv: str) -> list[str]:
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, cwd=ROOT, check=True
    )
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["rc"] == 0, proc.stderr
    heavy: list[str] = result["heavy"]
    return heavy


def _compiled(*argv: str) -> list[str]:
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, cwd=ROOT, check=True
    )
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["rc"] == 0, proc.stderr
    compiled: list[str] = result["compiled"]
    return compiled


def test_info_and_config_load_neither_numba_nor_scipy() -> None:
    assert _compiled("info", str(REFERENCE_LOG), "--json") == []
    assert _compiled("config") == []


def test_replay_json_loads_numba_but_no_scipy_module() -> None:
    # The mapping kernel needs numba (whose import checks scipy's version: the bare package);
    # neither scipy.ndimage nor scipy.linalg (numba's BLAS probe, youbot_logs._numba_init).
    loaded = _compiled("replay", str(REFERENCE_LOG), "--json")
    assert "numba" in loaded
    assert "scipy.ndimage" not in loaded and "scipy.linalg" not in loaded


def test_replay_json_loads_neither_rerun_nor_pandas() -> None:
    assert _loaded("replay", str(REFERENCE_LOG), "--json") == []


def test_info_loads_no_heavy_module() -> None:
    assert _loaded("info", str(REFERENCE_LOG), "--json") == []


def test_help_loads_no_heavy_module() -> None:
    assert _loaded("config") == []


def _cli(*argv: str) -> subprocess.CompletedProcess[str]:
    """``python -m youbot_logs.cli ARGV`` as a process (the console script's path: the collector
    paused for the start-up, the fast exit of ``info`` and ``replay``)."""
    return subprocess.run(
        [sys.executable, "-m", "youbot_logs.cli", *argv], capture_output=True, text=True, cwd=ROOT
    )


def test_fast_exit_keeps_output_and_exit_codes() -> None:
    from youbot_logs.cli import main

    for argv in (["replay", str(REFERENCE_LOG), "--json"], ["info", str(REFERENCE_LOG), "--json"]):
        proc = _cli(*argv)
        assert proc.returncode == 0, proc.stderr
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            assert main(argv) == 0
        assert json.loads(proc.stdout) == json.loads(out.getvalue())
    missing = _cli("info", str(ROOT / "no-such-log.mcap"))
    assert missing.returncode == 1
    assert missing.stderr.startswith("youbot-logs: ") and "no-such-log.mcap" in missing.stderr


def test_fast_exit_after_an_rrd_leaves_the_whole_recording(tmp_path: Path) -> None:
    """``replay --rrd`` ends without the interpreter's teardown once its recording is closed:
    the file written that way holds every row a normal exit writes (and ends in its footer)."""
    from rrd_readback import rrd_summary

    from youbot_logs.cli import main
    from youbot_logs.replay.display import rerun_out as ro

    fast, normal = tmp_path / "fast.rrd", tmp_path / "normal.rrd"
    proc = _cli("replay", str(REFERENCE_LOG), "--rrd", str(fast), "--json")
    assert proc.returncode == 0, proc.stderr
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["replay", str(REFERENCE_LOG), "--rrd", str(normal), "--json"]) == 0
    assert ro.open_recordings() == 0
    a, b = rrd_summary(fast), rrd_summary(normal)
    assert a.rows == b.rows and a.rows[ro.SCAN] == json.loads(proc.stdout)["scans"]
    assert a.static == b.static and a.blueprints == b.blueprints
    assert fast.read_bytes()[-12:-4] == normal.read_bytes()[-12:-4] == b"RRF2FOOT"


def test_open_recordings_counts_unclosed_sinks(tmp_path: Path) -> None:
    from youbot_logs.cli.main import _recording_open
    from youbot_logs.replay.display import rerun_out as ro

    before = ro.open_recordings()
    sink = ro.RerunSink.to_file(tmp_path / "a.rrd", ro.replay_blueprint())
    assert ro.open_recordings() == before + 1 and _recording_open()
    sink.close()
    sink.close()
    assert ro.open_recordings() == before


_KERNELS = r"""
import json, sys
import numba, numpy as np
from numba.core.registry import cpu_target
from youbot_logs import config, stack
grid = stack.warm_up(config.Config(), batched=True)  # every kernel from numba's cache
registries = len(cpu_target.target_context._registries)

@numba.njit
def fresh(a):  # not cached: compiled here, after the light start
    return a.sum(), np.empty(2).size, str(a.size)

print(json.dumps({
    "registries_after_cached": registries,
    "fresh": list(fresh(np.arange(4.0))),
    "registries_after_compile": len(cpu_target.target_context._registries),
    "scipy_linalg": "scipy.linalg" in sys.modules,
}))
"""


def test_cached_kernels_load_without_numba_registries_and_compiling_still_works() -> None:
    # youbot_logs._numba_init: the cached kernels need numba's runtime, not its registries; a
    # kernel compiled afterwards gets numba's full target, still without scipy.linalg. Twice:
    # the first run fills numba's cache on a fresh checkout.
    for _ in range(2):
        proc = subprocess.run(
            [sys.executable, "-c", _KERNELS], capture_output=True, text=True, cwd=ROOT, check=True
        )
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    assert r["registries_after_cached"] == 0
    assert r["fresh"] == [6.0, 2, "4"]
    assert r["registries_after_compile"] > 0
    assert r["scipy_linalg"] is False


_NO_PANDAS_PROBE = r"""
import atexit, os, sys
from youbot_logs.cli.main import run
exit_now = os._exit


def loaded():
    sys.stderr.write("LOADED " + " ".join(m for m in ("pandas", "pyarrow") if m in sys.modules))
    sys.stderr.write("\n")


def report(code):  # the fast exit: say what was loaded, then end as the command does
    atexit.unregister(loaded)
    loaded()
    exit_now(code)


atexit.register(loaded)  # a command that exits as usual
os._exit = report
sys.argv = ["youbot-logs", *sys.argv[1:]]
run()
"""


def _without_pandas_probe(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", _NO_PANDAS_PROBE, *argv], capture_output=True, text=True, cwd=ROOT
    )


def test_replay_rrd_runs_without_pandas_and_writes_the_same_rows(tmp_path: Path) -> None:
    """``replay --rrd`` never loads pandas (youbot_logs.cli._no_pandas); its recording holds
    the same rows, row for row, as one written in a process that has pandas loaded."""
    import pandas  # noqa: F401  (this process: pandas loaded before the recording starts)
    from rrd_readback import rrd_rows

    from youbot_logs.cli import main

    lean, usual = tmp_path / "lean.rrd", tmp_path / "usual.rrd"
    proc = _without_pandas_probe("replay", str(REFERENCE_LOG), "--json", "--rrd", str(lean))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines()[-1] == "LOADED pyarrow"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["replay", str(REFERENCE_LOG), "--rrd", str(usual), "--json"]) == 0
    a, b = rrd_rows(lean), rrd_rows(usual)
    assert a.keys() == b.keys() and "metrics/cells_changed" in a
    for entity in a:
        assert a[entity] == b[entity], entity


def test_view_runs_without_pandas(tmp_path: Path) -> None:
    rrd = tmp_path / "view.rrd"
    proc = _without_pandas_probe("view", str(REFERENCE_LOG), "--rrd", str(rrd))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines()[-1] == "LOADED pyarrow"
    assert rrd.stat().st_size > 0


def test_foreign_replay_rrd_runs_without_pandas(tmp_path: Path) -> None:
    """A bag written by rosbags, replayed A vs B into an ``.rrd``: no pandas either."""
    from bag_world import bag

    room = bag("cli_room", duration_s=8.0, map_every_s=4.0, splits=2)
    rrd = tmp_path / "bag.rrd"
    proc = _without_pandas_probe(
        "replay", str(room), "--json", "--rrd", str(rrd), "--set", "mapping.p_free=0.4"
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines()[-1] == "LOADED pyarrow"
    assert json.loads(proc.stdout)["cells_changed"] > 0 and rrd.stat().st_size > 0


def test_replay_metrics_keep_pandas(tmp_path: Path) -> None:
    """``--metrics`` writes tables: that command keeps pandas (and writes them)."""
    out = tmp_path / "m.csv"
    rrd = str(tmp_path / "a.rrd")
    proc = _without_pandas_probe(
        "replay", str(REFERENCE_LOG), "--json", "--rrd", rrd, "--metrics", str(out)
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines()[-1] == "LOADED pandas pyarrow"
    assert json.loads(proc.stdout)["metrics"]


_BLOCK_PROBE = r"""
import sys
from youbot_logs.cli._no_pandas import without_pandas
before = list(sys.meta_path)
with without_pandas() as blocked:
    try:
        import pandas
        raise SystemExit("pandas imported inside the block")
    except ModuleNotFoundError as exc:
        assert "runs without pandas" in str(exc), exc
with without_pandas(enabled=False) as off:
    pass
assert sys.meta_path == before
import pandas  # after the block: as usual
with without_pandas() as again:  # loaded already: nothing to do
    import pandas.api.types
print(blocked, off, again)
"""


def test_without_pandas_blocks_only_inside_and_only_when_not_loaded() -> None:
    proc = subprocess.run(
        [sys.executable, "-c", _BLOCK_PROBE], capture_output=True, text=True, cwd=ROOT
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "False", "False"]
