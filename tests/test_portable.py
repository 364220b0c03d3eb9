"""Bit for bit on every CPU: the golden session recorded and replayed under other CPU variants.

This machine is made to behave like others (docs/exactness.md): glibc picks another build of its
maths functions (``GLIBC_TUNABLES=glibc.cpu.hwcaps=-FMA`` and friends), numpy's SIMD dispatch
is narrowed to its baseline (``NPY_DISABLE_CPU_FEATURES``), numba compiles for a generic CPU
(``NUMBA_CPU_NAME=generic``). Each variant records the golden session in a fresh process and
replays the reference log: the messages must equal the golden ones and the replay must differ
in nothing. A probe in the same process shows that the variant really changed the maths
libraries (libm's own results differ without FMA on a CPU that has it).
"""

from __future__ import annotations

import functools
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REFERENCE_LOG, golden, golden_mismatch, message_digest

from youbot_logs.cli import main

TESTS = Path(__file__).resolve().parent
PROBE = TESTS / "portable_probe.py"
CONTROL = ("GLIBC_TUNABLES", "NPY_DISABLE_CPU_FEATURES", "NUMBA_CPU_NAME")


@functools.cache
def _numpy_dispatch() -> str:
    """numpy's SIMD dispatch targets this CPU offers (asked of a process with no variant set,
    so it holds when the tests themselves run under a variant)."""
    code = (
        "import numpy._core._multiarray_umath as m; "
        "print(' '.join(f for f in m.__cpu_dispatch__ if m.__cpu_features__.get(f)))"
    )
    env = {k: v for k, v in os.environ.items() if k not in CONTROL}
    proc = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    return proc.stdout.strip()


def _cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.partition(":")[2].split())
    return set()


VARIANTS: dict[str, dict[str, str]] = {
    "native": {},
    "libm-no-fma": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-FMA"},
    "libm-no-avx2": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2"},
    "baseline-x86-64": {
        "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX,-AVX2,-FMA",
        "NPY_DISABLE_CPU_FEATURES": "<every dispatch target numpy finds>",
        "NUMBA_CPU_NAME": "generic",
    },
}


def _env(variant: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in CONTROL}
    env.update(variant)
    if "NPY_DISABLE_CPU_FEATURES" in variant:
        targets = _numpy_dispatch()
        if targets:
            env["NPY_DISABLE_CPU_FEATURES"] = targets
        else:
            del env["NPY_DISABLE_CPU_FEATURES"]
    return env


def _probe(tmp_path: Path, name: str) -> dict[str, object]:
    out = tmp_path / f"{name}.mcap"
    proc = subprocess.run(
        [sys.executable, str(PROBE), str(out), str(REFERENCE_LOG)],
        env=_env(VARIANTS[name]),
        capture_output=True,
        text=True,
        timeout=600,
        cwd=TESTS,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    result: dict[str, object] = json.loads(proc.stdout.strip().splitlines()[-1])
    result["log"] = out
    return result


@pytest.fixture(scope="module")
def native_libm(tmp_path_factory: pytest.TempPathFactory) -> str:
    code = "import sys; sys.path.insert(0, sys.argv[1]); import portable_probe as p; "
    code += "print(p.libm_fingerprint())"
    proc = subprocess.run(
        [sys.executable, "-c", code, str(TESTS)],
        env=_env({}),
        capture_output=True,
        text=True,
        check=True,
    )
    return proc.stdout.strip()


def test_reference_log_is_the_golden_session() -> None:
    assert REFERENCE_LOG.stat().st_size <= 1_000_000
    assert message_digest(REFERENCE_LOG) == golden()["digest"]


def test_reference_log_replays_with_zero_difference(capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    assert main(["replay", str(REFERENCE_LOG), "--json"]) == 0
    s = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    _assert_zero(s)


def _assert_zero(s: dict[str, object]) -> None:
    assert s["maps_compared"] == golden()["topics"]["/map/state"]["count"]
    assert s["plans_compared"] == golden()["topics"]["/plan"]["count"]
    assert s["cells_changed_max"] == 0
    assert s["plans_changed"] == 0
    assert s["max_abs_dp_max"] == 0.0
    assert s["unresolved"] == 0


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_golden_session_under_cpu_variant(tmp_path: Path, name: str, native_libm: str) -> None:
    r = _probe(tmp_path, name)
    assert r["record_rc"] == 0 and r["replay_rc"] == 0
    # The variant took effect: the maths libraries of that process are not the native ones.
    on_x86 = platform.machine() in ("x86_64", "AMD64")
    if name == "libm-no-fma" and on_x86 and "fma" in _cpu_flags():
        assert r["libm"] != native_libm, "GLIBC_TUNABLES did not change libm's results"
    if name == "baseline-x86-64":
        assert r["numpy_dispatch"] == []
        assert r["numba_cpu"] == "generic"
    problem = golden_mismatch(Path(str(r["log"])))
    assert problem is None, f"[{name}] {problem}"
    replay = r["replay"]
    assert isinstance(replay, dict)
    _assert_zero(replay)


def _copy_with_one_byte_changed(src: Path, dst: Path, topic: str, index: int) -> None:
    """A real MCAP copy of ``src`` where message ``index`` of ``topic`` has its last byte
    flipped (schemas, channels, times and all other messages as they were)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with src.open("rb") as f_in, dst.open("wb") as f_out:
        reader = make_reader(f_in)
        writer = Writer(f_out)
        writer.start(profile="ros2", library="test")
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        seen = 0
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is not None and schema.id not in schema_ids:
                schema_ids[schema.id] = writer.register_schema(
                    schema.name, schema.encoding, schema.data
                )
            if channel.id not in channel_ids:
                channel_ids[channel.id] = writer.register_channel(
                    channel.topic,
                    channel.message_encoding,
                    schema_ids.get(channel.schema_id, 0),
                    dict(channel.metadata),
                )
            data = message.data
            if channel.topic == topic:
                if seen == index:
                    data = data[:-1] + bytes([data[-1] ^ 0x01])
                seen += 1
            writer.add_message(
                channel_ids[channel.id], message.log_time, data, message.publish_time
            )
        writer.finish()


def test_golden_mismatch_names_topic_and_message(tmp_path: Path) -> None:
    same = tmp_path / "same.mcap"
    _copy_with_one_byte_changed(REFERENCE_LOG, same, "/none", 0)
    assert golden_mismatch(same) is None
    bad = tmp_path / "bad.mcap"
    _copy_with_one_byte_changed(REFERENCE_LOG, bad, "/pose", 7)
    problem = golden_mismatch(bad)
    assert problem is not None
    assert "differs from the golden session" in problem and "on /pose;" in problem
    assert "/pose message #7 (log time 0.350 s)" in problem, problem


# pybullet's own part: ray casts against the obstacle meshes and contact queries of the base,
# 1,000 control steps of a reactive wanderer (its commands depend on the scans, so any change in
# a ray moves the path). pybullet imports sin, cos, atan2, acos, exp, pow from libm; this shows
# that the calls the simulator makes for us give the same bits whichever build libm picks.
_PYBULLET_SCRIPT = r"""
import hashlib, sys
import numpy as np
from youbot_logs import pmath
from youbot_logs.sim import World, load_scene
h = hashlib.sha256()
contacts = 0
with World(load_scene(sys.argv[1])) as w:
    scan = w.scan()
    for k in range(1000):
        t = k * w.dt
        blocked = float(np.min(scan.ranges[np.abs(scan.angles) < 0.6])) < 0.9
        turn = 0.9 if blocked else 0.6 * pmath.sin(0.21 * t)
        res = w.drive(0.0 if blocked else 0.9, 0.2 * pmath.sin(0.13 * t), turn)
        contacts += res.collided
        scan = w.scan()
        h.update(repr((res.collided, res.pose)).encode())
        h.update(scan.ranges.tobytes())
print(h.hexdigest(), contacts)
"""


@pytest.mark.parametrize("scene", ["house", "random:4"])
def test_pybullet_results_do_not_depend_on_the_cpu_variant(scene: str) -> None:
    outs = {}
    for name in ("native", "libm-no-fma", "baseline-x86-64"):
        proc = subprocess.run(
            [sys.executable, "-c", _PYBULLET_SCRIPT, scene],
            env=_env(VARIANTS[name]),
            capture_output=True,
            text=True,
            timeout=300,
            cwd=TESTS,
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
        outs[name] = proc.stdout.strip()
    assert len(set(outs.values())) == 1, outs
